"""Settings of the pushing planner, its check and its study, as frozen dataclasses.

``config/pushing.yaml`` holds the defaults below (a test keeps the two equal);
``load_push_settings(path)`` reads a file of the same shape, every key optional.
"""

from dataclasses import dataclass, field
from pathlib import Path

from shared_autonomy_planner.conditions import Modes, Seed
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.scenario_io import load_yaml_mapping
from shared_autonomy_planner.settings_io import one_of, settings_from_mapping

SOLVERS = ('ipopt', 'bonmin')
ROLLOUTS = ('off', 'rolled', 'rolled_blended', 'rolled_anchored')


@dataclass(frozen=True)
class ProblemSettings:
    """How the NLP is written."""

    control_weight: float = 1.0        # w_u of the running cost w_u ||u||^2 dt, s/m^2
    force_weight: float = 0.1          # w_f ||f||^2 dt: picks the least force (free modes)
    slip_weight: float = 0.01          # w_v (v+ + v-) dt: least slip split (free modes)
    state_weight: float = 10.0         # xi_x of the regulariser, 1/(m^2 s)
    reference_control_weight: float = 0.1   # xi_u of the regulariser, s/m^2
    face_margin: float = 0.005         # m kept between the contact point and a face's end
    contact_gap: float = 0.0009        # m, pusher-face gap of a planned contact (inside the
    #                                    model's 1 mm contact tolerance, where pushing begins)
    clearance_margin: float = 0.001    # m added to every wall radius in the NLP
    wall_slots: int = 16               # wall circles per knot in the NLP (the nearest ones)
    wall_reselect_distance: float = 0.005  # m: a circle left out this close: solve again
    wall_reselections: int = 2         # at most this many extra solves for that
    goal_fraction: float = 0.7         # the NLP's goal box is this fraction of the tolerance
    rigid_goal_blend: bool = True      # the human seed's goal miss moves the pusher with the
    #                                    box, turned with it (false: shifted only; repair.md)
    seed_speed_retime: bool = True     # the human demonstration is retimed onto the horizon so
    #                                    its pusher keeps within a fraction of max_speed
    #                                    (false: one time scale for every sample; repair.md)
    seed_speed_fraction: float = 0.8   # that fraction (room for the goal blend's own speed)
    # fixed modes from a human seed: the box rolled out by the NLP's own model under the
    # human's pusher path and z_H, so that the dynamics rows hold at the seed ('rolled';
    # 'rolled_blended': then its goal miss spread over the motion; 'rolled_anchored': and
    # every later contact starts from the human's box; 'off': the human's box; rollout.py)
    seed_box_rollout: str = one_of('rolled_blended', ROLLOUTS)
    seed_box_rollout_defect: float = 0.01  # m | rad: rolled out only when the human seed
    #                                    breaks a box dynamics row by more than this
    superellipse_exponent: int = 16    # smooth box outline for clearance rows
    max_normal_force: float = 0.5      # bound on f_n in the model's units (big-M for C5)


@dataclass(frozen=True)
class HomotopySettings:
    """Relaxed complementarity ``|f_n * gap| <= eps`` tightened over these steps (free modes)."""

    # from a straight-line seed: start loose (contact at a distance is allowed), tighten
    cold_relaxations: tuple = (1e-4, 1e-5, 1e-6, 1e-7)   # m^2/s (force x gap)
    # a human seed is already near complementarity: start at the final relaxation
    warm_relaxations: tuple = (1e-7,)


@dataclass(frozen=True)
class SolverSettings:
    default_solver: str = one_of('ipopt', SOLVERS)
    ipopt_tol: float = 1e-6
    # the running cost is ~1e-2 while unit barrier terms of the wall rows are not: scaling
    # the objective up keeps the barrier from dominating (IPOPT obj_scaling_factor)
    objective_scaling: float = 1000.0
    ipopt_max_iter: int = 3000
    cold_mu_init: float = 0.1          # barrier start from a straight-line seed
    warm_mu_init: float = 1e-4         # from a human seed, near a solution (fixed modes)
    free_warm_mu_init: float = 1e-3    # the same for free modes (complementarity rows)
    # fixed modes from a human seed: IPOPT's least-squares estimate of the constraint
    # multipliers is dropped when any is larger than this (constr_mult_init_max; 0: they
    # start at zero, as the free modes' warm start point has them; IPOPT's default 1000
    # kept the estimate at an infeasible seed; decision 0029)
    warm_constr_mult_init_max: float = 0.0
    # fixed modes from a human seed: a barrier problem ends at this factor times its mu
    # (IPOPT barrier_tol_factor, default 10); the plan still ends at ipopt_tol
    # (decision 0046)
    warm_barrier_tol_factor: float = 10.0
    warm_bound_push: float = 1e-4
    # free modes from a human seed: IPOPT keeps the seed (warm_start_init_point) instead
    # of estimating the constraint multipliers by least squares and setting every bound
    # multiplier to 1; the bound multipliers start at this floor (decision 0003)
    free_warm_start_point: bool = True
    warm_mult_bound_push: float = 1e-2
    # MUMPS, IPOPT's linear solver: its permuting scaling (MC64, IPOPT's default 7: chosen
    # by MUMPS) and its row/column scaling (default 77: automatic) cost more per KKT
    # factorisation than they save here; 0 turns each off, same iterations and plans
    # (decision 0037; docs/solvers.md)
    mumps_permuting_scaling: int = one_of(0, (0, 1, 2, 3, 4, 5, 6, 7))
    mumps_scaling: int = one_of(0, (0, 1, 3, 4, 7, 8, 77))
    # NLP-based branch and bound; bonmin's B-* algorithms
    bonmin_algorithm: str = one_of('B-BB', ('B-BB', 'B-OA', 'B-QG', 'B-Hyb', 'B-Ecp', 'B-iFP'))
    bonmin_node_max_iter: int = 500    # IPOPT iterations per branch-and-bound node


@dataclass(frozen=True)
class TimeLimitSettings:
    """Wall-clock limit of one solve per condition, s (0: none).

    A condition that is not a preset takes the limit of its switches: binary modes C5,
    fixed modes C4, free modes from a straight line C1, from the human seed C3 with the
    regulariser and C2 without. The solver gets the limit as its own (IPOPT
    ``max_wall_time``, bonmin ``time_limit``); a study also stops a solve that overruns it.
    """

    c1: float = 300.0       # contact-implicit from a straight line: thousands of iterations
    c2: float = 120.0
    c3: float = 120.0
    c4: float = 120.0
    c5: float = 60.0        # bonmin; it checks its limit between nodes only

    def for_condition(self, condition) -> float:
        """The limit of ``condition`` (conditions.Condition), s; 0 means none."""
        if condition.modes == Modes.BINARY:
            return self.c5
        if condition.modes == Modes.FIXED:
            return self.c4
        if condition.seed == Seed.STRAIGHT:
            return self.c1
        return self.c3 if condition.regularise else self.c2


@dataclass(frozen=True)
class CheckSettings:
    """Tolerances of the independent check."""

    dynamics_tol: float = 1e-6         # m, |p_{k+1} - p_k - dt u_k|
    integration_substeps: int = 16     # push_step substeps per interval (fine integration)
    step_position_tol: float = 1e-3    # m, planned box step against the fine integration
    step_yaw_tol: float = 1e-2         # rad, the same for yaw
    contact_gap_tol: float = 1e-3      # m, |gap| of a planned contact (= push_step's)
    cone_tol: float = 1e-6             # |f_t| - mu f_n
    clearance_tol: float = 5e-4        # m of overlap tolerated with walls and box
    bounds_tol: float = 1e-6           # m and m/s: workspace and speed


@dataclass(frozen=True)
class StudySettings:
    """Random scenes of sa-experiment push: the fig4 family with random starts, goal, gap."""

    box_start_x: tuple = (0.375, 0.40)     # m
    box_start_y: tuple = (0.05, 0.09)      # m
    goal_x: tuple = (0.49, 0.52)           # m
    goal_y: tuple = (-0.10, -0.03)         # m
    gap_width: tuple = (0.13, 0.16)        # m between the wall circles' centres minus radii
    c5_knots: int = 8                      # C5 (bonmin) runs at this horizon in the study


@dataclass(frozen=True)
class PushSettings:
    problem: ProblemSettings = field(default_factory=ProblemSettings)
    homotopy: HomotopySettings = field(default_factory=HomotopySettings)
    solver: SolverSettings = field(default_factory=SolverSettings)
    check: CheckSettings = field(default_factory=CheckSettings)
    study: StudySettings = field(default_factory=StudySettings)
    time_limits: TimeLimitSettings = field(default_factory=TimeLimitSettings)


_STUDY_RANGES = ('box_start_x', 'box_start_y', 'goal_x', 'goal_y', 'gap_width')


def load_push_settings(path) -> PushSettings:
    """Settings from a YAML file shaped like config/pushing.yaml; unknown keys are errors."""
    settings = settings_from_mapping(load_yaml_mapping(Path(path)), PushSettings(), str(path))
    fraction = settings.problem.seed_speed_fraction
    if not 0.0 < fraction <= 1.0:
        raise InputError(f'{path}: problem.seed_speed_fraction must be in (0, 1], got '
                         f'{fraction}')
    for name in _STUDY_RANGES:
        low_high = getattr(settings.study, name)
        if len(low_high) != 2 or low_high[0] > low_high[1]:
            raise InputError(f'{path}: study.{name} must be [low, high], got {list(low_high)}')
    return settings
