"""Benchmark of joystick_bridge: joy_bridge latency and joy_replay timing, through DDS.

Run with the overlay sourced (``source env.sh``): ``python bench/joy.py``. It starts the
installed joy_bridge and joy_replay executables as separate processes, as a user would,
and measures from this process:

- bridge latency: from writing one js_event into the FIFO that joy_bridge reads to the
  receipt of the /joy message it caused (both instants on this process's monotonic
  clock), with the default 1 ms coalesce window and with none;
- replay timing error: actual minus recorded gap between consecutive /joy messages of a
  bag written at 100 Hz and at 1 kHz, at receipt here and at publication (header.stamp,
  joy_replay restamps on publish).

Prints a table and writes bench/results/joy.json. Unless ROS_DOMAIN_ID is set, it uses a
domain in 101..200, away from the test sessions' 1..100.
"""

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
INSTALL_LIB = REPO_ROOT / 'ros2_ws' / 'install' / 'joystick_bridge' / 'lib' / 'joystick_bridge'
RESULTS = REPO_ROOT / 'bench' / 'results' / 'joy.json'
os.environ.setdefault('ROS_DOMAIN_ID', str(101 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from machine import machine_description  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from sensor_msgs.msg import Joy  # noqa: E402

from joystick_bridge.bag_io import JOY_TYPE, JoySample, serialize_joy, TYPESTORE  # noqa: E402
from joystick_bridge.js_event import JS_EVENT_AXIS, pack_js_event  # noqa: E402

SEQUENCE_BASE = 1000  # raw axis value of event 0; later events count up from it


def start(executable, params):
    arguments = [str(INSTALL_LIB / executable), '--ros-args']
    for name, value in params.items():
        arguments += ['-p', f'{name}:={value}']
    return subprocess.Popen(arguments, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def stop(process):
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=30)
    return output


class Listener:
    """A /joy subscription spun in a background thread; keeps receipt times."""

    def __init__(self, context, name):
        self.node = rclpy.create_node(name, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.received = []  # (monotonic ns at receipt, message)
        self.node.create_subscription(Joy, 'joy', self._keep, 5000)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._running = True
        self._thread.start()

    def _keep(self, message):
        self.received.append((time.monotonic_ns(), message))

    def _spin(self):
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for(self, predicate, timeout=60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.005)
        return predicate()

    def close(self):
        self._running = False
        self._thread.join()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


def percentiles_ms(values_ns):
    values = np.asarray(values_ns, dtype=float) * 1e-6
    return {'p50_ms': float(np.percentile(values, 50)), 'p99_ms': float(np.percentile(values, 99)),
            'max_ms': float(values.max()), 'count': int(values.size)}


def bench_bridge(context, coalesce_ms, events, period_s):
    with tempfile.TemporaryDirectory() as tmp:
        fifo = Path(tmp) / 'js0'
        os.mkfifo(fifo)
        bridge = start('joy_bridge', {'dev': fifo, 'deadzone': 0.0, 'autorepeat_rate': 0.0,
                                      'coalesce_interval_ms': coalesce_ms})
        listener = Listener(context, f'bench_bridge_{coalesce_ms}')
        writer = os.open(fifo, os.O_WRONLY)  # blocks until the bridge opens it
        try:
            # Warm up until the first message crosses (discovery), then measure.
            value = 1
            while not listener.wait_for(lambda: listener.received, timeout=0.2):
                os.write(writer, pack_js_event(0, value, JS_EVENT_AXIS, 0))
                value = 1 - value
            time.sleep(0.2)
            listener.received.clear()
            written = []
            for index in range(events):
                written.append(time.monotonic_ns())
                os.write(writer, pack_js_event(index, -(SEQUENCE_BASE + index), JS_EVENT_AXIS, 0))
                time.sleep(period_s)
            listener.wait_for(lambda: len(listener.received) >= events, timeout=10.0)
        finally:
            os.close(writer)
            listener.close()
            stop(bridge)
    latencies = []
    seen = set()
    for receipt_ns, message in listener.received:
        index = round(message.axes[0] * 32767) - SEQUENCE_BASE
        if 0 <= index < events:
            latencies.append(receipt_ns - written[index])
            seen.add(index)
    # How long after each missing event the next one was written (a short gap: both
    # were in the bridge's buffer at one read).
    next_write_gaps = [(written[i + 1] - written[i]) * 1e-6 for i in range(events - 1)
                       if i not in seen]
    # An event whose value never appears: most likely read together with a later one
    # (the message carries the newer state, the point of coalescing); a message lost in
    # transport would look the same here.
    return {'coalesce_interval_ms': coalesce_ms, 'events': events,
            'superseded': events - len(latencies),
            'superseded_next_write_gap_ms': next_write_gaps, **percentiles_ms(latencies)}


def write_bench_bag(path, rate_hz, count):
    period_ns = round(1e9 / rate_hz)
    start_ns = time.time_ns()
    timestamps = [start_ns + index * period_ns for index in range(count)]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection('/joy', JOY_TYPE, typestore=TYPESTORE)
        for index, timestamp in enumerate(timestamps):
            sample = JoySample(timestamp, timestamp, 'joy', (0.0, 0.0, float(index)), (0, 0))
            writer.write(connection, timestamp, serialize_joy(sample))
    return timestamps


def bench_replay(context, rate_hz, count):
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bag'
        recorded = write_bench_bag(bag, rate_hz, count)
        listener = Listener(context, f'bench_replay_{int(rate_hz)}')
        replay = start('joy_replay', {'bag': bag, 'wait_for_subscribers': 1})
        try:
            listener.wait_for(lambda: replay.poll() is not None, timeout=120.0)
            time.sleep(0.3)
        finally:
            output = stop(replay)
            listener.close()
    by_index = {round(message.axes[2]): (receipt, message) for receipt, message in
                listener.received}
    indices = sorted(by_index)
    receipt_errors, publish_errors = [], []
    for first, second in zip(indices, indices[1:], strict=False):
        if second != first + 1:
            continue
        recorded_gap = recorded[second] - recorded[first]
        receipt_errors.append(by_index[second][0] - by_index[first][0] - recorded_gap)
        stamp = [by_index[i][1].header.stamp for i in (first, second)]
        sent_gap = (stamp[1].sec - stamp[0].sec) * 10**9 + stamp[1].nanosec - stamp[0].nanosec
        publish_errors.append(sent_gap - recorded_gap)
    return {
        'rate_hz': rate_hz, 'messages': count, 'received': len(by_index),
        'lost': count - len(by_index),
        'exit_ok': 'replay finished' in output,
        'receipt_abs_error': percentiles_ms(np.abs(receipt_errors)),
        'publish_abs_error': percentiles_ms(np.abs(publish_errors)),
        'receipt_signed_p50_ms': float(np.percentile(receipt_errors, 50)) * 1e-6,
    }


def median_of(rows, *keys):
    values = []
    for row in rows:
        for key in keys:
            row = row[key]
        values.append(row)
    return float(np.median(values))


def summarise(runs, kind, key, value_keys):
    """Per configuration: the median over runs of each statistic, and every run's value."""
    summary = []
    for position, first in enumerate(runs[0][kind]):
        rows = [run[kind][position] for run in runs]
        entry = {key: first[key]}
        for name, path in value_keys.items():
            entry[name] = median_of(rows, *path)
            entry[name + '_runs'] = [median_of([row], *path) for row in rows]
        summary.append(entry)
    return summary


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--events', type=int, default=500, help='js_events per bridge run')
    parser.add_argument('--seconds', type=float, default=5.0, help='length of each replay bag')
    parser.add_argument('--repeats', type=int, default=3,
                        help='runs of everything; the table shows medians over runs')
    args = parser.parse_args()
    context = Context()
    rclpy.init(context=context)
    runs = []
    try:
        for _ in range(args.repeats):
            runs.append({
                'load_average_1min': os.getloadavg()[0],
                'bridge_latency': [bench_bridge(context, coalesce, args.events, period_s=0.01)
                                   for coalesce in (1, 0)],
                'replay_timing': [bench_replay(context, rate, int(rate * args.seconds))
                                  for rate in (100.0, 1000.0)]})
    finally:
        context.try_shutdown()
    bridge = summarise(runs, 'bridge_latency', 'coalesce_interval_ms', {
        'p50_ms': ('p50_ms',), 'p99_ms': ('p99_ms',), 'max_ms': ('max_ms',),
        'superseded': ('superseded',)})
    replay = summarise(runs, 'replay_timing', 'rate_hz', {
        'receipt_p50_ms': ('receipt_abs_error', 'p50_ms'),
        'receipt_p99_ms': ('receipt_abs_error', 'p99_ms'),
        'publish_p50_ms': ('publish_abs_error', 'p50_ms'),
        'publish_p99_ms': ('publish_abs_error', 'p99_ms'),
        'lost': ('lost',)})
    for entry, row in zip(replay, runs[0]['replay_timing'], strict=True):
        entry['messages'] = row['messages']
    results = {'machine': machine_description(),
               'date_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
               'repeats': args.repeats, 'bridge_events': args.events,
               'replay_seconds': args.seconds,
               'summary': {'bridge_latency': bridge, 'replay_timing': replay},
               'runs': runs,
               'targets': {'bridge_p99_ms': 5.0, 'replay_100hz_p99_ms': 2.0}}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + '\n')

    loads = ', '.join(f'{run["load_average_1min"]:.2f}' for run in runs)
    print(f'machine: {results["machine"]["platform"]}, {results["machine"]["cpus"]} cpus, '
          f'1-min load at the start of each run: {loads}')
    print(f'medians over {args.repeats} runs (superseded, lost: totals over the runs); '
          'at the right, the p99 of each run')
    print('\njoy_bridge latency, FIFO write -> /joy receipt (ms), '
          f'{args.events} events at 100 Hz per run')
    print(f'{"coalesce_interval_ms":>20} {"superseded":>10} {"p50":>7} {"p99":>7} {"max":>7}'
          '  p99 per run')
    for row in bridge:
        print(f'{row["coalesce_interval_ms"]:>20} {sum(row["superseded_runs"]):>10.0f} '
              f'{row["p50_ms"]:>7.3f} '
              f'{row["p99_ms"]:>7.3f} {row["max_ms"]:>7.3f}  '
              + ' '.join(f'{value:.3f}' for value in row['p99_ms_runs']))
    print('\njoy_replay timing error |actual - recorded inter-arrival| (ms), '
          f'{args.seconds:g} s bags')
    print(f'{"rate":>7} {"msgs":>6} {"lost":>5} {"receipt p50":>12} {"receipt p99":>12} '
          f'{"publish p50":>12} {"publish p99":>12}  receipt p99 per run')
    for row in replay:
        print(f'{row["rate_hz"]:>5.0f}Hz {row["messages"]:>6} {sum(row["lost_runs"]):>5.0f} '
              f'{row["receipt_p50_ms"]:>12.3f} {row["receipt_p99_ms"]:>12.3f} '
              f'{row["publish_p50_ms"]:>12.3f} {row["publish_p99_ms"]:>12.3f}  '
              + ' '.join(f'{value:.3f}' for value in row['receipt_p99_ms_runs']))
    print(f'\nwrote {RESULTS.relative_to(REPO_ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
