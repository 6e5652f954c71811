"""queries (ROS-free): merging spec text and request fields, the IK request bounds, FK checks."""
import numpy as np
import pytest

from trajectory_planner import queries
from trajectory_planner.errors import KinematicsError, PlanningError, SpecError
from trajectory_planner.kinematics import load_robot

WAYPOINTS = [{'positions': [0.0, 0.0]}, {'positions': [1.0, -0.5]}]


def test_fields_are_added_to_the_text_and_limits_merge_key_by_key():
    spec = queries.spec_with_fields('profile: trapezoidal\nlimits: {velocity: 1.0}\n',
                                    {'waypoints': WAYPOINTS, 'limits': {'acceleration': 2.0}})
    assert spec == {'profile': 'trapezoidal', 'waypoints': WAYPOINTS,
                    'limits': {'velocity': 1.0, 'acceleration': 2.0}}
    result, t, s = queries.plan_answer(spec, rate=10.0)
    # the trapezoid's binding joint: 1 rad at vmax 1, amax 2 -> T = 1/1 + 1/2 = 1.5 s
    assert result.trajectory.duration == pytest.approx(1.5, abs=1e-12)
    assert t.size == 16 and np.allclose(s.q[-1], [1.0, -0.5], atol=0, rtol=0)


@pytest.mark.parametrize('text, fields, field', [
    ('profile: cubic\n', {'profile': 'quintic'}, 'profile'),
    ('limits: {velocity: 1.0}\n', {'limits': {'velocity': 2.0}}, 'limits.velocity'),
    ('limits: 3\n', {'limits': {'velocity': 2.0}}, 'limits'),
])
def test_a_field_given_twice_is_refused(text, fields, field):
    with pytest.raises(SpecError) as exc:
        queries.spec_with_fields(text, fields)
    assert str(exc.value) == f'{field}: given both in spec and as a request field'


def test_plan_samples_are_bounded_before_they_are_made():
    spec = {'profile': 'cubic', 'waypoints': [{'time': 0, 'positions': [0]},
                                              {'time': 1000, 'positions': [1]}]}
    with pytest.raises(SpecError, match=r'^rate: 200 Hz over 1000 s would give 2e\+05 samples '
                                        r'\(at most 100000\); lower the rate$'):
        queries.plan_answer(spec, rate=200.0)
    _, t, _ = queries.plan_answer(spec, rate=0.0)      # 0 = the CLI's 100 Hz
    assert t.size == 100_001


def test_ik_request_bounds_and_defaults():
    robot = load_robot('puma560')
    T = robot.fk([0.2, -0.3, 0.4, 0.0, 0.5, 0.1])
    res = queries.ik_answer(robot, 'pose', T)
    ref = robot.ik(T, mode='pose', tol=1e-6, seeds=50, max_iter=200)
    assert res.success and np.array_equal(res.q, ref.q) and res.iterations == ref.iterations
    with pytest.raises(KinematicsError, match='more than a request may ask for'):
        queries.ik_answer(robot, 'pose', T, seeds=1000, max_iterations=101)
    assert queries.ik_answer(robot, 'pose', T, seeds=500, max_iterations=200).success
    for kw, says in (({'tolerance': float('nan')}, 'tolerance'), ({'seeds': -1}, 'seeds'),
                     ({'max_iterations': -1}, r'max_iterations: must not be negative \(0 = the '
                                              r'default 200\), got -1')):
        with pytest.raises(KinematicsError, match=says):
            queries.ik_answer(robot, 'pose', T, **kw)


def test_ik_targets():
    robot = load_robot('lab_3dof')
    c, s = np.cos(0.3), np.sin(0.3)
    quat = [0.0, 0.0, np.sin(0.15), np.cos(0.15)]            # 0.3 rad about z
    target = queries.ik_target(robot, 'planar', [0.5, 0.2, 7.0], quat)
    assert np.allclose(target, [0.5, 0.2, 0.3], rtol=0, atol=1e-15)
    T = queries.ik_target(robot, 'pose', [0.5, 0.2, 0.0], quat)
    assert np.allclose(T[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], rtol=0, atol=1e-15)
    assert np.array_equal(queries.ik_target(robot, 'position', [1, 2, 3], None), [1, 2, 3])
    with pytest.raises(KinematicsError, match='mode planar needs one'):
        queries.ik_target(robot, 'planar', [0.5, 0.2, 0.0], None)


def test_fk_answer_checks_as_the_python_api():
    robot = load_robot('lab_3dof')
    a = queries.fk_answer(robot, [0.0, 1.2, 0.3], robot.limits.position, all_links=True)
    T, J = robot.fk_jacobian([0.0, 1.2, 0.3])
    assert np.array_equal(a.T, T) and np.array_equal(a.J, J) and a.frames.shape == (5, 4, 4)
    with pytest.raises(KinematicsError) as exc:
        queries.fk_answer(robot, [0.0, 1.2])
    with pytest.raises(KinematicsError) as ref:
        robot.fk([0.0, 1.2])
    assert str(exc.value) == str(ref.value)
    with pytest.raises(PlanningError, match='joint2'):
        queries.fk_answer(robot, [0.0, 50.0, 0.0], robot.limits.position)
