"""Plan specs: parsing, validation (one error line naming the field), planning and output.

Most cases run the command in-process through ``cli.main`` (fast); test_plan_cli.py runs the
real executable in a subprocess. Expected numbers are closed forms computed here by hand.
"""
import json
import math

import numpy as np
import pytest
import yaml

from trajectory_planner import cli, spec
from trajectory_planner.errors import SpecError
from trajectory_planner.kinematics import load_robot

PI = math.pi
QA = np.array([0.0, 0.0, 0.0])
QB = np.array([-PI / 4, PI / 2, 0.0])
QC = np.array([-PI / 2, PI / 4, 0.0])

TASK_B = {
    'joint_names': ['joint1', 'joint2', 'joint3'],
    'profile': 'cubic',
    'via_velocities': 'heuristic',
    'waypoints': [
        {'time': 0.0, 'positions': [0, 0, 0], 'velocities': [0, 0, 0]},
        {'time': 2.5, 'positions': ['-pi/4', 'pi/2', 0]},
        {'time': 5.0, 'positions': ['-pi/2', 'pi/4', 0], 'velocities': [0, 0, 0]},
    ],
}

# An annotated spec that lists every joint-space field (cruise_velocity beside cubic included).
ANNOTATED_EXAMPLE = """
joint_names: [joint1, joint2, joint3]   # optional: from the robot when omitted
robot: lab_3dof                          # optional: builtin name or robot file path (limits)
profile: cubic        # cubic | quintic | sinusoidal | lspb | trapezoidal | spline | polynomial \
| ...
waypoints:            # 2 = point-to-point, more = via points
  - {time: 0.0, positions: [0, 0, 0], velocities: [0, 0, 0]}
  - {time: 2.5, positions: [-0.785398, 1.570796, 0]}
  - {time: 5.0, positions: [-1.570796, 0.785398, 0], velocities: [0, 0, 0]}
via_velocities: heuristic   # heuristic | zero | continuous (C2) | given  (piecewise methods)
limits: {velocity: [1, 1, 1], acceleration: [2, 2, 2]}   # per joint; used when times are omitted
cruise_velocity: [0.6, 0.6, 0.6]                          # lspb: the lecture's V, when given
"""

# every circle field; about a centre 0.63 m from the base, lab_3dof cannot follow it all
FAR_CIRCLE = """
robot: lab_3dof
profile: circle
center: [0.6, 0.2, 0.0]
normal: [0, 0, 1]
turns: 3
time_law: lspb
path_velocity: 1.2566
path_acceleration: 0.2513
start: {positions: [0.0, 1.2, 0.3]}
"""


def task_b_closed_form(t):
    """The lab's two cubics (coefficients derived by hand, see the module docstring of spec)."""
    a2 = np.array([-2 * PI / 25, 6 * PI / 25, 0.0])
    a3 = np.array([2 * PI / 125, -8 * PI / 125, 0.0])
    vvia = np.array([-PI / 10, 0.0, 0.0])
    b3 = np.array([-PI / 25, -3 * PI / 25, 0.0])
    b4 = np.array([2 * PI / 125, 4 * PI / 125, 0.0])
    if t < 2.5:
        return (a2 * t ** 2 + a3 * t ** 3, 2 * a2 * t + 3 * a3 * t ** 2, 2 * a2 + 6 * a3 * t)
    s = t - 2.5
    return (QB + vvia * s + b3 * s ** 2 + b4 * s ** 3, vvia + 2 * b3 * s + 3 * b4 * s ** 2,
            2 * b3 + 6 * b4 * s)


def write(tmp_path, data, name='spec.yaml'):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return str(path)


def run(capsys, tmp_path, data, *args):
    rc = cli.main(['plan', write(tmp_path, data), *args])
    out, err = capsys.readouterr()
    return rc, out, err


def plan_json(capsys, tmp_path, data, *args):
    rc, out, err = run(capsys, tmp_path, data, *args)
    assert rc == 0, err
    return json.loads(out), err


def arrays(doc):
    pts = doc['points']
    return (np.array([p['time_from_start'] for p in pts]),
            np.array([p['positions'] for p in pts]),
            np.array([p['velocities'] for p in pts]),
            np.array([p['accelerations'] for p in pts]))


# ------------------------------------------------------------------------------------------------
# planning and output
# ------------------------------------------------------------------------------------------------

def test_task_b_matches_the_lab_closed_form(capsys, tmp_path):
    doc, _ = plan_json(capsys, tmp_path, TASK_B, '--at', '0,1.25,2.5,5')
    t, q, qd, qdd = arrays(doc)
    assert t.tolist() == [0.0, 1.25, 2.5, 5.0]
    assert doc['joint_names'] == ['joint1', 'joint2', 'joint3']
    assert doc['duration'] == 5.0
    for i, ti in enumerate(t):
        eq, ev, ea = task_b_closed_form(ti)
        np.testing.assert_allclose(q[i], eq, atol=1e-12)
        np.testing.assert_allclose(qd[i], ev, atol=1e-12)
        if ti != 2.5:           # acceleration jumps at the via point (C1 only)
            np.testing.assert_allclose(qdd[i], ea, atol=1e-12)
    np.testing.assert_allclose(q[2], QB, atol=1e-12)
    np.testing.assert_allclose(q[3], QC, atol=1e-12)
    np.testing.assert_allclose(qd[2], [-PI / 10, 0, 0], atol=1e-12)
    left = task_b_closed_form(2.5 - 1e-15)[2]
    right = task_b_closed_form(2.5)[2]
    assert np.allclose(qdd[2], left, atol=1e-9) or np.allclose(qdd[2], right, atol=1e-9)


def test_task_b_example_file(capsys):
    rc = cli.main(['plan', 'config/task_b.yaml', '--at', '1.25,3.75'])
    out, err = capsys.readouterr()
    assert rc == 0, err
    _, q, qd, _ = arrays(json.loads(out))
    for i, ti in enumerate((1.25, 3.75)):
        np.testing.assert_allclose(q[i], task_b_closed_form(ti)[0], atol=1e-12)
        np.testing.assert_allclose(qd[i], task_b_closed_form(ti)[1], atol=1e-12)


def test_annotated_example_parses_and_plans(capsys, tmp_path):
    # the annotated example carries cruise_velocity (lspb-only) beside a cubic profile:
    # it plans, and the unused field is reported on stderr rather than silently dropped
    doc, err = plan_json(capsys, tmp_path, ANNOTATED_EXAMPLE, '--at', '1.25')
    assert err.count('\n') == 1
    assert 'warning: cruise_velocity: applies to the lspb profile only' in err
    _, q, _, _ = arrays(doc)
    np.testing.assert_allclose(q[0], task_b_closed_form(1.25)[0], atol=1e-5)


def test_far_circle_example(capsys, tmp_path):
    assert 'circle' in spec.known_profiles()
    rc, out, err = run(capsys, tmp_path, FAR_CIRCLE, '--rate', '10')
    if rc == 0:
        doc = json.loads(out)
        assert len(doc['points'][0]['ee_position']) == 3
    else:
        # every field is accepted; with lab_3dof's chosen link lengths (reach 1.1 m) this circle
        # (radius ~0.78 m about a centre 0.63 m away) leaves the workspace, which the task-space
        # planner reports in one line
        assert rc == 2 and err.count('\n') == 1 and 'unknown field' not in err
        assert 'workspace' in err


def test_at_evaluates_exactly_at_the_given_times(capsys, tmp_path):
    doc, _ = plan_json(capsys, tmp_path, TASK_B, '--at', '3.3, 0.1,pi/2,-1,7')
    t, q, qd, _ = arrays(doc)
    assert t.tolist() == [3.3, 0.1, PI / 2, -1.0, 7.0]
    np.testing.assert_allclose(q[0], task_b_closed_form(3.3)[0], atol=1e-12)
    np.testing.assert_allclose(q[2], task_b_closed_form(PI / 2)[0], atol=1e-12)
    # outside [t0, tf] the trajectory holds its end state
    np.testing.assert_allclose(q[3], QA, atol=0)
    np.testing.assert_allclose(q[4], QC, atol=1e-12)
    np.testing.assert_allclose(qd[3:], 0.0, atol=0)


@pytest.mark.parametrize('rate, count', [(3.0, 16), (100.0, 501), (0.3, 3)])
def test_rate_includes_both_ends(capsys, tmp_path, rate, count):
    doc, _ = plan_json(capsys, tmp_path, TASK_B, '--rate', str(rate))
    t = arrays(doc)[0]
    assert t.size == count
    assert t[0] == 0.0 and t[-1] == 5.0
    k = int(np.floor(5.0 * rate + 1e-9))
    np.testing.assert_allclose(t[:k + 1], np.arange(k + 1) / rate, atol=1e-12)


def test_default_rate_is_100_hz(capsys, tmp_path):
    doc, _ = plan_json(capsys, tmp_path, TASK_B)
    t = arrays(doc)[0]
    assert t.size == 501
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-12)


def test_json_shape(capsys, tmp_path):
    doc, _ = plan_json(capsys, tmp_path, TASK_B, '--rate', '1')
    assert set(doc) == {'joint_names', 'duration', 'points'}
    assert len(doc['points']) == 6
    for p in doc['points']:
        assert set(p) == {'time_from_start', 'positions', 'velocities', 'accelerations'}
        assert all(len(p[k]) == 3 for k in ('positions', 'velocities', 'accelerations'))


def test_csv_shape_and_agreement_with_json(capsys, tmp_path):
    rc, out, err = run(capsys, tmp_path, TASK_B, '--rate', '4', '--format', 'csv')
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert lines[0] == ('t,joint1_q,joint1_qd,joint1_qdd,joint2_q,joint2_qd,joint2_qdd,'
                        'joint3_q,joint3_qd,joint3_qdd')
    data = np.array([[float(x) for x in ln.split(',')] for ln in lines[1:]])
    assert data.shape == (21, 10)
    doc, _ = plan_json(capsys, tmp_path, TASK_B, '--rate', '4')
    t, q, qd, qdd = arrays(doc)
    np.testing.assert_array_equal(data[:, 0], t)
    np.testing.assert_array_equal(data[:, 1::3], q)
    np.testing.assert_array_equal(data[:, 2::3], qd)
    np.testing.assert_array_equal(data[:, 3::3], qdd)


def test_json_spec_file_and_output_file(capsys, tmp_path):
    src = write(tmp_path, json.dumps(TASK_B), 'spec.json')
    dest = tmp_path / 'out.json'
    rc = cli.main(['plan', src, '--at', '1.25', '-o', str(dest)])
    out, err = capsys.readouterr()
    assert rc == 0 and out == '', err
    _, q, _, _ = arrays(json.loads(dest.read_text()))
    np.testing.assert_allclose(q[0], task_b_closed_form(1.25)[0], atol=1e-12)


def test_nonzero_start_time(capsys, tmp_path):
    data = yaml.safe_load(yaml.safe_dump(TASK_B))
    for wp, t in zip(data['waypoints'], (10.0, 12.5, 15.0)):
        wp['time'] = t
    doc, _ = plan_json(capsys, tmp_path, data, '--rate', '2')
    t, q, _, _ = arrays(doc)
    # time_from_start counts from the first waypoint (trajectory_msgs), the duration too
    assert doc['duration'] == 5.0 and t[0] == 0.0 and t[-1] == 5.0
    np.testing.assert_allclose(t, np.arange(11) * 0.5, atol=1e-12)
    np.testing.assert_allclose(q[3], task_b_closed_form(1.5)[0], atol=1e-12)   # t = 11.5
    # --at times are on the spec's clock; a time before the start is negative
    doc, _ = plan_json(capsys, tmp_path, data, '--at', '9,11.5')
    t, q, _, _ = arrays(doc)
    np.testing.assert_allclose(t, [-1.0, 1.5], atol=1e-12)
    np.testing.assert_allclose(q[1], task_b_closed_form(1.5)[0], atol=1e-12)
    # CSV's t column stays on the spec's clock
    rc, out, err = run(capsys, tmp_path, data, '--rate', '2', '--format', 'csv')
    assert rc == 0, err
    col = [float(ln.split(',')[0]) for ln in out.strip().splitlines()[1:]]
    np.testing.assert_allclose(col, 10.0 + np.arange(11) * 0.5, atol=1e-12)


def test_point_to_point_profiles_closed_forms():
    """Two waypoints: the lecture's laws, checked at the midpoint."""
    base = {'joint_names': ['a'], 'waypoints': [{'time': 1.0, 'positions': ['10*pi/180']},
                                                {'time': 2.0, 'positions': ['-20*pi/180']}]}
    d = math.radians(-30)
    q0 = math.radians(10)
    mid = {'cubic': q0 + d / 2, 'quintic': q0 + d / 2, 'sinusoidal': q0 + d / 2}
    vmid = {'cubic': 1.5 * d, 'quintic': 15 / 8 * d, 'sinusoidal': PI / 2 * d}
    for name in mid:
        res = spec.plan_spec(dict(base, profile=name))
        assert res.trajectory.position(1.5)[0] == pytest.approx(mid[name], abs=1e-12)
        assert res.trajectory.velocity(1.5)[0] == pytest.approx(vmid[name], abs=1e-12)
    # lspb with V = 0.75 rad/s over T = 1 s, |dq| = pi/6: tb = T - |dq|/V
    res = spec.plan_spec(dict(base, profile='lspb', cruise_velocity=0.75))
    tb = 1.0 - (PI / 6) / 0.75
    assert res.trajectory.acceleration(1.0 + tb / 2)[0] == pytest.approx(-0.75 / tb, rel=1e-12)
    assert res.trajectory.velocity(1.5)[0] == pytest.approx(-0.75, rel=1e-12)


def test_via_velocity_modes():
    wps = [{'time': 0, 'positions': [0]}, {'time': 1, 'positions': [1]},
           {'time': 3, 'positions': [2]}, {'time': 4, 'positions': [0]}]
    base = {'profile': 'cubic', 'waypoints': wps}
    heur = spec.plan_spec(dict(base, via_velocities='heuristic')).trajectory
    # slopes 1, 0.5, -2: mean 0.75 at t=1, sign change -> 0 at t=3
    assert heur.velocity(1.0)[0] == pytest.approx(0.75, abs=1e-12)
    assert heur.velocity(3.0)[0] == pytest.approx(0.0, abs=1e-12)
    zero = spec.plan_spec(dict(base, via_velocities='zero')).trajectory
    np.testing.assert_allclose(zero.velocity([1.0, 3.0]), 0.0, atol=1e-12)
    given = [dict(w) for w in wps]
    given[1]['velocities'] = [0.3]
    given[2]['velocities'] = [-0.2]
    tg = spec.plan_spec(dict(base, via_velocities='given', waypoints=given)).trajectory
    np.testing.assert_allclose(tg.velocity([1.0, 3.0])[:, 0], [0.3, -0.2], atol=1e-12)
    c2 = spec.plan_spec(dict(base, via_velocities='continuous')).trajectory
    eps = 1e-7
    for tv in (1.0, 3.0):     # continuous acceleration at the vias
        assert c2.acceleration(tv - eps)[0] == pytest.approx(c2.acceleration(tv + eps)[0],
                                                             abs=1e-5)
    # heuristic cubic is only C1: its acceleration jumps at t=1
    assert abs(heur.acceleration(1 - eps)[0] - heur.acceleration(1 + eps)[0]) > 0.1


@pytest.mark.parametrize('profile', ['cubic', 'quintic', 'spline', 'polynomial', 'lspb'])
def test_via_profiles_plan_through_the_points(profile):
    wps = [{'time': 0, 'positions': [0, 1]}, {'time': 1, 'positions': [1, 0.5]},
           {'time': 2.5, 'positions': [0.5, 0.0]}, {'time': 4, 'positions': [2, 1]}]
    data = {'profile': profile, 'waypoints': wps}
    if profile == 'lspb':
        data['limits'] = {'velocity': 10, 'acceleration': 20}
    tr = spec.plan_spec(data).trajectory
    q = tr.position([0, 1, 2.5, 4])
    want = np.array([w['positions'] for w in wps], dtype=float)
    # ends exactly; vias exactly except lspb, which passes near them (blends cut corners)
    np.testing.assert_allclose(q[[0, -1]], want[[0, -1]], atol=1e-12)
    if profile != 'lspb':
        np.testing.assert_allclose(q, want, atol=1e-9)
    np.testing.assert_allclose(tr.velocity([0.0, 4.0]), 0.0, atol=1e-9)


def _dense_check(doc, vmax, amax):
    t, q, qd, qdd = arrays(doc)
    assert np.all(np.abs(qd) <= np.asarray(vmax) * (1 + 1e-9))
    assert np.all(np.abs(qdd) <= np.asarray(amax) * (1 + 1e-9))
    # the samples are consistent: velocities are the derivative of the positions
    fd = np.gradient(q, t, axis=0)
    np.testing.assert_allclose(fd[1:-1], qd[1:-1], atol=5e-3 * max(np.max(vmax), 1))
    return t, q, qd, qdd


def test_limit_timed_goal_is_time_optimal_and_within_limits(capsys):
    rc = cli.main(['plan', 'config/limits_goal.yaml', '--rate', '1000'])
    out, err = capsys.readouterr()
    assert rc == 0, err
    doc = json.loads(out)
    vmax, amax = np.array([1.0, 0.8, 1.5]), np.full(3, 2.0)
    t, q, qd, _ = _dense_check(doc, vmax, amax)
    # joint1 binds: |dq| = pi/2 reaches vmax = 1, so T = |dq|/v + v/a = pi/2 + 0.5
    assert doc['duration'] == pytest.approx(PI / 2 + 0.5, rel=1e-12)
    assert np.max(np.abs(qd[:, 0])) == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose(q[-1], [-PI / 2, PI / 4, 0.5], atol=1e-12)


@pytest.mark.parametrize('profile', ['cubic', 'quintic', 'sinusoidal', 'spline', 'lspb'])
def test_limit_timed_specs_respect_limits(capsys, tmp_path, profile):
    wps = [{'positions': [0, 0]}, {'positions': [1.0, -0.5]}]
    if profile not in ('sinusoidal',):
        wps = [{'positions': [0, 0]}, {'positions': [1.0, -0.5]}, {'positions': [0.2, 0.4]},
               {'positions': [1.5, 1.0]}]
    data = {'profile': profile, 'waypoints': wps,
            'limits': {'velocity': [0.7, 1.1], 'acceleration': [1.5, 3]}}
    doc, _ = plan_json(capsys, tmp_path, data, '--rate', '2000')
    t, q, qd, qdd = _dense_check(doc, [0.7, 1.1], [1.5, 3])
    # and tight: some joint reaches a limit (the shortest times, not merely safe ones)
    ratio = max(np.max(np.abs(qd) / [0.7, 1.1]), np.max(np.abs(qdd) / [1.5, 3]))
    assert ratio > 0.99


def test_rest_to_rest_cubic_min_time_is_the_lab_formula():
    data = {'profile': 'cubic', 'limits': {'velocity': [1, 2], 'acceleration': [4, 1]},
            'waypoints': [{'positions': [0, 0]}, {'positions': [1, 0.5]}]}
    T = spec.plan_spec(data).trajectory.duration
    want = max(3 * 1 / (2 * 1), 3 * 0.5 / (2 * 2), math.sqrt(6 * 1 / 4), math.sqrt(6 * 0.5 / 1))
    assert T == pytest.approx(want, rel=1e-9)


def test_limit_violation_names_the_joint_unless_allowed(capsys, tmp_path):
    data = dict(TASK_B, limits={'velocity': [1, 0.5, 1], 'acceleration': 10})
    rc, out, err = run(capsys, tmp_path, data)
    assert rc == 2 and out == ''
    assert err.count('\n') == 1
    assert err.startswith('trajectory-planner plan: error: limits.velocity: joint2 velocity')
    # joint2's peak is 3 pi / 10 (at t = 1.25 s), by hand
    assert f'{0.3 * PI:.6g}' in err
    rc, out, err = run(capsys, tmp_path, data, '--allow-violations', '--at', '1')
    assert rc == 0 and json.loads(out)['points']
    assert 'warning: limits.velocity: joint2 velocity' in err


def test_robot_supplies_names_and_limits(capsys, tmp_path):
    data = {'robot': 'lab_3dof', 'profile': 'trapezoidal',
            'waypoints': [{'positions': [0, 0, 0]}, {'positions': [1, -2, 0.5]}]}
    doc, _ = plan_json(capsys, tmp_path, data, '--rate', '500')
    assert doc['joint_names'] == ['joint1', 'joint2', 'joint3']
    # lab_3dof: 2 rad/s, 4 rad/s^2; joint2 binds: |dq| = 2 -> T = 2/2 + 2/4
    assert doc['duration'] == pytest.approx(1.5, rel=1e-12)
    _dense_check(doc, 2.0, 4.0)


def test_robot_limits_are_enforced_on_timed_specs(capsys, tmp_path):
    data = {'robot': 'lab_3dof', 'profile': 'cubic',
            'waypoints': [{'time': 0, 'positions': [0, 0, 0]},
                          {'time': 1, 'positions': [2, 0, 0]}]}
    rc, _, err = run(capsys, tmp_path, data)
    assert rc == 2
    assert "error: robot: joint1 acceleration peaks at 12," in err        # 6 |dq| / T^2
    assert "robot 'lab_3dof'" in err


def test_guarded_motion(tmp_path):
    data = {'profile': 'trapezoidal', 'guarded': {'fraction': 0.1, 'slow': 0.25},
            'limits': {'velocity': 1.0, 'acceleration': 2.0},
            'waypoints': [{'positions': [0, 0]}, {'positions': [2.0, -1.0]}]}
    tr = spec.plan_spec(data).trajectory
    t = np.linspace(tr.t0, tr.tf, 20001)
    q, qd = tr.position(t), tr.velocity(t)
    assert np.all(np.abs(qd) <= 1.0 + 1e-9)
    np.testing.assert_allclose(q[-1], [2.0, -1.0], atol=1e-12)
    # until joint1 passes 10 % of its move it goes at most a quarter of the speed limit
    lift = t <= t[np.argmax(q[:, 0] >= 0.2 - 1e-12)]
    assert np.max(np.abs(qd[lift])) <= 0.25 + 1e-9
    assert np.max(np.abs(qd[~lift])) > 0.9


def test_ill_conditioned_polynomial_warns_and_refuses(capsys, tmp_path):
    wps = [{'time': i, 'positions': [0.1 * math.sin(i)]} for i in range(10)]
    rc, out, err = run(capsys, tmp_path, {'profile': 'polynomial', 'waypoints': wps}, '--at', '1')
    assert rc == 0 and 'warning: polynomial:' in err and 'ill-conditioned' in err
    # sin(i) over 11 points: the polynomial would miss its waypoints by ~1e-8: refused
    wps = [{'time': i, 'positions': [math.sin(i)]} for i in range(11)]
    rc, out, err = run(capsys, tmp_path, {'profile': 'polynomial', 'waypoints': wps})
    assert rc == 2 and err.count('\n') == 1 and 'misses its position' in err
    wps = [{'time': i, 'positions': [math.sin(i)]} for i in range(20)]
    rc, out, err = run(capsys, tmp_path, {'profile': 'polynomial', 'waypoints': wps})
    assert rc == 2 and err.count('\n') == 1 and 'ill-conditioned' in err
    # 3,000 points: refused by their count, before a 3004 x 3004 condition estimate (27 s)
    wps = [{'time': i, 'positions': [math.sin(i)]} for i in range(3000)]
    rc, out, err = run(capsys, tmp_path, {'profile': 'polynomial', 'waypoints': wps})
    assert rc == 2 and err.count('\n') == 1 and 'beyond 20 points' in err


def test_the_polynomial_point_cap_refuses_only_what_the_condition_limit_would():
    # just past the cap, at the best-conditioned spacing tried (Chebyshev nodes), the
    # equilibrated system is already far past POLY_COND_MAX: the cap refuses nothing plannable
    from trajectory_planner.multipoint import POLY_COND_MAX, POLY_MAX_POINTS
    N = POLY_MAX_POINTS
    for nodes in (0.5 - 0.5 * np.cos(np.pi * np.arange(N) / (N - 1)), np.linspace(0, 1, N)):
        deg = N + 3
        k = np.arange(deg + 1)
        A = np.zeros((N + 4, deg + 1))
        A[:N] = nodes[:, None] ** k
        A[N, 1], A[N + 1, 2] = 1.0, 2.0
        A[N + 2, 1:], A[N + 3, 2:] = k[1:], k[2:] * (k[2:] - 1)
        A /= np.linalg.norm(A, axis=1)[:, None]
        A /= np.linalg.norm(A, axis=0)[None, :]
        assert np.linalg.cond(A) > 1e3 * POLY_COND_MAX


def test_quintic_via_accelerations_and_end_conditions():
    wps = [{'time': 0, 'positions': [0], 'velocities': [0.2], 'accelerations': [0.1]},
           {'time': 1, 'positions': [1], 'accelerations': [0.5]},
           {'time': 2, 'positions': [0], 'accelerations': [-0.3]}]
    tr = spec.plan_spec({'profile': 'quintic', 'waypoints': wps}).trajectory
    np.testing.assert_allclose(tr.acceleration([0.0, 1.0, 2.0 - 1e-12])[:, 0], [0.1, 0.5, -0.3],
                               atol=1e-9)
    assert tr.velocity(0.0)[0] == pytest.approx(0.2, abs=1e-12)


def test_guarded_true_uses_defaults():
    data = {'profile': 'cubic', 'guarded': True, 'limits': {'velocity': 1, 'acceleration': 1},
            'waypoints': [{'positions': [0]}, {'positions': [1]}]}
    tr = spec.plan_spec(data).trajectory
    assert tr.position(tr.tf)[0] == pytest.approx(1.0, abs=1e-12)
    assert tr.breakpoints.size >= 4            # three legs


def test_load_spec_sources(tmp_path, monkeypatch):
    import io
    assert spec.load_spec(TASK_B) is TASK_B
    monkeypatch.setattr('sys.stdin', io.StringIO(json.dumps(TASK_B)))
    assert spec.load_spec('-') == TASK_B
    path = write(tmp_path, TASK_B)
    assert spec.load_spec(path) == TASK_B


def test_a_profile_handler_adds_point_fields(capsys, tmp_path, monkeypatch):
    """A row of the profile table: a handler, its own fields, extra per-point data."""
    def handler(data, ctx):
        n = ctx.n_joints(default=2)
        ctx.joint_names(n)
        from trajectory_planner.profiles import cubic
        tr = cubic(np.zeros(n), np.ones(n), 0.0, spec.number(data['duration'], 'duration',
                                                             positive=True))
        return spec.PlanResult(tr, extra={'ee_position': lambda t: np.stack(
            [t, 2 * t, np.zeros_like(t)], axis=1)})

    monkeypatch.setitem(spec.PROFILES, 'test_path', spec.ProfileEntry(handler, ('duration',)))
    doc, _ = plan_json(capsys, tmp_path, {'profile': 'test_path', 'duration': 2},
                       '--at', '0.5,1')
    assert doc['points'][1]['ee_position'] == [1.0, 2.0, 0.0]
    rc, out, _ = run(capsys, tmp_path, {'profile': 'test_path', 'duration': 2},
                     '--at', '0.5', '--format', 'csv')
    header, row = out.strip().splitlines()
    assert header.endswith('ee_position_x,ee_position_y,ee_position_z')
    assert row.endswith('0.5,1.0,0.0')
    rc, _, err = run(capsys, tmp_path, {'profile': 'test_path', 'duration': 2,
                                        'waypoints': []})
    assert rc == 2 and 'error: waypoints: unknown field' in err
    rc, _, err = run(capsys, tmp_path, {'profile': 'test_path', 'duration': -1})
    assert rc == 2 and 'error: duration: must be positive' in err


def _profile_examples(tmp_path):
    """One small spec per profile of the table (the fourier one reads a CSV written here)."""
    t = np.arange(0.0, 6.0, 0.01)
    data = tmp_path / 'motion.csv'
    data.write_text('t,joint1\n' + ''.join(f'{a:.6f},{0.3 * np.sin(2 * PI * a / 2):.12f}\n'
                                           for a in t))
    two = [{'time': 0.0, 'positions': [0, 0]}, {'time': 2.0, 'positions': [1, -0.5]}]
    three = two + [{'time': 3.0, 'positions': [0.5, 0]}]
    lim = {'velocity': 2.0, 'acceleration': 4.0}
    lab = {'robot': 'lab_3dof', 'start': {'positions': [0.0, 1.2, 0.3]}, 'duration': 3.0}
    p0 = load_robot('lab_3dof').fk([0.0, 1.2, 0.3])[:3, 3]
    return {
        'cubic': {'waypoints': three},
        'quintic': {'waypoints': three},
        'sinusoidal': {'waypoints': two},
        'lspb': {'waypoints': three, 'limits': lim},
        'trapezoidal': {'waypoints': two, 'limits': lim},
        'spline': {'waypoints': three},
        'polynomial': {'waypoints': three},
        'scurve': {'waypoints': three, 'limits': dict(lim, jerk=40.0)},
        'line': dict(lab, goal={'positions': [0.2, 1.0, 0.4]}),
        'circle': dict(lab, center=[0.55, -0.48, 0.0], turns=0.25),
        'sinusoid_path': dict(lab, amplitude=[-0.05, 0.05, 0]),
        'cubic_path': dict(lab, xf=float(p0[0]) - 0.1, yf=float(p0[1]) + 0.05, slope0=0.5,
                           slopef=-1.0),
        'fourier': {'data': str(data), 'harmonics': 1, 'cycles': 1},
    }


def test_every_profile_in_the_table_plans_its_example(tmp_path):
    examples = _profile_examples(tmp_path)
    assert sorted(examples) == spec.known_profiles() == sorted(spec.PROFILES)
    for name, data in examples.items():
        res = spec.plan_spec(dict(data, profile=name))
        doc = spec.result_to_dict(res, spec.sample_times(res.trajectory, rate=10.0))
        assert doc['duration'] > 0 and len(doc['points']) >= 2, name
        assert np.isfinite(arrays(doc)[1]).all(), name


def test_unknown_profile_lists_every_profile_of_the_table():
    with pytest.raises(SpecError) as err:
        spec.plan_spec({'profile': 'circel'})
    text = str(err.value)
    assert text.startswith("profile: unknown profile 'circel' (did you mean 'circle'?)")
    assert text.endswith('known profiles: ' + ', '.join(sorted(spec.PROFILES)))


# ------------------------------------------------------------------------------------------------
# bad specs: exit 2, one stderr line that starts with the field path
# ------------------------------------------------------------------------------------------------

def with_(**changes):
    data = yaml.safe_load(yaml.safe_dump(TASK_B))
    for path, value in changes.items():
        keys = path.split('__')
        obj = data
        for k in keys[:-1]:
            obj = obj[int(k)] if k.isdigit() else obj[k]
        last = int(keys[-1]) if keys[-1].isdigit() else keys[-1]
        if value is DELETE:
            del obj[last]
        else:
            obj[last] = value
    return data


DELETE = object()
P2P = {'profile': 'lspb', 'joint_names': ['a', 'b'],
       'waypoints': [{'time': 0, 'positions': [0, 0]}, {'time': 2, 'positions': [1, -2]}]}

BAD = [
    (with_(waypoints__2__positions=[0, 1]), 'waypoints[2].positions',
     'expected 3 values, got 2'),
    (with_(waypoints__0__velocities=[0, 0, 0, 0]), 'waypoints[0].velocities',
     'expected 3 values, got 4'),
    (with_(joint_names=['a', 'b']), 'joint_names', 'expected 3 names, got 2'),
    (with_(joint_names=['a', 'b', 'a']), 'joint_names', "duplicate name 'a'"),
    (with_(waypoints__1__positions=[float('nan'), 0, 0]), 'waypoints[1].positions[0]',
     'must be finite'),
    (with_(waypoints__1__positions=['inf', 0, 0]), 'waypoints[1].positions[0]',
     'must be finite'),
    (with_(waypoints__1__time=float('inf')), 'waypoints[1].time', 'must be finite'),
    (with_(waypoints__1__positions=['abc', 0, 0]), 'waypoints[1].positions[0]',
     'expected a number'),
    (with_(waypoints__1__positions=[True, 0, 0]), 'waypoints[1].positions[0]',
     'expected a number'),
    (with_(waypoints__1__positions=3), 'waypoints[1].positions', 'expected a list'),
    (with_(waypoints__2__time=2.5), 'waypoints[2].time', 'times must increase'),
    (with_(waypoints__1__time=6.0), 'waypoints[2].time', 'times must increase'),
    (dict(P2P, waypoints=[{'time': 1, 'positions': [0, 0]}, {'time': 1, 'positions': [1, 1]}]),
     'waypoints[1].time', 'duration 0 s must be positive'),
    (dict(P2P, waypoints=[{'time': 1, 'positions': [0, 0]}, {'time': 0, 'positions': [1, 1]}]),
     'waypoints[1].time', 'duration -1 s must be positive'),
    (with_(waypoints__1__time=DELETE), 'waypoints[1].time', 'give a time for every waypoint'),
    (with_(waypoints__0__time=DELETE), 'waypoints[1].time', 'waypoints[0].time is not'),
    (with_(waypoints=[{'time': 0, 'positions': [0, 0, 0]}]), 'waypoints',
     'expected at least 2 waypoints, got 1'),
    (with_(waypoints={'a': 1}), 'waypoints', 'expected a list'),
    (with_(waypoints=5), 'waypoints', 'expected a list'),
    (with_(joint_names='joint1'), 'joint_names', 'expected a list of names'),
    (with_(joint_names=['a', '', 'c']), 'joint_names[1]', 'expected a non-empty name'),
    (with_(waypoints=DELETE), 'waypoints', 'missing'),
    (with_(waypoints__1=[1, 2, 3]), 'waypoints[1]', 'expected a mapping'),
    (with_(waypoints__1__positions=DELETE), 'waypoints[1].positions', 'missing'),
    (with_(profile='cubik'), 'profile', "unknown profile 'cubik' (did you mean 'cubic'?)"),
    (with_(profile='zigzag'), 'profile', "unknown profile 'zigzag'; known profiles: "),
    (with_(profile=DELETE), 'profile', 'missing; one of'),
    (dict(P2P, cruise_velocity=[2.0, 1.5]), 'cruise_velocity', '(0.5, 1]'),
    (dict(P2P, cruise_velocity=[0.4, 1.5]), 'cruise_velocity', 'feasible |V| per joint'),
    (dict(P2P, cruise_velocity=0.75), 'cruise_velocity', 'outside the feasible range'),
    (with_(limits={'velocity': [1, 0, 1], 'acceleration': 1}), 'limits.velocity[1]',
     'must be positive'),
    (with_(limits={'velocity': 1, 'acceleration': -2}), 'limits.acceleration',
     'must be positive'),
    (with_(limits={'velocity': [1, 1], 'acceleration': 2}), 'limits.velocity',
     'expected 3 values, got 2'),
    (with_(limits={'velocity': 'nan', 'acceleration': 2}), 'limits.velocity', 'must be finite'),
    (with_(limits={'velocity': 1, 'jerks': 2}), 'limits.jerks',
     "unknown field (did you mean 'jerk'?)"),
    # the heuristic cubic's acceleration steps by 4 pi / 25 at the via point: infinite jerk
    (with_(limits={'jerk': 2}), 'limits.jerk',
     'joint1 jerk is infinite: its acceleration steps by 0.502655 at t = 2.5 s (limit 2)'),
    (with_(limits=[1, 2]), 'limits', 'expected a mapping'),
    (with_(profle='cubic'), 'profle', "unknown field (did you mean 'profile'?)"),
    (with_(waypoints__0__velocity=[0, 0, 0]), 'waypoints[0].velocity',
     "unknown field (did you mean 'velocities'?)"),
    (with_(via_velocities='smooth'), 'via_velocities', "unknown value 'smooth'"),
    (with_(via_velocities='given'), 'waypoints[1].velocities', "'given'"),
    (with_(waypoints__1__velocities=[0, 0, 0]), 'waypoints[1].velocities',
     'set via_velocities: given'),
    (with_(waypoints__0__accelerations=[0, 0, 0]), 'waypoints[0].accelerations',
     'cannot prescribe accelerations'),
    (with_(profile='sinusoidal'), 'waypoints', 'point-to-point'),
    (with_(profile='lspb', waypoints__0__velocities=[1, 0, 0]), 'waypoints[0].velocities',
     'starts and ends at rest'),
    (with_(waypoints__0__time=DELETE, waypoints__1__time=DELETE, waypoints__2__time=DELETE),
     'limits', 'limit-driven timing'),
    (dict(P2P, profile='trapezoidal'), 'limits', 'needs velocity and acceleration limits'),
    (dict(P2P, profile='trapezoidal', limits={'velocity': 1, 'acceleration': 1}),
     'waypoints[1].time', 'shorter than the minimum'),
    (dict(P2P, waypoints=[{'positions': [0, 0]}, {'positions': [0, 0]}],
          limits={'velocity': 1, 'acceleration': 1}), 'waypoints[1].positions', 'no motion'),
    (dict(P2P, profile='cubic', waypoints=[{'positions': [0, 0], 'velocities': [0, 3]},
                                           {'positions': [1, 1]}],
          limits={'velocity': 1, 'acceleration': 1}), 'waypoints[0].velocities[1]',
     'exceeds the velocity limit 1 of b'),
    (with_(profile='lspb', via_velocities=DELETE, limits={'velocity': 9, 'acceleration': 0.1}),
     'limits.acceleration', 'blend acceleration'),
    (with_(profile='lspb', via_velocities=DELETE), 'limits', 'needs acceleration limits'),
    (with_(profile='lspb', via_velocities=DELETE, cruise_velocity=1), 'cruise_velocity',
     'for 2 waypoints'),
    (dict(P2P, cruise_velocity=1, waypoints=[{'positions': [0, 0]}, {'positions': [1, 1]}],
          limits={'velocity': 1, 'acceleration': 1}), 'cruise_velocity', 'needs waypoint times'),
    (with_(robot='lab_3dof', joint_names=['a', 'b']), 'joint_names', 'expected 3 names, got 2'),
    (with_(robot='no_such_robot'), 'robot', "unknown robot 'no_such_robot'"),
    (with_(robot=5), 'robot', 'expected a builtin robot name'),
    (with_(robot='lab_3dof', waypoints__1__positions=[4, 0, 0]), 'waypoints[1].positions[0]',
     'outside the position limits'),
    (dict(P2P, profile='cubic', guarded={'fraction': 0.7}), 'guarded', 'omit the waypoint'),
    (dict(P2P, profile='cubic', guarded={'fraction': 0.7}, waypoints=[
        {'positions': [0, 0]}, {'positions': [1, 1]}], limits={'velocity': 1, 'acceleration': 1}),
     'guarded.fraction', 'must be in [0, 0.5)'),
    (dict(P2P, profile='cubic', guarded={'slower': 0.2}, waypoints=[
        {'positions': [0, 0]}, {'positions': [1, 1]}]), 'guarded.slower', 'unknown field'),
    ('profile: cubic\nwaypoints: [\n  - {time: 0\n', 'spec', 'malformed YAML'),
    ('profile: cubic\nprofile: quintic\n', 'profile', 'given twice in the same mapping '
     '(lines 1 and 2)'),
    ('{"profile": "cubic", "waypoints": [], "profile": "x"}', 'profile', 'given twice'),
    ('profile: cubic\nwaypoints:\n  - {time: 0, time: 1, positions: [0]}\n', 'time',
     'given twice in the same mapping (line 3)'),
    ('[1, 2, 3]\n', 'spec', 'expected a mapping of fields'),
    ('', 'spec', 'is empty'),
]


@pytest.mark.parametrize('data, field, text', BAD, ids=[f'{i}-{b[1]}' for i, b in enumerate(BAD)])
def test_bad_spec_exits_2_with_one_line_naming_the_field(capsys, tmp_path, data, field, text):
    rc, out, err = run(capsys, tmp_path, data)
    assert rc == 2
    assert out == ''
    assert err.endswith('\n') and err.count('\n') == 1, err
    prefix = f'trajectory-planner plan: error: {field}: '
    assert err.startswith(prefix), err
    assert text in err, err


def test_missing_file(capsys, tmp_path):
    rc = cli.main(['plan', str(tmp_path / 'nope.yaml')])
    _, err = capsys.readouterr()
    assert rc == 2
    assert err == f'trajectory-planner plan: error: spec: file not found: {tmp_path}/nope.yaml\n'


@pytest.mark.parametrize('args, field, text', [
    (['--at', '1,x'], '--at[1]', 'expected a number'),
    (['--at', '1,nan'], '--at[1]', 'must be finite'),
    (['--at', ','], '--at', 'expected comma-separated times'),
    (['--rate', '0'], '--rate', 'must be a positive number'),
    (['--rate', '-5'], '--rate', 'must be a positive number'),
    (['--rate', 'inf'], '--rate', 'must be a positive number'),
    (['--rate', '1e7'], '--rate', 'would give 5e+07 samples'),
    (['--rate', '2.1e5'], '--rate', 'would give 1.05e+06 samples (at most 1e+06)'),
])
def test_bad_sampling_options(capsys, tmp_path, args, field, text):
    rc, out, err = run(capsys, tmp_path, TASK_B, *args)
    assert rc == 2 and out == ''
    assert err.startswith(f'trajectory-planner plan: error: {field}: ') and text in err, err
    assert err.count('\n') == 1


def test_spec_error_carries_the_field():
    with pytest.raises(SpecError) as info:
        spec.plan_spec(with_(waypoints__2__positions=[0, 1]))
    assert info.value.field == 'waypoints[2].positions'


def test_numbers_accept_pi_expressions_only():
    assert spec.number('-pi/4', 'x') == -PI / 4
    assert spec.number('2*(pi - 1)**2', 'x') == pytest.approx(2 * (PI - 1) ** 2)
    for bad in ('__import__("os")', 'pi.real', 'e', '1/0', '[1]'):
        with pytest.raises(SpecError):
            spec.number(bad, 'x')


def test_a_number_right_before_pi_multiplies_it():
    assert spec.number('2pi', 'x') == 2 * PI
    assert spec.number('-0.5pi', 'x') == -0.5 * PI
    assert spec.number('3 pi/4', 'x') == pytest.approx(3 * PI / 4)
    assert spec.number('1e-1tau', 'x') == pytest.approx(0.2 * PI)
    assert spec.number('.5pi*pi', 'x') == pytest.approx(0.5 * PI * PI)
    assert spec.vector(['2pi', 'pi/2', 1], 'q').tolist() == [2 * PI, PI / 2, 1.0]
    for bad in ('pi2', 'x2pi', '2pix', '2pi pi', 'pi 2'):
        with pytest.raises(SpecError):
            spec.number(bad, 'x')


# ------------------------------------------------------------------------------------------------
# properties: any mutation of a valid spec either plans or fails with a SpecError (never a crash)
# ------------------------------------------------------------------------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

JUNK = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True),
                 st.text(max_size=5), st.lists(st.floats(-2, 2), max_size=4),
                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, prefix + (i,))


BASES = [TASK_B, P2P, dict(P2P, profile='trapezoidal', waypoints=[
    {'positions': [0, 0]}, {'positions': [1, -1]}], limits={'velocity': 1, 'acceleration': 2})]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(base=st.sampled_from(BASES), pick=st.integers(0, 10 ** 6), junk=JUNK)
def test_mutated_specs_plan_or_raise_spec_error(base, pick, junk):
    data = yaml.safe_load(yaml.safe_dump(base))
    paths = [p for p in _paths(data) if p]
    path = paths[pick % len(paths)]
    obj = data
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = junk
    try:
        res = spec.plan_spec(data)
    except SpecError as exc:
        assert '\n' not in str(exc) and exc.field
        return
    t = np.linspace(res.trajectory.t0, res.trajectory.tf, 11)
    assert np.all(np.isfinite(res.trajectory.position(t)))


@settings(max_examples=40, deadline=None)
@given(profile=st.sampled_from(['cubic', 'quintic', 'spline', 'polynomial']),
       steps=st.lists(st.floats(0.2, 3.0), min_size=1, max_size=5),
       data=st.data())
def test_random_timed_specs_pass_through_their_waypoints(profile, steps, data):
    times = np.concatenate([[0.0], np.cumsum(steps)])
    q = data.draw(st.lists(st.lists(st.floats(-3, 3), min_size=2, max_size=2),
                           min_size=times.size, max_size=times.size))
    wps = [{'time': float(t), 'positions': p} for t, p in zip(times, q)]
    try:
        res = spec.plan_spec({'profile': profile, 'waypoints': wps})
    except SpecError as exc:
        # the single polynomial passes through its waypoints to 1e-9 or refuses
        assert profile == 'polynomial' and 'misses its' in str(exc)
        return
    np.testing.assert_allclose(res.trajectory.position(times), q, rtol=0, atol=1e-9)
    doc = spec.result_to_dict(res, times)
    assert [p['time_from_start'] for p in doc['points']] == times.tolist()



def test_position_limit_overshoot_between_waypoints(capsys, tmp_path):
    # joint1 passes 3.1 rad at t = 3 s moving at 0.5 rad/s and comes back to 3.0 at 8 s: the
    # second cubic (by hand: a2 = -0.212, a3 = 0.0216) peaks near 3.45 rad, over lab_3dof's pi
    data = {'robot': 'lab_3dof', 'profile': 'cubic', 'via_velocities': 'given',
            'waypoints': [{'time': 0, 'positions': [0, 0, 0]},
                          {'time': 3, 'positions': [3.1, 0, 0], 'velocities': [0.5, 0, 0]},
                          {'time': 8, 'positions': [3.0, 0, 0]}]}
    rc, out, err = run(capsys, tmp_path, data)
    assert rc == 2 and err.count('\n') == 1
    assert err.startswith('trajectory-planner plan: error: waypoints: joint1 reaches 3.4')
    assert 'outside its position limits [-3.14159, 3.14159]' in err
    rc, out, err = run(capsys, tmp_path, data, '--allow-violations', '--at', '2')
    assert rc == 0 and 'warning: waypoints: joint1 reaches' in err


@pytest.mark.parametrize('name', ['task_b', 'limits_goal', 'lspb_cruise', 'guarded_move',
                                  'via_spline_limits', 'via_time_optimal',
                                  'circle_time_optimal'])
def test_example_specs_plan_cleanly(capsys, name):
    rc = cli.main(['plan', f'config/{name}.yaml', '--rate', '200'])
    out, err = capsys.readouterr()
    assert rc == 0 and err == '', err
    doc = json.loads(out)
    t, q, qd, qdd = arrays(doc)
    assert t[0] == 0.0 and t[-1] == pytest.approx(doc['duration'], abs=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)     # all examples are rest to rest


def test_lspb_cruise_example_blend_times():
    tr = spec.plan_spec('config/lspb_cruise.yaml').trajectory
    # tb = T - |dq|/V: joint1 2 - 1/0.75 = 2/3, joint2 2 - 0.4/0.3 = 2/3; blend acc = V/tb
    np.testing.assert_allclose(tr.acceleration(0.3), [0.75 * 1.5, -0.3 * 1.5], rtol=1e-12)
    np.testing.assert_allclose(tr.velocity(1.0), [0.75, -0.3], rtol=1e-12)
    np.testing.assert_allclose(tr.acceleration(1.0), 0.0, atol=1e-12)


@pytest.mark.parametrize('profile', ['cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal',
                                     'spline', 'polynomial'])
def test_tiny_limits_one_line_error(capsys, tmp_path, profile):
    data = {'profile': profile, 'limits': {'velocity': 1e-300, 'acceleration': 1},
            'waypoints': [{'positions': [0]}, {'positions': [1]}]}
    rc, out, err = run(capsys, tmp_path, data)
    assert rc == 2 and out == '' and err.count('\n') == 1, err
    assert 'error: limits:' in err and 'too small for this move' in err


@pytest.mark.parametrize('positions, k', [([[0], [0]], 1), ([[0], [0], [0]], 1),
                                          ([[0], [1], [1], [2]], 2)])
def test_untimed_repeated_waypoint_refused_with_its_field(capsys, tmp_path, positions, k):
    for profile in ('cubic', 'spline', 'polynomial', 'quintic', 'lspb'):
        if profile not in ('cubic', 'quintic', 'lspb') and len(positions) == 2:
            continue
        data = {'profile': profile, 'limits': {'velocity': 1, 'acceleration': 1},
                'waypoints': [{'positions': p} for p in positions]}
        rc, out, err = run(capsys, tmp_path, data)
        assert rc == 2 and err.count('\n') == 1, err
        assert f'error: waypoints[{k}].positions: equal to waypoints[{k - 1}].positions' in err


@pytest.mark.parametrize('profile', ['cubic', 'trapezoidal'])
def test_cruise_velocity_on_other_profiles_is_reported(capsys, tmp_path, profile):
    data = dict(TASK_B, limits={'velocity': 2, 'acceleration': 2}, profile=profile,
                cruise_velocity=0.5)
    if profile != 'cubic':
        del data['via_velocities']
    doc, err = plan_json(capsys, tmp_path, data)
    assert 'warning: cruise_velocity: applies to the lspb profile only' in err
    assert f'not used by {profile}' in err


@pytest.mark.parametrize('extra, field, text', [
    ({'profile': 'spline', 'via_velocities': 'zero'}, 'via_velocities',
     'applies to the cubic and quintic profiles only, not spline'),
    ({'profile': 'lspb', 'via_velocities': 'heuristic'}, 'via_velocities', 'not lspb'),
    ({'profile': 'cubic', 'via_velocities': 'zero', 'waypoints': TASK_B['waypoints'][::2]},
     'via_velocities', 'no via points'),
])
def test_fields_a_profile_does_not_use_are_refused(capsys, tmp_path, extra, field, text):
    data = dict(TASK_B, limits={'velocity': 2, 'acceleration': 2})
    if 'via_velocities' not in extra:
        del data['via_velocities']
    data.update(extra)
    rc, out, err = run(capsys, tmp_path, data)
    assert rc == 2 and out == '' and err.count('\n') == 1, err
    assert f'error: {field}: ' in err and text in err, err


def test_position_limit_violation_reports_the_exact_extreme(capsys, tmp_path):
    # a clamped spline through 0, 3.1, 3.1 overshoots joint1's limit (pi) between waypoints;
    # the reported value and time are the exact extreme (checked against 1e6 samples)
    data = {'robot': 'lab_3dof', 'profile': 'spline', 'waypoints': [
        {'time': 0, 'positions': [0, 0, 0]}, {'time': 1, 'positions': [3.1, 0, 0]},
        {'time': 2, 'positions': [3.1, 0, 0.1]}]}
    res = spec.plan_spec(data, allow_violations=True)
    t = np.linspace(0, 2, 1_000_001)
    q = res.trajectory.position(t)[:, 0]
    text = [w for w in res.warnings if 'position limits' in w][0]
    value = float(text.split('reaches ')[1].split(' ')[0])
    when = float(text.split('at t = ')[1].split(' ')[0])
    assert value == pytest.approx(q.max(), abs=1e-5)      # printed with 6 significant digits
    assert when == pytest.approx(t[q.argmax()], abs=1e-5)
    rc, out, err = run(capsys, tmp_path, data)
    assert rc == 2 and err.count('\n') == 1       # the first problem (acceleration) is the error
