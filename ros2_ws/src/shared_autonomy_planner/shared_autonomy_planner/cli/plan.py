"""``sa-plan``: solve one scenario under one condition and report it.

Exit codes: 0 solved (solver converged and the independent check passed), 1 the solver
or the check failed or the solve reached its time limit, 2 bad input (one line on stderr
saying what was wrong). The solve runs in a solve process (experiments.executors) that is
stopped at its wall-clock limit (``--time-limit``, or the task's default for the
condition); the pushing solver also gets the limit as its own.
"""

import argparse
from dataclasses import dataclass
import importlib
import json
import logging
from pathlib import Path
import sys

from shared_autonomy_planner.cli.experiment import seconds
from shared_autonomy_planner.conditions import condition_from_name, Modes, Seed
from shared_autonomy_planner.errors import InputError, ScenarioError
from shared_autonomy_planner.scenario_io import load_yaml_mapping

# task name in the scenario file -> module with ``plan(document, options) -> dict``
TASK_PLANNERS = {
    'navigation': 'shared_autonomy_planner.problems.navigation.cli',
    'pushing': 'shared_autonomy_planner.problems.pushing.cli',
}


@dataclass(frozen=True)
class PlanOptions:
    """Everything the command line says about how to solve one scenario."""

    scenario_path: Path
    condition: object         # shared_autonomy_planner.conditions.Condition
    solver: str | None        # None: the task's documented default
    paper_settings: bool      # the settings that reproduce the paper, not our defaults
    session: Path | None      # pushing: operator session overriding the scenario's
    plot: Path | None         # write a PNG of the plan here
    time_limit_s: float | None = None   # wall-clock limit, s (0: none; None: the default)
    repair: bool = True       # pushing, fixed modes: repair z_H when it fails (repair.py)


def build_parser() -> argparse.ArgumentParser:
    """The sa-plan argument parser."""
    parser = argparse.ArgumentParser(
        prog='sa-plan', description='Solve one scenario under one condition.')
    parser.add_argument('scenario', type=Path, help='scenario YAML file')
    parser.add_argument('--condition', default='C3', help='preset C1..C5 (default C3)')
    parser.add_argument('--solver', choices=('ipopt', 'fatrop', 'bonmin'), default=None,
                        help='NLP solver (default: the task default, see README)')
    parser.add_argument('--seed', dest='seed_kind', choices=[s.value for s in Seed],
                        default=None, help='override the preset: solver seed')
    regulariser = parser.add_mutually_exclusive_group()
    regulariser.add_argument('--regularise', dest='regularise', action='store_true',
                             default=None, help='override the preset: add the regulariser')
    regulariser.add_argument('--no-regularise', dest='regularise', action='store_false',
                             help='override the preset: no regulariser')
    parser.add_argument('--modes', choices=[m.value for m in Modes], default=None,
                        help='override the preset: contact modes free, fixed or binary')
    parser.add_argument('--paper-settings', action='store_true',
                        help="use the settings that reproduce the paper's numbers")
    parser.add_argument('--session', type=Path, default=None,
                        help='pushing: operator session (rosbag2 or demonstration file)')
    parser.add_argument('--no-repair', dest='repair', action='store_false',
                        help="pushing, fixed modes: the paper's C4, z_H as demonstrated "
                             '(default: repaired when it fails, see docs/repair.md)')
    parser.add_argument('--plot', type=Path, default=None, help='write a PNG of the plan')
    parser.add_argument('--time-limit', type=seconds, default=None, metavar='S',
                        help='wall-clock limit of the solve, s (0: none; default: the '
                        "task settings' time_limits for the condition)")
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    return parser



def time_limit_of(options, task) -> float:
    """The wall-clock limit of a solve: ``--time-limit``, else the task's default."""
    if options.time_limit_s is not None:
        return options.time_limit_s
    if task == 'pushing':
        from shared_autonomy_planner.problems.pushing.settings import PushSettings
        return PushSettings().time_limits.for_condition(options.condition)
    from shared_autonomy_planner.problems.navigation.settings import NavigationSettings
    return NavigationSettings().time_limits.for_condition(options.condition)


def plan_in_process(options) -> dict:
    """``plan_scenario`` for a solve process: the result, or the input error's text.

    What the core logs as a warning (a session bag recovered after its writer died)
    reaches stderr as one line ``sa-plan: ...``.
    """
    _warnings_to_stderr()
    try:
        return {'result': plan_scenario(options)}
    except InputError as error:
        return {'input_error': str(error)}


def _warnings_to_stderr():
    logger = logging.getLogger('shared_autonomy_planner')
    if not any(getattr(handler, 'sa_plan', False) for handler in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter('sa-plan: %(message)s'))
        handler.sa_plan = True
        logger.addHandler(handler)
        logger.propagate = False


def scenario_document(options) -> tuple[dict, str]:
    """The scenario file ``options`` names and its task; ScenarioError for an unknown task."""
    document = load_yaml_mapping(options.scenario_path)
    task = document.get('task')
    if task not in TASK_PLANNERS:
        raise ScenarioError(f'{options.scenario_path}: task must be one of '
                            f'{", ".join(TASK_PLANNERS)}, got {task!r}')
    return document, task


def plan_limited(options) -> dict:
    """Solve in a solve process stopped at the time limit; InputError for bad input."""
    from shared_autonomy_planner.experiments.executors import Call, SolveProcess

    _, task = scenario_document(options)
    limit = time_limit_of(options, task)
    process = SolveProcess()
    try:
        outcome = process.run(Call(__name__, 'plan_in_process', options, limit))
    finally:
        process.close()
    if not outcome.ok:
        return {'task': task, 'condition': options.condition.name,
                'solver': options.solver, 'success': False,
                'solver_status': 'stopped at the time limit' if outcome.timed_out
                else 'error', 'iterations': None, 'solve_time_s': outcome.elapsed_s,
                'cost': None, 'failure_reason': 'time_limit' if outcome.timed_out
                else f'error: {outcome.error}', 'time_limit_s': limit}
    if 'input_error' in outcome.result:
        raise InputError(outcome.result['input_error'])
    return {**outcome.result['result'], 'time_limit_s': limit}


def plan_scenario(options) -> dict:
    """Load the scenario named in ``options`` and solve it with its task's planner."""
    document, task = scenario_document(options)
    planner = importlib.import_module(TASK_PLANNERS[task])
    return planner.plan(document, options)


def summary_lines(result) -> list[str]:
    """The lines sa-plan prints for result (without --json)."""
    keys = ('task', 'condition', 'solver', 'success', 'solver_status', 'iterations',
            'solve_time_s', 'cost')
    return [f'{key:>14}: {result.get(key)}' for key in keys] + [
        f'{"failure":>14}: {result["failure_reason"]}'
        for _ in [0] if result.get('failure_reason')] + [
        f'{"repair":>14}: {result["repair_summary"]}'
        for _ in [0] if result.get('repair_summary')]


def main(argv=None) -> int:
    """The sa-plan command: solve one scenario; 0 on success, 1 on failure, 2 bad input."""
    args = build_parser().parse_args(argv)
    try:
        condition = condition_from_name(args.condition, seed=args.seed_kind,
                                        regularise=args.regularise, modes=args.modes)
        options = PlanOptions(
            scenario_path=args.scenario, condition=condition, solver=args.solver,
            paper_settings=args.paper_settings, session=args.session, plot=args.plot,
            time_limit_s=args.time_limit, repair=args.repair)
        result = plan_limited(options)
    except InputError as error:
        print(f'sa-plan: {error}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
    else:
        print('\n'.join(summary_lines(result)))
    return 0 if result['success'] else 1


if __name__ == '__main__':
    # Run as ``python -m``: take main from the imported module, so that what the solve
    # process unpickles (PlanOptions) names that module, not __main__.
    sys.exit(importlib.import_module('shared_autonomy_planner.cli.plan').main())
