"""Jerk limits wherever limits are given: robot files, plan specs (``limits.jerk``, the
``scurve`` profile, ``trajectory-planner plan``), the planner's goal laws and limits.

Durations of the jerk-limited plans are checked against Ruckig's (the reference library, same
limits); acceleration steps against the trapezoid's closed form (D = 1, vmax = 1, amax = 2: the
acceleration drops from 2 to 0 at t = vmax / amax = 0.5 s).
"""
import json
import math
import re

import numpy as np
import pytest
import yaml

from trajectory_planner import cli
from trajectory_planner.errors import KinematicsError, LimitError, PlanningError
from trajectory_planner.kinematics import builtin_robots, load_robot, load_urdf, robot_from_dict
from trajectory_planner.limits import check_limits
from trajectory_planner.online import (
    check_limit_override,
    goal_profile,
    plan_goal,
    planning_jerk,
)
from trajectory_planner.peaks import peak_abs

ruckig = pytest.importorskip('ruckig')


def ruckig_rest_to_rest(q0, qf, vmax, amax, jmax, v0=None, a0=None, phase=False):
    """Ruckig's trajectory (duration, at_time) for the same move and limits; ``phase``: its
    phase synchronization (all joints on one straight line, as ours from rest)."""
    n = len(q0)
    inp = ruckig.InputParameter(n)
    if phase:
        inp.synchronization = ruckig.Synchronization.Phase
    inp.current_position = list(map(float, q0))
    inp.current_velocity = [0.0] * n if v0 is None else list(map(float, v0))
    inp.current_acceleration = [0.0] * n if a0 is None else list(map(float, a0))
    inp.target_position = list(map(float, qf))
    inp.max_velocity = list(np.broadcast_to(vmax, n).astype(float))
    inp.max_acceleration = list(np.broadcast_to(amax, n).astype(float))
    inp.max_jerk = list(np.broadcast_to(jmax, n).astype(float))
    out = ruckig.Trajectory(n)
    assert ruckig.Ruckig(n).calculate(inp, out) == ruckig.Result.Working
    return out


# -- robot files -------------------------------------------------------------------------------
def test_builtin_robots_have_jerk_limits_of_ten_times_their_acceleration():
    for name in builtin_robots():
        lim = load_robot(name).limits
        assert lim.jerk is not None and lim.jerk.shape == lim.acceleration.shape, name
        np.testing.assert_array_equal(lim.jerk, 10.0 * lim.acceleration)


def test_the_stated_price_of_the_builtin_jerk_limit():
    # lab_3dof.yaml: the rest-to-rest S-curve is 10 % slower than the trapezoid over 1 rad,
    # 5 % over 3 rad (trapezoid: D/v + v/a when D >= v^2/a, else 2 sqrt(D/a))
    lim = load_robot('lab_3dof').limits
    v, a, j = lim.velocity[0], lim.acceleration[0], lim.jerk[0]
    for D, price in ((1.0, 1.10), (3.0, 1.05)):
        trap = D / v + v / a if D >= v * v / a else 2.0 * math.sqrt(D / a)
        s = ruckig_rest_to_rest([0.0], [D], v, a, j).duration
        assert s / trap == pytest.approx(price, abs=0.006)


DH = {'name': 'two', 'convention': 'modified', 'joints': [
    {'alpha': 0.0, 'a': 0.0, 'd': 0.0, 'limits': {'velocity': 1.0, 'acceleration': 2.0}},
    {'alpha': 0.0, 'a': 0.5, 'd': 0.0, 'limits': {'velocity': 1.0, 'acceleration': 2.0}}]}


def _dh(jerks):
    data = yaml.safe_load(yaml.safe_dump(DH))
    for j, value in zip(data['joints'], jerks):
        if value is not None:
            j['limits']['jerk'] = value
    return data


def test_dh_robot_file_jerk_limits_or_none():
    assert robot_from_dict(_dh([None, None])).limits.jerk is None      # today's robot files
    r = robot_from_dict(_dh([30, 40.5]))
    np.testing.assert_array_equal(r.limits.jerk, [30.0, 40.5])


@pytest.mark.parametrize('jerks, message', [
    ([30.0, None], r'bad\.yaml\.joints\[1\]\.limits\.jerk: missing; joints\[0\] has a jerk '
                   r'limit, so every joint needs one'),
    ([None, 5.0], r'bad\.yaml\.joints\[0\]\.limits\.jerk: missing; joints\[1\] has'),
    ([-1.0, 5.0], r'bad\.yaml\.joints\[0\]\.limits\.jerk: expected a positive finite number, '
                  r'got -1\.0'),
    ([0, 5.0], r'joints\[0\]\.limits\.jerk: expected a positive finite number, got 0'),
    ([5.0, 'fast'], r'joints\[1\]\.limits\.jerk: expected a positive finite number, got '),
    ([5.0, True], r'joints\[1\]\.limits\.jerk: expected a positive finite number, got True'),
    ([5.0, math.inf], r'joints\[1\]\.limits\.jerk: expected a positive finite number, got inf'),
])
def test_bad_dh_jerk_limits_are_refused_naming_the_joint(jerks, message):
    with pytest.raises(KinematicsError, match=message):
        robot_from_dict(_dh(jerks), where='bad.yaml')


URDF = ('<robot name="t"><link name="a"/><link name="b"/><link name="c"/>'
        '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1.5"/></joint>'
        '<joint name="j2" type="revolute"><parent link="b"/><child link="c"/>'
        '<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2"/>'
        '</joint></robot>')


def test_urdf_has_no_jerk_limit_and_its_robot_file_may_give_one(tmp_path):
    assert load_urdf(URDF).limits.jerk is None           # URDF has no jerk: unlimited
    (tmp_path / 't.urdf').write_text(URDF)
    data = {'name': 't', 'urdf': 't.urdf', 'limits': {'acceleration': [3, 4], 'jerk': [30, 40]}}
    r = robot_from_dict(data, base_dir=str(tmp_path))
    np.testing.assert_array_equal(r.limits.jerk, [30.0, 40.0])
    np.testing.assert_array_equal(r.limits.acceleration, [3.0, 4.0])
    data['limits']['jerk'] = [30]
    with pytest.raises(KinematicsError, match=r'f\.yaml\.limits\.jerk: expected 2 values, got 1'):
        robot_from_dict(data, where='f.yaml', base_dir=str(tmp_path))
    data['limits'] = {'jerks': [1, 2]}
    with pytest.raises(KinematicsError, match='may give velocity, acceleration and jerk'):
        robot_from_dict(data, where='f.yaml', base_dir=str(tmp_path))


# -- plan specs --------------------------------------------------------------------------------
def _plan(capsys, tmp_path, data, *args):
    path = tmp_path / 'spec.yaml'
    path.write_text(yaml.safe_dump(data))
    rc = cli.main(['plan', str(path), *args])
    out, err = capsys.readouterr()
    return rc, out, err


def _points(out):
    doc = json.loads(out)
    pts = doc['points']
    return doc, (np.array([p['time_from_start'] for p in pts]),
                 np.array([p['positions'] for p in pts]),
                 np.array([p['velocities'] for p in pts]),
                 np.array([p['accelerations'] for p in pts]))


def test_scurve_spec_with_the_robot_equals_ruckig(capsys, tmp_path):
    # the robot's limits: 2 rad/s, 4 rad/s^2, 40 rad/s^3 on every joint of lab_3dof
    q0, qf = [0.0, 0.0, 0.0], [1.0, -0.5, 0.25]
    ref = ruckig_rest_to_rest(q0, qf, 2.0, 4.0, 40.0, phase=True)
    at = np.array([0.0, 0.1, 0.37, 0.5, 0.8, ref.duration])
    rc, out, err = _plan(capsys, tmp_path, {'profile': 'scurve', 'robot': 'lab_3dof',
                                            'waypoints': [{'positions': q0},
                                                          {'positions': qf}]},
                         '--at', ','.join(repr(float(x)) for x in at))
    assert rc == 0, err
    doc, (t, q, qd, qdd) = _points(out)
    assert doc['duration'] == pytest.approx(ref.duration, rel=1e-9)
    for k, tk in enumerate(at):
        p, v, a = ref.at_time(float(min(tk, ref.duration)))
        np.testing.assert_allclose(q[k], p, atol=1e-9)
        np.testing.assert_allclose(qd[k], v, atol=1e-9)
        np.testing.assert_allclose(qdd[k], a, atol=1e-9)
    np.testing.assert_allclose(q[-1], qf, atol=1e-12)


def test_scurve_spec_limits_jerk_one_value_or_per_joint(capsys, tmp_path):
    base = {'profile': 'scurve', 'limits': {'velocity': 1.0, 'acceleration': 2.0},
            'waypoints': [{'positions': [0, 0]}, {'positions': [1.0, -0.3]}]}
    for jerk in (10, [10, 10]):
        base['limits']['jerk'] = jerk
        rc, out, err = _plan(capsys, tmp_path, base, '--rate', '50')
        assert rc == 0, err
        assert json.loads(out)['duration'] == pytest.approx(
            ruckig_rest_to_rest([0, 0], [1.0, -0.3], 1.0, 2.0, 10.0).duration, rel=1e-9)
    base['limits']['jerk'] = [10, 3]             # joint2's jerk limit makes it the slower one
    rc, out, err = _plan(capsys, tmp_path, base, '--rate', '50')
    assert rc == 0, err
    assert json.loads(out)['duration'] == pytest.approx(
        ruckig_rest_to_rest([0, 0], [1.0, -0.3], 1.0, 2.0, [10.0, 3.0]).duration, rel=1e-9)


@pytest.mark.parametrize('jerk, message', [
    ([1, 2, 3], 'limits.jerk: expected 2 values, got 3'),
    ([1, -2], r'limits.jerk\[1\]: must be positive, got -2'),
    (0, 'limits.jerk: must be positive, got 0'),
    ('fast', "limits.jerk: expected a number .*got 'fast'"),
    ('.inf', 'limits.jerk: must be finite'),
    (True, r'limits.jerk: expected a number, got a boolean \(True\)'),
])
def test_bad_limits_jerk_is_one_line_naming_the_field(capsys, tmp_path, jerk, message):
    data = {'profile': 'scurve', 'limits': {'velocity': 1, 'acceleration': 2, 'jerk': jerk},
            'waypoints': [{'positions': [0, 0]}, {'positions': [1, 1]}]}
    rc, out, err = _plan(capsys, tmp_path, data)
    assert rc == 2 and out == ''
    assert err.count('\n') == 1
    assert err.startswith('trajectory-planner plan: error: limits.jerk')
    assert re.search(message, err), err


def test_limits_jerk_typo_gets_a_hint(capsys, tmp_path):
    data = {'profile': 'scurve', 'limits': {'velocity': 1, 'acceleration': 2, 'jerks': 5},
            'waypoints': [{'positions': [0]}, {'positions': [1]}]}
    rc, _, err = _plan(capsys, tmp_path, data)
    assert rc == 2 and "limits.jerks: unknown field (did you mean 'jerk'?)" in err


def test_a_trapezoid_under_limits_jerk_is_refused_at_its_first_step(capsys, tmp_path):
    data = {'profile': 'trapezoidal', 'limits': {'velocity': 1, 'acceleration': 2, 'jerk': 50},
            'waypoints': [{'positions': [0.0]}, {'positions': [1.0]}]}
    rc, out, err = _plan(capsys, tmp_path, data)
    assert rc == 2 and out == ''
    assert ('limits.jerk: joint1 jerk is infinite: its acceleration steps by 2 at t = 0.5 s '
            '(limit 50); use the scurve profile') in err
    rc, out, err = _plan(capsys, tmp_path, data, '--allow-violations')
    assert rc == 0 and 'jerk is infinite' in err and 'allowed by --allow-violations' in err


def test_a_robots_jerk_limits_bind_the_scurve_profile_only(capsys, tmp_path):
    # today's specs with a robot that now has jerk limits plan as before: the trapezoid's
    # acceleration steps are what it is, the robot's jerk limit is the S-curve's
    wp = [{'positions': [0, 0, 0]}, {'positions': [1.2, 0, 0]}]
    rc, out, err = _plan(capsys, tmp_path, {'profile': 'trapezoidal', 'robot': 'lab_3dof',
                                            'waypoints': wp})
    assert rc == 0 and err == ''
    assert json.loads(out)['duration'] == pytest.approx(1.2 / 2.0 + 2.0 / 4.0)


def test_scurve_needs_jerk_limits(capsys, tmp_path):
    data = {'profile': 'scurve', 'limits': {'velocity': 1, 'acceleration': 2},
            'waypoints': [{'positions': [0]}, {'positions': [1]}]}
    rc, _, err = _plan(capsys, tmp_path, data)
    assert rc == 2
    assert ('limits: the scurve profile needs jerk limits for every joint (give limits: '
            '{velocity: ..., acceleration: ..., jerk: ...}') in err


def test_scurve_with_times_is_stretched_or_refused_with_the_minimum(capsys, tmp_path):
    T = ruckig_rest_to_rest([0.0], [1.0], 1.0, 2.0, 10.0).duration
    data = {'profile': 'scurve', 'limits': {'velocity': 1, 'acceleration': 2, 'jerk': 10},
            'waypoints': [{'time': 1.0, 'positions': [0.0]},
                          {'time': 1.0 + 2 * T, 'positions': [1.0]}]}
    rc, out, err = _plan(capsys, tmp_path, data, '--at', f'1,{1 + T},{1 + 2 * T}')
    assert rc == 0, err
    doc, (t, q, qd, qdd) = _points(out)
    assert doc['duration'] == pytest.approx(2 * T)
    np.testing.assert_allclose(q[:, 0], [0.0, 0.5, 1.0], atol=1e-12)     # symmetric
    data['waypoints'][1]['time'] = 1.0 + 0.9 * T
    rc, out, err = _plan(capsys, tmp_path, data)
    assert rc == 2 and err.startswith('trajectory-planner plan: error: waypoints[1].time: ')
    minimum = re.search(r'shorter than the minimum ([0-9.e+-]+) s', err)
    assert minimum and float(minimum.group(1)) == pytest.approx(T, rel=1e-9)
    data['waypoints'][0]['velocities'] = [0.5]
    data['waypoints'][1]['time'] = 1.0 + 2 * T
    rc, out, err = _plan(capsys, tmp_path, data)
    assert rc == 2 and 'waypoints[0].velocities: with waypoint times the scurve profile is rest ' \
                       'to rest' in err


def test_scurve_without_times_honours_the_end_states(capsys, tmp_path):
    data = {'profile': 'scurve', 'limits': {'velocity': 1, 'acceleration': 2, 'jerk': 10},
            'waypoints': [{'positions': [0.0, 0.2], 'velocities': [0.5, -0.2],
                           'accelerations': [1.0, 0.0]},
                          {'positions': [1.0, -0.4], 'velocities': [0.3, 0.0]}]}
    rc, out, err = _plan(capsys, tmp_path, data, '--rate', '200')
    assert rc == 0, err
    doc, (t, q, qd, qdd) = _points(out)
    inp = ruckig.InputParameter(2)
    inp.current_position, inp.current_velocity = [0.0, 0.2], [0.5, -0.2]
    inp.current_acceleration = [1.0, 0.0]
    inp.target_position, inp.target_velocity = [1.0, -0.4], [0.3, 0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1.0] * 2, [2.0] * 2, [10.0] * 2
    ref = ruckig.Trajectory(2)
    ruckig.Ruckig(2).calculate(inp, ref)
    assert doc['duration'] == pytest.approx(ref.duration, rel=1e-6)
    np.testing.assert_allclose(q[[0, -1]], [[0.0, 0.2], [1.0, -0.4]], atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], [[0.5, -0.2], [0.3, 0.0]], atol=1e-9)
    np.testing.assert_allclose(qdd[[0, -1]], [[1.0, 0.0], [0.0, 0.0]], atol=1e-9)


# -- the planner's goal laws and limits ---------------------------------------------------------
LAB = load_robot('lab_3dof').limits
VMAX, AMAX, JMAX = LAB.velocity * 0.9, LAB.acceleration * 0.9, LAB.jerk


def test_the_default_goal_law_is_jerk_limited_when_there_are_jerk_limits():
    assert goal_profile('auto', JMAX) == 'scurve'
    assert goal_profile('auto', None) == 'trapezoidal'
    assert goal_profile('quintic', JMAX) == 'quintic'
    q0, qf = np.zeros(3), np.array([1.0, -0.5, 0.2])
    traj, note = plan_goal('auto', q0, np.zeros(3), np.zeros(3), qf, VMAX, AMAX, 2.0,
                           jmax=JMAX)
    assert note == '' and traj.t0 == 2.0
    assert traj.duration == pytest.approx(
        ruckig_rest_to_rest(q0, qf, VMAX, AMAX, JMAX).duration, rel=1e-9)
    assert check_limits(traj, VMAX, AMAX, JMAX).ok
    trap, _ = plan_goal('auto', q0, np.zeros(3), np.zeros(3), qf, VMAX, AMAX, 2.0)
    assert np.isinf(peak_abs(trap, 3)).all()          # its acceleration steps
    with pytest.raises(PlanningError, match='profile scurve: no jerk limits'):
        plan_goal('scurve', q0, np.zeros(3), np.zeros(3), qf, VMAX, AMAX)
    # at rest on the goal: a hold, as the other laws
    hold, _ = plan_goal('scurve', qf, np.zeros(3), np.zeros(3), qf, VMAX, AMAX, jmax=JMAX)
    assert hold.duration > 0 and np.all(hold.position(hold.tf) == qf)


def test_replanning_from_a_running_scurve_keeps_q_qd_qdd_continuous():
    q0, qa, qb = np.zeros(3), np.array([1.5, -1.0, 0.8]), np.array([-0.5, 0.6, -0.4])
    a, _ = plan_goal('scurve', q0, np.zeros(3), np.zeros(3), qa, VMAX, AMAX, 0.0, jmax=JMAX)
    rng = np.random.default_rng(12)
    for ts in rng.uniform(0.05, a.tf - 0.05, 10):
        q, v, acc = a.state(ts)
        b, note = plan_goal('scurve', q, v, acc, qb, VMAX, AMAX, ts, jmax=JMAX)
        assert note == ''
        for got, want in zip(b.state(ts), (q, v, acc)):
            np.testing.assert_allclose(got, want, atol=1e-12)
        np.testing.assert_allclose(b.position(b.tf), qb, atol=1e-12)
        assert check_limits(b, VMAX, AMAX, JMAX).ok
        ref = ruckig_rest_to_rest(q, qb, VMAX, AMAX, JMAX, v0=v, a0=acc)
        assert b.duration == pytest.approx(ref.duration, rel=1e-6)


def test_planning_jerk_and_its_override():
    assert planning_jerk(None, None) is None                           # no jerk limit at all
    np.testing.assert_allclose(planning_jerk(JMAX, None, 0.5), 0.5 * JMAX)
    np.testing.assert_allclose(planning_jerk(None, [5.0, 6.0, 7.0]), [5.0, 6.0, 7.0])
    names = ['joint1', 'joint2', 'joint3']
    np.testing.assert_allclose(check_limit_override('max_jerk', [1e3] * 3, None, names), 1e3)
    with pytest.raises(LimitError, match=r"max_jerk\[1\] \(joint2\) = 50: must be at most the "
                                         r"robot's limit 40"):
        check_limit_override('max_jerk', [10.0, 50.0, 10.0], JMAX, names)
    with pytest.raises(LimitError, match=r'max_jerk\[0\]: limits must be positive and finite'):
        check_limit_override('max_jerk', [0.0, 5.0, 5.0], JMAX, names)


def test_the_jerk_limited_examples_in_config():
    from pathlib import Path

    from trajectory_planner.spec import plan_spec
    config = Path(__file__).resolve().parents[1] / 'config'
    goal = plan_spec(str(config / 'scurve_goal.yaml'))
    q0, qf = [0.0, 0.0, 0.0], [-math.pi / 2, math.pi / 4, 0.5]
    ref = ruckig_rest_to_rest(q0, qf, [1.0, 0.8, 1.5], 2.0, 20.0)
    assert goal.trajectory.duration == pytest.approx(ref.duration, rel=1e-9)
    assert goal.trajectory.duration == pytest.approx(2.1707963, abs=1e-6)     # as it says
    via = plan_spec(str(config / 'scurve_via.yaml'))
    traj, jmax = via.trajectory, via.jmax
    np.testing.assert_array_equal(jmax, [20.0, 20.0, 30.0])
    assert check_limits(traj, via.vmax, via.amax, jmax).ok
    Q = yaml.safe_load((config / 'scurve_via.yaml').read_text())['waypoints']
    Q = np.array([w['positions'] for w in Q], dtype=float)
    np.testing.assert_allclose(traj.position(traj.waypoint_times), Q, atol=1e-9)
    # not stopping at the vias: shorter than Ruckig stopping at every one of them
    stops = sum(ruckig_rest_to_rest(a, b, via.vmax, via.amax, jmax).duration
                for a, b in zip(Q[:-1], Q[1:]))
    assert traj.duration < 0.8 * stops


def test_planner_waypoints_with_via_method_scurve_start_from_the_whole_state():
    from types import SimpleNamespace

    from trajectory_planner.online import plan_waypoints
    names = ['joint1', 'joint2', 'joint3']
    Q = np.array([[0.0, 0.0, 0.0], [0.6, -0.4, 0.3], [1.0, 0.2, -0.2]])
    a, _ = plan_goal('scurve', np.zeros(3), np.zeros(3), np.zeros(3), np.array([-1.0, 1.0, 0.5]),
                     VMAX, AMAX, 0.0, jmax=JMAX)
    q0, v0, a0 = a.state(0.3)                   # accelerating
    assert np.abs(a0).max() > 1.0
    for times in (None, np.array([1.5, 2.7, 3.9])):     # with times: q0 is prepended at 0
        wp = SimpleNamespace(q=Q, times=times, qd=None, qdd=None, qd_given=None,
                             qdd_given=None)
        traj = plan_waypoints(wp, q0, v0, a0, 'setpoint', 'scurve', VMAX, AMAX, 0.3, names,
                              0.05, JMAX)
        for got, want in zip(traj.state(0.3), (q0, v0, a0)):
            np.testing.assert_allclose(got, want, atol=1e-9)
        np.testing.assert_allclose(traj.position(traj.tf), Q[-1], atol=1e-9)
        assert check_limits(traj, VMAX, AMAX, JMAX).ok
        if times is not None:
            assert traj.tf == pytest.approx(0.3 + 3.9)
    with pytest.raises(PlanningError, match='via method scurve: no jerk limits'):
        plan_waypoints(wp, q0, v0, a0, 'setpoint', 'scurve', VMAX, AMAX, 0.3, names, 0.05)
