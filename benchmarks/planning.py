"""Planning benchmarks, each next to its reference measured in the same run.

- one 6-joint time-optimal trapezoid from a moving state (the planner's goal path) and one
  rest-to-rest ``profiles.trapezoidal``, per call, timed in turns with Ruckig on the same moves
  (second order: max_jerk = inf; CPU time, ratio: median of the turns' ratios) and their
  durations' largest relative difference;
- via points timed from the limits, next to TOPP-RA and scipy (``bench_splines`` (a), (b));
- 10,000 rest-to-rest plans as one batch, next to Ruckig (``bench_p2p`` (c));
- the time-optimal motion along via points next to TOPP-RA (``topp``): durations, planning
  times and exact/sampled peaks on random walks and one smooth path sampled ever more densely;
- jerk-limited plans (``jerk``): one 6-joint S-curve per call and a 10,000-plan batch next to
  Ruckig, and jerk-limited via points next to Ruckig stopping at every via and TOPP-RA.

Run: ``.venv/bin/python benchmarks/planning.py`` (Ruckig comes with the ``test`` extra, TOPP-RA
with ``bench``). Figures are medians of several runs; the machine is shared, so compare ratios.
Nothing here asserts timings.
"""
import math
import os
import pathlib
import platform
import statistics
import sys
import time
import traceback

import numpy as np
import scipy

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import bench_p2p  # noqa: E402
import bench_splines  # noqa: E402
import jerk as jerk_bench  # noqa: E402
import topp as topp_bench  # noqa: E402

from trajectory_planner import profiles  # noqa: E402

N_JOINTS = 6
VMAX = bench_p2p.VMAX
AMAX = bench_p2p.AMAX


def moving_moves(count=200, seed=1):
    """(q0, v0, qf): random starts moving at up to the velocity limit, random goals."""
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (count, N_JOINTS))
    qf = rng.uniform(-np.pi, np.pi, (count, N_JOINTS))
    v0 = rng.uniform(-1.0, 1.0, (count, N_JOINTS)) * VMAX
    return q0, v0, qf


def in_turns(runs, repeats=25):
    """Per-call CPU times (s) of several (fn, args) timed in turns, and their ratios to the first.

    Each repeat runs every fn over all its argument tuples twice, one fn right after the other,
    and times the second pass on this process's CPU time (``time.process_time``: the time other
    processes of a shared machine take is not counted; the first pass warms the caches, which
    the other fn filled: Ruckig timed right after our plans reads 10-20% slower). Returns the
    medians over repeats of each one's mean time per call, and the median over repeats of each
    one's time divided by the first one's in the same repeat.
    """
    times = [[] for _ in runs]
    for _ in range(repeats):
        for (fn, args), out in zip(runs, times):
            for a in args:
                fn(*a)
            t = time.process_time()
            for a in args:
                fn(*a)
            out.append((time.process_time() - t) / len(args))
    ratios = [statistics.median(x / r for x, r in zip(out, times[0])) for out in times]
    return [statistics.median(out) for out in times], ratios


def ruckig_reference(q0, v0, qf):
    """(call, args, durations, version): one Ruckig plan per call on the same moves (second
    order: max_jerk = inf), durations filled in by the calls; None without ruckig."""
    try:
        import ruckig
    except ImportError:
        return None
    otg = ruckig.Ruckig(N_JOINTS)
    inp = ruckig.InputParameter(N_JOINTS)
    out = ruckig.Trajectory(N_JOINTS)
    inp.max_velocity = list(VMAX)
    inp.max_acceleration = list(AMAX)
    inp.max_jerk = [math.inf] * N_JOINTS
    durations = np.empty(len(q0))

    def call(i, a, v, b):
        inp.current_position = a
        inp.current_velocity = v
        inp.target_position = b
        otg.calculate(inp, out)
        durations[i] = out.duration

    args = [(i, a, v, b) for i, (a, v, b) in enumerate(zip(q0.tolist(), v0.tolist(),
                                                           qf.tolist()))]
    return call, args, durations, getattr(ruckig, '__version__', '')


def single_plans():
    """Print one-plan figures next to Ruckig, timed in turns with it; returns them as a dict."""
    q0, v0, qf = moving_moves()
    rest = np.zeros_like(v0)
    res = {}
    for label, fn, starts in (
            ('trapezoid_from_state (moving start)', lambda a, v, b: profiles.trapezoid_from_state(
                a, v, b, VMAX, AMAX), v0),
            ('profiles.trapezoidal (rest to rest)', lambda a, v, b: profiles.trapezoidal(
                a, b, VMAX, AMAX), rest)):
        args = list(zip(q0, starts, qf))
        ours_T = np.array([fn(*a).duration for a in args])
        ref = ruckig_reference(q0, starts, qf)
        label = f'one 6-joint plan, {label:38s}'
        if ref is None:
            res[label] = {'ours_us': in_turns([(fn, args)])[0][0] * 1e6}
            print(f'{label} ours {res[label]["ours_us"]:8.1f} us/call   Ruckig: not installed')
            continue
        call, rargs, T_ref, version = ref
        (t_ref, ours), (_, ratio) = in_turns([(call, rargs), (fn, args)])
        rel = float(np.max(np.abs(ours_T - T_ref) / T_ref))
        res[label] = dict(ours_us=ours * 1e6, ruckig_us=t_ref * 1e6, ratio=ratio, max_rel=rel)
        print(f'{label} ours {ours * 1e6:8.1f} us/call   Ruckig {version} {t_ref * 1e6:6.2f} '
              f'us/call   ratio {ratio:5.1f}x   durations max rel diff {rel:.1e}')
    return res


def _section(name, fn):
    print(f'== {name} ==', flush=True)
    try:
        return fn()
    except Exception:                                  # report and go on with the other parts
        traceback.print_exc()
        print(f'{name}: FAILED (see the traceback above)')
        return None


def main():
    """Run every planning benchmark and print its lines; returns 0."""
    print(f'python {platform.python_version()}, numpy {np.__version__}, '
          f'scipy {scipy.__version__}, {os.cpu_count()} CPUs')
    _section('single plans, next to Ruckig', single_plans)
    _section('splines (a) and (b)', bench_splines.run)
    _section('p2p (c)', bench_p2p.run)
    _section('time-optimal along via points, next to TOPP-RA', topp_bench.run)
    _section('jerk-limited, next to Ruckig and TOPP-RA', jerk_bench.run)
    return 0


if __name__ == '__main__':
    sys.exit(main())
