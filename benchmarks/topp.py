"""Time-optimal motion along via points: ``plan_via(method='time_optimal')`` next to TOPP-RA.

Same waypoints, same limits (6 joints, velocity and acceleration), measured in the same run:

- random walks of 10, 200 and 1000 waypoints (steps uniform in [-1, 1] rad);
- one smooth closed-form joint curve sampled at 50, 200, 1000 and 5000 points.

Per row: both durations and their ratio (target <= 1.00), both planning times (medians) and
their ratio (target: ours at least 10x faster), and each side's peak |qd|/vmax and |qdd|/amax,
from the exact pieces (our degree-6 pieces; TOPP-RA's output spline, both through
``peaks.peak_abs``) and from 10 kHz samples (target for ours: never above 1 + 1e-9). The last
line compares the smooth path's durations across samplings (target: within 1%); the row "fine
grid" plans the 50 samples with ``resolution=1e-4, turn=0.01``, the row "first order" with
``order=1`` (sdd constant per interval: faster, its duration first order in the grid step).
TOPP-RA gets
its usual set-up: ``SplineInterpolator`` on a uniform path parameter, its own grid, and its
spline parametrizer. Nothing here asserts timings.

Run: ``.venv/bin/python benchmarks/topp.py`` (needs ``toppra``, the ``bench`` extra);
``benchmarks/planning.py`` calls :func:`run`.
"""
import logging
import statistics
import time

import numpy as np

from trajectory_planner import multipoint
from trajectory_planner.peaks import peak_abs
from trajectory_planner.trajectory import Trajectory

VMAX = np.array([2.0, 1.5, 2.5, 3.0, 3.0, 4.0])
AMAX = np.array([4.0, 3.0, 5.0, 8.0, 8.0, 10.0])
RATE = 10_000.0


def random_walk(n_points, seed=0):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-1.0, 1.0, (n_points, VMAX.size)), axis=0)


def smooth_path(n_points):
    """q_j(tau) = A_j sin(w_j tau + phi_j), tau in [0, 1], sampled at n_points."""
    tau = np.linspace(0.0, 1.0, n_points)[:, None]
    amp = np.array([1.5, 1.0, 1.2, 2.0, 1.8, 2.5])
    w = np.array([2.0, 3.0, 1.5, 4.0, 2.5, 3.5]) * np.pi
    return amp * np.sin(w * tau + 0.7 * np.arange(VMAX.size))


def _timed(fn, repeats):
    out, times = None, []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def _sampled_ratios(evaluate, t0, tf):
    """Peak |qd|/vmax and |qdd|/amax of evaluate(t, order) at RATE Hz, in chunks."""
    t_all = np.append(np.arange(t0, tf, 1.0 / RATE), tf)
    rv = ra = 0.0
    for t in np.array_split(t_all, max(1, t_all.size // 500_000)):
        rv = max(rv, float(np.max(np.abs(evaluate(t, 1)) / VMAX)))
        ra = max(ra, float(np.max(np.abs(evaluate(t, 2)) / AMAX)))
    return rv, ra


def _exact_ratios(traj):
    return (float(np.max(peak_abs(traj, 1) / VMAX)), float(np.max(peak_abs(traj, 2) / AMAX)))


def _toppra_plan(q):
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    path = toppra.SplineInterpolator(np.linspace(0.0, 1.0, q.shape[0]), q)
    inst = algo.TOPPRA([constraint.JointVelocityConstraint(np.column_stack([-VMAX, VMAX])),
                        constraint.JointAccelerationConstraint(np.column_stack([-AMAX, AMAX]))],
                       path, parametrizer='ParametrizeSpline')
    return inst.compute_trajectory()


def row(label, q, repeats, **grid):
    """One row's figures (dict); TOPP-RA's are None when it is not installed. ``grid``:
    ``resolution``/``turn`` for plan_via (default: its defaults)."""
    def ours():
        return multipoint.plan_via(q, method='time_optimal', vmax=VMAX, amax=AMAX, **grid)

    ours()
    t_ours, traj = _timed(ours, max(3, repeats))
    res = {'label': label, 'T': traj.duration, 't_plan': t_ours,
           'exact': _exact_ratios(traj),
           'sampled': _sampled_ratios(traj.evaluate, traj.t0, traj.tf)}
    try:
        import toppra  # noqa: F401
    except ImportError:
        return res
    logging.getLogger('toppra').setLevel(logging.ERROR)
    t_ref, jt = _timed(lambda: _toppra_plan(q), repeats)
    spline = getattr(jt, 'cspl', None)
    res.update(T_ref=float(jt.duration), t_ref=t_ref,
               sampled_ref=_sampled_ratios(lambda t, k: jt(t, k), 0.0, float(jt.duration)),
               exact_ref=_exact_ratios(Trajectory(spline)) if spline is not None else None)
    return res


def _fmt(pair):
    return 'n/a' if pair is None else f'{pair[0]:.10f} / {pair[1]:.10f}'


def run():
    """Print one line per row and the density check; returns the rows (dicts)."""
    rows = []
    cases = [(f'random walk, {n}', random_walk(n), reps, {})
             for n, reps in ((10, 7), (200, 3), (1000, 1))]
    cases += [(f'smooth path sampled at {n}', smooth_path(n), 5, {})
              for n in (50, 200, 1000, 5000)]
    # the same 50 samples on a 10x finer grid: what a finer grid buys in duration, at what cost
    cases += [('smooth 50, fine grid', smooth_path(50), 5, {'resolution': 1e-4, 'turn': 0.01})]
    # the first-order law (sdd constant per interval) on its default grid: the previous default
    cases += [('smooth 50, first order', smooth_path(50), 5, {'order': 1})]
    print('peaks are max |qd|/vmax / max |qdd|/amax over all joints; targets: duration ratio '
          '<= 1.00, planning ratio <= 0.1, our peaks <= 1 + 1e-9')
    for label, q, reps, grid in cases:
        r = row(label, q, reps, **grid)
        rows.append(r)
        line = (f"{label:28s} ours {r['T']:9.3f} s in {r['t_plan'] * 1e3:9.2f} ms, peaks exact "
                f"{_fmt(r['exact'])}, 10 kHz {_fmt(r['sampled'])}")
        print(line, flush=True)
        if 'T_ref' in r:
            print(f"{'':28s} TOPP-RA {r['T_ref']:9.3f} s in {r['t_ref'] * 1e3:9.2f} ms, peaks "
                  f"exact {_fmt(r['exact_ref'])}, 10 kHz {_fmt(r['sampled_ref'])}")
            print(f"{'':28s} duration ours/TOPP-RA {r['T'] / r['T_ref']:.4f}   planning time "
                  f"ours/TOPP-RA {r['t_plan'] / r['t_ref']:.4f}", flush=True)
        else:
            print(f"{'':28s} TOPP-RA: not installed (pip install toppra)")
    smooth = [r['T'] for r in rows if r['label'].startswith('smooth path')]
    spread = (max(smooth) - min(smooth)) / min(smooth)
    print(f'smooth path, durations over the 4 samplings: {min(smooth):.4f} .. {max(smooth):.4f} s, '
          f'spread {spread * 100:.2f}% [target <= 1%: {"met" if spread <= 0.01 else "NOT met"}]')
    return rows


if __name__ == '__main__':
    run()
