"""Time-optimal motion along the path through via points (plan_via method 'time_optimal').

Expected values come from closed forms (the trapezoid along a straight line), from the
waypoints themselves and from dense sampling of the returned trajectory -- never from the
planner's own numbers.
"""

import numpy as np
import pytest

from trajectory_planner import check_limits, multipoint, online
from trajectory_planner.errors import InfeasibleError, LimitError, PlanningError
from trajectory_planner.multipoint.topp import time_optimal_via
from trajectory_planner.spec import plan_spec

VMAX = np.array([1.0, 1.5, 2.0])
AMAX = np.array([2.0, 4.0, 3.0])


def trapezoid_time(L, V, A):
    """Rest-to-rest minimum time over distance L under speed V and acceleration A."""
    return L / V + V / A if L >= V * V / A else 2.0 * np.sqrt(L / A)


def dense_ratios(traj, vmax, amax, rate=20000.0):
    """max |qd|/vmax and |qdd|/amax over samples at ``rate`` Hz (both ends included)."""
    _, _, qd, qdd = traj.sample(rate)
    return float(np.max(np.abs(qd) / vmax)), float(np.max(np.abs(qdd) / amax))


def random_walk(n_points, n_joints, seed):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-1.0, 1.0, (n_points, n_joints)), axis=0)


def smooth_curve(n_points):
    """One smooth closed-form joint curve, sampled at n_points values of its parameter."""
    tau = np.linspace(0.0, 1.0, n_points)[:, None]
    amp = np.array([1.2, 0.8, 1.0])
    w = np.array([2.0, 3.0, 1.5]) * np.pi
    return amp * np.sin(w * tau + np.array([0.0, 0.7, 1.4]))


@pytest.mark.parametrize('qf, interior', [
    ([2.0, -1.0, 3.0], ()),                      # long: cruise at the binding speed
    ([0.2, 0.1, -0.05], ()),                     # short: triangular
    ([2.0, -1.0, 3.0], (0.1, 0.35, 0.8)),        # collinear via points, unevenly spaced
])
def test_straight_line_is_the_synchronized_trapezoid(qf, interior):
    q0 = np.array([0.3, 0.2, -0.1])
    d = np.asarray(qf) - q0
    L = np.linalg.norm(d)
    u = d / L
    Q = np.array([q0] + [q0 + f * d for f in interior] + [qf])
    traj = multipoint.plan_via(Q, method='time_optimal', vmax=VMAX, amax=AMAX)
    # along the line the path speed is bounded by min vmax_j/|u_j|, its acceleration by
    # min amax_j/|u_j|: the duration is that trapezoid's
    V, A = np.min(VMAX / np.abs(u)), np.min(AMAX / np.abs(u))
    T = trapezoid_time(L, V, A)
    assert traj.duration == pytest.approx(T, rel=1e-5)
    assert traj.duration >= T * (1 - 1e-12)
    t, q, qd, qdd = traj.sample(2000.0)
    # every joint moves along the line: q - q0 and qd parallel to d
    np.testing.assert_allclose(np.cross(q - q0, u), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.cross(qd, u), 0.0, atol=1e-9)
    np.testing.assert_allclose(traj.position(traj.tf), qf, atol=1e-12)
    rep = check_limits(traj, VMAX, AMAX)
    assert rep.ok
    # the binding limits are reached exactly: acceleration always, velocity when it cruises
    ja = int(np.argmin(AMAX / np.abs(u)))
    assert rep.peak_acceleration[ja] / AMAX[ja] == pytest.approx(1.0, abs=1e-9)
    jv = int(np.argmin(VMAX / np.abs(u)))
    reach_v = L >= V * V / A
    assert (rep.peak_velocity[jv] / VMAX[jv] == pytest.approx(1.0, abs=1e-9)) == reach_v


def test_single_joint_is_at_a_limit_on_every_stretch():
    # one joint, monotone via points: the path is the joint itself and the fastest law is the
    # trapezoid; at every instant the joint is at its speed or at its acceleration limit,
    # except inside the grid interval where one switches to the other
    Q = np.array([0.0, 0.4, 0.5, 1.7, 3.0, 3.2])[:, None]
    vmax, amax = np.array([1.2]), np.array([2.5])
    traj = multipoint.plan_via(Q, method='time_optimal', vmax=vmax, amax=amax)
    assert traj.duration == pytest.approx(trapezoid_time(3.2, 1.2, 2.5), rel=1e-3)
    t, _, qd, qdd = traj.sample(5000.0)
    at_limit = np.maximum(np.abs(qd[:, 0]) / vmax[0], np.abs(qdd[:, 0]) / amax[0])
    assert np.all(at_limit <= 1 + 1e-9)
    assert np.mean(at_limit >= 1 - 1e-9) > 0.99
    # accelerates at +amax, then cruises at vmax, then brakes at -amax
    first = t < 0.4 * 1.2 / 2.5
    np.testing.assert_allclose(qdd[first, 0], 2.5, rtol=1e-9)
    np.testing.assert_allclose(qd[np.abs(t - traj.duration / 2) < 0.5, 0], 1.2, rtol=1e-9)


@pytest.mark.parametrize('seed', range(6))
def test_random_paths_stay_within_the_limits_everywhere(seed):
    Q = random_walk(7, 3, seed)
    traj = multipoint.plan_via(Q, method='time_optimal', vmax=VMAX, amax=AMAX, t0=1.5)
    rep = check_limits(traj, VMAX, AMAX)
    assert rep.ok, rep.worst
    rv, ra = dense_ratios(traj, VMAX, AMAX)
    assert rv <= 1 + 1e-9 and ra <= 1 + 1e-9
    # through every waypoint, from rest to rest, q and qd continuous
    np.testing.assert_allclose(traj.position(traj.waypoint_times), Q, atol=1e-9)
    assert traj.t0 == 1.5 and traj.waypoint_times[0] == 1.5
    np.testing.assert_allclose(traj.velocity([traj.t0, traj.tf]), 0.0, atol=1e-12)
    pp = traj.curve
    inner = pp.x[1:-1]
    for order in (0, 1):
        left = np.stack([pp(x - 0.0, order) for x in inner])           # right-continuous
        h = np.diff(pp.x)[:-1]
        c = pp.c[:, :-1, :]
        deriv = np.polyder if order else (lambda p: p)
        vals = np.stack([np.polyval(deriv(c[:, s, j]), h[s]) for s in range(inner.size)
                         for j in range(3)]).reshape(inner.size, 3)
        np.testing.assert_allclose(vals, left, atol=1e-9)
    # faster than the knot-time search on the same spline method
    knots = multipoint.plan_via(Q, method='spline', vmax=VMAX, amax=AMAX)
    assert traj.duration < knots.duration


def test_start_from_a_given_velocity():
    Q = np.array([[0.0, 0.0, 0.0], [0.6, -0.3, 0.4], [1.0, 0.2, 0.9], [0.4, 0.8, 0.5]])
    v0 = np.array([0.5, -0.2, 0.3])
    traj = multipoint.plan_via(Q, method='time_optimal', vmax=VMAX, amax=AMAX, v0=v0, t0=2.0)
    np.testing.assert_allclose(traj.velocity(2.0), v0, atol=1e-12)
    np.testing.assert_allclose(traj.position(2.0), Q[0], atol=1e-12)
    np.testing.assert_allclose(traj.velocity(traj.tf), 0.0, atol=1e-12)
    np.testing.assert_allclose(traj.position(traj.waypoint_times), Q, atol=1e-9)
    assert check_limits(traj, VMAX, AMAX).ok
    # the same through the planner's arithmetic (a replan from a moving setpoint)
    traj2 = online.via_from_state(Q, 'time_optimal', VMAX, AMAX, v0, np.ones(3), 2.0)
    np.testing.assert_allclose(traj2.velocity(2.0), v0, atol=1e-12)
    assert traj2.duration == pytest.approx(traj.duration, rel=1e-12)


def test_start_velocity_that_cannot_be_stopped_is_refused():
    # 1 rad/s toward a goal 0.05 rad away with amax 2: the stopping distance is 0.25 rad
    Q = np.array([[0.0], [0.05]])
    with pytest.raises(InfeasibleError, match='cannot be brought to rest'):
        multipoint.plan_via(Q, method='time_optimal', vmax=[2.0], amax=[2.0], v0=[1.0])
    with pytest.raises(LimitError, match='v0'):
        multipoint.plan_via(Q, method='time_optimal', vmax=[0.5], amax=[2.0], v0=[1.0])


def test_refuses_what_it_cannot_honour():
    Q = random_walk(4, 3, 0)
    with pytest.raises(PlanningError, match='omit them'):
        multipoint.plan_via(Q, [0, 1, 2, 3], method='time_optimal', vmax=VMAX, amax=AMAX)
    with pytest.raises(PlanningError, match='vf'):
        multipoint.plan_via(Q, method='time_optimal', vmax=VMAX, amax=AMAX, vf=0.1)
    with pytest.raises(LimitError, match='amax'):
        time_optimal_via(Q, VMAX, None)
    with pytest.raises(PlanningError, match='repeats'):
        time_optimal_via(np.vstack([Q[:2], Q[1:]]), VMAX, AMAX)


def test_densely_sampled_smooth_path_keeps_its_duration():
    durations = []
    for n in (50, 1000):
        traj = multipoint.plan_via(smooth_curve(n), method='time_optimal', vmax=VMAX,
                                   amax=AMAX)
        assert check_limits(traj, VMAX, AMAX).ok
        durations.append(traj.duration)
    assert durations[1] == pytest.approx(durations[0], rel=0.01)
    # the knot-time search on the same dense samples is much slower (short, acceleration-
    # bound segments between close knots)
    knots = multipoint.plan_via(smooth_curve(1000), method='spline', vmax=VMAX, amax=AMAX)
    assert knots.duration > 1.5 * durations[1]


def test_spec_timing_optimal():
    spec = {'profile': 'spline', 'timing': 'optimal',
            'limits': {'velocity': VMAX.tolist(), 'acceleration': AMAX.tolist()},
            'waypoints': [{'positions': q.tolist()} for q in random_walk(5, 3, 2)]}
    res = plan_spec(spec)
    traj = res.trajectory
    assert check_limits(traj, VMAX, AMAX).ok
    knots = plan_spec({**spec, 'timing': 'knots'}).trajectory
    assert traj.duration < knots.duration
    timed = {**spec, 'waypoints': [{'time': float(i), **w}
                                   for i, w in enumerate(spec['waypoints'])]}
    with pytest.raises(PlanningError, match='timing: optimal: the time law'):
        plan_spec(timed)
    with pytest.raises(PlanningError, match='use profile: spline'):
        plan_spec({**spec, 'profile': 'cubic'})


def test_cartesian_path_under_joint_limits_is_exact_and_faster_than_a_uniform_slow_down():
    from trajectory_planner import load_robot
    from trajectory_planner import task_space as ts
    robot = load_robot('lab_3dof')
    q0 = np.array([0.0, 1.2, 0.3])
    p0 = robot.fk(q0)[:3, 3]
    center = np.array([0.55, -0.48, 0.0])
    circle = ts.CirclePath(center, [0, 0, 1], p0, turns=1)
    plan = ts.plan_path(robot, q0, circle, time_law='time_optimal')
    traj, vlim, alim = plan.trajectory, robot.limits.velocity, robot.limits.acceleration
    rep = check_limits(traj, vlim, alim)
    assert rep.ok
    # some limit is reached (to within what the per-interval bounds exceed the exact peaks by)
    assert rep.ratio == pytest.approx(1.0, abs=1e-6)
    # on the circle, once around, ending where it started
    t = np.linspace(traj.t0, traj.tf, 4001)
    p = robot.fk_batch(traj.position(t))[:, :3, 3]
    radius = np.linalg.norm(p0 - center)
    assert np.abs(np.linalg.norm(p - center, axis=1) - radius).max() < 1e-6
    np.testing.assert_allclose(p[-1], p0, atol=1e-9)
    # the best uniformly scaled quintic law over the same circle takes longer
    quint = ts.plan_path(robot, q0, circle, time_law='quintic', duration=1.0, fit_to_limits=True)
    assert traj.duration < quint.trajectory.duration


def test_acceleration_limit_alone_gives_the_triangle():
    q0, qf = np.array([0.0, 0.5, -0.2]), np.array([1.5, -0.5, 0.4])
    d = qf - q0
    L = np.linalg.norm(d)
    A = np.min(AMAX / np.abs(d / L))
    traj = multipoint.plan_via(np.array([q0, qf]), method='time_optimal', amax=AMAX)
    assert traj.duration == pytest.approx(2.0 * np.sqrt(L / A), rel=2e-3)
    rep = check_limits(traj, None, AMAX)
    assert rep.ok and rep.ratio == pytest.approx(1.0, abs=1e-9)


def test_a_path_that_turns_back_stops_at_the_turn():
    # one joint out and back: q' vanishes at the middle waypoint, so the motion is two
    # rest-to-rest trapezoids (1 rad at vmax 1, amax 2: 1.5 s each)
    Q = np.array([[0.0], [1.0], [0.0]])
    traj = multipoint.plan_via(Q, method='time_optimal', vmax=[1.0], amax=[2.0])
    assert traj.duration == pytest.approx(3.0, rel=2e-3)
    assert check_limits(traj, [1.0], [2.0]).ok
    np.testing.assert_allclose(traj.position(traj.waypoint_times), Q, atol=1e-12)
    assert traj.position(np.linspace(traj.t0, traj.tf, 2001)).max() <= 1.0 + 1e-12


def test_start_velocity_along_a_straight_line_is_the_trapezoid_from_that_speed():
    # leaving along the line at s0 = V/2: accelerate to V, cruise, brake (closed form)
    q0, qf = np.array([0.3, 0.2, -0.1]), np.array([2.0, -1.0, 3.0])
    d = qf - q0
    L = np.linalg.norm(d)
    u = d / L
    V, A = np.min(VMAX / np.abs(u)), np.min(AMAX / np.abs(u))
    s0 = 0.5 * V
    T = (V - s0) / A + V / A + (L - (V * V - s0 * s0) / (2 * A) - V * V / (2 * A)) / V
    traj = multipoint.plan_via(np.array([q0, qf]), method='time_optimal', vmax=VMAX, amax=AMAX,
                               v0=s0 * u)
    assert traj.duration == pytest.approx(T, rel=1e-5)
    assert traj.duration >= T * (1 - 1e-12)
    np.testing.assert_allclose(traj.velocity(traj.t0), s0 * u, atol=1e-12)
    assert check_limits(traj, VMAX, AMAX).ok


def test_smooth_path_is_no_slower_than_a_finer_exact_first_order_law():
    # the first-order law (sdd constant per interval, limits on whole intervals) is an exact
    # motion within the limits, so its duration bounds the optimum from above and shrinks as
    # its grid gets finer (its loss is first order in the step); the default law must beat
    # it on a 10x finer grid, keep its limits exactly and at 20 kHz, and keep its duration
    # when the same curve is sampled 20x more densely
    Q = smooth_curve(50)
    fine = time_optimal_via(Q, VMAX, AMAX, order=1, resolution=1e-4, turn=0.008)
    assert check_limits(fine, VMAX, AMAX).ok
    durations = []
    for n in (50, 1000):
        traj = multipoint.plan_via(smooth_curve(n), method='time_optimal', vmax=VMAX,
                                   amax=AMAX)
        rep = check_limits(traj, VMAX, AMAX)
        assert rep.ok, rep.worst
        rv, ra = dense_ratios(traj, VMAX, AMAX)
        assert rv <= 1 + 1e-9 and ra <= 1 + 1e-9
        np.testing.assert_allclose(traj.velocity([traj.t0, traj.tf]), 0.0, atol=1e-12)
        durations.append(traj.duration)
    assert durations[0] < fine.duration
    assert durations[1] == pytest.approx(durations[0], rel=1e-3)


@pytest.mark.parametrize('seed', range(4))
def test_random_smooth_curves_stay_within_the_limits_everywhere(seed):
    # the second-order law on smooth curves (random joints, frequencies, limits; every other
    # one without a velocity limit): exact peaks and 20 kHz samples within the limits, through
    # every waypoint, rest to rest
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    tau = np.linspace(0.0, 1.0, int(rng.integers(10, 60)))[:, None]
    Q = rng.uniform(0.3, 2, n) * np.sin(rng.uniform(1, 12, n) * tau + rng.uniform(0, 6, n))
    vmax = None if seed % 2 else rng.uniform(0.5, 3, n)
    amax = rng.uniform(1, 10, n)
    traj = time_optimal_via(Q, vmax, amax)
    rep = check_limits(traj, vmax, amax)
    assert rep.ok, rep.worst
    _, _, qd, qdd = traj.sample(20000.0)
    assert np.max(np.abs(qdd) / amax) <= 1 + 1e-9
    if vmax is not None:
        assert np.max(np.abs(qd) / vmax) <= 1 + 1e-9
    np.testing.assert_allclose(traj.position(traj.waypoint_times), Q, atol=1e-9)
    np.testing.assert_allclose(traj.velocity([traj.t0, traj.tf]), 0.0, atol=1e-12)


def test_two_point_chains_joined_at_restarts_solve_each_chain_alone():
    # two independent grids solved as one sweep, joined by a restart interval, give the same
    # x as each solved alone (with its own end values)
    from trajectory_planner.phase_plane import integrate_two_point, node_rows
    rng = np.random.default_rng(3)

    def chain(G):
        a = rng.uniform(0.5, 1.5, (G, 3)) * rng.choice([-1, 1], 3)
        b = rng.uniform(-1, 1, (G, 3))
        w, r = node_rows(a, b, np.broadcast_to(AMAX, a.shape))
        return np.full(G, 4.0), w, r, rng.uniform(0.01, 0.03, G - 1)
    (c1, w1, r1, h1), (c2, w2, r2, h2) = chain(40), chain(30)
    alone = [integrate_two_point(c1, w1, r1, h1, 0.5, 1.0)[0],
             integrate_two_point(c2, w2, r2, h2, 2.0, 0.0)[0]]
    restart = np.concatenate([np.zeros(39, bool), [True], np.zeros(29, bool)])
    pin = np.concatenate([np.zeros(39), [1.0, 2.0], np.zeros(29)])
    x, _ = integrate_two_point(np.concatenate([c1, c2]), np.vstack([w1, w2]),
                               np.vstack([r1, r2]), np.concatenate([h1, [1.0], h2]), 0.5, 0.0,
                               restart, pin)
    np.testing.assert_allclose(x, np.concatenate(alone), rtol=1e-12, atol=1e-15)


def test_refining_in_windows_matches_refining_the_whole_grid(monkeypatch):
    # the refinement re-solves only windows around the split intervals; solving the whole
    # refined grid instead (no windows) gives the same duration, and both keep the limits
    from trajectory_planner.multipoint import topp
    Q = smooth_curve(50)
    windowed = time_optimal_via(Q, VMAX, AMAX)
    monkeypatch.setattr(topp, 'WINDOW', ())
    whole = time_optimal_via(Q, VMAX, AMAX)
    for traj in (windowed, whole):
        assert traj.curve.c.shape[0] == 10          # the second-order law (degree 9)
        assert check_limits(traj, VMAX, AMAX).ok
    assert windowed.duration == pytest.approx(whole.duration, rel=1e-5)
