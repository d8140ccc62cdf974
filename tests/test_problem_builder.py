"""The problem builder: declare once, build per solver and ordering, solve many times."""

import casadi as ca
import numpy as np
import pytest

from shared_autonomy_planner.solvers.problem import ProblemBuilder, ProblemError, SolverChoice

STAGES = 12


def _declare(implicit):
    """A point on a line steered to a goal: x_{k+1} = x_k + dt (u_k - sin x), the sine at
    x_k (explicit) or at the interval's midpoint (implicit); |u| <= 2; cost sum u^2 dt."""
    builder = ProblemBuilder('tiny')
    start, goal, dt = builder.parameter('start'), builder.parameter('goal'), \
        builder.parameter('dt')
    x = [builder.variable('x', 1, stage=k, role='state') for k in range(STAGES + 1)]
    for k in range(STAGES):
        u = builder.variable('u', 1, stage=k, lower=-2.0, upper=2.0)
        drift = ca.sin(0.5 * (x[k] + x[k + 1])) if implicit else ca.sin(x[k])
        builder.equality('dynamics', x[k + 1] - x[k] - dt * (u - drift), stage=k)
        builder.cost('effort', u ** 2 * dt, stage=k)
    builder.equality('start', x[0] - start, stage=0)
    builder.constraint('goal', x[STAGES] - goal, -1e-3, 1e-3, stage=STAGES)
    return builder


PARAMETERS = {'start': 0.0, 'goal': 1.0, 'dt': 0.1}


def _seed():
    return {'x': np.linspace(0.0, 1.0, STAGES + 1)[:, None], 'u': np.ones((STAGES, 1))}


@pytest.mark.parametrize('implicit', [False, True])
def test_ipopt_and_fatrop_solve_the_same_declaration_to_the_same_point(implicit):
    builder = _declare(implicit)
    ipopt = builder.build(SolverChoice('ipopt', {'print_time': False,
                                                 'ipopt': {'print_level': 0, 'sb': 'yes'}}))
    fatrop = builder.build(SolverChoice('fatrop', {'print_time': False,
                                                   'fatrop': {'print_level': 0}}))
    first = ipopt.solve(PARAMETERS, _seed())
    second = fatrop.solve(PARAMETERS, _seed())
    assert first.stats.converged and second.stats.converged, second.stats.status
    assert first.stats.solver == 'ipopt' and second.stats.solver == 'fatrop'
    assert first['x'].shape == (STAGES + 1, 1) and first['u'].shape == (STAGES, 1)
    np.testing.assert_allclose(first['x'], second['x'], atol=1e-5)
    np.testing.assert_allclose(first['u'], second['u'], atol=1e-5)
    assert first['x'][0, 0] == pytest.approx(0.0, abs=1e-7)
    assert abs(first.at('x', STAGES)[0] - 1.0) <= 1e-3 + 1e-7


def test_parameters_change_between_solves_of_one_build_and_multipliers_warm_start():
    built = _declare(False).build(SolverChoice('ipopt', {'print_time': False,
                                                         'ipopt': {'print_level': 0,
                                                                   'sb': 'yes'}},
                                               starts={'warm': {'ipopt': {
                                                   'warm_start_init_point': 'yes'}}}))
    near = built.solve(PARAMETERS, _seed())
    far = built.solve({**PARAMETERS, 'goal': 1.5}, _seed())
    assert abs(far['x'][-1, 0] - 1.5) <= 1e-3 + 1e-7
    again = built.solve(PARAMETERS, near.values, warm_start='warm',
                        multipliers=near.multipliers)
    assert again.stats.converged
    assert again.stats.iterations < near.stats.iterations
    np.testing.assert_allclose(again['x'], near['x'], atol=1e-6)


def test_bounds_can_be_replaced_at_solve_time():
    built = _declare(False).build()
    solution = built.solve(PARAMETERS, _seed(), bounds={'u': (-1.5, 1.5)}, clip_seed=True)
    assert solution.stats.converged
    assert np.max(np.abs(solution['u'])) <= 1.5 + 1e-7
    assert np.max(np.abs(solution['u'])) > 1.0   # the declared bound 2 was not active


def test_prepare_creates_the_solver_and_the_last_stats_say_how_the_solve_went():
    built = _declare(False).build(SolverChoice('fatrop', {'print_time': False,
                                                          'fatrop': {'print_level': 0}}))
    assert built.last_solver_stats() == {}
    built.prepare_solver()
    assert built.last_solver_stats() == {}   # prepared, not solved
    solution = built.solve(PARAMETERS, _seed())
    stats = built.last_solver_stats()
    assert solution.stats.converged
    # CasADi's own counts of this solve: the Hessian was evaluated once per iteration
    assert stats['n_call_nlp_hess_l'] >= solution.stats.iterations > 0
    assert stats['t_wall_nlp_hess_l'] >= 0.0
    # the goal rows' indices are computed once and cannot be changed by a caller
    rows = built.constraint_indices('goal')
    assert rows is built.constraint_indices('goal') and not rows.flags.writeable



def test_first_calls_count_each_solvers_first_solve_once():
    # prepared is not called: a solver's first call is its first solve (decision 0041)
    built = _declare(False).build(SolverChoice('ipopt', {'print_time': False, 'ipopt': {
        'print_level': 0, 'sb': 'yes'}}, starts={'seed': {'ipopt': {'mu_init': 1e-3}}}))
    built.prepare_solver('cold')
    assert built.first_calls == 0
    built.solve(PARAMETERS, _seed())
    assert built.first_calls == 1
    built.solve(PARAMETERS, _seed())
    assert built.first_calls == 1          # the same solver again
    built.solve(PARAMETERS, _seed(), warm_start='seed')
    built.solve(PARAMETERS, _seed(), time_limit_s=5.0)
    assert built.first_calls == 3          # another start profile, another time limit

def _violation(solution):
    """The largest violation of _declare(False)'s rows at ``solution``, by hand."""
    x, u, dt = solution['x'][:, 0], solution['u'][:, 0], PARAMETERS['dt']
    dynamics = x[1:] - x[:-1] - dt * (u - np.sin(x[:-1]))
    goal = max(abs(x[-1] - PARAMETERS['goal']) - 1e-3, 0.0)
    bounds = np.maximum(np.abs(u) - 2.0, 0.0)
    return max(np.max(np.abs(dynamics)), abs(x[0] - PARAMETERS['start']), goal,
               np.max(bounds))


@pytest.mark.parametrize('implicit', [False, True])
def test_sqp_with_hpipm_and_the_objective_hessian_reaches_ipopts_point(implicit):
    builder = _declare(implicit)
    ipopt = builder.build(SolverChoice('ipopt', {'print_time': False,
                                                 'ipopt': {'print_level': 0, 'sb': 'yes'}}))
    quiet = {'print_time': False, 'error_on_fail': False}
    sqp = builder.build(SolverChoice(
        'sqpmethod', {**quiet, 'qpsol': 'hpipm', 'qpsol_options': quiet, 'max_iter': 50,
                      'print_header': False, 'print_iteration': False,
                      'print_status': False, 'tol_pr': 1e-9, 'tol_du': 1e-9},
        hessian='objective', starts={'one_step': {'max_iter': 1}}))
    assert sqp.choice.resolved_ordering() == 'stagewise'
    first = ipopt.solve(PARAMETERS, _seed())
    second = sqp.solve(PARAMETERS, _seed())
    assert first.stats.converged and second.stats.converged, second.stats.status
    np.testing.assert_allclose(first['x'], second['x'], atol=1e-5)
    np.testing.assert_allclose(first['u'], second['u'], atol=1e-5)
    # the dynamics' curvature (the sine) is left out of the Hessian: more than the one or
    # two steps that an exact Hessian takes from this seed, fewer than a first-order method
    assert 2 < second.stats.iterations < 50
    assert second.violation < 1e-8
    # one step from a seed far off: the violation the solution reports is the rows' own
    if not implicit:
        step = sqp.solve(PARAMETERS, {'x': np.zeros((STAGES + 1, 1)),
                                      'u': np.full((STAGES, 1), 2.0)}, warm_start='one_step')
        assert not step.stats.converged and step.stats.iterations == 1
        assert step.violation == pytest.approx(_violation(step), rel=1e-6, abs=1e-12)
        assert step.violation > 1e-4


def test_bad_inputs_raise_one_line_problem_errors():
    built = _declare(False).build()
    with pytest.raises(ProblemError, match="parameter 'goal' is missing"):
        built.solve({'start': 0.0, 'dt': 0.1}, _seed())
    with pytest.raises(ProblemError, match="unknown parameter 'speed'"):
        built.solve({**PARAMETERS, 'speed': 1.0}, _seed())
    with pytest.raises(ProblemError, match="parameter 'dt' must have shape"):
        built.solve({**PARAMETERS, 'dt': [0.1, 0.2]}, _seed())
    with pytest.raises(ProblemError, match="variable 'x' needs shape"):
        built.solve(PARAMETERS, {'x': np.zeros(3)})
    with pytest.raises(ProblemError, match="unknown variable 'y'"):
        built.solve(PARAMETERS, {'y': np.zeros(1)})
    with pytest.raises(ProblemError, match="unknown start profile 'warm'"):
        built.solve(PARAMETERS, _seed(), warm_start='warm')
    with pytest.raises(ProblemError, match='fatrop needs the stagewise ordering'):
        _declare(False).build(SolverChoice('fatrop', ordering='declaration'))
    with pytest.raises(ProblemError, match='fatrop takes no Hessian function'):
        SolverChoice('fatrop', hessian='objective')
    with pytest.raises(ProblemError, match='hessian must be one of exact, objective'):
        SolverChoice('ipopt', hessian='gauss')
    with pytest.raises(ProblemError, match='sqpmethod with hpipm needs the stagewise'):
        _declare(False).build(SolverChoice('sqpmethod', {'qpsol': 'hpipm'},
                                           ordering='declaration'))


def test_the_stagewise_ordering_rejects_unstaged_or_cross_stage_declarations():
    builder = _declare(False)
    builder.variable('slack', 1)
    with pytest.raises(ProblemError, match="'slack' has none"):
        builder.build(SolverChoice('fatrop'))
    builder = ProblemBuilder('cross')
    x = [builder.variable('x', 1, stage=k, role='state') for k in range(3)]
    for k in range(2):
        builder.variable('u', 1, stage=k)
    builder.constraint('reach', x[2] - x[0], 0.0, 1.0, stage=1)
    with pytest.raises(ProblemError, match="'reach' of stage 1 reads variables of other"):
        builder.build(SolverChoice('fatrop'))


@pytest.mark.parametrize('plugin', ['ipopt', 'fatrop'])
def test_flat_and_unflat_place_every_stage_where_its_offsets_say(plugin):
    # the former per-stage form: each stage's row at its own slice of the flat vector
    built = _declare(False).build(SolverChoice(plugin, {'print_time': False}))
    rng = np.random.default_rng(2)
    values = {'x': rng.normal(size=(STAGES + 1, 1)), 'u': rng.normal(size=(STAGES, 1))}
    expected = np.zeros(built.size)
    for name, rows in values.items():
        for stage, row in zip(built._stages[name], rows, strict=True):
            expected[built._offsets[(name, stage)]] = row
    flat = built.flat(values)
    np.testing.assert_array_equal(flat, expected)
    back = built.unflat(flat)
    for name, rows in values.items():
        np.testing.assert_array_equal(back[name], rows)
        np.testing.assert_array_equal(flat[built.indices(name)], rows)
    back['x'][0, 0] = 99.0   # unflat's arrays are the caller's own
    assert built.unflat(flat)['x'][0, 0] == values['x'][0, 0]
    if plugin == 'fatrop':   # stage-wise ordering interleaves x and u
        assert not np.array_equal(built.indices('x').ravel(),
                                  np.arange(STAGES + 1))
