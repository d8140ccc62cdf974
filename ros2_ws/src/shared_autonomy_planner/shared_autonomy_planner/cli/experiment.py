"""``sa-experiment nav|push``: run a seeded study and write trials, summary and figures.

Each study module provides ``add_arguments(parser)`` for its own options beyond the common
ones and ``run(args) -> int``; ``args`` has ``trials``, ``seed``, ``out`` and ``jobs``.
"""

import argparse
import importlib
from pathlib import Path
import sys

from shared_autonomy_planner.errors import InputError

STUDIES = {
    'nav': 'shared_autonomy_planner.experiments.nav',
    'push': 'shared_autonomy_planner.experiments.push',
}


def positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'expected a positive integer, got {text}')
    return value


def build_parser():
    parser = argparse.ArgumentParser(prog='sa-experiment', description=__doc__.split('\n')[0])
    studies = parser.add_subparsers(dest='study', required=True)
    for name, module_name in STUDIES.items():
        sub = studies.add_parser(name)
        sub.add_argument('--trials', type=positive_int, required=True)
        sub.add_argument('--seed', type=int, default=0)
        sub.add_argument('--out', type=Path, required=True, help='output directory')
        sub.add_argument('--jobs', type=positive_int, default=1, help='parallel trials')
        sub.set_defaults(module_name=module_name)
        importlib.import_module(module_name).add_arguments(sub)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return importlib.import_module(args.module_name).run(args)
    except InputError as error:
        print(f'sa-experiment: {error}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
