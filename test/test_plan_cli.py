"""`trajectory-planner plan` as a user runs it: a real subprocess, files and stdin."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PI = math.pi
CMD = [sys.executable, '-m', 'trajectory_planner.cli', 'plan']


def plan(*args, stdin=None):
    return subprocess.run(CMD + list(args), input=stdin, capture_output=True, text=True,
                          cwd=ROOT, timeout=60, env=dict(os.environ))


def test_task_b_file_at_times():
    r = plan('config/task_b.yaml', '--at', '0,1.25,2.5,5')
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    q = np.array([p['positions'] for p in doc['points']])
    # q_ab(1.25) = a2 t^2 + a3 t^3 with the lab's a2 = (-2pi/25, 6pi/25, 0),
    # a3 = (2pi/125, -8pi/125, 0)
    t = 1.25
    want = (np.array([-2 * PI / 25, 6 * PI / 25, 0]) * t ** 2
            + np.array([2 * PI / 125, -8 * PI / 125, 0]) * t ** 3)
    np.testing.assert_allclose(q[1], want, atol=1e-12)
    np.testing.assert_allclose(q[2], [-PI / 4, PI / 2, 0], atol=1e-12)
    np.testing.assert_allclose(q[3], [-PI / 2, PI / 4, 0], atol=1e-12)
    assert r.stderr == ''


def test_stdin_json_and_csv_output():
    spec = {'profile': 'quintic', 'joint_names': ['j'],
            'waypoints': [{'time': 0, 'positions': [0]}, {'time': 2, 'positions': [20]}]}
    r = plan('-', '--format', 'csv', '--rate', '2', stdin=json.dumps(spec))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0] == 't,j_q,j_qd,j_qdd'
    rows = np.array([[float(x) for x in ln.split(',')] for ln in lines[1:]])
    np.testing.assert_array_equal(rows[:, 0], [0, 0.5, 1, 1.5, 2])
    # the lecture's quintic 0 -> 20 in 2 s: q = 20 (10 s^3 - 15 s^4 + 6 s^5), s = t/2
    s = rows[:, 0] / 2
    np.testing.assert_allclose(rows[:, 1], 20 * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5),
                               atol=1e-12)
    assert rows[2, 2] == pytest.approx(20 * 15 / 8 / 2, rel=1e-12)   # peak 15/8 dq / T


def test_stdin_yaml():
    text = ('profile: sinusoidal\nwaypoints:\n  - {time: 0, positions: [0, 1]}\n'
            '  - {time: 1, positions: [pi, -1]}\n')
    r = plan('-', '--at', '0.5', stdin=text)
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)['points'][0]
    np.testing.assert_allclose(p['positions'], [PI / 2, 0.0], atol=1e-12)
    np.testing.assert_allclose(p['velocities'], [PI * PI / 2, -PI], atol=1e-12)


def test_bad_spec_one_line_exit_2():
    text = ('profile: cubic\nwaypoints:\n  - {time: 0, positions: [0, 0, 0]}\n'
            '  - {time: 1, positions: [1, 1, 1]}\n  - {time: 2, positions: [1, 2]}\n')
    r = plan('-', stdin=text)
    assert r.returncode == 2
    assert r.stdout == ''
    assert r.stderr == ('trajectory-planner plan: error: waypoints[2].positions: '
                        'expected 3 values, got 2\n')


def test_missing_file_and_unknown_profile():
    r = plan('does/not/exist.yaml')
    assert r.returncode == 2
    assert r.stderr == ('trajectory-planner plan: error: spec: file not found: '
                        'does/not/exist.yaml\n')
    r = plan('-', stdin='profile: jerk_limited\nwaypoints: []\n')
    assert r.returncode == 2 and r.stderr.count('\n') == 1
    assert r.stderr.startswith("trajectory-planner plan: error: profile: unknown profile "
                               "'jerk_limited'")
    for name in ('cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal', 'spline',
                 'polynomial'):
        assert name in r.stderr


def test_at_and_rate_are_exclusive():
    r = plan('config/task_b.yaml', '--at', '1', '--rate', '10')
    assert r.returncode == 2 and 'not allowed with argument' in r.stderr


def test_limits_goal_example_respects_limits():
    r = plan('config/limits_goal.yaml', '--rate', '1000')
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    qd = np.array([p['velocities'] for p in doc['points']])
    qdd = np.array([p['accelerations'] for p in doc['points']])
    assert np.all(np.abs(qd) <= np.array([1.0, 0.8, 1.5]) * (1 + 1e-9))
    assert np.all(np.abs(qdd) <= 2.0 * (1 + 1e-9))
    assert doc['duration'] == pytest.approx(PI / 2 + 0.5, rel=1e-12)


def test_negative_at_times_without_equals():
    # '--at -1,2' is a value, not an option (as fk's --q); before t0 the start state is held
    r = plan('config/task_b.yaml', '--at', '-1,-pi/4,2.5')
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    np.testing.assert_allclose([p['time_from_start'] for p in doc['points']],
                               [-1.0, -PI / 4, 2.5], atol=1e-12)
    np.testing.assert_allclose(doc['points'][0]['positions'], [0, 0, 0], atol=0)
    np.testing.assert_allclose(doc['points'][2]['positions'], [-PI / 4, PI / 2, 0], atol=1e-12)


def test_parser_imports_no_ros_for_offline_commands():
    code = ('import sys; from trajectory_planner import cli; cli.build_parser(["plan"]); '
            'cli.build_parser(["fk"]); print("rclpy" in sys.modules)')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, cwd=ROOT,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == 'False'


def test_a_broken_command_module_fails_loudly(monkeypatch):
    from trajectory_planner import cli
    monkeypatch.setitem(sys.modules, 'trajectory_planner.commands.info', None)  # import fails
    with pytest.raises(ImportError, match='trajectory_planner.commands.info'):
        cli.build_parser()
    assert cli.build_parser(['plan']).parse_args(['plan', 'x.yaml']).spec == 'x.yaml'
