"""plot: reading a run from a bag, the tracking numbers, and the PNG (no ROS graph needed).

The bag is written here with bag.BagWriter from messages whose values are known in closed form:
commands sample q = sin(t + j), the arm lags by a constant 0.01 rad, so the tracking error is
0.01 rad (up to the third-order remainder of the setpoint extrapolation, < 1e-6).
"""

import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('matplotlib')

from trajectory_planner.commands import plot  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
T0 = 100.0


def _stamp(msg, t):
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from trajectory_planner.bag import BagWriter

    path = tmp_path_factory.mktemp('plot') / 'run'
    w = BagWriter(str(path))
    for topic, type_name in (('/joint_command', 'trajectory_msgs/msg/JointTrajectory'),
                             ('/joint_states', 'sensor_msgs/msg/JointState'),
                             ('/ee_pose', 'geometry_msgs/msg/PoseStamped')):
        w.add_topic(topic, type_name)
    phase = np.arange(3.0)
    for k in range(301):                                    # commands at 100 Hz for 3 s
        t = k / 100.0
        m = JointTrajectory(joint_names=NAMES)
        _stamp(m, T0 + t)
        m.points = [JointTrajectoryPoint(positions=np.sin(t + phase).tolist(),
                                         velocities=np.cos(t + phase).tolist(),
                                         accelerations=(-np.sin(t + phase)).tolist())]
        w.write('/joint_command', serialize_message(m), int((T0 + t) * 1e9))
    for k in range(150):                                    # states at 50 Hz, 3 ms later
        t = k / 50.0 + 0.003
        # reversed name order: the reader must reorder by name
        m = JointState(name=NAMES[::-1],
                       position=(np.sin(t + phase) - 0.01)[::-1].tolist(),
                       velocity=np.cos(t + phase)[::-1].tolist())
        _stamp(m, T0 + t)
        w.write('/joint_states', serialize_message(m), int((T0 + t) * 1e9))
        p = PoseStamped()
        _stamp(p, T0 + t)
        p.pose.position.x, p.pose.position.y = float(np.cos(t)), float(np.sin(t))
        w.write('/ee_pose', serialize_message(p), int((T0 + t) * 1e9))
    w.close()
    return str(path)


def test_load_run_orders_joints_and_times(bag):
    run = plot.load_run(bag)
    assert run.joint_names == NAMES[::-1]                   # the first joint_states' order
    assert run.t0 == pytest.approx(T0)
    assert run.cmd_t.size == 301 and run.js_t.size == 150 and run.ee_xyz.shape == (150, 3)
    # column 0 is joint3 (phase 2) in both streams
    np.testing.assert_allclose(run.cmd_q[:, 0], np.sin(run.cmd_t + 2.0), atol=1e-9)
    np.testing.assert_allclose(run.js_q[:, 2], np.sin(run.js_t + 0.0) - 0.01, atol=1e-9)
    np.testing.assert_allclose(run.cmd_qdd[:, 1], -np.sin(run.cmd_t + 1.0), atol=1e-9)


def test_tracking_error_is_the_lag(bag):
    run = plot.load_run(bag)
    t, err, rms, mx = plot.tracking(run)
    assert t.size == 150                                    # all inside [0, 3] s
    np.testing.assert_allclose(err, 0.01, atol=1e-6)
    np.testing.assert_allclose(rms, 0.01, atol=1e-6)
    np.testing.assert_allclose(mx, 0.01, atol=1e-6)


def test_load_run_decodes_without_rclpy_serialization(bag, monkeypatch):
    a = plot.load_run(bag)
    monkeypatch.setitem(sys.modules, 'rclpy.serialization', None)    # import now fails
    b = plot.load_run(bag)
    for x, y in zip(a[1:10], b[1:10]):
        np.testing.assert_allclose(x, y)


def test_plot_writes_a_png(bag, tmp_path, capsys):
    out = tmp_path / 'fig.png'
    assert plot.run(SimpleNamespace(bag=bag, output=str(out))) == 0
    data = out.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 20000
    assert str(out) in capsys.readouterr().out


def test_plot_of_a_bag_without_joint_states_fails_with_a_message(tmp_path, capsys):
    from trajectory_planner.bag import BagWriter
    path = tmp_path / 'empty'
    w = BagWriter(str(path))
    w.add_topic('/goal', 'sensor_msgs/msg/JointState')
    w.close()
    assert plot.run(SimpleNamespace(bag=str(path), output=str(tmp_path / 'x.png'))) == 2
    assert 'no joint_states' in capsys.readouterr().err
    assert plot.run(SimpleNamespace(bag=str(tmp_path / 'nope'), output=None)) == 2


def test_commanded_and_actual_end_effector_from_the_robot(bag, tmp_path):
    from trajectory_planner.kinematics import load_robot
    robot = load_robot('lab_3dof')                 # joints joint1..3 (the bag has them reversed)
    run = plot.load_run(bag)
    phase = np.arange(3.0)
    q_cmd = np.sin(run.cmd_t[:, None] + phase)     # robot order, closed form
    np.testing.assert_allclose(plot.commanded_ee(run, robot),
                               robot.fk_batch(q_cmd)[:, :3, 3], atol=1e-9)
    t, e, rms, mx = plot.ee_tracking(run, robot)
    q = np.sin(t[:, None] + phase)
    expected = np.linalg.norm(robot.fk_batch(q)[:, :3, 3]
                              - robot.fk_batch(q - 0.01)[:, :3, 3], axis=1)
    np.testing.assert_allclose(e, expected, atol=1e-6)
    assert rms == pytest.approx(np.sqrt(np.mean(expected ** 2)), abs=1e-6)
    assert mx == pytest.approx(expected.max(), abs=1e-6) and mx > 1e-3
    out = tmp_path / 'ee.png'
    assert plot.run(SimpleNamespace(bag=bag, output=str(out), robot='lab_3dof')) == 0
    assert plot.commanded_ee(run._replace(joint_names=['a', 'b', 'c']), robot) is None


def _limit_lines(ax):
    """The constant levels of an axes' horizontal lines (axhline: two equal y values)."""
    return sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines()
                  if len(ln.get_ydata()) == 2 and ln.get_ydata()[0] == ln.get_ydata()[1])


def test_every_derivative_plot_has_the_limits_and_jerk_its_row(bag, tmp_path):
    from trajectory_planner.kinematics import robot_from_dict
    # different limits per joint, so that a limit drawn on the wrong joint's plot shows
    joints = [{'name': n, 'alpha': 0.0, 'a': 0.3, 'd': 0.0,
               'limits': {'velocity': v, 'acceleration': a, 'jerk': j}}
              for n, v, a, j in zip(NAMES, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (10, 20, 30))]
    robot = robot_from_dict({'name': 'lim', 'convention': 'modified', 'joints': joints})
    run = plot.load_run(bag)
    fig = plot.run_figure(run, robot=robot)
    axes = [ax for ax in fig.axes if ax.get_ylabel()]
    by_label = {}
    for ax in axes:
        by_label.setdefault(ax.get_ylabel(), []).append(ax)
    # columns in the run's order (the first joint_states': reversed), each with its own limits
    columns = [ax.get_title() for ax in by_label['q [rad]']]
    assert columns == run.joint_names == NAMES[::-1]
    for label, limits in (('qd [rad/s]', (1.0, 2.0, 3.0)), ('qdd [rad/s$^2$]', (4.0, 5.0, 6.0)),
                          ('jerk [rad/s$^3$]', (10.0, 20.0, 30.0))):
        assert len(by_label[label]) == 3, label
        for ax, name in zip(by_label[label], columns):
            lim = limits[NAMES.index(name)]
            assert _limit_lines(ax) == [-lim, lim], (label, name)
    assert _limit_lines(by_label['q [rad]'][0]) == []
    # the commanded jerk: finite differences of qdd = -sin(t + j), i.e. -cos at the midpoints
    t, jerk = plot.commanded_jerk(run)
    phase = np.array([NAMES.index(n) for n in run.joint_names], dtype=float)
    np.testing.assert_allclose(jerk, -np.cos(t[:, None] + phase), atol=1e-4)
    line = by_label['jerk [rad/s$^3$]'][1].get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), jerk[:, 1])
    # a robot without jerk limits (lab_3dof without them): no jerk row, limit lines still
    joints = [dict(j, limits={k: v for k, v in j['limits'].items() if k != 'jerk'})
              for j in joints]
    robot = robot_from_dict({'name': 'lim', 'convention': 'modified', 'joints': joints})
    fig = plot.run_figure(run, robot=robot)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert 'jerk [rad/s$^3$]' not in labels and labels.count('qdd [rad/s$^2$]') == 3
    assert all(_limit_lines(ax) for ax in fig.axes if ax.get_ylabel() == 'qd [rad/s]')
    # without a robot: no limits to draw
    fig = plot.run_figure(run)
    assert not any(_limit_lines(ax) for ax in fig.axes)


# -- a run of two plans: an LSPB of joint1 (the base turns: the end effector circles the base
# axis), then a cubic of joint2; joint_states from 0.5 s before the first plan, and a stale
# latched plan from before the recording -----------------------------------------------------
START = 200.5                     # bag time of the first plan's start
Q0, QF, V, TF = 0.0, 7.0, 2.43, 4.0             # 7 rad: more than one turn of the base
TB = (Q0 - QF + V * TF) / V                      # the lecture's blend time, 1.1193 s
CUBIC_T, CUBIC_DQ, PLAN2 = 1.0, -0.3, 5.0        # joint2 1.2 -> 0.9 in 1 s, 5 s after plan 1
REST = np.array([0.0, 1.2, 0.3])


def _motion(t):
    """q, qd, qdd (N, 3) of the two plans at run times t (s from the first plan's start)."""
    a = V / TB
    q = np.tile(REST, (len(t), 1)).astype(float)
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    tc = np.clip(t, 0.0, TF)
    q[:, 0] = np.where(tc < TB, 0.5 * a * tc ** 2, np.where(
        tc < TF - TB, 0.5 * a * TB ** 2 + V * (tc - TB), QF - 0.5 * a * (TF - tc) ** 2))
    inside = (t >= 0) & (t <= TF)
    qd[:, 0] = np.where(inside, np.where(tc < TB, a * tc, np.where(tc < TF - TB, V,
                                                                   a * (TF - tc))), 0.0)
    qdd[:, 0] = np.where(inside, np.where(tc < TB, a, np.where(tc < TF - TB, 0.0, -a)), 0.0)
    s = np.clip((t - PLAN2) / CUBIC_T, 0.0, 1.0)               # cubic: 3 s^2 - 2 s^3
    on = (t >= PLAN2) & (t <= PLAN2 + CUBIC_T)
    q[:, 1] = REST[1] + CUBIC_DQ * (3 * s ** 2 - 2 * s ** 3)
    qd[:, 1] = np.where(on, CUBIC_DQ * (6 * s - 6 * s ** 2) / CUBIC_T, 0.0)
    qdd[:, 1] = np.where(on, CUBIC_DQ * (6 - 12 * s) / CUBIC_T ** 2, 0.0)
    return q, qd, qdd


@pytest.fixture(scope='module')
def plans_bag(tmp_path_factory):
    from builtin_interfaces.msg import Duration
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from trajectory_planner.bag import BagWriter

    path = tmp_path_factory.mktemp('plans') / 'run'
    w = BagWriter(str(path))
    for topic, type_name in (('/planned_trajectory', 'trajectory_msgs/msg/JointTrajectory'),
                             ('/joint_command', 'trajectory_msgs/msg/JointTrajectory'),
                             ('/joint_states', 'sensor_msgs/msg/JointState')):
        w.add_topic(topic, type_name)
    # the first: a latched plan of before the recording, over before its first joint_states
    for start, tf in ((-30.0, 1.0), (0.0, TF), (PLAN2, CUBIC_T)):
        m = JointTrajectory(joint_names=NAMES)
        _stamp(m, START + start)
        tfs = np.linspace(0.0, tf, int(round(tf * 100)) + 1)
        q, qd, qdd = _motion(start + tfs)
        for k, x in enumerate(tfs):
            ns = int(round(x * 1e9))
            m.points.append(JointTrajectoryPoint(
                positions=q[k].tolist(), velocities=qd[k].tolist(),
                accelerations=qdd[k].tolist(),
                time_from_start=Duration(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)))
        w.write('/planned_trajectory', serialize_message(m), int((START + start) * 1e9))
    t = np.arange(-50, 651) / 100.0                  # 100 Hz from 0.5 s before plan 1
    q, qd, qdd = _motion(t)
    for k, x in enumerate(t):
        stamp = int(round((START + x) * 1e9))
        if x >= 0:
            m = JointTrajectory(joint_names=NAMES)
            _stamp(m, START + x)
            m.points = [JointTrajectoryPoint(positions=q[k].tolist(), velocities=qd[k].tolist(),
                                             accelerations=qdd[k].tolist())]
            w.write('/joint_command', serialize_message(m), stamp)
        m = JointState(name=NAMES, position=q[k].tolist(), velocity=qd[k].tolist())
        _stamp(m, START + x)
        w.write('/joint_states', serialize_message(m), stamp)
    w.close()
    return str(path)


def _vlines(ax, gid):
    return sorted(float(ln.get_xdata()[0]) for ln in ax.get_lines() if ln.get_gid() == gid)


def test_time_from_the_first_plan_and_its_samples(plans_bag):
    run = plot.load_run(plans_bag)
    # not the first joint_states, nor the latched plan of before the recording
    assert run.t0 == pytest.approx(START, abs=1e-6) and len(run.plans) == 2
    assert run.js_t[0] == pytest.approx(-0.5, abs=1e-6) and run.cmd_t[0] == pytest.approx(0.0)
    assert [p.start for p in run.plans] == pytest.approx([0.0, PLAN2], abs=1e-6)
    assert [p.duration for p in run.plans] == pytest.approx([TF, CUBIC_T], abs=1e-12)
    p = run.plans[0]
    q, qd, qdd = _motion(p.t)
    np.testing.assert_allclose(p.q, q, atol=1e-12)
    np.testing.assert_allclose(p.qd, qd, atol=1e-12)
    np.testing.assert_allclose(p.qdd, qdd, atol=1e-12)


def test_switching_times_and_plan_starts_are_marked(plans_bag):
    from trajectory_planner.kinematics import load_robot
    run = plot.load_run(plans_bag)
    fig = plot.run_figure(run, robot=load_robot('lab_3dof'))
    columns = {}
    for ax in fig.axes:
        if ax.get_subplotspec().colspan.start < 3:
            columns.setdefault(ax.get_subplotspec().colspan.start, []).append(ax)
    assert [len(c) for c in columns.values()] == [5, 5, 5]   # q, qd, qdd, jerk, error
    for j, axes in columns.items():
        for ax in axes:
            # joint1's LSPB: the lecture's t_b and t_f - t_b; joint2's cubic: no switch
            assert _vlines(ax, 'switch') == (pytest.approx([TB, TF - TB], abs=1e-6) if j == 0
                                             else []), (j, ax.get_ylabel())
            assert _vlines(ax, 'plan_start') == pytest.approx([0.0, PLAN2], abs=1e-6)
            lo, hi = ax.get_xlim()
            assert lo < 0.0 and hi > PLAN2 + CUBIC_T and lo > -0.5  # the motion, not the idle
    q_ax = columns[0][0]
    texts = [t.get_text() for t in q_ax.texts]
    assert f'$t_b$ = {TB:.3f} s' in texts and f'$t_f - t_b$ = {TF - TB:.3f} s' in texts
    assert 'plan 1' in texts and 'plan 2' in texts
    assert columns[0][-1].get_xlabel() == 't [s] from the start of plan 1'
    assert not any(ax.get_legend() for ax in fig.axes) and len(fig.legends) == 1


def test_the_circle_angle_panel(plans_bag):
    from trajectory_planner.kinematics import load_robot
    robot = load_robot('lab_3dof')
    run = plot.load_run(plans_bag)
    (cp,) = plot.circle_plans(run, robot)          # the base turn; joint2's cubic is no circle
    assert cp.index == 0
    # the base joint turns the EE about the base z axis: theta is joint1's angle
    np.testing.assert_allclose(cp.normal, [0.0, 0.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(cp.center[:2], [0.0, 0.0], atol=1e-9)
    x = robot.fk(REST)[:3, 3]
    assert cp.radius == pytest.approx(np.hypot(x[0], x[1]), abs=1e-9)
    q, qd, _ = _motion(cp.t)
    np.testing.assert_allclose(cp.theta, q[:, 0], atol=1e-9)
    np.testing.assert_allclose(cp.theta_dot, qd[:, 0], atol=1e-9)
    np.testing.assert_allclose(cp.switches, [TB, TF - TB], atol=1e-6)
    on = (run.js_t >= 0) & (run.js_t <= TF)
    np.testing.assert_allclose(cp.js_theta, run.js_q[on, 0], atol=1e-9)
    fig = plot.run_figure(run, robot=robot)
    (ax,) = [a for a in fig.axes if a.get_ylabel() == 'theta [rad]']
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), q[:, 0], atol=1e-9)
    assert _vlines(ax, 'switch') == pytest.approx([TB, TF - TB], abs=1e-6)
    assert {t.get_text() for t in ax.texts} == {f'$t_b$ = {TB:.3f} s',
                                                f'$t_f - t_b$ = {TF - TB:.3f} s'}
    (rate,) = [a for a in fig.axes if a.get_ylabel() == 'theta rate [rad/s]']
    assert _vlines(rate, 'switch') == pytest.approx([TB, TF - TB], abs=1e-6)
    # without a robot there is no FK, hence no circle
    assert plot.circle_plans(run, None) == []


@pytest.mark.parametrize('which', ['plans', 'sine', 'closed'])
def test_nothing_clipped_and_markers_on_top(which, plans_bag, bag):
    from trajectory_planner.kinematics import load_robot
    run = plot.load_run(plans_bag if which == 'plans' else bag)
    if which == 'closed':                                   # the EE ends where it started
        run = run._replace(ee_xyz=np.vstack((run.ee_xyz[:-1], run.ee_xyz[:1])))
    title = 'a long title ' * 30                                  # wrapped to the figure
    fig = plot.run_figure(run, title=title, robot=load_robot('lab_3dof'))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    inside = [ax.get_tightbbox(renderer) for ax in fig.axes]          # titles, labels, ticks
    inside += [a.get_window_extent(renderer) for a in fig.legends + fig.texts]
    for b in inside:
        assert (b.x0 >= box.x0 - 0.5 and b.y0 >= box.y0 - 0.5 and b.x1 <= box.x1 + 0.5
                and b.y1 <= box.y1 + 0.5), (b, box)
    # the legend covers no plot
    legend = fig.legends[0].get_window_extent(renderer)
    assert not any(legend.overlaps(ax.get_window_extent(renderer)) for ax in fig.axes)
    # the end-effector panel's markers are drawn above its lines and inside its view
    (ee,) = [ax for ax in fig.axes if ax.get_xlabel() == 'x [m]']
    markers = [ln for ln in ee.get_lines() if ln.get_linestyle() == 'None']
    lines = [ln for ln in ee.get_lines() if ln.get_linestyle() != 'None']
    assert len(markers) >= 2 and lines
    assert min(m.get_zorder() for m in markers) > max(ln.get_zorder() for ln in lines)
    (x0, x1), (y0, y1) = ee.get_xlim(), ee.get_ylim()
    for m in markers:
        assert x0 < m.get_xdata()[0] < x1 and y0 < m.get_ydata()[0] < y1
    # of two markers on one point (a closed path's start and end) the one drawn last is hollow
    same = 0
    for k, upper in enumerate(markers):
        for lower in markers[:k]:
            if np.allclose([upper.get_xdata()[0], upper.get_ydata()[0]],
                           [lower.get_xdata()[0], lower.get_ydata()[0]], atol=1e-3):
                assert upper.get_markerfacecolor() == 'none', upper.get_marker()
                same += 1
    assert same == (which == 'closed')


def test_measured_peaks_and_stream_warnings_of_a_synthetic_run():
    from trajectory_planner.commands.plot import Run, measured_peaks, stream_warnings
    # joint_states at 100 Hz with qd = 0.5 sin(2 t) (qdd = cos(2 t): peak 1), a gap from
    # 0.99 s to 1.15 s (160 ms)
    t = np.arange(0.0, 3.0, 0.01)
    t = t[(t < 1.0) | (t > 1.145)]
    qd = np.stack([0.5 * np.sin(2 * t), np.zeros_like(t)], axis=1)
    run = Run(['a', 'b'], t, np.zeros((t.size, 2)), np.zeros((t.size, 2)),
              np.zeros((t.size, 2)), t, np.zeros((t.size, 2)), qd, np.empty(0),
              np.empty((0, 3)), [], 0.0)
    v, a = measured_peaks(run)
    assert abs(v[0] - 0.5) < 1e-3 and v[1] == 0.0
    # finite differences of a smooth qd: within the true peak (mean value theorem), and close
    assert 0.99 < a[0] <= 1.0 and a[1] == 0.0
    v, _ = measured_peaks(run, 0.0, 0.5)            # 0.5 sin(1) at t = 0.5
    assert abs(v[0] - 0.5 * np.sin(1.0)) < 1e-3
    lines = stream_warnings(run, [6e-3, 1e-3])
    assert lines[0] == 'WARNING: a tracked 6.0 mrad off (above 5 mrad)'
    assert lines[1] == ('WARNING: gap of 160 ms in joint_states at 0.99 s (median interval '
                        '10.0 ms)')
    assert len(lines) == 3 and lines[2].startswith('WARNING: gap of 160 ms in commanded'), lines
