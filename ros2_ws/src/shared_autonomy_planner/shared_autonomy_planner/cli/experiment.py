"""``sa-experiment nav|push``: run a seeded study and write trials, summary and figures.

Every solve (scene x condition) is one unit of work with a wall-clock limit; rows are
appended to ``DIR/trials.jsonl`` as solves finish, so an interrupted study keeps what it
did and ``--resume DIR`` runs only what is missing. ``sa-experiment summarize DIR``
rebuilds summary and figures from the rows. Each study module provides
``add_arguments(parser)``, ``RECORDED_OPTIONS`` (its options that a resumed study takes
from ``study.json``), ``new_manifest(args)``, and the task interface of
``experiments.runner``.
"""

import argparse
import importlib
import math
from pathlib import Path
import sys

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.experiments.executors import EXECUTORS, make_executor
from shared_autonomy_planner.experiments.runner import read_manifest, run_study, summarize

STUDIES = {
    'nav': 'shared_autonomy_planner.experiments.nav',
    'push': 'shared_autonomy_planner.experiments.push',
}


def positive_int(text: str) -> int:
    """argparse type: an integer of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a positive integer, got {text}') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'expected a positive integer, got {text}')
    return value


def seconds(text: str) -> float:
    """argparse type: a finite, non-negative number of seconds (0: no limit)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected seconds, got {text}') from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f'expected non-negative seconds, got {text}')
    return value


def build_parser() -> argparse.ArgumentParser:
    """The sa-experiment argument parser: one subcommand per study, and summarize."""
    parser = argparse.ArgumentParser(prog='sa-experiment', description=__doc__.split('\n')[0])
    studies = parser.add_subparsers(dest='study', required=True)
    for name, module_name in STUDIES.items():
        sub = studies.add_parser(name)
        sub.add_argument('--trials', type=positive_int, default=None,
                         help='scenes (required for a new study; with --resume: extend to)')
        sub.add_argument('--seed', type=int, default=None, help='study seed (default 0)')
        sub.add_argument('--out', type=Path, default=None, help='output directory')
        sub.add_argument('--resume', type=Path, default=None, metavar='DIR',
                         help='complete the study in DIR (its study.json fixes the options)')
        sub.add_argument('--time-limit', type=seconds, default=None, metavar='S',
                         help='wall-clock limit of every solve, s (0: none; default: the '
                         "settings' time_limits per condition)")
        sub.add_argument('--jobs', type=positive_int, default=1,
                         help='parallel solves (local solve processes or LocalCluster workers)')
        sub.add_argument('--executor', choices=EXECUTORS, default='local',
                         help='local solve processes, or a Dask cluster')
        sub.add_argument('--scheduler', default=None, metavar='ADDRESS',
                         help='Dask scheduler (tcp://host:8786); default: a LocalCluster')
        sub.add_argument('--no-progress', action='store_true', help='no progress bar')
        sub.set_defaults(module_name=module_name)
        importlib.import_module(module_name).add_arguments(sub)
    summary = studies.add_parser('summarize', help='rebuild summary and figures of DIR')
    summary.add_argument('directory', type=Path, metavar='DIR')
    return parser


def study_manifest(module, args) -> tuple[dict, Path]:
    """The study to run and its directory: new from the options, or resumed."""
    if args.resume is None:
        if args.out is None or args.trials is None:
            raise InputError('a new study needs --out DIR and --trials N (or --resume DIR)')
        if args.seed is None:
            args.seed = 0
        return module.new_manifest(args), args.out
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise InputError('--resume DIR writes to DIR: leave out --out')
    manifest = read_manifest(args.resume)
    if manifest.get('study') != args.study:
        raise InputError(f'--resume {args.resume}: a {manifest.get("study")} study, not '
                         f'{args.study}')
    fixed = ['seed', 'time_limit', *module.RECORDED_OPTIONS]
    given = [name for name in fixed if getattr(args, name, None) not in (None, False)]
    if given:
        raise InputError(f'--resume: study.json fixes --{given[0].replace("_", "-")}')
    if args.trials is not None:
        if args.trials < manifest['trials']:
            raise InputError(f'--resume: the study has {manifest["trials"]} trials; '
                             f'--trials may only extend it')
        manifest['trials'] = args.trials
    return manifest, args.resume


def main(argv=None) -> int:
    """The sa-experiment command: run, resume or summarize a study; 2 for bad input."""
    args = build_parser().parse_args(argv)
    try:
        if args.study == 'summarize':
            manifest = read_manifest(args.directory)
            if manifest.get('study') not in STUDIES:
                raise InputError(f'{args.directory}: unknown study {manifest.get("study")!r}')
            print(summarize(importlib.import_module(STUDIES[manifest['study']]),
                            args.directory), file=sys.stderr)
            return 0
        module = importlib.import_module(args.module_name)
        manifest, directory = study_manifest(module, args)
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        with (directory / 'workers.log').open('a') as log:
            executor = make_executor(args.executor, args.jobs, args.scheduler, log)
            code, message = run_study(module, manifest, directory, executor,
                                      progress=not args.no_progress)
        print(message, file=sys.stderr)
        return code
    except InputError as error:
        print(f'sa-experiment: {error}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
