"""Benchmark of key_joy: how long the pusher keeps moving after the operator lets go.

Run with the overlay sourced (``source env.sh``): ``python bench/key_joy.py``. It starts
the installed key_joy executable on a pseudo-terminal, as a user's terminal runs it, and
types into it what a terminal sends for a held key: one press, the repeat delay, then
repeats at the repeat rate until the key is let go. Overshoot is the time from the last
byte written (the last repeat before the release) to the first /joy message with the axis
back at zero, both on this process's monotonic clock. Each configuration holds the key
``--trials`` times; the configurations are

- ``repeat_timeout = key_timeout = 0.6 s``: key_joy as it was (one timeout for the first
  press and for every repeat);
- the defaults of config/key_joy.yaml (key_timeout for the first press, repeat_timeout
  for a repeating key).

Prints a table and writes bench/results/key_joy.json. Unless ROS_DOMAIN_ID is set, it uses
a domain in 101..200, away from the test sessions' 1..100.
"""

import argparse
import json
import os
from pathlib import Path
import threading
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
RESULTS = REPO_ROOT / 'bench' / 'results' / 'key_joy.json'
os.environ.setdefault('ROS_DOMAIN_ID', str(101 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from machine import machine_description  # noqa: E402
import numpy as np  # noqa: E402

from shared_autonomy_planner.harness.key_joy_terminal import KeyJoyTerminal  # noqa: E402

CONFIGURATIONS = (('as it was: one 0.6 s timeout', {'key_timeout': 0.6,
                                                     'repeat_timeout': 0.6}),
                  ('defaults (config/key_joy.yaml)', {}))


class Listener:
    """/joy on this process's clock: (arrival, forward axis)."""

    def __init__(self):
        self.samples = []
        self._lock = threading.Lock()

    def on_joy(self, message):
        with self._lock:
            self.samples.append((time.monotonic(), float(message.axes[1])))

    def since(self, instant):
        with self._lock:
            return [sample for sample in self.samples if sample[0] >= instant]


def hold_key(terminal, delay, rate, duration):
    """Write a held 'w' as a terminal does; return the instant of the last byte."""
    terminal.type(b'w')
    time.sleep(delay)
    end = time.monotonic() + duration
    last = time.monotonic()
    while time.monotonic() < end:
        last = terminal.type(b'w')
        time.sleep(1.0 / rate)
    return last


def overshoot(listener, released, timeout=5.0):
    """s from ``released`` to the first /joy with the forward axis at zero."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for arrival, forward in listener.since(released):
            if forward == 0.0:
                return arrival - released
        time.sleep(0.005)
    return float('nan')


def run_configuration(params, trials, delay, rate, hold_s):
    listener = Listener()
    results = []
    with KeyJoyTerminal(listener.on_joy, params, node_name='key_joy_bench') as terminal:
        terminal.wait_for_joy(timeout_s=60.0)
        time.sleep(0.5)
        for _ in range(trials):
            released = hold_key(terminal, delay, rate, hold_s)
            results.append(overshoot(listener, released))
            time.sleep(1.0)
    return np.array(results)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trials', type=int, default=10)
    parser.add_argument('--repeat-delay', type=float, default=0.5,
                        help="the terminal's repeat delay (s)")
    parser.add_argument('--repeat-rate', type=float, default=30.0,
                        help="the terminal's repeat rate (Hz)")
    parser.add_argument('--hold', type=float, default=1.0, help='s the key repeats')
    arguments = parser.parse_args()
    rows = []
    for name, params in CONFIGURATIONS:
        values = run_configuration(params, arguments.trials, arguments.repeat_delay,
                                   arguments.repeat_rate, arguments.hold)
        finite = values[np.isfinite(values)]
        rows.append({'configuration': name, 'params': params, 'trials': len(values),
                     'overshoot_s': [round(float(v), 4) for v in values],
                     'median_s': float(np.median(finite)) if len(finite) else None,
                     'max_s': float(np.max(finite)) if len(finite) else None})
    print(f'key_joy stop overshoot (held key: {arguments.repeat_delay} s delay, '
          f'{arguments.repeat_rate} Hz repeats, {arguments.hold} s)')
    print(f'{"configuration":34s} {"trials":>6s} {"median (s)":>11s} {"max (s)":>8s}')
    for row in rows:
        print(f'{row["configuration"]:34s} {row["trials"]:6d} {row["median_s"]:11.3f} '
              f'{row["max_s"]:8.3f}')
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        'benchmark': 'key_joy stop overshoot', 'date': time.strftime('%Y-%m-%d %H:%M UTC',
                                                                     time.gmtime()),
        'machine': machine_description(), 'repeat_delay_s': arguments.repeat_delay,
        'repeat_rate_hz': arguments.repeat_rate, 'hold_s': arguments.hold,
        'results': rows}, indent=2) + '\n')
    print(f'written to {RESULTS.relative_to(REPO_ROOT)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
