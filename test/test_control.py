"""SimArm and JointPD: convergence, tracking, limits, deceleration (numbers from closed forms)."""
import numpy as np
import pytest

from trajectory_planner.control import (
    ACCELERATION_LIMIT,
    DECELERATE,
    POSITION_LIMIT,
    REST,
    TRACK,
    VELOCITY_LIMIT,
    Controller,
    JointPD,
    JointSetpoint,
    SimArm,
    critically_damped_gains,
    describe_limits,
)
from trajectory_planner.errors import LimitError, PlanningError
from trajectory_planner.trajectory import Trajectory


def quintic_traj(q0, qf, T):
    """Rest-to-rest quintic, coefficients from the boundary conditions (10, -15, 6)."""
    q0, qf = np.asarray(q0, float), np.asarray(qf, float)
    d = qf - q0
    c = np.zeros((6, q0.size))
    c[0], c[3], c[4], c[5] = q0, 10 * d / T ** 3, -15 * d / T ** 4, 6 * d / T ** 5
    return Trajectory.from_power_coeffs([0.0, T], c)


def test_pd_step_response_matches_critically_damped_closed_form():
    omega = 20.0
    kp, kv = critically_damped_gains(omega)
    assert kp == pytest.approx(400.0) and kv == pytest.approx(40.0)
    dt = 1e-4
    arm = SimArm(2, dt, controller=JointPD(kp, kv))
    e0 = np.array([0.3, -0.2])
    arm.command((e0, None, None))
    steps = 2000
    err = np.empty((steps, 2))
    for k in range(steps):
        arm.step()
        err[k] = e0 - arm.q
    t = dt * np.arange(1, steps + 1)[:, None]
    # e'' + 2w e' + w^2 e = 0, e(0) = e0, e'(0) = 0  =>  e = e0 (1 + w t) exp(-w t)
    expected = e0 * (1 + omega * t) * np.exp(-omega * t)
    assert np.max(np.abs(err - expected)) < 2e-3 * np.max(np.abs(e0))
    assert np.all(err * np.sign(e0) > 0)   # critically damped: no overshoot


def test_per_joint_gains_give_per_joint_dynamics():
    # joint 0 stiff, joint 1 zero gains: joint 1 must not move at all
    arm = SimArm(2, 1e-3, controller=JointPD([400.0, 0.0], [40.0, 0.0]))
    arm.command(([0.1, 0.1], None, None))
    for _ in range(500):
        arm.step()
    assert arm.q[0] == pytest.approx(0.1, abs=1e-4)
    assert arm.q[1] == 0.0


def test_feedforward_tracking_is_exact_with_zero_initial_error():
    T = 2.0
    traj = quintic_traj([0.0, 0.5, -0.3], [1.0, -0.5, 0.4], T)
    arm = SimArm(3, 1e-3, q0=traj.position(0.0))
    t, Q, QD, QDD, F = arm.track(traj)
    ref = traj.sample_at(t)
    err = np.max(np.abs(Q - ref.q))
    # the only error left is the zero-order hold of qdd_d(t_k) over each step: O(dt)
    assert err < 1e-5
    assert np.max(np.abs(QD - ref.qd)) < 1e-4
    assert not F.any()
    arm_fine = SimArm(3, 0.5e-3, q0=traj.position(0.0))
    t2, Q2 = arm_fine.track(traj)[:2]
    err2 = np.max(np.abs(Q2 - traj.position(t2)))
    assert 0.4 < err2 / err < 0.6
    # without feed-forward (qdd_d = qd_d = 0) the same gains lag far behind midway
    mid = t.size // 2
    arm3 = SimArm(3, 1e-3, q0=traj.position(0.0))
    for k in range(mid):
        arm3.command((ref.q[k], None, None))
        arm3.step()
    assert np.max(np.abs(arm3.q - ref.q[mid])) > 1000 * max(err, 1e-9)   # ... but lags midway


def test_acceleration_and_velocity_limits_are_never_exceeded_and_reported():
    amax = np.array([4.0, 2.0])
    vmax = np.array([1.0, 0.5])
    dt = 1e-3
    arm = SimArm(2, dt, velocity_limits=vmax, acceleration_limits=amax,
                 controller=JointPD(1e4, 200.0))
    arm.command(([2.0, -2.0], None, None))
    qd, flags = [arm.qd.copy()], []
    qdd = []
    for _ in range(6000):   # joint 1 needs 2 / 0.5 + 0.5 / 2 = 4.25 s
        r = arm.step()
        qd.append(arm.qd.copy())
        qdd.append(arm.qdd.copy())
        flags.append(r.flags)
    qd, qdd, flags = np.array(qd), np.array(qdd), np.array(flags)
    assert np.all(np.abs(qdd) <= amax + 1e-12)
    assert np.all(np.abs(np.diff(qd, axis=0)) / dt <= amax + 1e-9)
    assert np.all(np.abs(qd) <= vmax + 1e-12)
    assert (flags[:10] & ACCELERATION_LIMIT).all()        # a step command saturates at once
    assert (flags & VELOCITY_LIMIT).any(axis=0).all()     # both joints reach cruise speed
    assert np.abs(qd).max(axis=0) == pytest.approx(vmax)
    # a bang-coast-bang move to the target: arrives, at rest
    assert arm.q == pytest.approx([2.0, -2.0], abs=1e-3)
    assert np.abs(arm.qd).max() < 1e-3


def test_position_limit_brakes_within_acceleration_limit():
    amax, dt = 4.0, 1e-3
    arm = SimArm(1, dt, position_limits=[[-1.0, 1.0]], velocity_limits=2.0,
                 acceleration_limits=amax, controller=JointPD(1e4, 200.0))
    arm.command(([5.0], None, None))   # beyond the limit (the core does not reject, it enforces)
    q, qd, pos_flag = [], [0.0], False
    for _ in range(3000):
        r = arm.step()
        q.append(arm.q[0])
        qd.append(arm.qd[0])
        pos_flag |= bool(r.flags[0] & POSITION_LIMIT)
    q, qd = np.array(q), np.array(qd)
    assert q.max() <= 1.0
    assert q[-1] == pytest.approx(1.0, abs=1e-3)
    assert pos_flag
    # braking along the discrete envelope never needs more than a_max
    assert np.max(np.abs(np.diff(qd))) / dt <= amax + 1e-6


def test_decelerate_to_rest_at_the_acceleration_limit():
    amax = np.array([4.0, 2.0, 1.0])
    dt = 1e-3
    arm = SimArm(3, dt, velocity_limits=3.0, acceleration_limits=amax)
    v0 = np.array([1.5, -1.0, 0.3])
    arm.reset(q=[0.0, 0.0, 0.0], qd=v0)
    assert arm.mode == DECELERATE
    stopped_at, qd_hist = None, [v0]
    for k in range(2000):
        r = arm.step()
        qd_hist.append(arm.qd.copy())
        if r.stopped:
            assert stopped_at is None
            stopped_at = k + 1
    qd_hist = np.array(qd_hist)
    # all joints at rest after max(|v0| / amax) = 0.375 s; each joint brakes at exactly amax
    assert stopped_at == int(np.ceil(np.max(np.abs(v0) / amax) / dt - 1e-9))
    assert np.all(np.abs(np.diff(qd_hist, axis=0)) / dt <= amax + 1e-9)
    # braking distance v^2 / (2 a), to within one step of travel
    assert np.all(np.abs(arm.q - np.sign(v0) * v0 ** 2 / (2 * amax)) <= np.abs(v0) * dt)
    assert arm.mode == REST and not arm.qd.any()
    q_rest = arm.q.copy()
    for _ in range(100):
        arm.step()
    assert arm.q == pytest.approx(q_rest, abs=1e-12)


def test_decelerate_from_tracking_then_resume():
    arm = SimArm(1, 1e-3, acceleration_limits=2.0)
    arm.command(([0.0], [1.0], [0.0]))     # a moving setpoint
    for _ in range(200):
        arm.step()
    assert arm.mode == TRACK and arm.qd[0] > 0.3
    arm.decelerate()
    n = 0
    while arm.mode != REST:
        arm.step()
        n += 1
        assert n < 2000
    arm.command(([0.2], None, None))
    assert arm.mode == TRACK


def test_bad_setpoints_are_rejected_and_the_old_one_kept():
    arm = SimArm(2, 1e-3)
    arm.command(([0.1, 0.2], None, None))
    good = arm.setpoint
    with pytest.raises(PlanningError, match='positions: expected 2'):
        arm.command(([0.1], None, None))
    with pytest.raises(PlanningError, match=r'velocities\[1\]: not finite'):
        arm.command(([0.1, 0.2], [0.0, np.nan], None))
    assert arm.setpoint is good
    with pytest.raises(LimitError):
        SimArm(2, 1e-3, velocity_limits=[1.0, -1.0])
    with pytest.raises(LimitError):
        SimArm(2, 0.0)
    with pytest.raises(LimitError, match='outside the position limits'):
        SimArm(1, 1e-3, position_limits=[[0.0, 1.0]], q0=[2.0])


def test_reset_restores_initial_state():
    arm = SimArm(2, 1e-3, q0=[0.1, -0.1])
    arm.command(([1.0, 1.0], None, None))
    for _ in range(100):
        arm.step()
    arm.reset()
    assert arm.t == 0.0 and arm.q.tolist() == [0.1, -0.1] and not arm.qd.any()
    assert arm.mode == REST


def test_describe_limits():
    flags = np.array([0, VELOCITY_LIMIT | ACCELERATION_LIMIT, POSITION_LIMIT], dtype=np.uint8)
    assert describe_limits(flags, ['a', 'b', 'c']) == 'b: velocity, acceleration; c: position'


def test_custom_controller_plugs_in():
    class ConstantAccel(Controller):
        def command(self, state, setpoint):
            return np.full_like(state.q, setpoint)

        def hold_setpoint(self, state):
            return 0.0

    arm = SimArm(2, 1e-3)
    arm.set_controller(ConstantAccel(), setpoint=1.0)
    for _ in range(1000):
        arm.step()
    # q = a t^2 / 2 exactly under a zero-order hold
    assert arm.q == pytest.approx([0.5, 0.5], rel=1e-12)
    assert isinstance(JointPD().hold_setpoint(arm.state), JointSetpoint)


def test_non_finite_controller_output_decelerates():
    class Broken(Controller):
        def command(self, state, setpoint):
            return np.full_like(state.q, np.nan)

        def hold_setpoint(self, state):
            return None

    arm = SimArm(1, 1e-3, acceleration_limits=2.0, qd0=[1.0])
    arm.mode = TRACK
    arm.set_controller(Broken(), setpoint=0.0)
    r = arm.step()
    assert r.fault and 'Broken returned [nan]' in r.fault and r.mode == DECELERATE
    assert arm.qd[0] == pytest.approx(1.0 - 2.0e-3)      # braking at a_max, state finite
    results = [arm.step() for _ in range(600)]
    assert sum(r.stopped for r in results) == 1 and not any(r.fault for r in results)
    q_rest = arm.q.copy()
    assert arm.mode == REST and arm.fault and not arm.qd.any()
    assert arm.q == pytest.approx(q_rest)    # stays put without calling the controller

    class Raising(JointPD):
        def command(self, state, setpoint):
            raise RuntimeError('boom')

    arm.set_controller(Raising(), setpoint=([0.0], None, None))
    assert arm.fault is None
    assert "Raising raised RuntimeError('boom')" in arm.step().fault


# -- why sim_arm hit its acceleration limit at trapezoid corners, and the S-curve does not ----
def _corner_run(traj, amax, feed):
    """Track ``traj`` with sim_arm's gains (kp 400, kv 40) at 1 kHz within ``amax``; ``feed(k)``
    is the setpoint of step k. Returns (times of the steps the acceleration limit bound, peak
    |PD term| = |qdd_cmd - qdd_d|)."""
    arm = SimArm(traj.n_joints, 1e-3, acceleration_limits=amax, q0=traj.position(traj.t0),
                 controller=JointPD(400.0, 40.0))
    hits, pd = [], 0.0
    for k in range(int(round((traj.duration + 0.5) / 1e-3))):
        arm.command(feed(k))
        cmd = arm.controller.command(arm.state, arm.setpoint)
        pd = max(pd, float(np.abs(cmd - arm.setpoint.qdd).max()))
        if (arm.step().flags & ACCELERATION_LIMIT).any():
            hits.append(k * 1e-3)
    return np.array(hits), pd


def _goal_plans():
    """The demo's limit-timed goal planned as the planner does (limits of lab_3dof times the
    0.9 of config/params.yaml): trapezoid and S-curve."""
    from trajectory_planner.kinematics import load_robot
    from trajectory_planner.online import plan_goal
    lim = load_robot('lab_3dof').limits
    q0, qf = np.array([-np.pi / 2, np.pi / 4, 0.0]), np.array([np.pi / 4, -np.pi / 3, np.pi / 2])
    z = np.zeros(3)
    return lim.acceleration, [plan_goal(law, q0, z, z, qf, 0.9 * lim.velocity,
                                        0.9 * lim.acceleration, 0.0, jmax=lim.jerk)[0]
                              for law in ('trapezoidal', 'scurve')]


def test_streamed_setpoints_hit_the_acceleration_limit_at_trapezoid_corners_only():
    # a setpoint streamed at 200 Hz (planner execution: stream) is continued between messages
    # at its own qd and qdd, as sim_arm does. Across an acceleration step (a trapezoid's corner)
    # that continuation is wrong by the step until the next message: up to 5 ms, so the
    # velocity error reaches 3.6 x 0.005 = 0.018 rad/s and kv = 40 adds up to 0.72 rad/s^2 to a
    # feed-forward of 3.6 where the step goes to the (planning) limit: over the robot's 4. How
    # much depends on where the corner falls between two messages. The S-curve's acceleration
    # is continuous: the continuation errs by about jerk x (5 ms)^2 / 2 only.
    amax, (trap, scurve) = _goal_plans()
    for traj, law in ((trap, 'trapezoid'), (scurve, 'S-curve')):
        def feed(k, traj=traj):
            tc = (k // 5) * 5e-3                       # the latest 200 Hz sample
            q, qd, qdd = traj.state(tc)
            s = k * 1e-3 - tc
            return q + qd * s + 0.5 * qdd * s * s, qd + qdd * s, qdd
        hits, pd = _corner_run(traj, amax, feed)
        if law == 'trapezoid':
            assert hits.size > 0 and pd > 4.0 - 3.6
            # every hit follows a corner within a few command periods
            after = hits[:, None] - traj.breakpoints[None, 1:-1]
            assert np.all(((after >= 0) & (after < 0.03)).any(axis=1))
        else:
            assert hits.size == 0 and pd < 4.0 - 3.6           # within the headroom


def test_through_the_controller_the_s_curve_leaves_the_pd_term_near_zero():
    # whole trajectories interpolated by the controller at 1 kHz (the default path): the
    # reference is exact, but the arm applies each step's reference acceleration for the whole
    # step (zero-order hold), so a corner still leaves a velocity error of up to step x 1 ms
    from trajectory_planner.execution import TrajectoryExecutor, points_for
    amax, plans = _goal_plans()
    peaks = []
    for traj in plans:
        ex = TrajectoryExecutor(traj.joint_names, acceleration_limits=amax,
                                q0=traj.position(traj.t0))
        t, q, qd, qdd = points_for(traj, 100.0)
        ex.submit(ex.validate(traj.joint_names, t, q, qd, [] if qdd is None else qdd), 0.0,
                  0.0)
        hits, pd = _corner_run(traj, amax, lambda k, ex=ex: ex.update(k * 1e-3, None, None)[0])
        assert hits.size == 0
        peaks.append(pd)
    assert peaks[1] < 0.3 * peaks[0]
