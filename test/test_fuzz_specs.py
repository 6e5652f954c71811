"""A seeded fuzz of plan specs: every mutated example either plans or is refused with a
SpecError/PlanningError/KinematicsError whose message is one bounded line — never another
exception (a crash with a traceback in the CLI), never an unbounded echo."""
import copy
import math
import random
from pathlib import Path

import pytest

from trajectory_planner.errors import KinematicsError, PlanningError
from trajectory_planner.inputs import MAX_ECHO
from trajectory_planner.spec import load_spec, plan_spec

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ['task_b.yaml', 'limits_goal.yaml', 'lspb_cruise.yaml', 'via_spline_limits.yaml',
            'guarded_move.yaml', 'via_time_optimal.yaml']
CASES_PER_EXAMPLE = 120

# values of every kind, the awkward ones included: types, signs, sizes, non-finite text
ODD_VALUES = [None, True, False, 0, -1, 1, 2 ** 63, 10 ** 25, -1e308, 1e308, 1e-320, 0.5,
              'nan', '-inf', 'pi*pi', '2pi', 'pi/0', '', 'x' * 5000, 'cubic', 'spline',
              'heuristic', [], [0], [0, 0], [0, 0, 0, 0, 0], ['a', 'b'], [[1, 2], [3]],
              {}, {'a': 1}, {'positions': [0, 0, 0]}, list(range(200))]


def leaves(node, path=()):
    """Every (path, value) below ``node`` (mappings and lists), the node itself included."""
    yield path, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from leaves(v, path + (i,))


def set_at(doc, path, value):
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value


def mutate(spec, rng):
    """One to three random edits: replace a value, drop a key, add an unknown key, drop or
    repeat a list entry."""
    doc = copy.deepcopy(spec)
    for _ in range(rng.randint(1, 3)):
        places = [p for p, _ in leaves(doc) if p]
        if not places:
            break
        path = rng.choice(places)
        kind = rng.random()
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        if kind < 0.6:
            set_at(doc, path, copy.deepcopy(rng.choice(ODD_VALUES)))
        elif kind < 0.75 and isinstance(parent, dict):
            del parent[path[-1]]
        elif kind < 0.85 and isinstance(parent, dict):
            parent[f'unknown_{rng.randint(0, 9)}'] = rng.choice(ODD_VALUES)
        elif isinstance(parent, list):
            if rng.random() < 0.5 and len(parent) > 1:
                del parent[path[-1]]
            else:
                parent.insert(path[-1], copy.deepcopy(parent[path[-1]]))
    return doc


@pytest.mark.parametrize('example', EXAMPLES)
def test_mutated_specs_plan_or_are_refused_in_one_bounded_line(example):
    base = load_spec(ROOT / 'config' / example)
    rng = random.Random(f'{example}-1')
    outcomes = {'planned': 0, 'refused': 0}
    for case in range(CASES_PER_EXAMPLE):
        spec = mutate(base, rng)
        try:
            result = plan_spec(spec)
        except (PlanningError, KinematicsError) as exc:
            text = str(exc)
            assert '\n' not in text, (case, spec, text)
            # a field path, a reason and at most a few short echoes of the values
            assert len(text) < 12 * MAX_ECHO + 600, (case, spec, text[:300])
            outcomes['refused'] += 1
            continue
        traj = result.trajectory
        assert math.isfinite(traj.duration) and traj.duration > 0, (case, spec)
        outcomes['planned'] += 1
    # the mutations reach both outcomes (a fuzz that only ever hits the first check is no fuzz)
    assert outcomes['refused'] > CASES_PER_EXAMPLE // 4
    assert outcomes['planned'] > 0


@pytest.mark.parametrize('name', ['lab_3dof', 'puma560', 'ur5e'])
def test_mutated_robot_files_load_or_are_refused_in_one_bounded_line(name):
    import numpy as np
    import yaml

    from trajectory_planner.kinematics import ROBOTS_DIR, robot_from_dict
    path = Path(ROBOTS_DIR) / f'{name}.yaml'
    base = yaml.safe_load(path.read_text())
    rng = random.Random(f'{name}-1')
    outcomes = {'loaded': 0, 'refused': 0}
    for case in range(CASES_PER_EXAMPLE):
        data = mutate(base, rng)
        try:
            robot = robot_from_dict(data, where=f'{name}.yaml', base_dir=str(path.parent))
            T = robot.fk(np.zeros(robot.n))
        except (KinematicsError, PlanningError) as exc:
            assert '\n' not in str(exc) and len(str(exc)) < 800, (case, data, str(exc)[:300])
            outcomes['refused'] += 1
            continue
        assert np.all(np.isfinite(T)), (case, data)
        outcomes['loaded'] += 1
    assert outcomes['refused'] > CASES_PER_EXAMPLE // 4 and outcomes['loaded'] > 0
