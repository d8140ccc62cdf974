"""Freeze the NumPy pushing model's behaviour into tests/data/push_reference.json.

Run once, from the repository root with env.sh sourced, on the code whose behaviour is the
reference (it was run on commit 8db8eac, before the float fast paths of physics.py):

    python scripts/freeze_push_reference.py

It writes seeded random cases with the outputs the code gave for them:

- ``push_step``: box pose, pusher, velocity and dt covering every mode (free, touching
  and moving away, sticking, sliding both ways), every face, pushers off the face ends,
  inside the box and past a corner, on a square and on an oblong box;
- ``integrate_interval``: straight pusher segments that enter a face's contact band
  mid-substep, start in contact, or never come near, each marked when its end is decided
  by rounding at a band entry (see ``decided_by_rounding``);
- ``box_circle_distance``: points inside, beside and past the corners of a box;
- ``check_plan``: the fig4_channel C4 plan from session fig4_a (60 knots) and three
  plans the check must reject, with every reported number.

tests/test_push_physics.py replays the cases and asserts the outputs to 1e-12. Do not
rerun this after changing the model: the file is the record of the old behaviour.
"""

import json
import math
from pathlib import Path
import sys

import numpy as np

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.heuristics.joystick import (
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing import check
from shared_autonomy_planner.problems.pushing.check import check_plan, integrate_interval
from shared_autonomy_planner.problems.pushing.physics import (
    FACE_NORMALS,
    FACE_TANGENTS,
    limit_surface_radius,
    push_step,
    PushParams,
)
from shared_autonomy_planner.problems.pushing.planner import plan_push
from shared_autonomy_planner.problems.pushing.scenario import (
    box_circle_distance,
    load_push_scenario,
)
from shared_autonomy_planner.problems.pushing.settings import CheckSettings

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'tests'))
from stored_plan import plan_arrays, stored_plan  # noqa: E402  (the stored plans' format)

OUTPUT = REPO / 'tests' / 'data' / 'push_reference.json'
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO / 'data' / 'sessions' / 'fig4_a'
BOXES = ((0.045, 0.045, 0.3, 0.008), (0.045, 0.06, 0.5, 0.01))   # a, b, mu_p, radius


def params_of(a, b, mu_p, radius):
    return PushParams(half_size=(a, b), limit_radius=limit_surface_radius((a, b)),
                      mu_p=mu_p, pusher_radius=radius)


def floats(values):
    return [float(v) for v in np.ravel(values)]


def random_box(rng):
    return np.array([rng.uniform(0.3, 0.6), rng.uniform(-0.2, 0.2), rng.uniform(-math.pi,
                                                                              math.pi)])


def to_world(box, local):
    cos_yaw, sin_yaw = math.cos(box[2]), math.sin(box[2])
    return box[:2] + np.array([cos_yaw * local[0] - sin_yaw * local[1],
                               sin_yaw * local[0] + cos_yaw * local[1]])


def pusher_near_face(rng, params, kind):
    """A box-frame pusher centre and velocity for one kind of case."""
    face = int(rng.integers(4))
    depth, width = params.face_depth(face), params.face_half_width(face)
    reach = depth + params.pusher_radius
    tolerance = params.contact_tolerance
    normal, tangent = FACE_NORMALS[face], FACE_TANGENTS[face]
    speed = rng.uniform(0.0, 0.1)
    # the angle of the velocity from the inward normal: small sticks, large slides,
    # beyond 90 degrees moves away
    angle = {'stick': rng.uniform(-0.25, 0.25), 'slide': rng.choice([-1.0, 1.0])
             * rng.uniform(0.35, 1.5), 'any': rng.uniform(-math.pi, math.pi)}
    coordinate = rng.uniform(-width, width)
    gap = rng.uniform(-tolerance, tolerance)
    if kind in ('stick', 'slide'):
        turn = angle[kind]
    elif kind == 'off_end':      # in the band but past the face's end
        coordinate = rng.choice([-1.0, 1.0]) * rng.uniform(width, width + 0.02)
        turn = angle['any']
    elif kind == 'approach':     # outside the band, moving in: may be projected out
        gap = rng.uniform(tolerance, 0.01)
        turn = angle['any'] / 3.0
    elif kind == 'inside':       # overlapping the box, centre inside or outside it
        gap = rng.uniform(-reach, -tolerance)
        turn = angle['any']
    else:                        # far from the box
        gap = rng.uniform(0.01, 0.1)
        turn = angle['any']
    local = (reach + gap) * normal + coordinate * tangent
    inward = -normal
    direction = math.cos(turn) * inward + math.sin(turn) * tangent
    return local, speed * direction


CASES_PER_KIND = {'stick': 40, 'slide': 40, 'off_end': 25, 'approach': 30, 'inside': 30,
                  'far': 15}   # per box


def push_step_cases(rng):
    cases = []
    for box_index, box_spec in enumerate(BOXES):
        params = params_of(*box_spec)
        for kind, count in CASES_PER_KIND.items():
            for _ in range(count):
                box = random_box(rng) if rng.uniform() < 0.8 else np.zeros(3)
                local, velocity_local = pusher_near_face(rng, params, kind)
                pusher = to_world(box, local)
                velocity = to_world(np.array([0.0, 0.0, box[2]]), velocity_local)
                dt = float(10.0 ** rng.uniform(-4.0, -1.0))
                result = push_step(box, pusher, velocity, dt, params)
                cases.append({
                    'box': box_index, 'kind': kind, 'box_pose': floats(box),
                    'pusher_xy': floats(pusher), 'velocity': floats(velocity), 'dt': dt,
                    'result': {
                        'box_pose': floats(result.box_pose),
                        'box_twist': floats(result.box_twist),
                        'in_contact': bool(result.in_contact), 'face': result.face,
                        'mode': result.mode.label, 'pusher_xy': floats(result.pusher_xy),
                        'force': floats(result.force),
                        'slip_velocity': float(result.slip_velocity)}})
    return cases


def integrate_interval_cases(rng, count_per_box=60):
    cases = []
    for box_index, box_spec in enumerate(BOXES):
        params = params_of(*box_spec)
        for _ in range(count_per_box):
            box = random_box(rng)
            kind = rng.choice(['approach', 'stick', 'slide', 'far'])
            local, velocity_local = pusher_near_face(rng, params, str(kind))
            dt = float(rng.uniform(0.05, 0.2))
            start = to_world(box, local)
            end = start + dt * to_world(np.array([0.0, 0.0, box[2]]), velocity_local)
            substeps = int(rng.choice([4, 16]))
            arguments = (box, start, end, dt, substeps, params)
            end_box, faces = integrate_interval(*arguments)
            cases.append({
                'box': box_index, 'kind': str(kind), 'box_pose': floats(box),
                'start_xy': floats(start), 'end_xy': floats(end), 'dt': dt,
                'substeps': substeps, 'result': {'box_pose': floats(end_box),
                                                 'faces': sorted(int(f) for f in faces)},
                'decided_by_rounding': decided_by_rounding(arguments, end_box)})
    return cases


def decided_by_rounding(arguments, end_box):
    """Whether an interval's end hinges on rounding at a contact-band entry.

    The push after a band entry starts exactly on the band's edge, where the contact test
    ``abs(gap) <= contact_tolerance`` is decided by the last bit of the gap (and, in the
    NumPy code, by the BLAS kernel the CPU selects); a push that starts there can ride the
    edge for the rest of the interval. Such a case is one whose end moves by more than
    1e-12 when every entry time is nudged by one part in 1e12 either way.
    """
    band_entry = check.band_entry_floats
    try:
        for factor in (1.0 - 1e-12, 1.0 + 1e-12):
            def nudged(*entry_arguments, factor=factor):
                time = band_entry(*entry_arguments)
                return None if time is None else time * factor
            check.band_entry_floats = nudged
            moved, _ = integrate_interval(*arguments)
            if np.max(np.abs(moved - end_box)) > 1e-12:
                return True
        return False
    finally:
        check.band_entry_floats = band_entry


def box_circle_distance_cases(rng, count=100):
    cases = []
    half = (0.045, 0.06)
    for _ in range(count):
        box = random_box(rng)
        local = rng.uniform(-0.1, 0.1, 2)
        point = to_world(box, local)
        cases.append({'box_pose': floats(box), 'half_size': list(half),
                      'center': floats(point),
                      'distance': float(box_circle_distance(box, np.array(half), point))})
    return cases


def check_plan_cases():
    """The fig4 C4 plan and three variants the check must reject, with their reports."""
    scenario = load_push_scenario(FIG4)
    demonstration = demonstration_from_joy_samples(read_joy_samples(SESSION), scenario)
    plan = plan_push(scenario, demonstration, condition_from_name('C4'))
    planned = plan_arrays(plan.trajectory)
    jumped = np.array(planned['box_pose'])
    jumped[10:, 1] += 0.005                 # the box jumps with nothing pushing it
    in_wall = np.array(planned['pusher_xy'])
    in_wall[-1] = scenario.obstacles[0].center
    resting = np.repeat(np.array(planned['pusher_xy'])[:1], len(in_wall), axis=0)
    variants = {
        'c4': planned,
        'box_jumps': {**planned, 'box_pose': jumped.tolist()},
        'pusher_in_wall': {**planned, 'pusher_xy': in_wall.tolist()},
        'pusher_resting': {**planned, 'pusher_xy': resting.tolist(),
                           'pusher_velocity': np.zeros((len(resting) - 1, 2)).tolist()},
    }
    params = PushParams.from_scenario(scenario)
    cases = []
    for name, arrays in variants.items():
        report = check_plan(scenario, params,
                            stored_plan(arrays, scenario.horizon.duration), CheckSettings())
        cases.append({'name': name, 'plan': arrays, 'report': report.to_dict()})
    return cases


def main():
    rng = np.random.default_rng(20261212)
    document = {
        'what': __doc__.splitlines()[0],
        'boxes': [{'half_size': [a, b], 'mu_p': mu_p, 'pusher_radius': radius,
                   'limit_radius': limit_surface_radius((a, b))}
                  for a, b, mu_p, radius in BOXES],
        'scenario': str(FIG4.relative_to(REPO)),
        'push_step': push_step_cases(rng),
        'integrate_interval': integrate_interval_cases(rng),
        'box_circle_distance': box_circle_distance_cases(rng),
        'check_plan': check_plan_cases(),
    }
    OUTPUT.parent.mkdir(parents=True, exist_ok=True)
    OUTPUT.write_text(json.dumps(document, separators=(',', ':')) + '\n')
    modes = {}
    for case in document['push_step']:
        key = (case['result']['mode'], case['result']['face'])
        modes[key] = modes.get(key, 0) + 1
    print(f'wrote {OUTPUT.relative_to(REPO)} ({OUTPUT.stat().st_size:,} bytes)')
    print('push_step (mode, face): cases', sorted(modes.items(), key=str))
    faces = [tuple(case['result']['faces']) for case in document['integrate_interval']]
    print('integrate_interval faces:', {f: faces.count(f) for f in set(faces)})
    decided = sum(case['decided_by_rounding'] for case in document['integrate_interval'])
    print(f'integrate_interval decided by rounding at a band entry: {decided}')
    for case in document['check_plan']:
        print(f"check_plan {case['name']}: passed={case['report']['passed']} "
              f"{case['report']['failure']}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
