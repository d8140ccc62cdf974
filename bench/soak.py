"""Soak: resident memory (RSS) of every node of the graph over a long run.

Starts nextage_sim, heuristic_model and planner as the demo does (separate processes,
their config files), keeps /joy alive at ``--joy-rate`` Hz with an idle joystick (what
joy_bridge does with a pad on the desk) and replays the scenario's recorded session
every ``--replay-every`` s, so that demonstrations, solves and arm trajectories keep
happening. Before each replay after the first it resets the world and the model
(``/nextage_sim/reset``, then ``/heuristic_model/reset``), as an operator's cycle does:
every replay is then the same push from the scenario's start.
Every ``--sample`` s it reads VmRSS of each node from /proc. It reports, per
node, RSS after the warm-up, at the end, the peak, and the least-squares growth rate over
the samples after the warm-up (kB/min, MB/h) and over the second half of the run alone.
Prints a table, writes
bench/results/soak.json.

    python bench/soak.py [--minutes 30] [--sample 10] [--warmup 120] [--replay-every 300]
"""

import argparse
import json
from pathlib import Path
import sys
import tempfile
import threading
import time

from machine import machine_description
import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
RESULTS = REPO_ROOT / 'bench' / 'results' / 'soak.json'
DEFAULT_SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'


def resident_kb(pid):
    """VmRSS of process ``pid`` in kB, or None once it has exited."""
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None


class IdleJoystick:
    """A /joy publisher at a fixed rate with every axis and button at rest; pausable."""

    def __init__(self, context, rate_hz):
        from rclpy.node import Node
        from sensor_msgs.msg import Joy

        self._joy_type = Joy
        self.node = Node('soak_idle_joy', context=context)
        self._publisher = self.node.create_publisher(Joy, 'joy', 10)
        self.paused = threading.Event()
        self.published = 0
        if rate_hz > 0.0:
            self.node.create_timer(1.0 / rate_hz, self._publish)

    def _publish(self):
        if self.paused.is_set():
            return
        message = self._joy_type()
        message.header.stamp = self.node.get_clock().now().to_msg()
        message.header.frame_id = 'joy'
        message.axes = [0.0] * 6
        message.buttons = [0] * 12
        self._publisher.publish(message)
        self.published += 1


def growth(samples, warmup_s):
    """Least-squares slope (kB/min) of RSS over the samples taken after the warm-up."""
    points = [(t, kb) for t, kb in samples if t >= warmup_s and kb is not None]
    if len(points) < 3:
        return float('nan')
    times, values = np.array(points, dtype=float).T
    return float(np.polyfit(times / 60.0, values, 1)[0])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=30.0)
    parser.add_argument('--sample', type=float, default=10.0, help='s between RSS samples')
    parser.add_argument('--warmup', type=float, default=120.0,
                        help='s before the growth fit starts (imports, first solve)')
    parser.add_argument('--replay-every', type=float, default=300.0,
                        help='s between replays of the session (0: never)')
    parser.add_argument('--joy-rate', type=float, default=50.0,
                        help='Hz of the idle /joy between replays (0: none)')
    parser.add_argument('--condition', default='C4')
    parser.add_argument('--out', type=Path, default=RESULTS)
    arguments = parser.parse_args(argv)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from shared_autonomy_planner.harness.graph_run import (
        graph_commands,
        graph_environment,
        ProcessGroup,
        replay_command,
        reset_cycle,
        spin_until_shutdown,
    )
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    scenario = load_push_scenario(DEFAULT_SCENARIO)
    session = Path(scenario.operator.session).resolve()
    env = graph_environment()
    work = Path(tempfile.mkdtemp(prefix='sa_soak_'))
    group = ProcessGroup(work)
    context = rclpy.context.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    joystick = IdleJoystick(context, arguments.joy_rate)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(joystick.node)
    spinner = threading.Thread(target=spin_until_shutdown, args=(executor, context), daemon=True)
    spinner.start()
    commands = graph_commands(arguments.condition, str(scenario.source.resolve()), '',
                                   str(work / 'demonstrations'))
    pids = {name: group.start(name, command, env).pid for name, command in commands.items()}
    samples = {name: [] for name in pids}
    replays = 0
    replay = None
    started = time.monotonic()
    next_replay = arguments.warmup / 2.0
    duration_s = arguments.minutes * 60.0
    print(f'soak: {", ".join(pids)} for {arguments.minutes:g} min, logs in {work}', flush=True)
    try:
        while (elapsed := time.monotonic() - started) < duration_s:
            for name, pid in pids.items():
                samples[name].append((elapsed, resident_kb(pid)))
            if replay is not None and replay.poll() is not None:
                replay, replays = None, replays + 1
                joystick.paused.clear()
            if (replay is None and arguments.replay_every > 0.0
                    and elapsed >= next_replay):
                joystick.paused.set()
                if replays:
                    try:
                        reset_cycle(joystick.node)
                    except RuntimeError as error:
                        raise SystemExit(f'soak: {error}; logs in {work}') from None
                replay = group.start(f'joy_replay_{replays}',
                                     replay_command(str(session)), env)
                next_replay = elapsed + arguments.replay_every
            dead = group.failed_early()
            if dead:
                raise SystemExit(f'soak: {", ".join(dead)} exited early; logs in {work}')
            line = '  '.join(f'{name} {samples[name][-1][1] or 0:>7} kB' for name in pids)
            print(f'  {elapsed:7.0f} s  {line}', flush=True)
            time.sleep(arguments.sample)
    finally:
        codes = group.stop_all()
        joystick.node.destroy_node()
        context.try_shutdown()
        spinner.join(timeout=2.0)

    rows = {}
    for name, series in samples.items():
        after = [kb for t, kb in series if t >= arguments.warmup and kb is not None]
        slope = growth(series, arguments.warmup)
        half = growth(series, (arguments.warmup + arguments.minutes * 60.0) / 2.0)
        rows[name] = {'rss_after_warmup_kb': after[0] if after else None,
                      'rss_end_kb': after[-1] if after else None,
                      'rss_peak_kb': max(after) if after else None,
                      'growth_kb_per_min': round(slope, 2),
                      'growth_mb_per_h': round(slope * 60.0 / 1024.0, 3),
                      # the same fit over the second half of the run: a growth that
                      # stops (allocator pools filling at the first plans) shows here
                      'second_half_growth_kb_per_min': round(half, 2),
                      'exit_code': codes.get(name)}
    print(f'\n{"node":<16} {"after warm-up":>14} {"end":>10} {"peak":>10} '
          f'{"kB/min":>8} {"MB/h":>7}')
    for name, row in rows.items():
        print(f'{name:<16} {row["rss_after_warmup_kb"]:>11} kB {row["rss_end_kb"]:>7} kB '
              f'{row["rss_peak_kb"]:>7} kB {row["growth_kb_per_min"]:>8.1f} '
              f'{row["growth_mb_per_h"]:>7.2f}')
    result = {'date_utc': time.strftime('%Y-%m-%d %H:%M', time.gmtime()),
              'machine': machine_description(), 'minutes': arguments.minutes,
              'warmup_s': arguments.warmup, 'sample_s': arguments.sample,
              'joy_rate_hz': arguments.joy_rate, 'idle_joy_messages': joystick.published,
              'replays': replays, 'condition': arguments.condition, 'nodes': rows,
              'samples': samples}
    arguments.out.parent.mkdir(parents=True, exist_ok=True)
    arguments.out.write_text(json.dumps(result, indent=1) + '\n')
    print(f'wrote {arguments.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
