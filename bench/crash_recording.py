"""Crash recording: /joy messages published vs recovered after joy_record is SIGKILLed.

For each storage (mcap, sqlite3) and rate (100 Hz, 1 kHz) it starts the installed
joy_record as a separate process, publishes ``--seconds`` of /joy at that rate from this
process, SIGKILLs the recorder ``--kill-after`` s after the last message (0: at once, the
worst case) and reads the bag back as joy_replay does (bag_io.read_joy_session, which
recovers a bag whose writer died). Reports published, recovered, lost and the lost
messages as seconds of input, split into those after the last recovered message (what
the kill cost) and those dropped before it (the recorder never received them).
Prints a table, writes bench/results/crash_recording.json.

    python bench/crash_recording.py [--seconds 3] [--kill-after 0] [--repeats 2]
"""

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
RECORDER = REPO_ROOT / 'ros2_ws' / 'install' / 'joystick_bridge' / 'lib' / 'joystick_bridge' \
    / 'joy_record'
RESULTS = REPO_ROOT / 'bench' / 'results' / 'crash_recording.json'


def run_once(context, executor, node, storage, rate_hz, seconds, kill_after, work,
             stop=signal.SIGKILL):
    from sensor_msgs.msg import Joy

    from joystick_bridge.bag_io import read_joy_session
    from joystick_bridge.errors import BagError

    run = time.monotonic_ns()
    bag = work / f'{storage}_{int(rate_hz)}_{run}'
    # A topic of its own per run: a killed recorder's endpoint lingers in the graph.
    topic = f'/crash_joy_{run}'
    recorder = subprocess.Popen(
        [str(RECORDER), '--ros-args', '-p', f'output:={bag}', '-p', f'storage:={storage}',
         '-r', f'/joy:={topic}'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ))
    publisher = node.create_publisher(Joy, topic, 1000)
    deadline = time.monotonic() + 60.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    pause = time.monotonic() + 0.5
    while time.monotonic() < pause:
        executor.spin_once(timeout_sec=0.05)
    count = int(round(seconds * rate_hz))
    start = time.monotonic()
    for index in range(count):
        while time.monotonic() < start + index / rate_hz:
            pass
        message = Joy()
        message.header.stamp = node.get_clock().now().to_msg()
        message.axes = [0.0, 0.0, float(index)]
        message.buttons = [0, 0]
        publisher.publish(message)
    time.sleep(kill_after)
    recorder.send_signal(stop)
    recorder.wait(timeout=30)
    node.destroy_publisher(publisher)
    try:
        indices = [int(sample.axes[2]) for sample in read_joy_session(bag).samples]
        error = ''
    except BagError as failure:
        indices, error = [], str(failure)
    recovered = len(indices)
    # Message i carries i in axes[2]: what is missing after the last recovered one is what
    # the kill cost; what is missing before it the recorder never received (it fell behind).
    last = max(indices) + 1 if indices else 0
    return {'storage': storage, 'rate_hz': rate_hz, 'published': count,
            'recovered': recovered, 'lost': count - recovered,
            'lost_s': round((count - recovered) / rate_hz, 3),
            'lost_at_end': count - last, 'lost_at_end_s': round((count - last) / rate_hz, 3),
            'dropped_before_end': last - recovered, 'error': error}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=3.0)
    parser.add_argument('--kill-after', type=float, default=0.0)
    parser.add_argument('--repeats', type=int, default=2)
    parser.add_argument('--stop', choices=('kill', 'int'), default='kill',
                        help='kill: SIGKILL (the crash); int: SIGINT, a clean stop, the '
                             'baseline of what the recorder received at all')
    parser.add_argument('--rates', type=float, nargs='+', default=[100.0, 1000.0])
    parser.add_argument('--out', type=Path, default=RESULTS)
    arguments = parser.parse_args(argv)

    from machine import machine_description
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from shared_autonomy_planner.harness.domain import claim_free_domain_id

    os.environ.setdefault('ROS_DOMAIN_ID', str(claim_free_domain_id()))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('crash_recording_bench', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = signal.SIGKILL if arguments.stop == 'kill' else signal.SIGINT
    rows = []
    with tempfile.TemporaryDirectory(prefix='sa_crash_') as work:
        for storage in ('mcap', 'sqlite3'):
            for rate in arguments.rates:
                for _ in range(arguments.repeats):
                    rows.append(run_once(context, executor, node, storage, rate,
                                         arguments.seconds, arguments.kill_after,
                                         Path(work), stop))
                    row = rows[-1]
                    print(f'  {storage:<8} {rate:>6.0f} Hz: {row["recovered"]:>5} of '
                          f'{row["published"]:>5} recovered {row["error"]}', flush=True)
    node.destroy_node()
    context.try_shutdown()
    print(f'\n{"storage":<8} {"rate":>7} {"published":>9} {"recovered":>9} {"lost":>5} '
          f'{"lost (s)":>8} {"at end (s)":>10} {"dropped before":>14}')
    for row in rows:
        print(f'{row["storage"]:<8} {row["rate_hz"]:>5.0f}Hz {row["published"]:>9} '
              f'{row["recovered"]:>9} {row["lost"]:>5} {row["lost_s"]:>8.3f} '
              f'{row["lost_at_end_s"]:>10.3f} {row["dropped_before_end"]:>14}')
    result = {'date_utc': time.strftime('%Y-%m-%d %H:%M', time.gmtime()),
              'machine': machine_description(), 'seconds': arguments.seconds,
              'kill_after_s': arguments.kill_after, 'stop': arguments.stop, 'runs': rows}
    arguments.out.parent.mkdir(parents=True, exist_ok=True)
    arguments.out.write_text(json.dumps(result, indent=1) + '\n')
    print(f'wrote {arguments.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
