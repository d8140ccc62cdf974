"""One problem builder: declare named variables, parameters, constraints and costs once,
choose the solver and the variable ordering separately, build once, solve many times.

Declaration (``ProblemBuilder``) says *what* the problem is: decision variables by name
(with a stage index for stage-wise problems and a role, state or control), parameters by
name and shape, constraint groups by name with bounds, cost terms by name.
``SolverChoice`` says *how* it is solved: the CasADi plugin (ipopt, fatrop, bonmin, ...),
its options, extra options per start profile (e.g. a small barrier for a warm start) and
the variable ordering: ``'declaration'`` keeps the order in which things were declared,
``'stagewise'`` orders variables and rows by stage as fatrop's manual structure detection
needs. ``build`` freezes both into a ``BuiltProblem``; ``BuiltProblem.solve`` takes the
parameters and the seed as dicts and returns the variables by name, the stats and the
multipliers (for a later warm start).

Stage-wise ordering: stage ``k`` holds its states ``x_k`` then its controls ``u_k``; its
rows are the gap rows that define ``x_{k+1}`` followed by its path rows (which may only
depend on ``x_k``, ``u_k``). When the rows of stage ``k`` that reference ``x_{k+1}`` are
exactly explicit gap rows ``x_{k+1} - F(x_k, u_k) = 0`` they are used as they are.
Otherwise (implicit dynamics, or path rows that read the next state) the stage is lifted:
a control copy ``z_k`` of ``x_{k+1}`` is added, the gap rows become ``x_{k+1} - z_k = 0``
and every row and cost term of stage ``k`` reads ``z_k`` in place of ``x_{k+1}``. The
declaration is the same for every solver; only the built layout differs.

CasADi's ``sqpmethod`` with the ``hpipm`` QP solver takes the same stage-wise layout (its
stage sizes go to the QP solver), and ``SolverChoice.hessian = 'objective'`` gives a solver
that takes a Hessian function (sqpmethod, IPOPT) the objective's Hessian alone, without the
constraints' curvature: the Gauss-Newton Hessian of a least-squares cost, which the
real-time-iteration MPC uses (docs/decisions/0018).
"""

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
import threading
import time

import casadi as ca
import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.solvers.stats import (
    readable_status,
    SolverStats,
    stats_from_casadi,
)

ORDERINGS = ('declaration', 'stagewise')
ROLES = ('state', 'control')
STAGEWISE_PLUGINS = ('fatrop',)   # plugins that need the stage-wise layout
HESSIANS = ('exact', 'objective')
_HESSIAN_PLUGINS = ('sqpmethod', 'ipopt')   # plugins that take a Hessian function
_STAGEWISE_QPS = ('hpipm',)       # sqpmethod QP solvers that take the stage sizes


class ProblemError(InputError):
    """A declaration, a solver choice or solve input that does not fit the problem."""


@dataclass(frozen=True)
class SolverChoice:
    """The solver and the layout, apart from the declaration.

    ``options`` are the plugin options as ``casadi.nlpsol`` takes them (nested, e.g.
    ``{'ipopt': {'tol': 1e-8}}``); ``starts`` maps a start-profile name (the
    ``warm_start`` argument of ``solve``) to options merged over them; the profile
    ``'cold'`` needs no entry. ``ordering`` is ``'declaration'`` or ``'stagewise'``
    (fatrop needs ``'stagewise'``; ``None`` picks it for fatrop and declaration order for
    the rest). ``objective_scale`` multiplies the objective the plugin sees (for plugins
    without a scaling option of their own, e.g. fatrop); costs are reported unscaled.
    ``hessian``: ``'exact'`` (the plugin's own Lagrangian Hessian) or ``'objective'`` (the
    objective's Hessian only, for sqpmethod and IPOPT: Gauss-Newton for a least-squares
    cost). sqpmethod with ``qpsol: 'hpipm'`` needs the ``'stagewise'`` ordering.
    """

    plugin: str = 'ipopt'
    options: Mapping = field(default_factory=dict)
    starts: Mapping = field(default_factory=dict)
    ordering: str | None = None
    objective_scale: float = 1.0
    hessian: str = 'exact'

    def __post_init__(self):
        if self.hessian not in HESSIANS:
            raise ProblemError(f'hessian must be one of {", ".join(HESSIANS)}, '
                               f'got {self.hessian!r}')
        if self.hessian != 'exact' and self.plugin not in _HESSIAN_PLUGINS:
            raise ProblemError(f'{self.plugin} takes no Hessian function; hessian '
                               f'{self.hessian!r} needs one of {", ".join(_HESSIAN_PLUGINS)}')

    def resolved_ordering(self) -> str:
        """The ordering this choice builds with."""
        if self.ordering is None:
            return 'stagewise' if self.plugin in STAGEWISE_PLUGINS or self._stagewise_qp() \
                else 'declaration'
        if self.ordering not in ORDERINGS:
            raise ProblemError(f'ordering must be one of {", ".join(ORDERINGS)}, '
                               f'got {self.ordering!r}')
        if self.plugin in STAGEWISE_PLUGINS and self.ordering != 'stagewise':
            raise ProblemError(f'{self.plugin} needs the stagewise ordering, '
                               f'got {self.ordering!r}')
        if self._stagewise_qp() and self.ordering != 'stagewise':
            raise ProblemError(f'sqpmethod with {self.options.get("qpsol")} needs the '
                               f'stagewise ordering, got {self.ordering!r}')
        return self.ordering

    def _stagewise_qp(self) -> bool:
        return self.plugin == 'sqpmethod' and self.options.get('qpsol') in _STAGEWISE_QPS


@dataclass(frozen=True)
class Multipliers:
    """Bound and constraint multipliers of one solve, in the built problem's layout."""

    variables: np.ndarray
    constraints: np.ndarray
    layout_id: int            # the BuiltProblem they belong to


@dataclass(frozen=True)
class Solution:
    """Variables by name, the solver's statistics and the multipliers of one solve.

    A stage-wise variable's value is a ``(stages, size)`` array, its rows in the order of
    ``stages[name]``; an unstaged variable's value is a ``(size,)`` array.
    """

    values: Mapping[str, np.ndarray]
    stages: Mapping[str, tuple[int, ...]]
    stats: SolverStats
    multipliers: Multipliers
    violation: float = 0.0     # largest bound or row violation at the returned point

    def __getitem__(self, name: str) -> np.ndarray:
        """The value of variable ``name``."""
        if name not in self.values:
            raise ProblemError(f'no variable named {name!r}')
        return self.values[name]

    def at(self, name: str, stage: int) -> np.ndarray:
        """The value of stage-wise variable ``name`` at ``stage``, shape ``(size,)``."""
        stages = self.stages.get(name)
        if stages is None or stage not in stages:
            raise ProblemError(f'variable {name!r} has no stage {stage}')
        return self.values[name][stages.index(stage)]


@dataclass
class _Variable:
    name: str
    stage: int | None
    role: str
    symbol: ca.SX
    lower: np.ndarray
    upper: np.ndarray
    discrete: bool


@dataclass
class _Rows:
    name: str
    stage: int | None
    expression: ca.SX
    lower: np.ndarray
    upper: np.ndarray


@dataclass
class _Cost:
    name: str
    stage: int | None
    expression: ca.SX


def _as_shape(shape) -> tuple[int, int]:
    if isinstance(shape, (int, np.integer)):
        return int(shape), 1
    shape = tuple(int(size) for size in shape)
    if len(shape) == 1:
        return shape[0], 1
    if len(shape) != 2:
        raise ProblemError(f'a parameter shape has one or two sizes, got {shape}')
    return shape


class ProblemBuilder:
    """Collects the declaration of one problem; ``build`` turns it into a solvable one."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._variables: list[_Variable] = []
        self._variable_keys: dict[tuple[str, int | None], _Variable] = {}
        self._sizes: dict[str, tuple[int, bool]] = {}   # name -> (size, staged)
        self._parameters: dict[str, ca.SX] = {}
        self._rows: list[_Rows] = []
        self._row_keys: set[tuple[str, int | None]] = set()
        self._costs: list[_Cost] = []

    # --- declaration ------------------------------------------------------------------

    def variable(self, name: str, size: int, *, stage: int | None = None,
                 role: str = 'control', lower=-np.inf, upper=np.inf,
                 discrete: bool = False) -> ca.SX:
        """Declare decision variable ``name`` (at ``stage``) of ``size`` entries.

        ``lower`` and ``upper`` (scalars or ``size`` arrays) are its default bounds;
        ``solve(bounds=...)`` can replace them. ``role`` is ``'state'`` or ``'control'``
        (used by the stage-wise layout). Returns the CasADi symbol.
        """
        if role not in ROLES:
            raise ProblemError(f'variable {name!r}: role must be state or control, '
                               f'got {role!r}')
        if (name, stage) in self._variable_keys:
            raise ProblemError(f'variable {name!r} at stage {stage} is declared twice')
        known = self._sizes.get(name)
        if known is not None and known != (size, stage is not None):
            raise ProblemError(f'variable {name!r}: every stage needs the same size and '
                               'either all or none of its declarations need a stage')
        self._sizes[name] = (size, stage is not None)
        label = name if stage is None else f'{name}[{stage}]'
        symbol = ca.SX.sym(label, size)
        variable = _Variable(name, stage, role, symbol,
                             np.broadcast_to(np.asarray(lower, float), size).copy(),
                             np.broadcast_to(np.asarray(upper, float), size).copy(),
                             discrete)
        self._variables.append(variable)
        self._variable_keys[(name, stage)] = variable
        return symbol

    def parameter(self, name: str, shape=1) -> ca.SX:
        """Declare parameter ``name`` of ``shape`` (an int or (rows, cols)); its symbol."""
        if name in self._parameters:
            raise ProblemError(f'parameter {name!r} is declared twice')
        rows, cols = _as_shape(shape)
        symbol = ca.SX.sym(name, rows, cols)
        self._parameters[name] = symbol
        return symbol

    def constraint(self, name: str, expression, lower=-np.inf, upper=np.inf, *,
                   stage: int | None = None) -> None:
        """Declare the constraint group ``lower <= expression <= upper`` (elementwise)."""
        if (name, stage) in self._row_keys:
            raise ProblemError(f'constraint {name!r} at stage {stage} is declared twice')
        expression = ca.vec(ca.SX(expression))
        count = expression.numel()
        self._row_keys.add((name, stage))
        self._rows.append(_Rows(name, stage, expression,
                                np.broadcast_to(np.asarray(lower, float), count).copy(),
                                np.broadcast_to(np.asarray(upper, float), count).copy()))

    def equality(self, name: str, expression, *, stage: int | None = None) -> None:
        """Declare the constraint group ``expression == 0``."""
        self.constraint(name, expression, 0.0, 0.0, stage=stage)

    def cost(self, name: str, expression, *, stage: int | None = None) -> None:
        """Add the cost term ``expression``; the objective is the sum in declaration
        order."""
        self._costs.append(_Cost(name, stage, ca.SX(expression)))

    def variable_symbol(self, name: str, stage: int | None = None) -> ca.SX:
        """The symbol of a declared variable."""
        variable = self._variable_keys.get((name, stage))
        if variable is None:
            raise ProblemError(f'no variable {name!r} at stage {stage}')
        return variable.symbol

    # --- building ---------------------------------------------------------------------

    def build(self, choice: SolverChoice | None = None) -> 'BuiltProblem':
        """Freeze the declaration with ``choice`` into a ``BuiltProblem``."""
        choice = choice or SolverChoice()
        ordering = choice.resolved_ordering()
        if ordering == 'stagewise':
            layout = _stagewise_layout(self)
        else:
            layout = _declaration_layout(self)
        return BuiltProblem(self.name, self, layout, choice)


@dataclass
class _Layout:
    """The flat problem: variable blocks, rows, objective, and plugin structure options."""

    blocks: list[_Variable]        # in layout order (lifted copies included)
    rows: list[ca.SX]
    row_lower: np.ndarray
    row_upper: np.ndarray
    objective: ca.SX
    structure: dict                # extra plugin options (fatrop's structure)
    row_blocks: list = field(default_factory=list)   # (name, stage, count) in row order


def _objective(costs) -> ca.SX:
    total = 0
    for term in costs:
        total += term.expression
    return ca.SX(total)


def _declaration_layout(builder) -> _Layout:
    rows = [block.expression for block in builder._rows]
    lower = np.concatenate([block.lower for block in builder._rows]) if rows else np.zeros(0)
    upper = np.concatenate([block.upper for block in builder._rows]) if rows else np.zeros(0)
    return _Layout(list(builder._variables), rows, lower, upper,
                   _objective(builder._costs), {},
                   [(b.name, b.stage, b.expression.numel()) for b in builder._rows])


def _is_explicit_gap(rows, next_state) -> bool:
    """Rows ``next_state - F(x_k, u_k) = 0`` with the identity as their Jacobian."""
    if not rows or any(np.any(row.lower != 0) or np.any(row.upper != 0) for row in rows):
        return False
    expression = ca.vertcat(*[row.expression for row in rows])
    if expression.numel() != next_state.numel():
        return False
    jacobian = ca.densify(ca.jacobian(expression, next_state))
    if ca.symvar(jacobian):
        return False
    return bool(np.allclose(np.array(ca.evalf(jacobian)), np.eye(next_state.numel())))


def _stagewise_layout(builder) -> _Layout:
    """Variables and rows by stage in the form fatrop's manual structure detection takes."""
    for variable in builder._variables:
        if variable.stage is None:
            raise ProblemError(f'the stagewise ordering needs a stage on every variable; '
                               f'{variable.name!r} has none')
    for rows in builder._rows:
        if rows.stage is None:
            raise ProblemError(f'the stagewise ordering needs a stage on every constraint; '
                               f'{rows.name!r} has none')
    last = max(variable.stage for variable in builder._variables)
    states = {k: [v for v in builder._variables if v.stage == k and v.role == 'state']
              for k in range(last + 1)}
    controls = {k: [v for v in builder._variables if v.stage == k and v.role == 'control']
                for k in range(last + 1)}
    if controls[last]:
        raise ProblemError(f'the last stage ({last}) of a stagewise problem has no controls')
    state_of = {k: ca.vertcat(*[v.symbol for v in states[k]]) if states[k] else ca.SX(0, 1)
                for k in range(last + 1)}
    variable_names = {element.name() for v in builder._variables
                      for element in ca.symvar(v.symbol)}
    blocks, rows, lower, upper, row_blocks = [], [], [], [], []
    nx, nu, ng, equality = [], [], [], []
    costs_of = {k: [c for c in builder._costs if c.stage == k] for k in range(last + 1)}
    objective_terms = []
    for k in range(last + 1):
        stage_rows = [r for r in builder._rows if r.stage == k]
        next_state = state_of[k + 1] if k < last else ca.SX(0, 1)
        current = ca.vertcat(state_of[k], *[v.symbol for v in controls[k]])
        reads_next = [r for r in stage_rows if next_state.numel()
                      and ca.depends_on(r.expression, next_state)]
        path = [r for r in stage_rows if r not in reads_next]
        stage_controls = list(controls[k])
        substitute = None
        if k < last and not _is_explicit_gap(reads_next, next_state):
            copy = ca.SX.sym(f'lifted[{k}]', next_state.numel())
            stage_controls.append(_Variable('_lifted', k, 'control', copy,
                                            np.full(copy.numel(), -np.inf),
                                            np.full(copy.numel(), np.inf), False))
            gap = [_Rows('_lift', k, next_state - copy, np.zeros(copy.numel()),
                         np.zeros(copy.numel()))]
            path = [_Rows(r.name, k, ca.substitute(r.expression, next_state, copy),
                          r.lower, r.upper) for r in stage_rows]
            substitute = (next_state, copy)
            current = ca.vertcat(current, copy)
        else:
            gap = reads_next
        allowed = {element.name() for element in ca.symvar(current)}
        for row in path:
            stray = [name for name in (e.name() for e in ca.symvar(row.expression))
                     if name in variable_names and name not in allowed]
            if stray:
                raise ProblemError(f'constraint {row.name!r} of stage {k} reads variables '
                                   f'of other stages ({stray[0]})')
        for term in costs_of[k]:
            expression = term.expression
            if substitute is not None:
                expression = ca.substitute(expression, *substitute)
            objective_terms.append(expression)
        blocks += states[k] + stage_controls
        for row in gap + path:
            rows.append(row.expression)
            row_blocks.append((row.name, k, row.expression.numel()))
            lower.append(row.lower)
            upper.append(row.upper)
            equality += list(np.logical_and(row.lower == row.upper, np.isfinite(row.lower)))
        nx.append(int(state_of[k].numel()))
        nu.append(int(sum(v.symbol.numel() for v in stage_controls)))
        ng.append(int(sum(row.expression.numel() for row in path)))
    unstaged = [c.expression for c in builder._costs if c.stage is None]
    objective = _objective([_Cost('', None, e) for e in objective_terms + unstaged])
    structure = {'structure_detection': 'manual', 'N': last, 'nx': nx, 'nu': nu,
                 'ng': ng, 'equality': [bool(e) for e in equality]}
    return _Layout(blocks, rows, np.concatenate(lower) if lower else np.zeros(0),
                   np.concatenate(upper) if upper else np.zeros(0), objective, structure,
                   row_blocks)


# plugin -> its own wall-clock limit option (others are limited by the caller's process)
_WALL_TIME_OPTIONS = {'ipopt': 'max_wall_time', 'bonmin': 'time_limit'}


_NLPSOL_LOCK = threading.Lock()   # one nlpsol created at a time, process-wide


def _wall_time_options(plugin: str, time_limit_s: float) -> dict:
    """Plugin options that make the solver stop itself after ``time_limit_s`` (0: none)."""
    if not time_limit_s or plugin not in _WALL_TIME_OPTIONS:
        return {}
    return {plugin: {_WALL_TIME_OPTIONS[plugin]: float(time_limit_s)}}


def _merged(base: Mapping, extra: Mapping) -> dict:
    """Nested dict merge: ``extra`` over ``base``."""
    merged = {key: dict(value) if isinstance(value, Mapping) else value
              for key, value in base.items()}
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


class BuiltProblem:
    """A frozen problem and its solver choice; ``solve`` runs it many times.

    One CasADi solver is created per start profile on its first use; the symbolic
    problem is built once.
    """

    def __init__(self, name: str, builder: ProblemBuilder, layout: _Layout,
                 choice: SolverChoice) -> None:
        started = time.perf_counter()
        self.name = name
        self.choice = choice
        self._layout = layout
        self._parameters = dict(builder._parameters)
        self._offsets = {}           # (name, stage) -> slice into the flat variables
        self._stages: dict[str, list[int]] = {}
        self._sizes = {name: size for name, (size, _) in builder._sizes.items()}
        self._staged = {name: staged for name, (_, staged) in builder._sizes.items()}
        offset = 0
        for block in layout.blocks:
            size = block.symbol.numel()
            if not block.name.startswith('_'):
                self._offsets[(block.name, block.stage)] = slice(offset, offset + size)
            offset += size
        self.size = offset
        for variable in builder._variables:
            if variable.stage is not None:
                self._stages.setdefault(variable.name, []).append(variable.stage)
        for stages in self._stages.values():
            stages.sort()
        # each stage-wise variable's positions in the flat vector, (stages, size): one
        # indexing moves all its stages (read-only, shared by flat, unflat and indices)
        self._stage_indices = {}
        for name in (name for name, staged in self._staged.items() if staged):
            indices = np.array([np.arange(self._offsets[(name, stage)].start,
                                          self._offsets[(name, stage)].stop)
                                for stage in self._stages.get(name, [])],
                               dtype=int).reshape(-1, self._sizes[name])
            indices.flags.writeable = False
            self._stage_indices[name] = indices
        self._lower = np.concatenate([b.lower for b in layout.blocks]) if offset else \
            np.zeros(0)
        self._upper = np.concatenate([b.upper for b in layout.blocks]) if offset else \
            np.zeros(0)
        self._discrete = [bool(b.discrete) for b in layout.blocks
                          for _ in range(b.symbol.numel())]
        self._x = ca.vertcat(*[b.symbol for b in layout.blocks])
        self._p = ca.vertcat(*[ca.vec(symbol) for symbol in self._parameters.values()]) \
            if self._parameters else ca.SX(0, 1)
        objective = layout.objective if choice.objective_scale == 1.0 \
            else choice.objective_scale * layout.objective
        self._nlp = {'x': self._x, 'p': self._p, 'f': objective,
                     'g': ca.vertcat(*layout.rows) if layout.rows else ca.SX(0, 1)}
        self._solvers: dict[tuple[str, float], ca.Function] = {}
        self._called: set[tuple[str, float]] = set()   # solvers that have run once
        self.first_calls = 0   # solves that were their solver's first call
        self._row_groups: dict[str, list[tuple[int, slice]]] = {}
        self._row_indices: dict[str, np.ndarray] = {}   # constraint_indices, computed once
        self._last_stats: dict = {}
        offset = 0
        for name, stage, count in layout.row_blocks:
            self._row_groups.setdefault(name, []).append(
                (-1 if stage is None else stage, slice(offset, offset + count)))
            offset += count
        self.build_time_s = time.perf_counter() - started

    def last_solver_stats(self) -> dict:
        """CasADi's statistics of the last solve (``Function.stats()``: iterations, the
        time of each function evaluation, ...); empty before the first."""
        return dict(self._last_stats)

    @property
    def variable_names(self) -> tuple[str, ...]:
        """The declared variable names."""
        return tuple(self._sizes)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The declared parameter names."""
        return tuple(self._parameters)

    def stages(self, name: str) -> tuple[int, ...]:
        """The stages at which stage-wise variable ``name`` is declared."""
        self._check_variable(name)
        return tuple(self._stages.get(name, ()))

    def _check_variable(self, name):
        if name not in self._sizes:
            raise ProblemError(f'{self.name}: unknown variable {name!r}; known: '
                               f'{", ".join(self._sizes)}')

    @property
    def solvers_built(self) -> int:
        """How many solvers (one per start profile and time limit) this problem holds."""
        return len(self._solvers)

    def prepare_solver(self, start: str = 'cold', time_limit_s: float = 0.0) -> None:
        """Create the solver that ``solve(warm_start=start, time_limit_s=...)`` runs, now
        (creating one takes most of a first solve's time)."""
        self._solver(start, time_limit_s)

    def _solver(self, start: str, time_limit_s: float = 0.0) -> ca.Function:
        key = (start, time_limit_s)
        if key not in self._solvers:
            if start != 'cold' and start not in self.choice.starts:
                raise ProblemError(f'{self.name}: unknown start profile {start!r}; known: '
                                   f'{", ".join(["cold", *self.choice.starts])}')
            options = _merged(self.choice.options, self.choice.starts.get(start, {}))
            options = _merged(options, self._structure_options())
            if self.choice.hessian == 'objective':
                options['hess_lag'] = self._objective_hessian()
            options = _merged(options, _wall_time_options(self.choice.plugin, time_limit_s))
            if any(self._discrete):
                options['discrete'] = self._discrete
            # CasADi's nlpsol (its plugin loading) is not safe from two threads at once:
            # the planner node builds a re-plan's solvers beside its worker's (decision 0039)
            with _NLPSOL_LOCK:
                self._solvers[key] = ca.nlpsol(f'{self.name}_{start}', self.choice.plugin,
                                               self._nlp, options)
        return self._solvers[key]

    def _structure_options(self) -> dict:
        """The stage-wise structure as the plugin (or its QP solver) takes it."""
        structure = self._layout.structure
        if not structure:
            return {}
        if self.choice._stagewise_qp():
            return {'qpsol_options': {key: structure[key] for key in ('N', 'nx', 'nu', 'ng')}}
        if self.choice.plugin in STAGEWISE_PLUGINS:
            return structure
        return {}

    def _objective_hessian(self) -> ca.Function:
        """The Lagrangian Hessian function with the constraints' curvature left out:
        ``lam_f`` times the objective's Hessian (CasADi's ``nlp_hess_l`` signature)."""
        x, p = self._nlp['x'], self._nlp['p']
        lam_f = ca.SX.sym('lam_f')
        lam_g = ca.SX.sym('lam_g', self._nlp['g'].numel())
        hessian = ca.hessian(self._nlp['f'], x)[0]
        return ca.Function(f'{self.name}_hess_objective', [x, p, lam_f, lam_g],
                           [lam_f * hessian], ['x', 'p', 'lam_f', 'lam_g'],
                           ['hess_gamma_x_x'])

    # --- values in and out ------------------------------------------------------------

    def parameter_vector(self, parameters: Mapping) -> np.ndarray:
        """The flat parameter vector of ``parameters`` (every declared name, no other)."""
        unknown = set(parameters) - set(self._parameters)
        if unknown:
            raise ProblemError(f'{self.name}: unknown parameter {sorted(unknown)[0]!r}; '
                               f'known: {", ".join(self._parameters)}')
        parts = []
        for name, symbol in self._parameters.items():
            if name not in parameters:
                raise ProblemError(f'{self.name}: parameter {name!r} is missing')
            value = np.asarray(parameters[name], float)
            shape = symbol.shape
            if value.shape != shape and not (shape[1] == 1 and value.size == shape[0]
                                             and value.ndim <= 1):
                raise ProblemError(f'{self.name}: parameter {name!r} must have shape '
                                   f'{shape}, got {value.shape}')
            parts.append(value.reshape(shape).ravel(order='F'))
        return np.concatenate(parts) if parts else np.zeros(0)

    def flat(self, values: Mapping, default: float | np.ndarray = 0.0) -> np.ndarray:
        """Variables by name (stage-wise ones as (stages, size)) as one flat vector;
        names left out take ``default`` (a scalar or a flat vector)."""
        flat = np.array(np.broadcast_to(np.asarray(default, float), self.size))
        for name, value in values.items():
            self._check_variable(name)
            value = np.asarray(value, float)
            size = self._sizes[name]
            if self._staged[name]:
                stages = self._stages[name]
                if value.shape != (len(stages), size):
                    raise ProblemError(f'{self.name}: variable {name!r} needs shape '
                                       f'{(len(stages), size)}, got {value.shape}')
                flat[self._stage_indices[name]] = value
            else:
                if value.size != size or value.ndim > 1:
                    raise ProblemError(f'{self.name}: variable {name!r} needs shape '
                                       f'({size},), got {value.shape}')
                flat[self._offsets[(name, None)]] = value
        return flat

    def unflat(self, flat) -> dict[str, np.ndarray]:
        """Variables by name from a flat vector (the inverse of ``flat``)."""
        flat = np.asarray(flat, float).reshape(-1)
        values = {}
        for name in self._sizes:
            if self._staged[name]:
                values[name] = flat[self._stage_indices[name]]
            else:
                values[name] = flat[self._offsets[(name, None)]].copy()
        return values

    def indices(self, name: str) -> np.ndarray:
        """Positions of variable ``name`` in the flat vector, shaped like its value."""
        self._check_variable(name)
        if self._staged[name]:
            return self._stage_indices[name].copy()
        where = self._offsets[(name, None)]
        return np.arange(where.start, where.stop)

    def constraint_indices(self, name: str) -> np.ndarray:
        """Positions of the rows of constraint group ``name`` in the row vector, by stage
        (the order ``solve(constraint_bounds=...)`` takes them in)."""
        cached = self._row_indices.get(name)
        if cached is not None:
            return cached
        if name not in self._row_groups:
            raise ProblemError(f'{self.name}: unknown constraint {name!r}')
        blocks = sorted(self._row_groups[name], key=lambda block: block[0])
        indices = np.concatenate([np.arange(where.start, where.stop) for _, where in blocks])
        indices.flags.writeable = False
        self._row_indices[name] = indices
        return indices

    def default_bounds(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The declared lower and upper bounds by name."""
        return self.unflat(self._lower), self.unflat(self._upper)

    def bound_vectors(self, bounds: Mapping | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Flat lower and upper bounds: the declared ones with ``bounds`` (``{name:
        (lower, upper)}``, broadcast to the variable's shape) in their place."""
        lower, upper = self._lower.copy(), self._upper.copy()
        for name, (low, high) in (bounds or {}).items():
            indices = self.indices(name)
            lower[indices] = np.broadcast_to(np.asarray(low, float), indices.shape)
            upper[indices] = np.broadcast_to(np.asarray(high, float), indices.shape)
        return lower, upper

    def clipped(self, values: Mapping, bounds: Mapping | None = None) -> dict[str, np.ndarray]:
        """Every variable by name, ``values`` (left-out ones 0) moved inside the bounds."""
        return self.unflat(np.clip(self.flat(values), *self.bound_vectors(bounds)))

    def evaluator(self, expression) -> Callable[[Mapping], np.ndarray]:
        """A function of variables by name (as ``flat`` takes them) returning
        ``expression`` (which may read variables only) as a flat array."""
        function = ca.Function(f'{self.name}_eval', [self._x], [ca.vec(ca.SX(expression))])
        return lambda values: np.array(function(self.flat(values))).ravel()

    # --- solving ----------------------------------------------------------------------

    def solve(self, parameters: Mapping, seed: Mapping, *, warm_start: str = 'cold',
              multipliers: Multipliers | None = None, bounds: Mapping | None = None,
              clip_seed: bool = False, constraint_bounds: Mapping | None = None,
              time_limit_s: float = 0.0) -> Solution:
        """Solve once from ``seed`` with ``parameters``.

        ``parameters``: every declared parameter by name. ``seed``: variables by name
        (left-out ones start at 0). ``warm_start``: the start profile (``'cold'`` or a key
        of ``SolverChoice.starts``), whose options the solver runs with. ``multipliers``:
        those of an earlier solution of this problem, to start the duals from.
        ``bounds``: ``{name: (lower, upper)}`` replacing declared bounds (broadcast to
        the variable's shape). ``clip_seed``: move the seed inside the bounds first.
        ``constraint_bounds``: ``{name: (lower, upper)}`` replacing a constraint group's
        declared bounds (over its rows in stage order, ``constraint_indices``); a row
        declared as an inequality stays one for a stage-wise solver, whatever its bounds.
        ``time_limit_s`` (0: none): the solver's own wall-clock limit, where the plugin
        has one (IPOPT ``max_wall_time``, bonmin ``time_limit``); one solver is built per
        start profile and limit.
        """
        p = self.parameter_vector(parameters)
        lower, upper = self.bound_vectors(bounds)
        x0 = self.flat(seed)
        if clip_seed:
            x0 = np.clip(x0, lower, upper)
        row_lower, row_upper = self._layout.row_lower, self._layout.row_upper
        if constraint_bounds:
            row_lower, row_upper = row_lower.copy(), row_upper.copy()
            for name, (low, high) in constraint_bounds.items():
                indices = self.constraint_indices(name)
                row_lower[indices] = np.broadcast_to(np.asarray(low, float), indices.shape)
                row_upper[indices] = np.broadcast_to(np.asarray(high, float), indices.shape)
        arguments = {'x0': x0, 'p': p, 'lbx': lower, 'ubx': upper,
                     'lbg': row_lower, 'ubg': row_upper}
        if multipliers is not None:
            if multipliers.layout_id != id(self):
                raise ProblemError(f'{self.name}: multipliers of another problem')
            arguments.update(lam_x0=multipliers.variables, lam_g0=multipliers.constraints)
        solver = self._solver(warm_start, float(time_limit_s))
        if (warm_start, float(time_limit_s)) not in self._called:
            # a solver's first call is the one that meets its first-time costs
            self._called.add((warm_start, float(time_limit_s)))
            self.first_calls += 1
        started = time.perf_counter()
        result = solver(**arguments)
        elapsed = time.perf_counter() - started
        self._last_stats = solver.stats()
        stats = stats_from_casadi(self.choice.plugin, readable_status(self._last_stats),
                                  float(result['f']) / self.choice.objective_scale, elapsed)
        flat = np.array(result['x']).ravel()
        rows = np.array(result['g']).ravel()
        violation = max(np.max(lower - flat, initial=0.0), np.max(flat - upper, initial=0.0),
                        np.max(row_lower - rows, initial=0.0),
                        np.max(rows - row_upper, initial=0.0))
        if not np.isfinite(violation):
            violation = np.inf
        return Solution(values=self.unflat(flat),
                        stages={name: tuple(s) for name, s in self._stages.items()},
                        stats=stats,
                        multipliers=Multipliers(np.array(result['lam_x']).ravel(),
                                                np.array(result['lam_g']).ravel(), id(self)),
                        violation=float(violation))
