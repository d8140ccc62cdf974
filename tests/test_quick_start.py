"""The README's live quick start, followed as written, with a person's timing.

The nodes start as the README's terminals start them (installed executables, installed
parameter files, the planner under C4); the README's fig4 keys are typed into the real
key_joy on a pseudo-terminal the way a terminal sends them (a press, the repeat delay,
repeats) with a person's reaction pauses and holds a little long or short. The hold
durations are read from the README itself, so the test follows the docs: the demonstration
must be planned and executed, and the box must end at the goal, on the first try. Then
the operator's cycle goes round once more as docs/operator.md says: `r` in key_joy (it
calls /heuristic_model/reset and /nextage_sim/reset at once, the model first), and once
the viewer shows the box back at the start the same keys again; the second demonstration
must start from the box the sim put back and be planned and executed to the goal too.
"""

import math
import random
import re
import threading
import time

import pytest
from ros_helpers import REPO_ROOT

README = REPO_ROOT / 'README.md'
REPEAT_DELAY_S = 0.5      # a terminal's delay before it repeats a held key
REPEAT_RATE_HZ = 30.0     # and its repeat rate
HOLD_PATTERN = re.compile(r'[Hh]old `(\w)` (?:for )?about ([\d.]+) s')


def readme_holds():
    """The (key, seconds) holds of the README's fig4 quick start, in order."""
    text = README.read_text()
    steps = text[text.index('The fig4 push:'):text.index('The planner optimises the push')]
    holds = [(key, float(seconds)) for key, seconds in HOLD_PATTERN.findall(steps)]
    assert [key for key, _ in holds] == ['d', 's', 'd', 'w'], holds
    return holds


def typed_keys(holds, rng):
    """``(t, bytes)`` a person types for the README's steps: space, hold, x, ... Enter.

    Holds are off by up to 7 % and every action comes after a reaction pause of
    0.3-0.8 s, the first one after 1 s.
    """
    down_1, back, down_2, forward = holds
    actions = [' ', down_1, ' ', back, down_2, ' ', forward, ' ', '\r']
    events, t = [], 1.0
    for action in actions:
        t += rng.uniform(0.3, 0.8)
        if isinstance(action, str):
            events.append((t, action.encode()))
            continue
        key, seconds = action
        held = seconds * rng.uniform(0.93, 1.07)
        events.append((t, key.encode()))
        repeat = t + REPEAT_DELAY_S
        while repeat < t + held:
            events.append((repeat, key.encode()))
            repeat += 1.0 / REPEAT_RATE_HZ
        t += held
        events.append((t, b'x'))   # the README's stop right after each hold
    return events


@pytest.mark.timeout(2400)
def test_the_readme_quick_start_typed_into_key_joy_is_planned_and_executed_twice(
        ros_context, tmp_path, child_env):
    from rclpy.executors import SingleThreadedExecutor

    from shared_autonomy_planner.harness.graph_run import (
        NodeCommand,
        ProcessGroup,
        spin_until_shutdown,
    )
    from shared_autonomy_planner.harness.graph_watcher import GraphWatcher
    from shared_autonomy_planner.harness.key_joy_terminal import KeyJoyTerminal
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    events = typed_keys(readme_holds(), random.Random(20261217))
    scenario = load_push_scenario(REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml')
    group = ProcessGroup(tmp_path, cwd=REPO_ROOT)
    # the README's terminals: sim, heuristic model, planner under C4 (its config files)
    group.start('nextage_sim', NodeCommand('pusher_sim', 'nextage_sim'), child_env)
    group.start('heuristic_model', NodeCommand(
        'shared_autonomy_planner', 'heuristic_model',
        overrides=(('output_dir', str(tmp_path / 'demonstrations')),)), child_env)
    group.start('planner', NodeCommand('shared_autonomy_planner', 'planner',
                                       overrides=(('condition', 'C4'),)), child_env)
    watcher = GraphWatcher(ros_context, scenario, name='quick_start_watcher')
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(watcher)
    spinner = threading.Thread(target=spin_until_shutdown, args=(executor, ros_context),
                               daemon=True)
    spinner.start()

    def wait(predicate, timeout_s, what):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not predicate():
            dead = group.failed_early()
            assert not dead, f'{dead} exited waiting for {what}:\n' + '\n'.join(
                group.log_tail(name, 30) for name in dead)
            time.sleep(0.05)
        assert predicate(), f'timed out waiting for {what}:\n{group.log_tail("planner", 30)}'

    try:
        # the planner says ready after its start-up build: minutes on a loaded machine
        wait(lambda: watcher.planner_values.get('stage') == 'ready' and watcher.box_poses,
             900.0, 'the planner to be ready')
        with KeyJoyTerminal(lambda message: None, node_name='quick_start_keys') as terminal:
            assert terminal.wait_for_joy(60.0), 'no /joy from key_joy'
            for cycle in range(2):
                if cycle:
                    # r, and a look at the viewer until the box is back at its start
                    terminal.type(b'r')
                    wait(lambda: watcher.box_poses and math.dist(
                        watcher.box_poses[-1][1:3], scenario.box.start[:2]) < 0.01, 60.0,
                        "the sim's reset")
                watcher.reset_run()
                terminal.type_at_times(events)
                wait(lambda: watcher.demonstration is not None, 120.0, 'the demonstration')
                assert watcher.demonstration.box_pose[0][:2] == pytest.approx(
                    scenario.box.start[:2], abs=0.01), cycle
                wait(watcher.planner_finished, 1500.0, "the planner's answer")
                status = watcher.planner_result()
                assert status['stage'] == 'done', (cycle, status.get('failure_reason'), status)
                wait(watcher.execution_finished, 300.0, 'the arm to execute the push')
                values = watcher.task_values
                error = math.dist((float(values['box_x']), float(values['box_y'])),
                                  scenario.goal.pose[:2])
                assert error <= scenario.goal.position_tolerance, (cycle, error, status)
    finally:
        group.stop_all()
        watcher.destroy_node()
        ros_context.try_shutdown()
        spinner.join(timeout=5.0)
