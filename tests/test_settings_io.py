"""Settings files of both tasks: one reader, the same rules (settings_io)."""

import pytest

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.experiments.push import study_settings as push_study_settings
from shared_autonomy_planner.problems.navigation.settings import (
    load_navigation_settings,
    navigation_settings_from_mapping,
    NavigationSettings,
)
from shared_autonomy_planner.problems.pushing.settings import load_push_settings, PushSettings
from shared_autonomy_planner.settings_io import one_of, settings_from_mapping


def test_overrides_replace_only_the_keys_given():
    settings = settings_from_mapping(
        {'solver': {'ipopt_max_iter': 10, 'warm_mult_bound_push': 1}, 'check': None},
        PushSettings(), 'test')
    assert settings.solver.ipopt_max_iter == 10
    assert settings.solver.warm_mult_bound_push == 1.0
    assert isinstance(settings.solver.warm_mult_bound_push, float)
    assert settings.problem == PushSettings().problem
    assert settings.check == PushSettings().check


@pytest.mark.parametrize(('mapping', 'message'), [
    ([1, 2], 'test: expected a mapping of sections'),
    ({'solvers': {}}, "test: unknown section 'solvers'"),
    ({'solver': 3}, 'test: solver must be a mapping'),
    ({'solver': {'max_iterations': 3}}, 'test: unknown key solver.max_iterations'),
    ({'solver': {'free_warm_start_point': 1}}, 'solver.free_warm_start_point: expected true'),
    ({'solver': {'ipopt_max_iter': 2.5}}, 'solver.ipopt_max_iter: expected a non-negative int'),
    ({'solver': {'ipopt_max_iter': -1}}, 'solver.ipopt_max_iter: expected a non-negative int'),
    ({'solver': {'ipopt_max_iter': True}}, 'solver.ipopt_max_iter: expected a non-negative int'),
    ({'problem': {'control_weight': -1.0}}, 'problem.control_weight: expected a non-negative'),
    ({'problem': {'control_weight': float('nan')}}, 'problem.control_weight: expected a non'),
    ({'problem': {'control_weight': 'heavy'}}, 'problem.control_weight: expected a non'),
    ({'homotopy': {'cold_relaxations': []}}, 'homotopy.cold_relaxations: expected a list'),
    ({'homotopy': {'cold_relaxations': [1e-4, 'x']}}, 'cold_relaxations: expected a list'),
    ({'solver': {'default_solver': 4}}, 'solver.default_solver: expected a string'),
])
def test_bad_overrides_raise_one_line_errors(mapping, message):
    with pytest.raises(InputError, match=message) as error:
        settings_from_mapping(mapping, PushSettings(), 'test')
    assert '\n' not in str(error.value)


def test_choices_limit_strings():
    # pushing's solver is one of ipopt and bonmin (declared with the field, settings_io.one_of)
    assert settings_from_mapping({'solver': {'default_solver': 'bonmin'}}, PushSettings(),
                                 'test').solver.default_solver == 'bonmin'
    with pytest.raises(InputError, match='expected one of ipopt, bonmin, got .snopt.'):
        settings_from_mapping({'solver': {'default_solver': 'snopt'}}, PushSettings(), 'test')
    with pytest.raises(InputError, match='obstacle_form: expected one of squared, distance'):
        settings_from_mapping({'problem': {'obstacle_form': 'box'}}, NavigationSettings(),
                              'test')


def test_a_study_manifest_is_held_to_the_same_choices():
    # A study's manifest is read by the same rules as a settings file (it once skipped the
    # choice check for pushing: the choices were a table only the file loader passed).
    with pytest.raises(InputError, match='study.json settings: solver.bonmin_algorithm'):
        push_study_settings({'settings': {'solver': {'bonmin_algorithm': 'B-XX'}}})
    assert push_study_settings({'settings': {}}) == PushSettings()


def test_one_of_refuses_a_default_outside_its_choices():
    with pytest.raises(ValueError, match="'fast' is not one of"):
        one_of('fast', ('ipopt', 'fatrop'))


def test_both_tasks_read_their_files_by_the_same_rules(tmp_path):
    # The same mistakes give the same errors in either task's file.
    for body, message in (('extra: {a: 1}\n', "unknown section 'extra'"),
                          ('solver: {nonsense: 1}\n', 'unknown key solver.nonsense'),
                          ('solver: {default_solver: cplex}\n', 'expected one of')):
        path = tmp_path / 'settings.yaml'
        path.write_text(body)
        for load in (load_push_settings, load_navigation_settings):
            with pytest.raises(InputError, match=message) as error:
                load(path)
            assert str(error.value).startswith(str(path))
    # Task rules on top of the shared ones.
    with pytest.raises(InputError, match='world minimums'):
        navigation_settings_from_mapping({'world': {'min_radius': 0.2, 'max_radius': 0.1}})
    path.write_text('study: {goal_x: [0.52, 0.49]}\n')
    with pytest.raises(InputError, match=r'study.goal_x must be \[low, high\]'):
        load_push_settings(path)
    path.write_text('study: {goal_y: [-0.1, -0.03]}\n')
    assert load_push_settings(path).study.goal_y == (-0.1, -0.03)
    assert navigation_settings_from_mapping({}) == NavigationSettings()
