"""Helpers of the joystick tests: bags written with rosbags, FIFO writers, child nodes."""

import os
from pathlib import Path
import signal
import subprocess
import threading

import numpy as np
from ros_helpers import installed_executable
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
JOY = 'sensor_msgs/msg/Joy'
STORAGE_PLUGINS = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


def joy_bytes(axes, buttons, stamp_ns=0, frame_id='joy'):
    """CDR bytes of a Joy built with the rosbags type store (not with our own code)."""
    types = TYPESTORE.types
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    message = types[JOY](
        header=types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
            frame_id=frame_id),
        axes=np.asarray(axes, dtype=np.float32), buttons=np.asarray(buttons, dtype=np.int32))
    return bytes(TYPESTORE.serialize_cdr(message, JOY))


def string_bytes(text):
    message = TYPESTORE.types['std_msgs/msg/String'](data=text)
    return bytes(TYPESTORE.serialize_cdr(message, 'std_msgs/msg/String'))


def write_bag(path, topics, storage='mcap', version=9):
    """A rosbag2 at ``path``: ``topics`` maps (topic, type) -> [(timestamp_ns, bytes)]."""
    with Writer(path, version=version, storage_plugin=STORAGE_PLUGINS[storage]) as writer:
        connections = {key: writer.add_connection(key[0], key[1], typestore=TYPESTORE)
                       for key in topics}
        rows = sorted((timestamp, key, data) for key, messages in topics.items()
                      for timestamp, data in messages)
        for timestamp, key, data in rows:
            writer.write(connections[key], timestamp, data)
    return Path(path)


def joy_series(count, period_ns, start_ns=1_700_000_000_000_000_000):
    """(timestamp_ns, axes, buttons) of a recognisable series: axes[2] counts up."""
    return [(start_ns + index * period_ns,
             (round(0.01 * (index % 100), 2), -0.5, float(index)),
             (index % 2, 0)) for index in range(count)]


def write_joy_bag(path, series, storage='mcap', version=9, topic='/joy', extra=None):
    topics = {(topic, JOY): [(t, joy_bytes(axes, buttons, stamp_ns=t))
                             for t, axes, buttons in series]}
    topics.update(extra or {})
    return write_bag(path, topics, storage, version)


def start_node(executable, params, env, params_file=None, **popen_kwargs):
    """Start an installed joystick_bridge executable with ``-p name:=value`` parameters."""
    arguments = [str(installed_executable('joystick_bridge', executable)), '--ros-args']
    if params_file is not None:
        arguments += ['--params-file', str(params_file)]
    for name, value in params.items():
        arguments += ['-p', f'{name}:={_param_text(value)}']
    env = {**env, 'PYTHONFAULTHANDLER': '1'}
    popen_kwargs.setdefault('stdout', subprocess.PIPE)
    popen_kwargs.setdefault('stderr', subprocess.STDOUT)
    return subprocess.Popen(arguments, env=env, text=True, **popen_kwargs)


def run_node(executable, params, env, timeout=60):
    """Run an executable to its end; return (exit code, stdout, stderr)."""
    process = start_node(executable, params, env, stderr=subprocess.PIPE)
    stdout, stderr = process.communicate(timeout=timeout)
    return process.returncode, stdout, stderr


def stop_node(process, signum=signal.SIGINT, timeout=30):
    """Send ``signum``; return (exit code, combined output)."""
    if process.poll() is None:
        process.send_signal(signum)
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        # SIGABRT makes faulthandler (PYTHONFAULTHANDLER in the child's env) show where
        # it hangs, in the output that the failing assertion prints.
        process.send_signal(signal.SIGABRT)
        try:
            output, _ = process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            output, _ = process.communicate()
    return process.returncode, output


def _param_text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_param_text(item) for item in value) + ']'
    return str(value)


class FifoWriter:
    """The writing end of a FIFO standing in for /dev/input/js*; open blocks for a reader."""

    def __init__(self, path, timeout=30.0):
        self.fd = None
        opened = threading.Event()

        def open_blocking():
            self.fd = os.open(path, os.O_WRONLY)
            opened.set()

        thread = threading.Thread(target=open_blocking, daemon=True)
        thread.start()
        if not opened.wait(timeout):
            # Unblock the thread's open() by becoming its reader, then give up.
            os.close(os.open(path, os.O_RDONLY | os.O_NONBLOCK))
            raise TimeoutError(f'no reader opened {path}')

    def write(self, data):
        os.write(self.fd, data)

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


class JoyCollector:
    """A subscription on /joy that keeps every message and a test-side receipt time."""

    def __init__(self, node, depth=1000):
        import time

        from sensor_msgs.msg import Joy

        self._time = time.monotonic
        self.messages = []
        self.receipt_times = []
        self.subscription = node.create_subscription(Joy, 'joy', self._keep, depth)

    def _keep(self, message):
        self.messages.append(message)
        self.receipt_times.append(self._time())

    def values(self):
        return [(tuple(round(v, 5) for v in m.axes), tuple(m.buttons)) for m in self.messages]

    def last_matches(self, axes=None, buttons=None):
        if not self.messages:
            return False
        message = self.messages[-1]
        if axes is not None and (len(message.axes) != len(axes)
                                 or not np.allclose(message.axes, axes, atol=1e-4)):
            return False
        return buttons is None or list(message.buttons) == list(buttons)
