"""execution.TrajectoryExecutor: validation codes, interpolation, switching, tolerances, cancel.

ROS-free: the executor is driven with explicit times and measured states (a SimArm for the
closed-loop cases).
"""
import numpy as np
import pytest

from trajectory_planner import execution as ex
from trajectory_planner.control import JointPD, SimArm
from trajectory_planner.errors import TrajectoryRejectedError

NAMES = ['joint1', 'joint2', 'joint3']
PLIM = np.array([[-3.0, 3.0], [-2.0, 2.0], [-1.0, 1.0]])
VMAX = np.array([2.0, 2.0, 2.0])
AMAX = np.array([4.0, 4.0, 4.0])


def executor(**kw):
    kw.setdefault('tolerances', ex.default_tolerances(3, goal=(0.01, 0.05, 0.0), goal_time=0.5))
    return ex.TrajectoryExecutor(NAMES, PLIM, VMAX, AMAX, max_points=100, **kw)


def reject(e, *args, **kw):
    with pytest.raises(TrajectoryRejectedError) as info:
        e.validate(*args, **kw)
    return info.value


# -- validation ------------------------------------------------------------------------------
@pytest.mark.parametrize('names, code, words', [
    (['joint1', 'joint2', 'elbow'], ex.INVALID_JOINTS, "unknown joint 'elbow'"),
    (['joint1', 'joint1', 'joint3'], ex.INVALID_JOINTS, "'joint1' appears more than once"),
    (['joint1', 'joint2'], ex.INVALID_JOINTS, 'missing joint3'),
    ([], ex.INVALID_JOINTS, 'empty'),
])
def test_joint_names_are_checked(names, code, words):
    err = reject(executor(), names, [1.0], [[0.0] * len(names)])
    assert err.code == code and words in str(err)


@pytest.mark.parametrize('times, pos, vel, words', [
    ([], [], [], 'empty trajectory'),
    ([1.0, 1.0], [[0, 0, 0], [1, 0, 0]], [], 'points[1].time_from_start: 1 s is not after'),
    ([-1.0, 1.0], [[0, 0, 0], [1, 0, 0]], [], 'points[0].time_from_start: -1.0'),
    ([1.0, 2.0], [[0, 0, 0], [1, 0]], [],
     'points[1].positions: expected 3 values (one per joint name), got 2'),
    ([1.0, 2.0], [[0, 0, 0], [1, np.nan, 0]], [], 'points[1].positions[1]: not finite'),
    ([1.0, 2.0], [[0, 0, 0], [1, 0, np.inf]], [], 'points[1].positions[2]: not finite'),
    ([1.0, 2.0], [[0, 0, 0], [0, 2.5, 0]], [],
     'points[1].positions: joint2 = 2.5 is outside the position limits [-2, 2]'),
    ([1.0, 2.0], [[0, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 0, -3.0]],
     'points[1].velocities: joint3 = -3 is over the limit 2'),
    ([1.0, 2.0], [[0, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 0]],
     'points[1].velocities: expected 3 values'),
    ([0.0], [[0, 0, 0]], [], 'a single point needs a time > 0'),
])
def test_bad_points_are_invalid_goals(times, pos, vel, words):
    err = reject(executor(), NAMES, times, pos, vel)
    assert err.code == ex.INVALID_GOAL and words in str(err), str(err)


def test_too_many_points_and_efforts_are_refused():
    e = executor()
    t = np.arange(1, 102) * 0.01
    err = reject(e, NAMES, t, [[0, 0, 0]] * 101)
    assert err.code == ex.INVALID_GOAL and '101 points, more than max_points 100' in str(err)
    err = reject(e, NAMES, [1.0], [[0, 0, 0]], efforts=[[1, 2, 3]])
    assert err.code == ex.INVALID_GOAL and 'effort' in str(err)


def test_joints_in_any_order_and_partial_goals():
    e = executor()
    p = e.validate(['joint3', 'joint1', 'joint2'], [1.0], [[0.3, 0.1, 0.2]])
    np.testing.assert_array_equal(p.q[0], [0.1, 0.2, 0.3])
    part = executor(allow_partial=True, q0=[0.5, -0.5, 0.25])
    p = part.validate(['joint2'], [1.0], [[1.0]])
    assert p.given.tolist() == [False, True, False]
    part.submit(p, 0.0, now=0.0)
    q, _, _ = part.reference(2.0)
    np.testing.assert_allclose(q, [0.5, 1.0, 0.25])        # the others hold


def test_old_header_stamp():
    e = executor()
    p = e.validate(NAMES, [1.0], [[0.1, 0, 0]])
    with pytest.raises(TrajectoryRejectedError) as info:
        e.submit(p, start_time=5.0, now=10.0)
    assert info.value.code == ex.OLD_HEADER_TIMESTAMP and '4.000 s in the past' in str(info.value)


# -- interpolation -----------------------------------------------------------------------------
def test_linear_cubic_quintic_pass_through_the_points():
    t = [0.0, 1.0, 2.0]
    q = [[0, 0, 0], [1.0, -0.5, 0.2], [1.5, 0.5, 0.0]]
    v = [[0, 0, 0], [0.8, 0.2, -0.1], [0, 0, 0]]
    a = [[0, 0, 0], [0.5, -1.0, 0.3], [0, 0, 0]]
    for vel, acc in (([], []), (v, []), (v, a)):
        e = executor()
        e.submit(e.validate(NAMES, t, q, vel, acc), 0.0, now=0.0)
        for k, tk in enumerate(t):
            qk, qdk, qddk = e.reference(tk)
            np.testing.assert_allclose(qk, q[k], atol=1e-12)
            if vel:
                np.testing.assert_allclose(qdk, v[k], atol=1e-9)
            if acc:
                np.testing.assert_allclose(qddk, a[k], atol=1e-9)
    e = executor()
    e.submit(e.validate(NAMES, t, q), 0.0, now=0.0)
    q_mid, qd_mid, _ = e.reference(0.25)
    np.testing.assert_allclose(q_mid, [0.25, -0.125, 0.05])     # linear between points
    np.testing.assert_allclose(qd_mid, [1.0, -0.5, 0.2])
    # cubic Hermite at mid-segment: (q0 + q1)/2 + h (v0 - v1)/8
    e = executor()
    e.submit(e.validate(NAMES, t, q, v), 0.0, now=0.0)
    np.testing.assert_allclose(e.reference(0.5)[0],
                               (np.array(q[0]) + q[1]) / 2 + (np.array(v[0]) - v[1]) / 8)


def test_first_point_later_starts_from_the_current_state():
    e = executor(q0=[0.2, 0.0, 0.0])
    e.submit(e.validate(NAMES, [1.0, 2.0], [[1, 0, 0], [2, 0, 0]], [[1, 0, 0], [0, 0, 0]],
                        [[0, 0, 0], [0, 0, 0]]), 0.0, now=0.0)
    q, qd, qdd = e.reference(0.0)
    np.testing.assert_allclose(q, [0.2, 0, 0])
    np.testing.assert_allclose(qd, 0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0, atol=1e-12)
    q, qd, _ = e.reference(1.0)
    np.testing.assert_allclose(q, [1, 0, 0])
    np.testing.assert_allclose(qd, [1, 0, 0])


def test_replacement_at_its_start_time_is_continuous():
    e = executor()
    e.submit(e.validate(NAMES, [0.0, 2.0], [[0, 0, 0], [2, 1, -0.5]], [[0, 0, 0], [0, 0, 0]]),
             0.0, now=0.0, tag='a')
    ref_old = e.reference(1.2)
    out = e.submit(e.validate(NAMES, [0.5, 1.5], [[0, 0, 0], [-1, 0, 0]],
                              [[0, 0, 0], [0, 0, 0]]), start_time=1.2, now=1.0, tag='b')
    assert [(o.tag, o.status, o.code) for o in out] == [('a', 'aborted', ex.INVALID_GOAL)]
    # before its start the old one still runs
    np.testing.assert_allclose(e.update(1.1, *e.reference(1.1))[0][0],
                               executor_ref(0.0, 2.0, 1.1))
    dt = 1e-3
    before = e.update(1.2 - dt, *e.reference(1.2 - dt))[0]
    after = e.update(1.2 + dt, *e.reference(1.2 + dt))[0]
    np.testing.assert_allclose(e.reference(1.2)[0], ref_old[0], atol=1e-12)
    np.testing.assert_allclose(e.reference(1.2)[1], ref_old[1], atol=1e-12)
    # q and qd continuous: the change over 2 ms is what the velocity and acceleration give
    assert np.max(np.abs(after[0] - before[0])) < 2 * dt * 2.0
    assert np.max(np.abs(after[1] - before[1])) < 2 * dt * 50.0
    assert e.active_tag == 'b'


def test_a_replacement_of_a_pending_trajectory_that_starts_first_runs_it_until_then():
    # a goal planned from the state the previous plan has at the new start: that previous plan
    # must run from its own start until then, even when it had not started at the submission
    # (planner goals closer together than switch_lead)
    e = executor()
    pts = e.validate(NAMES, [0.0, 2.0], [[0, 0, 0], [2, 1, -0.5]], [[0, 0, 0], [0, 0, 0]])
    assert e.submit(pts, 1.0, now=0.5, tag='a') == []
    out = e.submit(e.validate(NAMES, [0.0, 1.5], [executor_ref(1.0, 3.0, 1.5), [-1, 0, 0]],
                              [[0, 0, 0], [0, 0, 0]]), start_time=1.5, now=0.6, tag='b')
    assert [(o.tag, o.status) for o in out] == [('a', 'aborted')]
    assert e.active_tag == 'b'
    for t, want in ((0.9, np.zeros(3)), (1.2, executor_ref(1.0, 3.0, 1.2)),
                    (1.5 - 1e-9, executor_ref(1.0, 3.0, 1.5 - 1e-9))):
        ref, outcomes = e.update(t, *e.reference(t)[:2])
        np.testing.assert_allclose(ref[0], want, atol=1e-12)
        assert outcomes == []                 # 'a' was reported at the submission, once
    # from 1.5 on 'b', whose first point is where 'a' is then: q continuous
    ref, _ = e.update(1.5 + 1e-9, *e.reference(1.5)[:2])
    np.testing.assert_allclose(ref[0], executor_ref(1.0, 3.0, 1.5), atol=1e-7)
    np.testing.assert_allclose(e.reference(3.0)[0], [-1, 0, 0], atol=1e-12)
    # a pending one that would start after the new one is simply replaced
    e = executor()
    e.submit(pts, 2.0, now=0.5, tag='a')
    e.submit(pts, 1.0, now=0.6, tag='b')
    np.testing.assert_allclose(e.update(1.5, np.zeros(3), np.zeros(3))[0][0],
                               executor_ref(1.0, 3.0, 1.5))
    np.testing.assert_allclose(e.update(2.5, np.zeros(3), np.zeros(3))[0][0],
                               executor_ref(1.0, 3.0, 2.5))


def executor_ref(t0, t1, t):
    """Position of the cubic rest-to-rest [0,0,0] -> [2,1,-0.5] on [t0, t1] at t."""
    s = (t - t0) / (t1 - t0)
    return np.array([2, 1, -0.5]) * (3 * s * s - 2 * s ** 3)


# -- tolerances, outcomes, cancel ---------------------------------------------------------------
def track(e, arm, t_end, dt=1e-3, t0=0.0):
    outcomes = []
    t = t0
    while t < t_end and not outcomes:
        s = arm.state
        ref, outcomes = e.update(t, s.q, s.qd)
        arm.command(ref)
        arm.step()
        t += dt
    return t, outcomes


def test_tracking_task_b_succeeds_within_the_goal_tolerance():
    times = np.linspace(0, 5, 101)
    # the lab's Task B as a piecewise cubic: q_a -> q_b (2.5 s) -> q_c (5 s), sampled at 20 Hz
    from trajectory_planner import multipoint
    traj = multipoint.piecewise_cubic([0.0, 2.5, 5.0], np.array(
        [[0, 0, 0], [-np.pi / 4, np.pi / 2, 0], [-np.pi / 2, np.pi / 4, 0]]))
    s = traj.sample_at(times)
    e = ex.TrajectoryExecutor(NAMES, None, None, None, ex.default_tolerances(
        3, path=(0.05, 0.0, 0.0), goal=(0.005, 0.02, 0.0), goal_time=0.5))
    e.submit(e.validate(NAMES, times, s.q, s.qd, s.qdd), 0.0, now=0.0, tag='b')
    arm = SimArm(3, 1e-3, controller=JointPD(400, 40))
    t, out = track(e, arm, 7.0)
    assert [(o.tag, o.status, o.code) for o in out] == [('b', 'succeeded', ex.SUCCESSFUL)]
    assert 5.0 < t < 5.5
    np.testing.assert_allclose(arm.q, [-np.pi / 2, np.pi / 4, 0], atol=0.005)


def test_path_tolerance_violation_names_the_joint_and_brakes():
    e = ex.TrajectoryExecutor(NAMES, None, VMAX, AMAX, ex.default_tolerances(
        3, path=(0.01, 0.0, 0.0), goal=(0.01, 0.0, 0.0)))
    e.submit(e.validate(NAMES, [0.0, 1.0], [[0, 0, 0], [0, 1.5, 0]]), 0.0, now=0.0, tag='g')
    # a sluggish arm: kp 4 cannot keep a linear ramp of 1.5 rad/s within 10 mrad
    arm = SimArm(3, 1e-3, velocity_limits=VMAX, acceleration_limits=AMAX,
                 controller=JointPD(4.0, 4.0))
    t, out = track(e, arm, 2.0)
    assert len(out) == 1 and out[0].code == ex.PATH_TOLERANCE_VIOLATED
    assert out[0].message.startswith('path tolerance violated: joint2 position error 0.01')
    # the reference brakes from the measured state within amax, then holds
    q0, qd0 = arm.q.copy(), arm.qd.copy()
    ts = np.linspace(t, t + 2.0, 401)
    refs = np.array([e.reference(x)[2] for x in ts])
    assert np.all(np.abs(refs) <= AMAX + 1e-9)
    q_end, qd_end, _ = e.reference(t + 2.0)
    np.testing.assert_allclose(qd_end, 0)
    assert np.all(np.sign(q_end - q0) == np.sign(qd0)) or np.allclose(qd0, 0)
    assert not e.executing


def test_goal_time_violation():
    e = ex.TrajectoryExecutor(NAMES, None, None, None, ex.default_tolerances(
        3, goal=(0.001, 0.0, 0.0), goal_time=0.2))
    e.submit(e.validate(NAMES, [1.0], [[0.5, 0, 0]]), 0.0, now=0.0, tag='g')
    out = []
    for t in np.arange(0, 1.5, 0.01):
        _, out = e.update(t, np.zeros(3), np.zeros(3))     # an arm that never moves
        if out:
            break
    assert out[0].code == ex.GOAL_TOLERANCE_VIOLATED and 1.2 < t < 1.22
    assert 'joint1 position error 0.5' in out[0].message


def test_goal_tolerances_from_the_goal_override_the_defaults():
    base = ex.default_tolerances(3, path=(0.1, 0, 0), goal=(0.01, 0, 0), goal_time=1.0)
    tol = ex.merge_tolerances(base, NAMES, path=[('joint2', 0.5, 0, 0), ('joint3', -1, 0, 0)],
                              goal=[('joint1', 0, 0.2, 0)], goal_time=0.0)
    np.testing.assert_allclose(tol.path[0], [0.1, 0.5, 0.0])
    np.testing.assert_allclose(tol.goal[:2], [[0.01, 0.01, 0.01], [0.2, 0, 0]])
    assert tol.goal_time == 1.0
    with pytest.raises(TrajectoryRejectedError) as info:
        ex.merge_tolerances(base, NAMES, path=[('wrist', 0.1, 0, 0)])
    assert info.value.code == ex.INVALID_JOINTS and "'wrist'" in str(info.value)


def test_cancel_brakes_within_the_acceleration_limit():
    e = executor()
    e.submit(e.validate(NAMES, [0.0, 1.0, 2.0], [[0, 0, 0], [1, 0.5, 0], [2, 1, 0]],
                        [[0, 0, 0], [1, 0.5, 0], [0, 0, 0]]), 0.0, now=0.0, tag='c')
    q0, qd0, _ = e.reference(1.0)
    out = e.cancel(1.0)
    assert [(o.tag, o.status) for o in out] == [('c', 'canceled')]
    ts = np.linspace(1.0, 2.0, 1001)
    states = [e.reference(x) for x in ts]
    qdd = np.array([s[2] for s in states])
    qd = np.array([s[1] for s in states])
    assert np.all(np.abs(qdd) <= AMAX + 1e-9)
    np.testing.assert_allclose(qd[0], qd0, atol=1e-9)          # no jump in velocity
    np.testing.assert_allclose(qd[-1], 0.0)
    # stops after |v0| / amax on the joint that needs longest: 1/4 s, at q0 + v0 T / 2
    np.testing.assert_allclose(states[-1][0], q0 + qd0 * 0.25 / 2, atol=1e-9)
    assert e.cancel(1.5) == [] and not e.executing


def test_points_for_reproduce_a_trapezoid_and_a_quintic():
    from trajectory_planner import profiles
    for traj, with_acc in ((profiles.trapezoidal([0, 0, 0], [1.2, -0.9, 1.0], vmax=[1.8] * 3,
                                                 amax=[3.6] * 3), False),
                           (profiles.quintic([0, 0, 0], [1.2, -0.9, 1.0], tf=1.5), True)):
        t, q, qd, qdd = ex.points_for(traj, 100)
        assert (qdd is not None) == with_acc
        # every breakpoint, at the nanosecond a message carries
        assert np.abs(t[:, None] - (traj.breakpoints - traj.t0)).min(axis=0).max() <= 5e-10
        np.testing.assert_array_equal(t, np.round(t * 1e9) * 1e-9)
        e = ex.TrajectoryExecutor(NAMES, None, None, None)
        e.submit(e.validate(NAMES, t, q, qd, [] if qdd is None else qdd), 0.0, now=0.0)
        ts = np.linspace(0, traj.tf, 3001)
        ref = np.array([e.reference(x) for x in ts])        # (M, 3, n)
        np.testing.assert_allclose(ref[:, 0], traj.position(ts), atol=1e-9)
        np.testing.assert_allclose(ref[:, 1], traj.velocity(ts), atol=1e-7)
        peak = np.abs(traj.acceleration(ts)).max()
        assert np.abs(ref[:, 2]).max() <= peak * (1 + 1e-6)


def test_points_for_switches_closer_than_a_nanosecond():
    # two joints' phase switches 1e-10 s apart (as synchronized S-curves have): the message
    # times have nanoseconds, so one point there, not two equal times (INVALID_GOAL); the end
    # point stays. q = t^3 on every piece (local Taylor coefficients about each start s).
    from trajectory_planner.trajectory import Trajectory
    for x, kept in (([0.0, 0.5, 0.5 + 1e-10, 1.0], [0.5]), ([0.0, 0.5, 1.0 - 1e-10, 1.0], [0.5]),
                    ([0.0, 0.5 - 6e-9, 0.5 + 6e-9, 1.0], [0.5 - 6e-9, 0.5 + 6e-9])):  # 12 ns
        c = np.array([[[s ** 3] * 2, [3 * s * s] * 2, [3 * s] * 2, [1.0] * 2] for s in x[:-1]])
        traj = Trajectory.from_power_coeffs(x, c, NAMES[:2])
        t, q, qd, qdd = ex.points_for(traj, 100)
        ns = np.round(t * 1e9)
        assert np.all(np.diff(ns) > 0) and t[-1] == 1.0 and qdd is not None
        assert np.diff(t).min() >= 1e-8 and all(np.abs(t - b).min() <= 5e-10 for b in kept)
        np.testing.assert_allclose(q[:, 0], t ** 3, atol=1e-15)
        e = ex.TrajectoryExecutor(NAMES[:2], None, None, None)
        e.submit(e.validate(NAMES[:2], ns * 1e-9, q, qd, qdd), 0.0, now=0.0)
        ts = np.linspace(0.0, 1.0, 1001)
        ref = np.array([e.reference(v)[0] for v in ts])
        np.testing.assert_allclose(ref[:, 0], ts ** 3, atol=1e-8)


def test_a_late_trajectory_is_joined_without_a_jump():
    e = ex.TrajectoryExecutor(NAMES, None, VMAX, np.full(3, 50.0))
    e.submit(e.validate(NAMES, [0.0, 2.0], [[0, 0, 0], [2, 1, -0.5]], [[0, 0, 0], [0, 0, 0]]),
             0.0, now=0.0, tag='a')
    ref = e.reference(1.0)
    # meant to start at 0.98 from (about) where the first one is; arrives at 1.0
    t = [0.0, 0.5, 1.0]
    q = [[1.0, 0.5, -0.25], [0.5, 0.5, 0.0], [0.0, 0.0, 0.0]]
    v = [[1.5, 0.75, -0.375], [-1.0, 0, 0.5], [0, 0, 0]]
    e.submit(e.validate(NAMES, t, q, v), start_time=0.98, now=1.0, tag='b')
    for k in range(3):
        np.testing.assert_allclose(e.reference(1.0)[k], ref[k], atol=1e-12)
    # 0.1 s later (the join keeps amax 50) it is on the new trajectory
    new = ex.TrajectoryExecutor(NAMES, None, VMAX, np.full(3, 50.0))
    new.submit(new.validate(NAMES, t, q, v), 0.98, now=0.98)
    for x in (1.1, 1.3, 1.9):
        np.testing.assert_allclose(e.reference(x)[0], new.reference(x)[0], atol=1e-12)
        np.testing.assert_allclose(e.reference(x)[1], new.reference(x)[1], atol=1e-12)
    # as the planner sends it: the new plan starts from the old one's state at its start
    # (0.98 s); it arrives 20 ms late, and the join keeps amax 4
    slow = ex.TrajectoryExecutor(NAMES, None, VMAX, AMAX)
    slow.submit(slow.validate(NAMES, [0.0, 2.0], [[0, 0, 0], [2, 1, -0.5]],
                              [[0, 0, 0], [0, 0, 0]]), 0.0, now=0.0)
    q0, qd0, _ = slow.reference(0.98)
    slow.submit(slow.validate(NAMES, [0.0, 1.5], [q0, [2.0, 1.0, -0.5]], [qd0, [0, 0, 0]]),
                start_time=0.98, now=1.0)
    h = slow.active.traj.breakpoints[1] - 1.0
    assert 0.1 <= h <= 0.8
    acc = np.array([slow.reference(x)[2] for x in np.linspace(1.0, 1.0 + h, 401)])
    assert np.abs(acc).max() <= 4.0 + 1e-9


def test_a_late_trajectory_from_rest_is_delayed():
    e = executor(q0=[0.5, 0.0, 0.0])
    p = e.validate(NAMES, [0.0, 1.0], [[0.5, 0, 0], [1.0, 0, 0]], [[0, 0, 0], [0, 0, 0]])
    e.submit(p, start_time=2.0, now=2.03)
    np.testing.assert_allclose(e.reference(2.03)[0], [0.5, 0, 0])
    np.testing.assert_allclose(e.reference(3.03)[0], [1.0, 0, 0])
    np.testing.assert_allclose(e.reference(2.53)[0], [0.75, 0, 0])


def test_points_for_an_s_curve_reproduce_it_at_message_nanoseconds():
    # a replan from an accelerating S-curve: its switches fall anywhere, some within a
    # millisecond of a 100 Hz sample. The controller gets the points as a message carries them
    # (times in whole nanoseconds) and reproduces the plan, never above its acceleration limit
    from trajectory_planner.online import plan_goal
    vmax, amax, jmax = np.full(3, 1.8), np.full(3, 3.6), np.full(3, 40.0)
    b, _ = plan_goal('scurve', np.zeros(3), np.zeros(3), np.zeros(3), np.array([1.2, -0.9, 1.0]),
                     vmax, amax, 0.0, NAMES, jmax)
    for switch in (0.05, 0.0914, 0.2, 0.35):
        c, _ = plan_goal('scurve', *b.state(switch), np.array([-0.4, 0.5, -0.6]), vmax, amax,
                         switch, NAMES, jmax)
        t, q, qd, qdd = ex.points_for(c, 100.0)
        ns = np.array([int(round(x * 1e9)) for x in t])          # sec_to_duration's rounding
        np.testing.assert_array_equal(ns * 1e-9, t)
        e = ex.TrajectoryExecutor(NAMES)
        e.submit(e.validate(NAMES, ns * 1e-9, q, qd, qdd), 1.0, now=0.0)
        ts = np.arange(0.0, c.duration, 1e-3)
        ref = np.array([e.reference(1.0 + x)[2] for x in ts])
        np.testing.assert_allclose(ref, c.acceleration(switch + ts), atol=1e-7)
        assert np.abs(ref).max() <= 3.6 * (1 + 1e-8)
