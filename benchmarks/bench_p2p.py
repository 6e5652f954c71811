"""Benchmark (c): 10,000 rest-to-rest 6-joint time-optimal synchronized trapezoids as one batch.

Prints our amortized time per plan (median of several runs) and, when ``ruckig`` is importable
(``pip install ruckig``), Ruckig's per-call time with the jerk limit off (max_jerk = inf) and the
largest relative difference between its durations and ours on the same moves.

Run: ``.venv/bin/python benchmarks/bench_p2p.py``; ``benchmarks/planning.py`` calls :func:`run`.
"""
import math
import statistics
import time

import numpy as np

from trajectory_planner import profiles

N_PLANS = 10_000
N_JOINTS = 6
VMAX = np.array([2.0, 1.5, 2.5, 3.0, 3.0, 4.0])
AMAX = np.array([4.0, 3.0, 5.0, 8.0, 8.0, 10.0])


def moves(n_plans=N_PLANS, n_joints=N_JOINTS, seed=0):
    """Random rest-to-rest moves in [-pi, pi]^n (a few short ones to get triangular profiles)."""
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (n_plans, n_joints))
    qf = rng.uniform(-np.pi, np.pi, (n_plans, n_joints))
    short = rng.random(n_plans) < 0.2
    qf[short] = q0[short] + rng.uniform(-0.2, 0.2, (short.sum(), n_joints))
    return q0, qf


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def ruckig_durations(q0, qf, vmax, amax):
    """Ruckig's durations (jerk limit off) and its median per-call time in seconds, or None."""
    try:
        import ruckig
    except ImportError:
        return None
    n = q0.shape[1]
    otg = ruckig.Ruckig(n)
    inp = ruckig.InputParameter(n)
    inp.max_velocity = list(vmax)
    inp.max_acceleration = list(amax)
    inp.max_jerk = [math.inf] * n
    out = ruckig.Trajectory(n)
    q0l, qfl = q0.tolist(), qf.tolist()
    durations = np.empty(len(q0l))
    per_call = []
    for _ in range(3):
        t = time.perf_counter()
        for i in range(len(q0l)):
            inp.current_position = q0l[i]
            inp.target_position = qfl[i]
            otg.calculate(inp, out)
            durations[i] = out.duration
        per_call.append((time.perf_counter() - t) / len(q0l))
    return durations, statistics.median(per_call), ruckig


def run(n_plans=N_PLANS, repeats=7):
    """Measure and print benchmark (c); returns the figures as a dict."""
    q0, qf = moves(n_plans)
    batch = profiles.trapezoid_batch(q0, qf, VMAX, AMAX)      # warm-up
    t_batch = _median_time(lambda: profiles.trapezoid_batch(q0, qf, VMAX, AMAX), repeats)
    ours_us = t_batch / n_plans * 1e6
    t_single = _median_time(lambda: profiles.trapezoidal(q0[0], qf[0], VMAX, AMAX), repeats)
    t_built = _median_time(lambda: profiles.trapezoidal(q0[0], qf[0], VMAX, AMAX).curve, repeats)
    res = {'plans': n_plans, 'ours_us_per_plan': ours_us, 'single_trajectory_us': t_single * 1e6,
           'single_with_ppoly_us': t_built * 1e6}
    print(f'(c) {n_plans} rest-to-rest {q0.shape[1]}-joint time-optimal synchronized trapezoids '
          f'in one batch: ours {ours_us:.3f} us/plan amortized (median of {repeats}; '
          f'target < 5 us)')
    print(f'    one plan as a checked Trajectory (profiles.trapezoidal): {t_single * 1e6:.0f} us; '
          f'with its PPoly built (built on first use): {t_built * 1e6:.0f} us')
    ref = ruckig_durations(q0, qf, VMAX, AMAX)
    if ref is None:
        print('    Ruckig: not installed (pip install ruckig) -- no reference figure')
        return res
    dur, per_call, mod = ref
    rel = np.abs(batch.duration - dur) / dur
    res.update(ruckig_us_per_call=per_call * 1e6, max_rel_duration_diff=float(rel.max()))
    version = getattr(mod, '__version__', '')
    print(f'    Ruckig {version} (max_jerk = inf), calculate() from Python: '
          f'{per_call * 1e6:.3f} us/call; ours/Ruckig = {ours_us / (per_call * 1e6):.3f}')
    print(f'    largest relative duration difference vs Ruckig: {rel.max():.3e} '
          f'(target <= 1e-9)')
    return res


if __name__ == '__main__':
    run()
