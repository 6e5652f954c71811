"""Operational-space control on the simulated arm (offline, 1 kHz, no ROS)."""
import numpy as np
import pytest

from trajectory_planner import opspace, task_space
from trajectory_planner.control import ArmState, JointPD, JointSetpoint, SimArm
from trajectory_planner.errors import PlanningError
from trajectory_planner.kinematics import load_robot

Q_START = np.array([0.0, 1.2, 0.3])
CENTER = [0.55, -0.48, 0.0]
OFFSET = np.array([0.02, -0.02, 0.02])     # initial joint error (rad)


@pytest.fixture(scope='module')
def robot():
    return load_robot('lab_3dof')


@pytest.fixture(scope='module')
def circle_plan(robot):
    # one circle, LSPB: 1.6 rad/s cruise, blends of 1 s -> tf = 2 pi/1.6 + 1 = 4.93 s
    p0 = robot.fk(Q_START)[:3, 3]
    circ = task_space.CirclePath(CENTER, [0, 0, 1], p0, turns=1)
    return task_space.plan_path(robot, Q_START, circ, time_law='lspb', path_velocity=1.6,
                                path_acceleration=1.6, rate=200)


def test_kp_kv_sweep_error_falls_as_gains_grow(circle_plan):
    rows = []
    for kp in (25.0, 100.0, 400.0):
        kv = 2 * np.sqrt(kp)                          # critically damped
        res = opspace.simulate_task_tracking(circle_plan, kp, kv, q0_offset=OFFSET)
        late = res.error[res.t > 1.0].max()
        rows.append((kp, res.rms, res.max, late))
    rms = [r[1] for r in rows]
    late = [r[3] for r in rows]
    assert rms[0] > rms[1] > rms[2]
    assert late[0] > late[1] > late[2]
    # bound from the error dynamics e'' + kv e' + kp e = 0 (omega = sqrt(kp)):
    # e(t) = e0 (1 + w t) exp(-w t) -> at w = 20, t = 1 s: 21 e^-20 e0 ~ 1e-9 e0; the 1 kHz
    # zero-order hold adds a small steady error. 1e-5 m leaves a wide margin and still fails if
    # the feedforward (xdd_d, Jdot qd) were missing (that error is ~ |xdd| / kp ~ 1e-3 m).
    assert late[2] < 1e-5
    # the initial error is the same for all gains; RMS at kp=400 is a fraction of kp=25's
    assert rms[2] < 0.6 * rms[0]


def test_error_decays_like_the_critically_damped_closed_form(robot):
    # hold a fixed task target: x error obeys e'' + kv e' + kp e = 0 per task coordinate
    kp, kv = 100.0, 20.0
    ctrl = opspace.OperationalSpacePD(robot, kp, kv)
    target = ctrl.task_setpoint(Q_START)
    arm = SimArm(3, 1e-3, q0=Q_START + [0.01, -0.005, 0.008], controller=ctrl)
    x0 = ctrl.task_state(arm.q, arm.qd)[0]
    e0 = target.x - x0
    arm.command(target)
    t_check = 0.15
    for _ in range(int(round(t_check / 1e-3))):
        arm.step()
    e = target.x - ctrl.task_state(arm.q, arm.qd)[0]
    w = np.sqrt(kp)
    expected = e0 * (1 + w * t_check) * np.exp(-w * t_check)
    # discrete ZOH at 1 kHz vs continuous time: a few percent
    assert np.allclose(e, expected, rtol=0.05, atol=1e-6)


def test_tracking_without_initial_error_is_tight(circle_plan):
    res = opspace.simulate_task_tracking(circle_plan, 400.0, 40.0)
    assert res.max < 1e-5


def test_joint_setpoints_are_mapped_by_fk(robot, circle_plan):
    # the node streams joint setpoints; the operational controller maps them to the task space
    ctrl = opspace.make_controller('operational', robot, kp=400.0, kv=40.0)
    arm = SimArm.from_robot(robot, controller=ctrl, q0=Q_START)
    traj = circle_plan.trajectory
    t = np.arange(0, 2.0, 1e-3)
    ref = traj.sample_at(t)
    err = []
    for k in range(t.size - 1):
        arm.command((ref.q[k], ref.qd[k], ref.qdd[k]))
        arm.step()
        err.append(np.abs(arm.q - traj.position(t[k + 1])).max())
    assert max(err) < 1e-4
    sp = ctrl.task_setpoint(ref.q[500], ref.qd[500], ref.qdd[500])
    x, xd, _, _ = ctrl.task_state(ref.q[500], ref.qd[500])
    assert np.allclose(sp.x, x) and np.allclose(sp.xd, xd)
    # acceleration: finite difference of J qd along the trajectory
    h = 1e-5
    J = lambda tt: robot.jacobian(traj.position(tt))[[0, 1, 5]] @ traj.velocity(tt)  # noqa: E731
    fd = (J(0.5 + h) - J(0.5 - h)) / (2 * h)
    assert np.allclose(sp.xdd, fd, atol=1e-5)


def test_damped_inverse_bounded_at_a_singularity(robot):
    ctrl = opspace.OperationalSpacePD(robot, 400.0, 40.0)
    q_sing = np.array([0.3, 0.0, 0.2])                     # q2 = 0: links 1 and 2 stretched
    qdd = ctrl.command(ArmState(0.0, q_sing, np.zeros(3), np.zeros(3)),
                       opspace.TaskSetpoint(ctrl.task_state(q_sing, np.zeros(3))[0]
                                            + [0.01, 0.0, 0.0], np.zeros(3), np.zeros(3)))
    assert np.all(np.isfinite(qdd))
    assert ctrl.last_lambda > 0
    # gain of the DLS inverse is at most 1/(2 lambda) along the lost direction
    assert np.abs(qdd).max() < 400.0 * 0.01 / (2 * ctrl.last_lambda) * 1.01 + 1e-9


def test_make_controller_modes(robot):
    assert isinstance(opspace.make_controller('joint', kp=10.0, kv=2.0), JointPD)
    op = opspace.make_controller('operational', robot, kp=[100.0] * 3, kv=20.0)
    assert isinstance(op, opspace.OperationalSpacePD)
    op.kp, op.kv = 50.0, [10.0, 10.0, 10.0]                # the node assigns gains like this
    assert np.allclose(op.kp, 50.0)
    with pytest.raises(PlanningError, match='needs a robot'):
        opspace.make_controller('operational')
    with pytest.raises(PlanningError, match='control_mode'):
        opspace.make_controller('cartesian', robot)
    hold = op.hold_setpoint(ArmState(0.0, Q_START, np.zeros(3), np.zeros(3)))
    assert isinstance(hold, JointSetpoint)
    with pytest.raises(PlanningError, match='setpoint.x'):
        op.check_setpoint(opspace.TaskSetpoint([0.1, 0.2], None, None), 3)


def test_lab_circle_sweep_bound():
    """The lab's own motion (three turns, 2 pi/25 rad/s^2 to 2 pi/5 rad/s, 20 s) tracked from
    0.02 rad off: after the transient (t > 1 s) the error falls with the gains, and at kp = 400
    stays below 5e-6 m. Without the feedforward (xdd_d, Jdot qd) it would be about
    |xdd_d| / kp = r w^2 / kp = 0.143 (2 pi/5)^2 / 400 = 5.6e-4 m; the 1 kHz hold leaves about
    r w^3 dt / kp ~ 4e-7 m."""
    lab = task_space.lab_circle_plan(rate=100)
    assert lab.law.duration == pytest.approx(20.0)
    late = []
    for kp in (25.0, 400.0):
        res = opspace.simulate_task_tracking(lab, kp, 2 * np.sqrt(kp), q0_offset=OFFSET)
        late.append(res.error[res.t > 1.0].max())
    assert late[0] > 10 * late[1]
    assert late[1] < 5e-6
