"""``sa-plan`` for task 'pushing': ``plan(document, options) -> dict`` (DESIGN.md 4)."""

from pathlib import Path

from shared_autonomy_planner.errors import InputError, ScenarioError, SessionError
from shared_autonomy_planner.heuristics.joystick import (
    demonstration_from_joy_samples,
    load_demonstration,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing.planner import plan_push
from shared_autonomy_planner.problems.pushing.repair import plan_with_repair
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.trajectories import ContactMode, PushTrajectory


def load_operator_demonstration(scenario, session=None) -> PushTrajectory | None:
    """The demonstration of ``session`` (or the scenario's operator), or None if none.

    A rosbag2 directory (or its .mcap / .db3 file) is replayed through the joystick
    heuristic model; a ``.json`` file is read as a demonstration file.
    """
    if session is None:
        session = scenario.operator.session or scenario.operator.demonstration
    if session is None:
        return None
    path = Path(session)
    if path.suffix == '.json':
        return load_demonstration(path)
    if not path.exists():
        raise SessionError(f'{path}: no such session (rosbag2 directory or demonstration '
                           'file)')
    return demonstration_from_joy_samples(read_joy_samples(path), scenario)


def plan_to_dict(scenario, plan, condition) -> dict:
    """The JSON object of one push plan: the documented keys and the pushing extras."""
    stats = plan.stats
    intervals = plan.knots   # PushPlan.knots counts intervals K
    trajectory = plan.trajectory
    states = [[*box, *pusher] for box, pusher in zip(trajectory.box_pose.tolist(),
                                                      trajectory.pusher_xy.tolist(),
                                                      strict=True)]
    return {
        'task': 'pushing',
        'condition': plan.condition,
        'switches': {'seed': condition.seed.value, 'regularise': condition.regularise,
                     'modes': condition.modes.value},
        'solver': stats.solver,
        'success': plan.success,
        'solver_status': stats.status,
        'converged': stats.converged,
        'iterations': stats.iterations,
        'iterations_per_step': list(plan.iterations_per_step),
        'solve_time_s': stats.solve_time_s,
        'cost': stats.cost,
        'failure_reason': plan.failure_reason,
        'dt': plan.dt,
        'knots': intervals + 1,
        'intervals': intervals,
        'state_names': ['box_x', 'box_y', 'box_yaw', 'pusher_x', 'pusher_y'],
        'states': states,
        'controls': trajectory.pusher_velocity[:intervals].tolist(),
        'times': trajectory.times.tolist(),
        'box_pose': trajectory.box_pose.tolist(),
        'pusher_xy': trajectory.pusher_xy.tolist(),
        'modes': [ContactMode(mode).label for mode in trajectory.mode[:intervals]],
        'faces': [int(face) for face in trajectory.face[:intervals]],
        'forces': trajectory.forces[:intervals].tolist(),
        'goal': list(scenario.goal.pose),
        'check': plan.check.to_dict(),
    }


def plan(document, options) -> dict:
    """Solve the pushing scenario ``document`` as ``options`` (cli.plan.PlanOptions) say."""
    if options.paper_settings:
        raise InputError('--paper-settings: the paper gives no solver settings for pushing; '
                         'the defaults are documented in config/pushing.yaml')
    base_dir = Path(options.scenario_path).resolve().parent
    try:
        scenario = load_push_scenario(document, base_dir=base_dir)
    except ScenarioError as error:
        raise ScenarioError(f'{options.scenario_path}: {error}') from None
    condition = options.condition
    needs_human = (condition.seed.value == 'human' or condition.regularise
                   or condition.modes.value == 'fixed')
    demonstration = None
    if needs_human or options.session is not None:
        demonstration = load_operator_demonstration(scenario, options.session)
    time_limit_s = getattr(options, 'time_limit_s', None)
    repair, said = None, {}
    if condition.modes.value == 'fixed' and getattr(options, 'repair', True):
        repaired = plan_with_repair(scenario, demonstration, solver=options.solver,
                                    condition=condition, time_limit_s=time_limit_s)
        result, repair = repaired.plan, repaired.to_dict()
        # what is wrong with the demonstration and what was tried, also when z_H as
        # demonstrated gave the plan (repair null)
        said = {'problems': list(repaired.problems), 'repair_summary': repaired.summary()}
    else:
        result = plan_push(scenario, demonstration, condition, solver=options.solver,
                           time_limit_s=time_limit_s)
    if options.plot is not None:
        from shared_autonomy_planner.plots.push import plot_plan
        plot_plan(scenario, result, demonstration, options.plot)
    return {**plan_to_dict(scenario, result, condition), 'repair': repair, **said}

