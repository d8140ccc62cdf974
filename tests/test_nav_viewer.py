"""sa-nav-viewer driven headless: synthetic matplotlib events on the Agg backend."""

import subprocess

from matplotlib.backend_bases import KeyEvent, MouseEvent
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np
import pytest
from ros_helpers import installed_executable, REPO_ROOT

from shared_autonomy_planner.problems.navigation.scenario import load_nav_scenario
from shared_autonomy_planner.viewers.nav_viewer import NavViewer

SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'nav_fig2.yaml'


@pytest.fixture
def viewer(tmp_path):
    figure = Figure(figsize=(7, 7.4))
    FigureCanvasAgg(figure)
    bare = load_nav_scenario(SCENARIO).with_waypoints([])
    return NavViewer(figure, bare, tmp_path / 'clicked.yaml', png_path=tmp_path / 'view.png')


def click(viewer, x, y, button=1):
    canvas = viewer.figure.canvas
    canvas.draw()
    px, py = viewer.axis.transData.transform((x, y))
    event = MouseEvent('button_press_event', canvas, px, py, button=button)
    canvas.callbacks.process('button_press_event', event)


def press(viewer, key):
    canvas = viewer.figure.canvas
    canvas.callbacks.process('key_press_event', KeyEvent('key_press_event', canvas, key))


def test_clicks_undo_and_enter_solve_save_the_scenario_and_png(viewer, tmp_path):
    for point in [(0.45, 0.22), (0.6, 0.55), (0.3, 0.9), (0.88, 0.72)]:
        click(viewer, *point)
    click(viewer, 0.5, 0.5, button=3)          # right button: ignored
    assert len(viewer.waypoints) == 4
    np.testing.assert_allclose(viewer.waypoints[0], (0.45, 0.22), atol=2e-3)
    press(viewer, 'backspace')
    press(viewer, 'backspace')
    click(viewer, 0.88, 0.72)
    assert len(viewer.waypoints) == 3
    press(viewer, '2')
    assert viewer.condition.name == 'C2'
    press(viewer, 'enter')
    assert viewer.plan is not None and viewer.plan.success, viewer.plan.failure_reason
    assert viewer.rrt_path is not None
    saved = load_nav_scenario(tmp_path / 'clicked.yaml')
    np.testing.assert_allclose(saved.waypoints, np.array(viewer.waypoints))
    np.testing.assert_array_equal(saved.centers, viewer.scenario.centers)
    assert (tmp_path / 'view.png').stat().st_size > 20_000
    assert 'success' in viewer.message


def test_clear_key_and_clicks_outside_the_axes_are_handled(viewer):
    click(viewer, 0.3, 0.3)
    canvas = viewer.figure.canvas
    outside = MouseEvent('button_press_event', canvas, 1, 1, button=1)
    canvas.callbacks.process('button_press_event', outside)
    assert len(viewer.waypoints) == 1
    press(viewer, 'c')
    assert viewer.waypoints == []
    press(viewer, 'enter')                       # no clicks: the straight polyline is h
    assert viewer.plan is not None


def test_bad_scenario_file_exits_2(child_env, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('task: navigation\n')
    exe = installed_executable('shared_autonomy_planner', 'sa-nav-viewer')
    result = subprocess.run([str(exe), str(bad)], capture_output=True, text=True,
                            env=child_env, timeout=120)
    assert result.returncode == 2 and 'missing key' in result.stderr
