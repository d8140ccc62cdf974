"""Record imperfect joystick sessions by typing into key_joy through a pseudo-terminal.

For each session below, the noisy keyboard operator (scripts/keyboard_operator.py) works
out its key presses on the scene; this script then starts the installed key_joy on a
pseudo-terminal, types those keys at their times (the terminal's press, repeat delay and
repeats, the person's reaction delays, pauses and mistakes), records the /joy that key_joy
publishes (header stamps) and writes it as a rosbag2 (mcap, /joy, sensor_msgs/msg/Joy;
the format of joy_record and of data/sessions/fig4_a) under the package's
ros2_ws/src/shared_autonomy_planner/data/sessions/<name>/, with ``session.yaml`` beside
it (scenario, operator seed and flaws, the mistakes made, what the recorded
demonstration does), and links it from data/sessions/<name> (relative). Usage
(repository root, env.sh sourced):

    python scripts/record_human_sessions.py [--only NAME ...] [--out DIR]
"""

import argparse
import math
import os
from pathlib import Path
import shutil
import sys
import threading
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault('ROS_DOMAIN_ID', str(101 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from keyboard_operator import KeyboardOperator  # noqa: E402
import yaml  # noqa: E402

from shared_autonomy_planner.errors import InputError  # noqa: E402
from shared_autonomy_planner.harness.key_joy_terminal import KeyJoyTerminal  # noqa: E402
from shared_autonomy_planner.heuristics.joystick import (  # noqa: E402
    demonstration_from_joy_samples,
    write_joy_session,
)
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402

KEY_BYTES = {'up': b'\x1b[A', 'down': b'\x1b[B', 'right': b'\x1b[C', 'left': b'\x1b[D'}
SCENES = REPO / 'config' / 'scenarios'
PACKAGE_SESSIONS = REPO / 'ros2_ws' / 'src' / 'shared_autonomy_planner' / 'data' / 'sessions'
# name -> (scenario file, operator seed, flaws in [0, 1])
SESSIONS = {
    'human_fig4_a': ('fig4_channel.yaml', 11, 0.5),
    'human_fig4_b': ('fig4_channel.yaml', 12, 0.8),
    'human_fig4_c': ('fig4_channel.yaml', 13, 1.0),
    'human_wide_a': ('wide_channel.yaml', 21, 0.5),
    'human_wide_b': ('wide_channel.yaml', 23, 0.9),
    'human_reorient_a': ('open_reorient.yaml', 31, 0.5),
    'human_reorient_b': ('open_reorient.yaml', 32, 0.9),
    'human_wall_a': ('around_wall.yaml', 41, 0.5),
    'human_wall_b': ('around_wall.yaml', 42, 0.9),
    'human_longbox_a': ('long_box_slippery.yaml', 56, 0.5),
    'human_longbox_b': ('long_box_slippery.yaml', 60, 0.9),
}


class JoyRecorder:
    """/joy as (header stamp s, axes, buttons), from a start mark on."""

    def __init__(self):
        self._lock = threading.Lock()
        self._samples = None

    def on_joy(self, message):
        with self._lock:
            if self._samples is not None:
                stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
                self._samples.append((stamp, tuple(message.axes), tuple(message.buttons)))

    def start(self):
        with self._lock:
            self._samples = []

    def stop(self):
        with self._lock:
            samples, self._samples = self._samples, None
        first = samples[0][0]
        return [(stamp - first, axes, buttons) for stamp, axes, buttons in samples]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', type=Path, default=PACKAGE_SESSIONS,
                        help='where the sessions go (default: the package; then linked '
                        'from data/sessions)')
    parser.add_argument('--only', nargs='*', default=None, help='session names to record')
    args = parser.parse_args(argv)
    names = args.only or list(SESSIONS)
    unknown = [name for name in names if name not in SESSIONS]
    if unknown:
        print(f'record_human_sessions: unknown session {unknown[0]!r}', file=sys.stderr)
        return 2
    recorder = JoyRecorder()
    with KeyJoyTerminal(recorder.on_joy, node_name='human_session_recorder',
                        depth=200) as terminal:
        if not terminal.wait_for_joy(timeout_s=60.0):
            print('record_human_sessions: no /joy from key_joy within 60 s', file=sys.stderr)
            return 1
        for name in names:
            record_one(name, args.out, terminal, recorder)
    return 0


def record_one(name, out, terminal, recorder):
    scenario_file, seed, flaws = SESSIONS[name]
    scenario = load_push_scenario(SCENES / scenario_file)
    operator = KeyboardOperator(scenario, flaws=flaws, seed=seed)
    events, _, planned = operator.record()
    time.sleep(1.0)
    recorder.start()
    time.sleep(0.3)
    terminal.type_at_times([(t, KEY_BYTES.get(key, key.encode())) for t, key in events])
    time.sleep(1.2)                  # the end press is held, then released
    samples = recorder.stop()
    path = out / name
    if path.exists():
        shutil.rmtree(path)
    write_joy_session(path, samples)
    try:
        demonstration = demonstration_from_joy_samples(samples, scenario)
        final = demonstration.box_pose[-1]
        goal = scenario.goal.pose
        outcome = {
            'duration_s': round(float(demonstration.duration), 2),
            'contact_phases': [{'face': int(face), 'start_s': round(float(start), 2),
                                'end_s': round(float(end), 2)}
                               for start, end, face in demonstration.contact_phases()],
            'final_box_error_m': round(math.dist(final[:2], goal[:2]), 4),
            'final_yaw_error_rad': round(float(final[2] - goal[2]), 3)}
    except InputError as error:
        outcome = {'unusable': str(error)}
    note = {'scenario': f'config/scenarios/{scenario_file}', 'operator': 'keyboard_operator',
            'seed': seed, 'flaws': flaws, 'keys_typed': len(events),
            'mistakes': [{'t_s': t, 'what': what} for t, what in operator.mistakes],
            'planned_final_box': [round(float(v), 4) for v in planned.box_pose],
            'recorded': outcome}
    (path / 'session.yaml').write_text(yaml.safe_dump(note, sort_keys=False))
    link = REPO / 'data' / 'sessions' / name
    if path.resolve().parent == PACKAGE_SESSIONS.resolve() and not link.is_symlink():
        link.symlink_to(os.path.relpath(path.resolve(), link.parent))
    print(f'{path}: {len(samples)} /joy messages; {outcome}')


if __name__ == '__main__':
    sys.exit(main())
