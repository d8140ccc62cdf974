"""A push executed in a world that differs from the model, open loop or closed loop, ROS-free.

The world is the pushing model (physics.push_step) with its own box, friction and start,
kicks of the box at given times and noise on the measured pose. The pusher follows a
path of positions (what the arm's trajectory controller does): open loop the plan's path
on the plan's clock; closed loop the latest horizon of ``tracking.PushTracker``, replaced
at every cycle of ``rate_hz``. A re-plan holds the pusher where it is for the time it took
(a quasi-static box does not move meanwhile). Both end when the box is within the goal
tolerance (closed loop), the plan's time is over (open loop), or at ``time_limit_s``.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.physics import push_step, PushParams
from shared_autonomy_planner.problems.pushing.tracking import TrackerRecord


@dataclass(frozen=True)
class Kick:
    """The box moved by (dx, dy, dyaw) at ``time_s`` after the start of the push."""

    time_s: float
    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0


@dataclass(frozen=True)
class WorldSpec:
    """How the world differs from the scenario (every field optional)."""

    mu_p: float | None = None          # pusher-box friction; None: the scenario's
    box_size: tuple | None = None      # (length, width) m; None: the scenario's
    box_offset: tuple = (0.0, 0.0, 0.0)   # added to the scenario's box start
    kicks: tuple = ()                  # of Kick
    noise_position_m: float = 0.0      # standard deviation of the measured position
    noise_yaw_rad: float = 0.0
    seed: int = 0


class PushWorld:
    """The box and the pusher of one world, stepped by a pusher path."""

    def __init__(self, scenario, spec=WorldSpec(), max_substep_s=0.002):
        half = np.array(spec.box_size if spec.box_size is not None else scenario.box.size,
                        dtype=float) / 2.0
        model = PushParams.from_scenario(scenario)
        from shared_autonomy_planner.problems.pushing.physics import limit_surface_radius

        self.params = PushParams(
            half_size=tuple(half), limit_radius=limit_surface_radius(tuple(half)),
            mu_p=model.mu_p if spec.mu_p is None else float(spec.mu_p),
            pusher_radius=model.pusher_radius, contact_tolerance=model.contact_tolerance)
        self.spec = spec
        self.scenario = scenario
        self.box_pose = np.array(scenario.box.start, dtype=float) + np.asarray(spec.box_offset)
        self.pusher_xy = np.array(scenario.pusher.start, dtype=float)
        self.time_s = 0.0
        self.max_substep_s = max_substep_s
        self._kicks = sorted(spec.kicks, key=lambda kick: kick.time_s)
        self._rng = np.random.default_rng(spec.seed)

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """The measured box pose (with the world's noise) and the pusher position."""
        noise = self._rng.normal(0.0, [self.spec.noise_position_m] * 2
                                 + [self.spec.noise_yaw_rad]) if (
            self.spec.noise_position_m or self.spec.noise_yaw_rad) else np.zeros(3)
        return self.box_pose + noise, self.pusher_xy.copy()

    def step_to(self, target_xy, dt) -> None:
        """Move the pusher in a straight line to ``target_xy`` over ``dt`` s."""
        if dt <= 0.0:
            return
        target = np.asarray(target_xy, float)
        velocity = (target - self.pusher_xy) / dt
        substeps = max(1, math.ceil(dt / self.max_substep_s))
        sub_dt = dt / substeps
        for _ in range(substeps):
            result = push_step(self.box_pose, self.pusher_xy, velocity, sub_dt, self.params)
            self.box_pose, self.pusher_xy = result.box_pose, result.pusher_xy
        self.time_s += dt
        while self._kicks and self._kicks[0].time_s <= self.time_s:
            kick = self._kicks.pop(0)
            self.box_pose = self.box_pose + [kick.dx, kick.dy, kick.dyaw]

    def goal_error(self) -> tuple[float, float]:
        """(position m, |yaw| rad) of the box to the scenario's goal."""
        goal = self.scenario.goal.pose
        return (math.dist(self.box_pose[:2], goal[:2]),
                abs(math.remainder(float(self.box_pose[2]) - goal[2], math.tau)))

    def reached(self) -> bool:
        position, yaw = self.goal_error()
        goal = self.scenario.goal
        return position <= goal.position_tolerance and yaw <= goal.yaw_tolerance


@dataclass
class RunResult:
    """How one execution in a world ended."""

    execution: str                   # 'open_loop' | 'mpc'
    reached: bool
    position_error_m: float
    yaw_error_rad: float
    duration_s: float
    failure: str = ''
    solve_times_s: list = field(default_factory=list)
    late_cycles: int = 0
    failed_cycles: int = 0
    fallback_cycles: int = 0
    events: list = field(default_factory=list)
    max_tracking_error_m: float = 0.0


def run_open_loop(world, plan, step_s=0.01, settle_s=0.5) -> 'RunResult':
    """The pusher path of ``plan`` (a ``PushTrajectory``) on its clock, then ``settle_s``
    at its end."""
    times, path = plan.times, plan.pusher_xy
    end = float(times[-1]) + settle_s
    while world.time_s < end - 1e-9:
        t = min(world.time_s + step_s, end)
        target = [np.interp(t, times, path[:, i]) for i in range(2)]
        world.step_to(target, t - world.time_s)
    position, yaw = world.goal_error()
    return RunResult(execution='open_loop', reached=world.reached(), position_error_m=position,
                     yaw_error_rad=yaw, duration_s=world.time_s)


def run_closed_loop(world, tracker, plan, rate_hz=25.0, step_s=0.01, time_limit_s=None,
                    max_failed_in_row=5, count_solve_time=False) -> 'RunResult':
    """Track ``plan`` (a ``PushTrajectory``) with ``tracker`` (a ``PushTracker``) at
    ``rate_hz`` in ``world``.

    Between cycles the pusher follows the last horizon's path from the time it was
    measured; a failed cycle keeps the previous path (it covers the horizon ahead);
    ``max_failed_in_row`` failures in a row stop the push. With ``count_solve_time`` a
    solve longer than the period counts as a late cycle whose path starts late.
    """
    if not math.isfinite(rate_hz) or rate_hz <= 0.0:
        raise InputError(f'rate_hz must be positive, got {rate_hz}')
    period = 1.0 / rate_hz
    limit = time_limit_s if time_limit_s is not None else 2.0 * float(plan.times[-1]) + 5.0
    tracker.start(plan)
    tracker.record = TrackerRecord()   # the figures of this run only
    path_times, path_xy = None, None
    failed_in_row, late = 0, 0
    failure = ''
    while world.time_s < limit:
        now = world.time_s
        box, pusher = world.measure()
        cycle = tracker.cycle(now, box, pusher)
        if cycle.at_goal:
            break
        if cycle.event is not None:
            # the pusher holds while the rest of the push is planned again (a quasi-static
            # box does not move meanwhile, so the world's clock is not advanced)
            path_times = None
        if cycle.ok:
            failed_in_row = 0
            solution = cycle.solution
            path_times = now + solution.dt * np.arange(len(solution.pusher_xy))
            path_xy = solution.pusher_xy
            if count_solve_time and solution.stats.solve_time_s > period:
                late += 1
        else:
            failed_in_row += 1
            if cycle.event is not None and cycle.event.replan == 'failed' or \
                    failed_in_row >= max_failed_in_row:
                failure = cycle.reason
                break
        cycle_end = world.time_s + period
        while world.time_s < cycle_end - 1e-9:
            t = min(world.time_s + step_s, cycle_end)
            if path_times is None:
                target = world.pusher_xy
            else:
                target = [np.interp(t, path_times, path_xy[:, i]) for i in range(2)]
            world.step_to(target, t - world.time_s)
    position, yaw = world.goal_error()
    reached = world.reached()
    if not reached and not failure:
        failure = f'time limit {limit:.1f} s' if world.time_s >= limit else ''
    record = tracker.record
    return RunResult(execution='mpc', reached=reached, position_error_m=position,
                     yaw_error_rad=yaw, duration_s=world.time_s, failure=failure,
                     solve_times_s=list(record.solve_times_s), late_cycles=late,
                     failed_cycles=record.failed_cycles,
                     fallback_cycles=record.fallback_cycles, events=list(record.events),
                     max_tracking_error_m=record.max_tracking_error_m)
