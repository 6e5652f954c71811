"""Jerk-limited planning (issue 12) next to Ruckig and TOPP-RA, measured in the same run.

- one 6-joint jerk-limited plan per call: ``profiles.scurve`` (rest to rest, our closed form)
  and ``profiles.scurve_from_state`` (moving start: Ruckig's step converted into our exact
  piecewise cubics), next to Ruckig's own per-call time on the same moves, and the largest
  relative difference of the durations;
- 10,000 rest-to-rest 6-joint plans as one ``profiles.scurve_batch``, amortized per plan, next
  to Ruckig's per-call time on the same moves (target: at or below it);
- via points (random 6-joint walks, steps uniform in [-1, 1] rad, 10 and 50 vias):
  ``plan_via(method='scurve')`` next to Ruckig stopping at every via (the sum of its
  rest-to-rest durations) and next to TOPP-RA along the path without jerk limits, each with
  its peak |jerk| / jmax (exact pieces; TOPP-RA's output spline has finite but large jerk).
  Target: at least 30% shorter than stopping. The ratio depends on jmax / amax (how long
  reaching amax takes), so three jerk levels are shown, each next to a lower bound no planner
  can beat (:func:`lower_bound`: no jerk limit, only that a joint turning back at a via makes
  one of its two segments at least as slow as from rest): how much of the gap is left.

Limits: ``topp.VMAX``/``AMAX``; jmax = 5 amax unless a row says otherwise. Run:
``.venv/bin/python benchmarks/jerk.py`` (``planning.py`` calls :func:`run`). Medians; the
machine is shared, so compare ratios. Nothing here asserts timings.
"""
import functools
import logging
import statistics

import numpy as np
from topp import AMAX, VMAX, _toppra_plan, random_walk
from topp import _timed as _median

from trajectory_planner import multipoint, profiles
from trajectory_planner.peaks import peak_abs
from trajectory_planner.trajectory import Trajectory

N_JOINTS = VMAX.size
JMAX = 5.0 * AMAX


class _Ruckig:
    def __init__(self, jmax=JMAX):
        import ruckig
        self.otg = ruckig.Ruckig(N_JOINTS)
        self.inp = ruckig.InputParameter(N_JOINTS)
        self.out = ruckig.Trajectory(N_JOINTS)
        self.inp.max_velocity = VMAX.tolist()
        self.inp.max_acceleration = AMAX.tolist()
        self.inp.max_jerk = list(jmax)

    def plan(self, q0, v0, a0, qf):
        inp = self.inp
        inp.current_position, inp.current_velocity, inp.current_acceleration = q0, v0, a0
        inp.target_position = qf
        self.otg.calculate(inp, self.out)
        return self.out.duration

    def per_call(self, moves, repeats=5):
        """(median per-call time (s), durations) over the moves (lists)."""
        def run():
            return [self.plan(*m) for m in moves]
        t, T = _median(run, repeats)
        return t / len(moves), np.array(T)


def _moves(count, seed, moving):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (count, N_JOINTS))
    qf = rng.uniform(-np.pi, np.pi, (count, N_JOINTS))
    v0 = a0 = np.zeros_like(q0)
    if moving:
        v0 = rng.uniform(-0.5, 0.5, (count, N_JOINTS)) * VMAX
        a0 = rng.uniform(-0.5, 0.5, (count, N_JOINTS)) * AMAX
    return q0, v0, a0, qf


def _plan_all(moving, q0, v0, a0, qf):
    if moving:
        return [profiles.scurve_from_state(*m, VMAX, AMAX, JMAX) for m in zip(q0, v0, a0, qf)]
    return [profiles.scurve(a, b, VMAX, AMAX, JMAX) for a, b in zip(q0, qf)]


def single_plans(ref):
    for label, moving in (('scurve (rest to rest)', False),
                          ('scurve_from_state (moving start)', True)):
        moves = _moves(200, 3 + moving, moving)
        t, trajs = _median(functools.partial(_plan_all, moving, *moves), 5)
        ours = t / len(trajs)
        T = np.array([tr.duration for tr in trajs])
        line = f'one 6-joint plan, {label:34s} ours {ours * 1e6:8.1f} us/call'
        if ref is None:
            print(line + '   Ruckig: not installed')
            continue
        t_ref, T_ref = ref.per_call(list(zip(*(m.tolist() for m in moves))))
        rel = float(np.max(np.abs(T - T_ref) / T_ref))
        print(f'{line}   Ruckig {t_ref * 1e6:6.2f} us/call   ratio {ours / t_ref:5.1f}x   '
              f'durations max rel diff {rel:.1e}')


def batch(ref, count=10_000):
    q0, _, _, qf = _moves(count, 7, False)
    profiles.scurve_batch(q0[:10], qf[:10], VMAX, AMAX, JMAX)                  # warm-up
    t, b = _median(lambda: profiles.scurve_batch(q0, qf, VMAX, AMAX, JMAX), 5)
    line = f'{count} rest-to-rest 6-joint plans, scurve_batch: {t * 1e6 / count:6.2f} us/plan'
    if ref is None:
        print(line + '   Ruckig: not installed')
        return
    zero = [0.0] * N_JOINTS
    t_ref, T_ref = ref.per_call([(a, zero, zero, c) for a, c in zip(q0.tolist(), qf.tolist())],
                                repeats=3)
    rel = float(np.max(np.abs(b.duration - T_ref) / T_ref))
    print(f'{line} (amortized)   Ruckig {t_ref * 1e6:6.2f} us/call   ratio '
          f'{t * 1e6 / count / (t_ref * 1e6):5.2f}   durations max rel diff {rel:.1e}   '
          f'phase-synchronized {b.phase_sync.mean():.0%}')


def _ratios(traj, jmax):
    return tuple(float(np.max(peak_abs(traj, k) / lim))
                 for k, lim in ((1, VMAX), (2, AMAX), (3, jmax)))


def _stopping(ref, q):
    zero = [0.0] * N_JOINTS
    return sum(ref.plan(q[k].tolist(), zero, zero, q[k + 1].tolist()) for k in range(len(q) - 1))


def _tau(d, start_rest, end_rest):
    """Least time (s) a joint with VMAX, AMAX (no jerk limit) needs for the distances ``d``
    (..., n), starting at rest or free (any speed up to vmax towards the target) and ending so."""
    v, a = VMAX, AMAX
    both = np.where(d >= v * v / a, d / v + v / a, 2.0 * np.sqrt(d / a))
    one = np.where(d >= v * v / (2.0 * a), d / v + v / (2.0 * a), np.sqrt(2.0 * d / a))
    return np.where(start_rest & end_rest, both,
                    np.where(start_rest | end_rest, one, d / v))


def lower_bound(q):
    """A duration no motion through the waypoints ``q`` (N, n) from rest to rest can beat,
    whatever its jerk: per segment the slowest joint's least time, where a joint that turns
    back at a via moves away from the next waypoint there or towards it from beyond (one of
    its two segments is at least as slow as from rest; the cheaper split is chosen by dynamic
    programming over the turning joints), and every other joint may pass at vmax."""
    D = np.diff(q, axis=0)
    d = np.abs(D)
    N = d.shape[0]                                            # segments
    turning = [np.flatnonzero(D[k - 1] * D[k] < 0) for k in range(1, N)]
    # choices at via k: bit i of c for the k-th via's turning joint i: 1 = the segment before
    # it ends free and the one after starts at rest, 0 = the other way round
    def rest_masks(k):              # (choices, n): start-at-rest of segment k, end-at-rest of k-1
        n = d.shape[1]
        if k == 0:
            return np.ones((1, n), bool), None
        joints = turning[k - 1]
        c = np.arange(2 ** joints.size)[:, None] >> np.arange(joints.size) & 1
        start = np.zeros((c.shape[0], n), bool)
        end = np.zeros((c.shape[0], n), bool)
        start[:, joints] = c == 1
        end[:, joints] = c == 0
        return start, end
    start, _ = rest_masks(0)
    value = np.zeros(1)
    for k in range(N):
        if k + 1 < N:
            nxt_start, end = rest_masks(k + 1)
        else:
            nxt_start, end = None, np.ones((1, d.shape[1]), bool)
        cost = _tau(d[k], start[:, None, :], end[None, :, :]).max(axis=2)    # (now, next)
        value = (value[:, None] + cost).min(axis=0)
        start = nxt_start
    return float(value.min())


def via_points(ref_factory, seeds=5):
    """Per number of vias and jerk level: walk 0 in detail, then ours/stopping over ``seeds``
    walks (the ratio varies with the walk)."""
    logging.getLogger('toppra').setLevel(logging.ERROR)
    print(f'peaks: max |qd|/vmax, |qdd|/amax, |jerk|/jmax over joints (exact pieces); walks '
          f'0..{seeds - 1}; TOPP-RA: walk 0, along the path, velocity and acceleration limits '
          f'only')
    for n_via in (10, 50):
        walks = [random_walk(n_via + 2, seed=s) for s in range(seeds)]
        try:
            jt = _toppra_plan(walks[0])
            topp_T = float(jt.duration)
            topp_j = peak_abs(Trajectory(jt.cspl), 3)
        except ImportError:
            topp_T = topp_j = None
        for factor in (2.0, 5.0, 20.0):
            jmax = factor * AMAX
            ref = ref_factory(jmax)
            ratios, bounds = [], []
            for i, q in enumerate(walks):
                t_plan, tr = _median(functools.partial(multipoint.plan_via, q, method='scurve',
                                                       vmax=VMAX, amax=AMAX, jmax=jmax),
                                     3 if i == 0 else 1)
                stop = None if ref is None else _stopping(ref, q)
                if stop is not None:
                    ratios.append(tr.duration / stop)
                    bounds.append(lower_bound(q) / stop)
                if i:
                    continue
                rv, ra, rj = _ratios(tr, jmax)
                line = (f'{n_via:2d} vias, jmax = {factor:4.1f} amax, walk 0: ours '
                        f'{tr.duration:8.3f} s (planned in {t_plan * 1e3:6.1f} ms, peaks '
                        f'{rv:.9f} {ra:.9f} {rj:.9f})')
                if stop is not None:
                    line += f'   Ruckig stopping at every via {stop:8.3f} s (jerk peak 1.0)'
                if topp_T is not None:
                    line += (f'   TOPP-RA {topp_T:8.3f} s, peak |jerk|/jmax '
                             f'{float(np.max(topp_j / jmax)):.1f}')
                print(line)
            if ratios:
                print(f'{"":34s}ours/stopping over {len(ratios)} walks: median '
                      f'{statistics.median(ratios):.3f}, worst {max(ratios):.3f}, best '
                      f'{min(ratios):.3f}   (target <= 0.70); no planner can go below '
                      f'{min(bounds):.3f} .. {max(bounds):.3f} (lower bound / stopping, '
                      f'median {statistics.median(bounds):.3f})', flush=True)


def run():
    """Print every jerk-limited row."""
    try:
        ref_factory = _Ruckig
        ref = _Ruckig()
    except ImportError:
        ref_factory, ref = (lambda jmax: None), None
    print(f'limits: vmax {VMAX.tolist()}, amax {AMAX.tolist()}, jmax 5 amax = {JMAX.tolist()}')
    single_plans(ref)
    batch(ref)
    via_points(ref_factory)


if __name__ == '__main__':
    run()
