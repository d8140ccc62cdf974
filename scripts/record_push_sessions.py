"""Regenerate the shipped joystick sessions of fig4_channel from the scripted operator.

Each session is a rosbag2 directory (mcap storage, topic /joy, sensor_msgs/msg/Joy),
the format joy_record writes. Usage (from the repository root, env.sh sourced):

    python scripts/record_push_sessions.py [--scenario config/scenarios/fig4_channel.yaml]
"""

import argparse
from pathlib import Path
import shutil
import sys

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.joystick import write_joy_session
from shared_autonomy_planner.heuristics.scripted_operator import ScriptedOperator
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

REPO = Path(__file__).resolve().parents[1]
# session name -> operator seed
SESSIONS = {'fig4_a': 1, 'fig4_b': 2}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', type=Path,
                        default=REPO / 'config' / 'scenarios' / 'fig4_channel.yaml')
    parser.add_argument('--out', type=Path, default=REPO / 'data' / 'sessions')
    args = parser.parse_args(argv)
    try:
        scenario = load_push_scenario(args.scenario)
    except InputError as error:
        print(f'record_push_sessions: {error}', file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for name, seed in SESSIONS.items():
        samples, heuristic = ScriptedOperator(scenario, seed=seed).record()
        demonstration = heuristic.demonstration()
        path = args.out / name
        if path.exists():
            shutil.rmtree(path)
        write_joy_session(path, samples)
        phases = ', '.join(f'face {face} {start:.2f}-{end:.2f} s'
                           for start, end, face in demonstration.contact_phases())
        print(f'{path}: {len(samples)} /joy messages, {demonstration.duration:.2f} s, '
              f'contact {phases}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
