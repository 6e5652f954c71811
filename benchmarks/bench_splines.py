"""Benchmarks (a) and (b): via-point C2 splines.

(a) 6 joints x 10 via points, C2 spline with limit-driven timing (``multipoint.plan_via``),
    sampled at 1 kHz (q, qd, qdd): our median time, next to the same data (our chosen times)
    through bare ``scipy.interpolate.CubicSpline`` + sampling; with ``toppra`` importable
    (``pip install toppra``), TOPP-RA's time and trajectory duration on the same waypoints and
    limits, and the peak/limit ratios of both results sampled at 1 kHz.
(b) 6 joints x 100,000 via points: spline build + evaluation (q, qd, qdd at 200,000 times),
    ours (``multipoint.cubic_spline`` + ``Trajectory.evaluate``) vs bare scipy, as a ratio.

Targets: (a) under 2 ms; (b) at most 1.5x scipy.
Run: ``.venv/bin/python benchmarks/bench_splines.py``; ``benchmarks/planning.py`` calls :func:`run`.
"""
import statistics
import time

import numpy as np
from scipy.interpolate import CubicSpline

from trajectory_planner import multipoint
from trajectory_planner.timing import peak_abs

N_JOINTS = 6
VMAX = np.array([2.0, 1.5, 2.5, 3.0, 3.0, 4.0])
AMAX = np.array([4.0, 3.0, 5.0, 8.0, 8.0, 10.0])


def waypoints(n_points, n_joints=N_JOINTS, seed=0):
    """A random walk of joint positions (rad), steps uniform in [-1, 1]."""
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-1.0, 1.0, (n_points, n_joints)), axis=0)


def _median(fn, repeats):
    out = None
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def _median_pair(fa, fb, repeats):
    """Medians of fa and fb timed alternately (fair under a varying machine load)."""
    ta, tb = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        fa()
        ta.append(time.perf_counter() - t)
        t = time.perf_counter()
        fb()
        tb.append(time.perf_counter() - t)
    return statistics.median(ta), statistics.median(tb)


def _ratio(qd, qdd):
    return max(np.max(np.abs(qd).max(axis=0) / VMAX), np.max(np.abs(qdd).max(axis=0) / AMAX))


def _toppra(q, repeats):
    try:
        import toppra
        import toppra.algorithm as algo
        import toppra.constraint as constraint
    except ImportError:
        return None
    toppra.setup_logging('WARNING') if hasattr(toppra, 'setup_logging') else None
    vlim = np.column_stack([-VMAX, VMAX])
    alim = np.column_stack([-AMAX, AMAX])
    ss = np.linspace(0.0, 1.0, q.shape[0])

    def plan():
        path = toppra.SplineInterpolator(ss, q)
        inst = algo.TOPPRA([constraint.JointVelocityConstraint(vlim),
                            constraint.JointAccelerationConstraint(alim)], path,
                           parametrizer='ParametrizeConstAccel')
        jt = inst.compute_trajectory()
        t = np.arange(0.0, jt.duration, 1e-3)
        return jt, jt(t), jt(t, 1), jt(t, 2)

    plan()
    dt, (jt, _, qd, qdd) = _median(plan, repeats)
    return dt, float(jt.duration), _ratio(qd, qdd)


def bench_a(repeats=50):
    """(a): returns a dict of figures (seconds, ratios)."""
    q = waypoints(10)

    def ours():
        traj = multipoint.plan_via(q, method='spline', vmax=VMAX, amax=AMAX)
        return traj, traj.sample(1000.0)

    traj, smp = ours()
    times = traj.waypoint_times
    t_s = smp.t

    def bare():
        cs = CubicSpline(times, q, axis=0, bc_type='clamped')
        return cs(t_s), cs(t_s, 1), cs(t_s, 2)

    bare()
    t_ours, t_scipy = _median_pair(ours, bare, repeats)
    t_plan, _ = _median(lambda: multipoint.plan_via(q, method='spline', vmax=VMAX, amax=AMAX),
                        repeats)
    exact = max(np.max(peak_abs(traj, 1) / VMAX), np.max(peak_abs(traj, 2) / AMAX))
    res = {'ours_s': t_ours, 'scipy_s': t_scipy, 'plan_s': t_plan, 'duration': traj.duration,
           'ours_ratio': exact, 'samples': t_s.size}
    tp = _toppra(q, max(5, repeats // 5))
    if tp is not None:
        res.update(toppra_s=tp[0], toppra_duration=tp[1], toppra_ratio=tp[2])
    return res


def bench_b(n_points=100_000, repeats=7):
    """(b): returns a dict with our and scipy's median build+evaluate times and their ratio."""
    rng = np.random.default_rng(1)
    q = waypoints(n_points, seed=1)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.05, n_points - 1))])
    t_eval = np.sort(rng.uniform(times[0], times[-1], 2 * n_points))

    def ours():
        traj = multipoint.cubic_spline(times, q)
        return traj.evaluate(t_eval, 0), traj.evaluate(t_eval, 1), traj.evaluate(t_eval, 2)

    def bare():
        cs = CubicSpline(times, q, axis=0, bc_type='clamped')
        return cs(t_eval), cs(t_eval, 1), cs(t_eval, 2)

    a, b = ours(), bare()
    t_ours, t_scipy = _median_pair(ours, bare, repeats)
    err = max(np.abs(x - y).max() for x, y in zip(a, b))
    return {'ours_s': t_ours, 'scipy_s': t_scipy, 'ratio': t_ours / t_scipy, 'max_diff': err}


def run(repeats=101):
    """Run (a) and (b) and print one line per figure; returns {'a': ..., 'b': ...}."""
    a = bench_a(repeats)
    print(f"(a) 6 joints x 10 via points, C2 spline, limit-driven timing, 1 kHz "
          f"({a['samples']} samples of q, qd, qdd):")
    print(f"    ours (plan_via + sample): {a['ours_s'] * 1e3:8.3f} ms median   "
          f"[target < 2 ms: {'met' if a['ours_s'] < 2e-3 else 'NOT met'}]")
    print(f"    of which plan_via alone: {a['plan_s'] * 1e3:8.3f} ms median")
    print(f"    bare scipy CubicSpline + sampling (our times): {a['scipy_s'] * 1e3:8.3f} ms median "
          f"(ratio {a['ours_s'] / a['scipy_s']:.2f}x)")
    print(f"    duration ours {a['duration']:.4f} s, peak/limit (exact) {a['ours_ratio']:.12f}")
    if 'toppra_s' in a:
        print(f"    TOPP-RA (spline path, const-accel parametrizer, + 1 kHz sampling): "
              f"{a['toppra_s'] * 1e3:8.3f} ms median, duration {a['toppra_duration']:.4f} s, "
              f"peak/limit at 1 kHz {a['toppra_ratio']:.6f} (limits are enforced at its grid "
              f"points only; its path is a spline in the path parameter, not through the "
              f"waypoints at our times)")
        print(f"    duration ours/TOPP-RA: {a['duration'] / a['toppra_duration']:.4f}")
    else:
        print('    TOPP-RA: not installed (pip install toppra)')
    b = bench_b()
    print('(b) 6 joints x 100,000 via points, spline build + q/qd/qdd at 200,000 times:')
    print(f"    ours {b['ours_s'] * 1e3:8.2f} ms, scipy {b['scipy_s'] * 1e3:8.2f} ms median, "
          f"ratio {b['ratio']:.3f}x [target <= 1.5x: {'met' if b['ratio'] <= 1.5 else 'NOT met'}]"
          f", max |diff| {b['max_diff']:.1e}")
    return {'a': a, 'b': b}


if __name__ == '__main__':
    run()
