"""Jerk-limited motion through via points: time-optimal S-curve segments through chosen states.

The motion is a chain of segments, each the time-optimal synchronized jerk-limited move from
one waypoint state (q, qd, qdd) to the next (:func:`~trajectory_planner.profiles.scurve.
scurve_chain`, Ruckig's single-axis step): C2, |jerk| <= jmax, every waypoint met exactly, every
segment within vmax, amax, jmax because every via state is inside the limits (|qd| +
qdd^2 / (2 jmax) <= vmax, |qdd| <= amax: a state the limits can pass through without braking).

The planner chooses the via states (qd, qdd at the interior waypoints) by a coordinate search
(:class:`_Search`): per via, it changes the qd and qdd of the joints that set the adjacent
segments' durations, and scales the whole via state; it keeps every change that lowers the cost
of the two segments it touches, and halves its step until it is below 1% of the limits.

- Without ``times`` the cost is the duration. The search starts from the via velocities and
  accelerations of the time-optimal motion along the C2 path through the waypoints
  (:func:`~trajectory_planner.multipoint.topp.time_optimal_via`, without jerk limits), scaled
  by alpha (qd) and alpha^2 (qdd) for the best alpha of a grid, with stopping at every via (all
  zero) as the fallback. Measured on random 6-joint walks (``benchmarks/jerk.py``), this is 22
  to 41% shorter than stopping at every via (medians over walks), depending on jmax / amax.
- With ``times`` every segment must take exactly its time; the cost is the time a segment needs
  beyond it. The search starts from the best of the C2 cubic spline's via states on those times
  (moved inside the limits), the same scaled down, and stopping, and ends as soon as no segment
  needs longer. Times for which it finds no such via states are refused, naming the segment.
"""

import numpy as np

from ..errors import InfeasibleError, PlanningError
from ..profiles.ruckig_step import RuckigSolver
from ..profiles.scurve import scurve_chain
from .methods import cubic_spline
from .topp import time_optimal_via

__all__ = ['scurve_via', 'project_states']

MARGIN = 1e-9       # via states keep this relative distance from the limits (no brake needed)
ALPHAS = (1.0, 0.95, 0.9, 0.8, 0.7, 0.6, 0.5)


def project_states(v, a, vmax, amax, jmax):
    """Via states (v, a) (..., n) moved inside the limits: |a| <= amax and |v| + a^2/(2 jmax)
    <= vmax (each with :data:`MARGIN`), by clipping a, then shortening v (a too if needed)."""
    V, A = vmax * (1.0 - MARGIN), amax * (1.0 - MARGIN)
    a = np.clip(a, -A, A)
    a = np.sign(a) * np.minimum(np.abs(a), np.sqrt(2.0 * jmax * V))
    room = np.maximum(V - a * a / (2.0 * jmax), 0.0)
    return np.clip(v, -room, room), a


def _inside(v, a, vmax, amax, jmax):
    return bool(np.all(np.abs(a) <= amax) and np.all(np.abs(v) + a * a / (2.0 * jmax) <= vmax))


class _Search:
    """Segment costs of a chain through the states (q, v, a) and the coordinate search.

    Cost of segment k: its synchronized minimum duration, or with ``h`` (given durations) the
    time it needs beyond h[k] (0 when it can take exactly h[k]).
    """

    def __init__(self, q, v, a, vmax, amax, jmax, solver, h=None):
        self.q, self.v, self.a = q, v.copy(), a.copy()
        self.vmax, self.amax, self.jmax, self.solver, self.given = vmax, amax, jmax, solver, h
        self.V, self.A = vmax * (1.0 - MARGIN), amax * (1.0 - MARGIN)
        N = q.shape[0]
        self.cost = np.empty(N - 1)
        self.lim = np.zeros(N - 1, dtype=int)
        for k in range(N - 1):
            self.cost[k], self.lim[k] = self._segment(k)

    @property
    def total(self):
        return float(self.cost.sum())

    def _segment(self, k):
        s, q, v, a = self.solver, self.q, self.v, self.a
        h = None if self.given is None else float(self.given[k])
        T = s.duration(q[k], v[k], a[k], q[k + 1], v[k + 1], a[k + 1], min_duration=h)
        lim = s.limiting_joint() if np.isfinite(T) else 0
        if h is not None:
            T = T - h if T > h * (1.0 + 1e-12) else 0.0
        return T, lim

    def _try(self, k):
        """Costs of the two segments at via k with its current state; keep if lower."""
        if not _inside(self.v[k], self.a[k], self.V, self.A, self.jmax):
            return False
        c1, l1 = self._segment(k - 1)
        c2, l2 = self._segment(k)
        if c1 + c2 < (self.cost[k - 1] + self.cost[k]) * (1.0 - 1e-12):
            self.cost[k - 1], self.cost[k], self.lim[k - 1], self.lim[k] = c1, c2, l1, l2
            return True
        return False

    def run(self, max_sweeps=40, step=0.2, min_step=0.01):
        """Coordinate search on the via states (in place); stops early at cost 0."""
        N = self.q.shape[0]
        v, a = self.v, self.a
        for _ in range(max_sweeps):
            if self.given is not None and not self.cost.any():
                return
            improved = False
            for k in range(1, N - 1):
                if self.given is not None and not (self.cost[k - 1] or self.cost[k]):
                    continue
                # the whole via state scaled (keeps its direction)
                for f in (1.0 + step, 1.0 - step):
                    old = v[k].copy(), a[k].copy()
                    v[k], a[k] = old[0] * f, old[1] * f * f
                    if self._try(k):
                        improved = True
                        break
                    v[k], a[k] = old
                for j in {int(self.lim[k - 1]), int(self.lim[k])}:
                    for arr, lim in ((v, self.vmax), (a, self.amax)):
                        for d in (step, -step):
                            old = arr[k, j]
                            arr[k, j] = np.clip(old + d * lim[j], -lim[j], lim[j])
                            if self._try(k):
                                improved = True
                                break
                            arr[k, j] = old
            if not improved:
                step *= 0.5
                if step < min_step:
                    return


def _topp_states(q, vmax, amax, v0):
    """(qd, qdd) at the waypoints of the time-optimal motion along the C2 path, or None."""
    try:
        traj = time_optimal_via(q, vmax, amax, v0=v0)
    except PlanningError:
        return None
    t = traj.waypoint_times
    return traj.velocity(t), traj.acceleration(t)


def _best(q, v, a, candidates, vmax, amax, jmax, solver, h=None):
    """The :class:`_Search` of lowest cost over the interior via states ``candidates``
    ((N-2, n) qd and qdd pairs, moved inside the limits; the first of equal cost wins); v, a
    carry the end states."""
    best = None
    for vi, ai in candidates:
        v[1:-1], a[1:-1] = project_states(vi, ai, vmax, amax, jmax)
        cand = _Search(q, v, a, vmax, amax, jmax, solver, h)
        if best is None or cand.total < best.total:
            best = cand
    return best


def _search(q, v, a, vmax, amax, jmax, solver, max_sweeps, times=None):
    """The via-state search of the module docstring; returns its :class:`_Search`."""
    N, n = q.shape
    candidates = []
    h = None
    if times is not None:
        h = np.diff(times)
        sp = cubic_spline(times, q, v[0], v[-1])
        vs, as_ = sp.velocity(times)[1:-1], sp.acceleration(times)[1:-1]
        candidates += [(vs * f, as_ * f * f) for f in (1.0, 0.75, 0.5, 0.25)]
    elif N > 2:
        topp = _topp_states(q, vmax, amax, v[0])
        if topp is not None:
            candidates += [(topp[0][1:-1] * f, topp[1][1:-1] * f * f) for f in ALPHAS]
    zero = np.zeros((N - 2, n))
    candidates.append((zero, zero))             # stopping at every via: the fallback
    best = _best(q, v, a, candidates, vmax, amax, jmax, solver, h)
    if N > 2 and (h is None or best.cost.any()):
        best.run(max_sweeps)
    if h is not None and best.cost.any() and np.isfinite(best.total):
        # the fastest motion's via states, slowed to the given times around each via (qd by
        # s, qdd by s^2 for the local time ratio s <= 1): exact for times that stretch it
        fast = _search(q, v, a, vmax, amax, jmax, solver, max_sweeps)
        h_fast = np.array([solver.duration(q[k], fast.v[k], fast.a[k], q[k + 1],
                                           fast.v[k + 1], fast.a[k + 1]) for k in range(N - 1)])
        ratio = np.minimum((h_fast[:-1] + h_fast[1:]) / (h[:-1] + h[1:]), 1.0)[:, None]
        cand = _best(q, v, a, [(fast.v[1:-1] * ratio, fast.a[1:-1] * ratio ** 2)], vmax, amax,
                     jmax, solver, h)
        if cand.total < best.total:
            best = cand
            best.run(max_sweeps)
    return best


def scurve_via(q, times, vmax, amax, jmax, v0, vf, a0, af, t0=0.0, joint_names=None,
               max_sweeps=40):
    """Jerk-limited motion through the waypoints q (N, n) (see the module docstring).

    Inputs are validated by :func:`~trajectory_planner.multipoint.timing.plan_via`: limits (n,)
    positive, end states (n,) inside them, ``times`` (N,) increasing or None. Returns a
    Trajectory with ``waypoint_times``.
    """
    N, n = q.shape
    solver = RuckigSolver(n, vmax, amax, jmax)
    v = np.zeros((N, n))
    a = np.zeros((N, n))
    v[0], a[0], v[-1], a[-1] = v0, a0, vf, af
    best = _search(q, v, a, vmax, amax, jmax, solver, max_sweeps, times)
    if not np.isfinite(best.total):
        raise InfeasibleError("plan_via(method='scurve'): no jerk-limited motion through the "
                              "waypoints found from these end states")
    if times is not None and best.cost.any():
        k = int(np.argmax(best.cost))
        raise InfeasibleError(
            f"plan_via(method='scurve'): segment {k} [{times[k]:g}, {times[k + 1]:g}] s needs "
            f'{best.cost[k]:.6g} s more than given with the best via states found (the '
            f'limits, jerk included, do not allow these times); lengthen the times or omit '
            f'them')
    return scurve_chain(q, best.v, best.a, vmax, amax, jmax, t0=t0, times=times,
                        joint_names=joint_names, solver=solver)
