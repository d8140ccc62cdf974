"""The joystick heuristic model H, demonstrations, /joy sessions and the scripted operator."""

import json
from pathlib import Path

import numpy as np
import pytest

from shared_autonomy_planner.errors import InputError, SessionError
from shared_autonomy_planner.heuristics.joystick import (
    demonstration_from_joy_samples,
    JoyMapping,
    JoystickHeuristic,
    load_demonstration,
    read_joy_samples,
    save_demonstration,
    write_joy_session,
)
from shared_autonomy_planner.heuristics.scripted_operator import ScriptedOperator
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory

REPO = Path(__file__).resolve().parents[1]
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSIONS = REPO / 'data' / 'sessions'
# fig4_a resampled to 31 samples, written by save_demonstration before PushTrajectory existed
OLD_FILE = REPO / 'tests' / 'data' / 'fig4_a_demonstration_31.json'
# key_joy layout: axes[0] +y, axes[1] +x, axes[2] rotation; buttons[0] trigger, [1] end
IDLE = ((0.0, 0.0, 0.0), (0, 0))


@pytest.fixture(scope='module')
def fig4():
    return load_push_scenario(FIG4)


def run(heuristic, axes, buttons, seconds, t0=0.0, rate=50.0):
    steps = round(seconds * rate)
    for i in range(1, steps + 1):
        heuristic.step(axes, buttons, t0 + i / rate)
    return t0 + steps / rate


def test_trigger_held_pushes_the_box_released_the_pusher_moves_freely(fig4):
    heuristic = JoystickHeuristic(fig4)
    box_start = heuristic.box_pose.copy()
    # the pusher starts on the +y side: with the trigger held, -y pushes the box
    t = run(heuristic, (-0.8, 0.0, 0.0), (0, 0), 0.3)     # approach, trigger released
    assert np.array_equal(heuristic.box_pose, box_start)
    t = run(heuristic, (-0.8, 0.0, 0.0), (1, 0), 1.0, t0=t)
    assert heuristic.held_face == 1
    assert heuristic.box_pose[1] < box_start[1] - 0.05
    assert abs(heuristic.box_pose[0] - box_start[0]) < 1e-3
    pushed = heuristic.box_pose.copy()
    # released: moving into the box does not move it, and the pusher never overlaps it
    t = run(heuristic, (-0.8, 0.0, 0.0), (0, 0), 0.5, t0=t)
    assert heuristic.held_face is None
    assert np.array_equal(heuristic.box_pose, pushed)
    local_y = heuristic.pusher_xy[1] - heuristic.box_pose[1]
    assert local_y == pytest.approx(0.045 + 0.008, abs=1e-9)
    # with the trigger held the pusher cannot pull away from the face
    t = run(heuristic, (0.8, 0.0, 0.0), (1, 0), 0.5, t0=t)
    assert heuristic.held_face == 1
    assert heuristic.pusher_xy[1] - heuristic.box_pose[1] == pytest.approx(0.053, abs=1e-9)
    heuristic.step((0.0, 0.0, 0.0), (0, 1), t + 0.02)
    assert heuristic.finished
    demonstration = heuristic.demonstration()
    faces = [face for _, _, face in demonstration.contact_phases()]
    assert faces == [1, 1]
    assert set(demonstration.mode[demonstration.in_contact]) <= {
        ContactMode.STICK, ContactMode.SLIDE_POS, ContactMode.SLIDE_NEG}


def test_the_pusher_stays_inside_the_workspace(fig4):
    heuristic = JoystickHeuristic(fig4)
    run(heuristic, (1.0, 0.0, 0.0), (0, 0), 2.0)
    assert heuristic.pusher_xy[1] == pytest.approx(fig4.workspace.upper[1])


def test_recording_starts_when_the_operator_first_acts(fig4):
    heuristic = JoystickHeuristic(fig4)
    t = run(heuristic, *IDLE, 1.0)
    run(heuristic, (0.5, 0.0, 0.0), (0, 0), 0.2, t0=t)
    demonstration = heuristic.demonstration()
    assert demonstration.times[0] == 0.0
    assert demonstration.duration == pytest.approx(0.2)


def test_a_session_without_trigger_presses_is_refused(fig4):
    samples = [(i / 50, (-0.5, 0.0, 0.0), (0, 0)) for i in range(100)]
    with pytest.raises(SessionError, match='no trigger presses'):
        demonstration_from_joy_samples(samples, fig4)


def test_messages_with_too_few_axes_are_refused(fig4):
    with pytest.raises(SessionError, match='axes'):
        demonstration_from_joy_samples([(0.0, (0.5,), (1, 0))], fig4)


def test_shipped_sessions_read_back_and_give_two_contact_phases_on_two_faces(fig4):
    for name in ('fig4_a', 'fig4_b'):
        samples = read_joy_samples(SESSIONS / name)
        assert samples[0][0] == 0.0 and len(samples) > 100
        demonstration = demonstration_from_joy_samples(samples, fig4)
        faces = [face for _, _, face in demonstration.contact_phases()]
        assert faces == [1, 2]   # push -y from the +y face, then +x from the -x face
        error = np.linalg.norm(demonstration.box_pose[-1, :2] - np.array(fig4.goal.pose[:2]))
        assert error < 0.02
        assert fig4.operator.session.resolve() == (SESSIONS / 'fig4_a').resolve()


def test_the_script_regenerates_the_shipped_sessions(fig4):
    recorded = read_joy_samples(SESSIONS / 'fig4_a')
    samples, _ = ScriptedOperator(fig4, seed=1).record()
    assert len(samples) == len(recorded)
    np.testing.assert_allclose([s[1] for s in samples], [r[1] for r in recorded], atol=1e-6)
    assert [s[2] for s in samples] == [r[2] for r in recorded]


def test_replaying_operator_samples_reproduces_the_live_demonstration(fig4):
    samples, heuristic = ScriptedOperator(fig4, seed=7).record()
    live = heuristic.demonstration()
    replayed = demonstration_from_joy_samples(samples, fig4)
    np.testing.assert_allclose(replayed.box_pose, live.box_pose, atol=1e-12)
    np.testing.assert_array_equal(replayed.mode, live.mode)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sessions_round_trip_through_rosbag2(tmp_path, storage):
    samples = [(0.0, (0.0, 0.5, 0.0), (1, 0)), (0.05, (0.25, -0.5, 0.0), (0, 1))]
    write_joy_session(tmp_path / 'bag', samples, storage=storage)
    read = read_joy_samples(tmp_path / 'bag')
    assert [s[0] for s in read] == pytest.approx([0.0, 0.05])
    assert read[1][1] == pytest.approx((0.25, -0.5, 0.0)) and read[1][2] == (0, 1)


def test_a_directory_that_is_not_a_bag_is_refused(tmp_path):
    with pytest.raises(SessionError, match='not a rosbag2 directory'):
        read_joy_samples(tmp_path)


def test_resampling_keeps_dynamics_consistent_and_modes_at_interval_middles(fig4):
    demonstration = demonstration_from_joy_samples(read_joy_samples(SESSIONS / 'fig4_a'),
                                                   fig4)
    knots = demonstration.resampled(31)
    assert len(knots.times) == 31 and knots.times[-1] == pytest.approx(demonstration.duration)
    dt = np.diff(knots.times)
    np.testing.assert_allclose(knots.pusher_xy[1:],
                               knots.pusher_xy[:-1] + knots.pusher_velocity[:-1] * dt[:, None],
                               atol=1e-12)
    assert knots.face[-1] == NO_FACE and not knots.in_contact[-1]
    assert [f for _, _, f in knots.contact_phases()] == [1, 2]
    for (s0, e0, _), (s1, e1, _) in zip(demonstration.contact_phases(),
                                        knots.contact_phases(), strict=True):
        assert abs(s0 - s1) <= dt[0] and abs(e0 - e1) <= dt[0]


def make_demo(faces):
    n = len(faces)
    faces = np.array(faces)
    return PushTrajectory(times=np.arange(n) * 0.1, pusher_xy=np.zeros((n, 2)),
                          box_pose=np.zeros((n, 3)), pusher_velocity=np.zeros((n, 2)),
                          face=faces, mode=(faces >= 0).astype(int))


def test_contact_phases_are_runs_of_one_face():
    demo = make_demo([-1, 2, 2, -1, 1, 1, 3, -1])
    assert demo.contact_phases() == [(pytest.approx(0.1), pytest.approx(0.3), 2),
                                     (pytest.approx(0.4), pytest.approx(0.6), 1),
                                     (pytest.approx(0.6), pytest.approx(0.7), 3)]


def test_demonstration_files_round_trip_and_bad_ones_are_refused(tmp_path, fig4):
    demo = demonstration_from_joy_samples(read_joy_samples(SESSIONS / 'fig4_b'), fig4)
    path = tmp_path / 'demo.json'
    save_demonstration(demo, path)
    loaded = load_demonstration(path)
    for name in ('times', 'pusher_xy', 'box_pose', 'pusher_velocity', 'face', 'mode'):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(demo, name))
    path.write_text('{"format": "something else"}')
    with pytest.raises(SessionError, match='not a sa_push_demonstration'):
        load_demonstration(path)


def test_inconsistent_demonstrations_are_refused():
    with pytest.raises(InputError, match='not strictly increasing'):
        PushTrajectory(times=np.array([0.0, 0.0]), pusher_xy=np.zeros((2, 2)),
                       box_pose=np.zeros((2, 3)), pusher_velocity=np.zeros((2, 2)),
                       face=-np.ones(2, int), mode=np.zeros(2, int))


def test_files_written_before_push_trajectory_read_back_and_are_written_the_same(tmp_path,
                                                                                 fig4):
    demonstration = demonstration_from_joy_samples(read_joy_samples(SESSIONS / 'fig4_a'),
                                                   fig4).resampled(31)
    loaded = load_demonstration(OLD_FILE)
    for name in ('times', 'pusher_xy', 'box_pose', 'pusher_velocity', 'face', 'mode'):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(demonstration, name))
    assert [face for _, _, face in loaded.contact_phases()] == [1, 2]
    save_demonstration(loaded, tmp_path / 'again.json')
    assert (tmp_path / 'again.json').read_text() == OLD_FILE.read_text()


@pytest.mark.parametrize(('change', 'reason'), [
    ({'times': 'soon'}, 'malformed demonstration .*times is not numeric'),
    ({'in_contact': [False] * 31}, 'demonstration in_contact, face and mode disagree'),
    ({'mode': [0] * 31}, "malformed demonstration .*contact mode 'none' with face 1"),
    ({'version': 2}, 'unsupported demonstration version 2'),
    ({'pusher_xy': None}, 'malformed demonstration'),
])
def test_unusable_demonstration_files_are_refused_with_the_file_named(tmp_path, change,
                                                                       reason):
    document = {**json.loads(OLD_FILE.read_text()), **change}
    path = tmp_path / 'bad.json'
    path.write_text(json.dumps(document))
    with pytest.raises(SessionError, match=f'bad.json: {reason}'):
        load_demonstration(path)


def test_demonstration_files_must_start_at_zero_and_hold_every_field(tmp_path):
    document = json.loads(OLD_FILE.read_text())
    path = tmp_path / 'late.json'
    path.write_text(json.dumps({**document, 'times': [t + 1.0 for t in document['times']]}))
    with pytest.raises(SessionError, match='times must start at 0'):
        load_demonstration(path)
    del document['face']
    path.write_text(json.dumps(document))
    with pytest.raises(SessionError, match="lacks field 'face'"):
        load_demonstration(path)


def test_mapping_validation():
    with pytest.raises(SessionError, match='rate_hz'):
        JoyMapping(rate_hz=0.0)


def test_the_scene_start_follows_the_measured_box_until_the_demonstration_starts(fig4):
    """After start-up and after a reset the virtual box follows every measured pose; the
    first input freezes it. A model reset before the world's reset (key_joy's ``r``) thus
    still starts the next demonstration from the box the world put back."""
    from shared_autonomy_planner.heuristics.scene_start import SceneStart
    from shared_autonomy_planner.problems.pushing.physics import face_gaps, PushParams

    params = PushParams.from_scenario(fig4)
    goal = tuple(fig4.goal.pose)
    scene = SceneStart(fig4)
    assert scene.following and scene.start_scenario is fig4
    # start-up: waiting for input, it follows each /box/pose
    assert scene.measured((0.40, 0.02, 0.05))
    assert scene.start_scenario.box.start == (0.40, 0.02, 0.05)
    assert scene.start_scenario.pusher.start == fig4.pusher.start   # no overlap: stays
    assert not scene.measured((0.40, 0.02, 0.05))                   # the same pose again
    assert scene.measured(fig4.box.start)
    assert scene.start_scenario.box.start == fig4.box.start
    # the first input freezes it: the arm's push to the goal moves nothing
    scene.freeze()
    assert not scene.measured(goal)
    assert scene.measured_box == goal
    assert scene.start_scenario.box.start == fig4.box.start
    # r: the model's reset comes first and starts from the box at the goal ...
    scene.reset()
    assert scene.following and scene.start_scenario.box.start == goal
    # ... then the world's reset puts the box back and the virtual box follows it
    assert scene.measured(fig4.box.start)
    heuristic = JoystickHeuristic(scene.start_scenario)
    np.testing.assert_allclose(heuristic.box_pose, fig4.box.start)
    np.testing.assert_allclose(heuristic.pusher_xy, fig4.pusher.start)
    # a box measured on the pusher's start puts the pusher beside it, not inside
    scene.reset()
    assert scene.measured((fig4.pusher.start[0], fig4.pusher.start[1], 0.0))
    gaps, _ = face_gaps(scene.start_scenario.box.start, scene.start_scenario.pusher.start,
                        params)
    assert max(gaps) >= -1e-9, gaps
    with pytest.raises(ValueError, match='three finite numbers'):
        scene.measured((0.4, float('nan'), 0.0))
    with pytest.raises(ValueError, match='three finite numbers'):
        scene.measured((0.4, 0.1))
