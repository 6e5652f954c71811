"""Time-optimal jerk-limited (S-curve, 7-phase) motion: rest to rest, from any state, batch.

Per joint the motion is a sequence of phases of constant jerk (+-jmax or 0): q(t) is an exact
piecewise cubic, qd, qdd continuous, |qdddot| <= jmax. Every joint of a move finishes at the
slowest joint's time T (synchronized).

Two calculators, one per case:

- **rest to rest** (``scurve``, ``scurve_batch`` without start/target motion): our closed form
  of the 7-phase profile (:func:`_rest_phases`: the three cases "reaches vmax", "reaches amax
  only", "reaches neither"), vectorized over plans and joints. The other joints are re-timed to
  T in closed form: phase-synchronized (the limiting joint's profile scaled by the ratio of the
  displacements, a straight line in joint space) when every joint's limits allow it, otherwise
  each joint's own time-optimal profile is stretched in time by T / T_j (qd / s, qdd / s^2,
  jerk / s^3: within its limits because s >= 1).
- **from any state** (``scurve_from_state`` with v0, a0, vf or af not zero): the single-axis
  step and the synchronization are Ruckig's (the ``ruckig`` package, Time synchronization with
  phase synchronization where possible); its phase durations and jerks are converted into our
  piecewise cubics exactly as below, so durations are Ruckig's.

A start state outside the limits (|v0| > vmax, |a0| > amax, or a start whose velocity must
overshoot vmax because a0 is too large to take back in time) is first brought back inside as
fast as the limits allow (Ruckig's brake pre-profile: jerk at jmax, then acceleration at amax,
until a state from which the limits can be kept); the trajectory then carries ``brake_time``
(s after t0 from which every joint is within vmax and amax for good, 0.0 when it starts
inside) and ``note`` (text for a log line, '' when there is none). Every trajectory of this
module has both attributes.

Conversion into a PPoly (:func:`_ppoly`): per joint, the phases before its longest one are
written forward from the start state and the phases after it backwards from the target state,
so that q, qd, qdd at t0 and tf are the given states to the last bits; the longest phase joins
them. The breakpoints are the union of all joints' phase switches (zero-length phases dropped).
"""

import numpy as np
from scipy.interpolate import PPoly

from ..errors import InfeasibleError, LimitError, PlanningError
from ..limits import as_limit, as_vector
from ..peaks import peak_abs
from ..timing import check_duration
from ..trajectory import Trajectory
from .common import as_time, points, rest_duration
from .jerk_phases import boundary_states
from .polynomial import quintic
from .ruckig_step import JUNCTION_RTOL, RuckigSolver, outside_note

__all__ = ['ScurveBatch', 'scurve', 'scurve_batch', 'scurve_chain',
           'scurve_from_state', 'scurve_min_times']

_TINY = 1e-300
_UP = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])     # jerk signs of a move in +q


# -- the rest-to-rest closed form (arrays of any common shape) ---------------------------------

def _rest_phases(D, vmax, amax, jmax):
    """Phase lengths (tj, ta, tv) and minimum time T of the time-optimal rest-to-rest S-curve.

    Phases: jerk +J for tj, 0 for ta (at +-amax), -J for tj, cruise tv, and the mirror image;
    T = 4 tj + 2 ta + tv. With d = |D|, V, A, J:
    reaching V takes tj = A/J, ta = V/A - A/J when V J >= A^2 (else tj = sqrt(V/J), ta = 0) and
    the way up and down covers d_V = V (2 tj + ta); for d >= d_V: tv = (d - d_V) / V. Below,
    the peak velocity vp < V solves vp (vp/A + A/J) = d when A is reached (d >= 2 A^3/J^2):
    vp = 2d / (A/J + sqrt(A^2/J^2 + 4d/A)), tj = A/J, ta = vp/A - A/J; otherwise
    tj = (d / (2J))^(1/3), ta = 0.
    """
    d = np.abs(D)
    A, V, J = amax, vmax, jmax
    aj = A / J
    full_acc = V * J >= A * A
    tj_v = np.where(full_acc, aj, np.sqrt(V / J))
    ta_v = np.where(full_acc, np.maximum(V / A - aj, 0.0), 0.0)
    d_v = V * (2.0 * tj_v + ta_v)
    reach_v = d >= d_v
    reach_a = d >= 2.0 * A * aj * aj
    vp = 2.0 * d / (aj + np.sqrt(aj * aj + 4.0 * d / A))
    tj = np.where(reach_v, tj_v, np.where(reach_a, aj, np.cbrt(d / (2.0 * J))))
    ta = np.where(reach_v, ta_v, np.where(reach_a, np.maximum(vp / A - aj, 0.0), 0.0))
    tv = np.where(reach_v, (d - d_v) / V, 0.0)
    return tj, ta, tv, 4.0 * tj + 2.0 * ta + tv


def _synchronized_rest(D, vmax, amax, jmax, T=None, own=None):
    """Phase durations (..., n, 7) and jerks of rest-to-rest moves D (..., n) lasting T.

    T (scalar or (...,)) defaults to the slowest joint's minimum time; ``own``: the
    :func:`_rest_phases` result when the caller has it. Returns (T, Tmin, dur, jerk,
    phase_sync (...,) bool).
    """
    tj, ta, tv, Tj = _rest_phases(D, vmax, amax, jmax) if own is None else own
    Tmin = Tj.max(axis=-1, initial=0.0)
    T = Tmin if T is None else np.broadcast_to(np.asarray(T, dtype=float), Tmin.shape)
    Te = T[..., None]
    s = np.sign(D)
    own = np.stack([tj, ta, tj, tv, tj, ta, tj], axis=-1)          # (..., n, 7)
    # each joint's own profile stretched to T: sigma = T / Tj >= 1 (a still joint just waits)
    moving = Tj > 0
    sigma = np.where(moving, Te / np.where(moving, Tj, 1.0), 1.0)
    dur = own * sigma[..., None]
    dur[..., 3] = np.where(moving, dur[..., 3], Te)
    jerk = (s * jmax / (sigma * sigma * sigma))[..., None] * _UP
    # phase synchronization: every joint on the limiting joint's phases (stretched to T),
    # scaled by r = D_j / D_lim, when its peaks r vp, r ap, r J stay within its limits
    lim = np.argmax(Tj, axis=-1)[..., None]
    D_l = np.take_along_axis(D, lim, -1)
    sig_l = np.take_along_axis(sigma, lim, -1)
    J_l = np.take_along_axis(np.broadcast_to(jmax, D.shape), lim, -1) / sig_l ** 3
    tj_s, ta_s = (np.take_along_axis(x, lim, -1) * sig_l for x in (tj, ta))   # stretched
    r = np.abs(D) / np.maximum(np.abs(D_l), _TINY)
    ap = r * J_l * tj_s
    vp = ap * (tj_s + ta_s)
    tol = 1.0 + 1e-12
    ok = (r * J_l <= jmax * tol) & (ap <= amax * tol) & (vp <= vmax * tol)
    ok |= np.arange(D.shape[-1]) == lim              # the limiting joint is its own profile
    sync = np.all(ok, axis=-1) & (Tmin > 0)
    if np.any(sync):
        lead = np.take_along_axis(dur, lim[..., None], -2)               # (..., 1, 7)
        dur = np.where(sync[..., None, None], np.broadcast_to(lead, dur.shape), dur)
        jerk = np.where(sync[..., None, None], (s * r * J_l)[..., None] * _UP, jerk)
    return T, Tmin, dur, jerk, sync


# -- exact piecewise cubics from phase tables -------------------------------------------------

def _ppoly(t0, tf, dur, jerk, start, end, inexact=None):
    """Exact PPoly of n joints from phase tables: durations and jerks (n, K), start and end
    states (q, qd, qdd), each (n,), at t0 and tf.

    Per joint, the phases before its longest one (the junction) are written forward from the
    start state, the phases after it backwards from the end state (switch times too), so both
    ends are exact. The junction starts on the forward state. Where the forward and backward
    parts miss each other by more than :data:`JUNCTION_RTOL` of the position, its jerk is
    corrected so that it ends on the backward position. That happens on a long cruise, which
    integrates the last bits of its velocity into ~1e-8 of position; the correction is then
    6 gap / h^3 in jerk, with h the longest phase, and it leaves steps of 3 gap / h in qd and
    6 gap / h^2 in qdd. Otherwise the junction keeps the table's jerk, and the step left is
    rounding. Joints marked ``inexact`` (their phases do not reach the end state) get the
    quintic from their start to their end state instead, on the same breakpoints (the PPoly is
    then of degree 5; :func:`_build` decides and checks it against the limits).
    """
    n, K = dur.shape
    m = np.argmax(dur, axis=1)[:, None]                               # (n, 1) junction phase
    k = np.arange(K + 1)
    fwd = np.concatenate([np.zeros((n, 1)), np.cumsum(dur, axis=1)], axis=1)
    bwd = np.concatenate([np.cumsum(dur[:, ::-1], axis=1)[:, ::-1], np.zeros((n, 1))], axis=1)
    b = np.where(k <= m, t0 + fwd, tf - bwd)
    b[:, 0], b[:, K] = t0, tf
    b = np.maximum.accumulate(np.clip(b, t0, tf), axis=1)
    F = boundary_states(start, jerk, dur)                           # forward states
    Bk = boundary_states(end, jerk[:, ::-1], -dur[:, ::-1])[:, :, ::-1]   # backward states
    kk = k[:K]
    back = kk > m                                                     # (n, K)
    ref_t = np.where(back, b[:, 1:], b[:, :K])
    ref = np.where(back, Bk[:, :, 1:], F[:, :, :K])
    jerk = jerk.copy()
    rows = np.arange(n)
    mm = m[:, 0]
    h = b[rows, mm + 1] - b[rows, mm]
    p, v, a = F[:, rows, mm]
    gap = Bk[0, rows, mm + 1] - (p + h * (v + h * (0.5 * a + h * jerk[rows, mm] / 6.0)))
    fix = (np.abs(gap) > JUNCTION_RTOL * np.maximum(1.0, np.abs(Bk[0, rows, mm + 1]))) & (h > 0)
    jerk[rows, mm] += np.where(fix, 6.0 * gap / np.where(fix, h, 1.0) ** 3, 0.0)
    x = np.unique(b)
    if x.size < 2:
        raise PlanningError('scurve: the motion has no duration')
    xk = x[:-1]
    # the phase of every joint on every segment: the last phase starting at or before x_k
    idx = np.count_nonzero(b[None, :, 1:K] <= xk[:, None, None], axis=2)
    cols = np.arange(n)
    J = jerk[cols, idx]
    P, Vv, Aa = ref[0][cols, idx], ref[1][cols, idx], ref[2][cols, idx]
    d = xk[:, None] - ref_t[cols, idx]
    c = np.empty((4, xk.size, n))
    c[0] = J / 6.0
    c[1] = 0.5 * (Aa + J * d)
    c[2] = Vv + d * (Aa + 0.5 * J * d)
    c[3] = P + d * (Vv + d * (0.5 * Aa + d * J / 6.0))
    if inexact is not None and inexact.any():
        i = np.nonzero(inexact)[0]
        s0, s1 = ([np.asarray(x, dtype=float)[i] for x in state] for state in (start, end))
        qt = quintic(s0[0], s1[0], t0, tf, s0[1], s1[1], s0[2], s1[2])
        c = np.concatenate([np.zeros((2,) + c.shape[1:]), c])
        for nu, f in enumerate((1.0, 1.0, 2.0, 6.0, 24.0, 120.0)):
            c[5 - nu][:, i] = qt.curve(xk, nu) / f
    return PPoly.construct_fast(c, x)


def _over(pp, inexact, vmax, amax, jmax):
    """(name, joint, ratio) of the worst limit the ``inexact`` joints of ``pp`` exceed, or None
    (exact peaks; a step in q, qd or qdd is an infinite peak)."""
    traj = Trajectory(pp)
    worst = None
    for order, name, lim in ((1, 'velocity', vmax), (2, 'acceleration', amax), (3, 'jerk', jmax)):
        r = np.where(inexact, peak_abs(traj, order) / lim, 0.0)
        j = int(np.argmax(r))
        if r[j] > 1.0 + 1e-9 and (worst is None or r[j] > worst[2]):
            worst = (name, j, r[j])
    return worst


def _build(t0, tf, dur, jerk, start, end, inexact=None, limits=None, who='scurve'):
    """:func:`_ppoly` of the phase tables; joints marked ``inexact`` (their phases miss the end
    state, :func:`~trajectory_planner.profiles.ruckig_step.RuckigSolver.tables`) keep them if
    the result is still within the limits (the gap is absorbed as in :func:`_ppoly`), else get
    the quintic between their states if that is, else the plan is refused."""
    pp = _ppoly(t0, tf, dur, jerk, start, end)
    if inexact is None or not inexact.any() or _over(pp, inexact, *limits) is None:
        return pp
    pp = _ppoly(t0, tf, dur, jerk, start, end, inexact)
    worst = _over(pp, inexact, *limits)
    if worst is not None:
        name, j, r = worst
        raise InfeasibleError(f"{who}: Ruckig's profile of joint {j} misses its target state by "
                              f'more than rounding and the quintic that replaces it exceeds the '
                              f'{name} limit (ratio {r:.6g})')
    return pp


def _trajectory(t0, T, dur, jerk, start, end, joint_names, brake_time=0.0, note='',
                inexact=None, limits=None, who='scurve'):
    traj = Trajectory(_build(t0, t0 + T, dur, jerk, start, end, inexact, limits, who),
                      joint_names)
    traj.brake_time = float(brake_time)
    traj.note = note
    return traj


# -- public API --------------------------------------------------------------------------------

def _limits(vmax, amax, jmax, n):
    return as_limit(vmax, n, 'vmax'), as_limit(amax, n, 'amax'), as_limit(jmax, n, 'jmax')


def scurve_min_times(q0, qf, vmax, amax, jmax):
    """Per-joint shortest rest-to-rest durations (s) of the jerk-limited S-curve (closed form)."""
    q0, qf = points(q0, qf)
    vmax, amax, jmax = _limits(vmax, amax, jmax, q0.size)
    return _rest_phases(qf - q0, vmax, amax, jmax)[3]


def scurve_from_state(q0, v0, a0, qf, vmax, amax, jmax, vf=0.0, af=0.0, t0=0.0,
                      joint_names=None):
    """Time-optimal synchronized jerk-limited motion from (q0, v0, a0) to (qf, vf, af) at t0.

    vmax, amax, jmax: per-joint limits (units/s, /s^2, /s^3; scalar or n). The target state must
    be within the limits (|vf| <= vmax, |af| <= amax), else :class:`LimitError`. Durations are
    Ruckig's (rest to rest: our closed form, equal to Ruckig's). Returns an exact
    piecewise-cubic Trajectory on [t0, t0 + T] with ``brake_time`` and ``note`` (see the module
    docstring: a start outside the limits is first brought inside, and the note says so); a
    joint whose Ruckig profile misses its target gets a quintic (:func:`_build`), or the plan
    is refused with :class:`InfeasibleError`.
    """
    q0, qf = points(q0, qf)
    n = q0.size
    v0, a0, vf, af = (as_vector(x, n, name) for x, name in
                      ((v0, 'v0'), (a0, 'a0'), (vf, 'vf'), (af, 'af')))
    vmax, amax, jmax = _limits(vmax, amax, jmax, n)
    t0 = as_time(t0, 't0')
    for name, val, lim in (('vf', vf, vmax), ('af', af, amax)):
        over = np.abs(val) > lim
        if over.any():
            j = int(np.argmax(over))
            raise LimitError(f'scurve_from_state: {name}[{j}] = {val[j]:g} exceeds the limit '
                             f'{lim[j]:g}')
    start, end = (q0, v0, a0), (qf, vf, af)
    if not (v0.any() or a0.any() or vf.any() or af.any()):
        T, Tmin, dur, jerk, _ = _synchronized_rest(qf - q0, vmax, amax, jmax)
        T = check_duration(T, 'scurve_from_state')
        if not T > 0:
            raise PlanningError('scurve_from_state: q0 equals qf at rest, there is no motion')
        return _trajectory(t0, T, dur, jerk, start, end, joint_names)
    T, dur, jerk, brake, inexact = RuckigSolver(n, vmax, amax, jmax).tables(q0, v0, a0, qf,
                                                                            vf, af)
    check_duration(T, 'scurve_from_state')
    if not T > 0:
        raise PlanningError('scurve_from_state: the start state is the target, there is no '
                            'motion')
    names = joint_names or [f'joint{i + 1}' for i in range(n)]
    return _trajectory(t0, T, dur, jerk, start, end, joint_names, brake.max(),
                       outside_note(v0, a0, vmax, amax, brake, names), inexact,
                       (vmax, amax, jmax), 'scurve_from_state')


def scurve(q0, qf, vmax, amax, jmax, t0=0.0, tf=None, joint_names=None):
    """Time-optimal synchronized jerk-limited S-curve, rest to rest (closed form).

    The duration is the slowest joint's minimum time (:func:`scurve_min_times`), or ``tf - t0``
    when a ``tf`` at least that late is given (an earlier one is refused with
    :class:`InfeasibleError`; q0 == qf with tf holds the position). Within vmax, amax, jmax by
    construction.
    """
    q0, qf = points(q0, qf)
    n = q0.size
    vmax, amax, jmax = _limits(vmax, amax, jmax, n)
    D = qf - q0
    own = _rest_phases(D, vmax, amax, jmax)
    t0, T = rest_duration(t0, tf, check_duration(own[3], 'scurve'), 'scurve', degree=3)
    T, _, dur, jerk, _ = _synchronized_rest(D, vmax, amax, jmax, T, own)
    zero = np.zeros(n)
    return _trajectory(t0, float(T), dur, jerk, (q0, zero, zero), (qf, zero, zero),
                       joint_names)


class ScurveBatch:
    """N synchronized jerk-limited moves (see :func:`scurve_batch`).

    ``duration`` (N,) s; ``q0``, ``qf`` (N, n); ``phase_sync`` (N,) whether the plan is
    phase-synchronized (a straight line in joint space; rest-to-rest plans only, else False);
    ``brake_time`` (N,) s; ``trajectory(i)`` builds plan i as an exact Trajectory.
    """

    def __init__(self, t0, duration, dur, jerk, start, end, phase_sync, brake_time, notes,
                 inexact, limits):
        self.t0, self.duration = float(t0), duration
        self._dur, self._jerk, self._start, self._end = dur, jerk, start, end
        self.q0, self.qf = start[0], end[0]
        self.phase_sync, self.brake_time, self._notes = phase_sync, brake_time, notes
        self._inexact, self._limits = inexact, limits

    def __len__(self):
        return self.duration.shape[0]

    def trajectory(self, i, joint_names=None):
        """Plan ``i`` as a :class:`~trajectory_planner.trajectory.Trajectory` (exact PPoly)."""
        if not self.duration[i] > 0:
            raise PlanningError(f'plan {i}: q0 equals qf at rest, there is no motion to build')
        return _trajectory(self.t0, float(self.duration[i]), self._dur[i], self._jerk[i],
                           tuple(s[i] for s in self._start), tuple(s[i] for s in self._end),
                           joint_names, self.brake_time[i], self._notes[i], self._inexact[i],
                           tuple(x[i] for x in self._limits), f'scurve_batch: plan {i}')


def _batch_array(value, shape, name, positive=False):
    arr = np.broadcast_to(np.asarray(value, dtype=float), shape)
    ok = np.isfinite(arr) & (arr > 0) if positive else np.isfinite(arr)
    if not ok.all():
        i, j = np.argwhere(~ok)[0]
        what = 'positive and finite' if positive else 'finite'
        err = LimitError if positive else PlanningError
        raise err(f'{name}: must be {what}, got {arr[i, j]} (plan {i}, joint {j})')
    return arr


def scurve_batch(q0, qf, vmax, amax, jmax, v0=None, a0=None, vf=None, af=None, t0=0.0):
    """Plan N time-optimal synchronized jerk-limited moves at once.

    q0, qf: (N, n); v0, a0, vf, af: (N, n) or None (rest); vmax, amax, jmax: (n,) or (N, n).
    Plans from and to rest are solved together by the vectorized closed form (no loop over N);
    plans with a moving start or target go through Ruckig one by one (as
    :func:`scurve_from_state`). Returns a :class:`ScurveBatch`.
    """
    q0 = np.asarray(q0, dtype=float)
    if q0.ndim != 2:
        raise PlanningError(f'q0: expected an (N, n) array, got shape {q0.shape}')
    shape = q0.shape
    N, n = shape
    q0 = _batch_array(q0, shape, 'q0')
    qf = _batch_array(qf, shape, 'qf')
    moving = [None if x is None else _batch_array(x, shape, name)
              for x, name in ((v0, 'v0'), (a0, 'a0'), (vf, 'vf'), (af, 'af'))]
    vmax, amax, jmax = (_batch_array(x, shape, name, positive=True)
                        for x, name in ((vmax, 'vmax'), (amax, 'amax'), (jmax, 'jmax')))
    zero = np.zeros(shape)
    v0, a0, vf, af = (zero if x is None else x for x in moving)
    for name, val, lim in (('vf', vf, vmax), ('af', af, amax)):
        over = np.abs(val) > lim
        if over.any():
            i, j = np.argwhere(over)[0]
            raise LimitError(f'scurve_batch: {name} = {val[i, j]:g} exceeds the limit '
                             f'{lim[i, j]:g} (plan {i}, joint {j})')
    general = np.any((v0 != 0) | (a0 != 0) | (vf != 0) | (af != 0), axis=1)
    T, Tmin, dur7, jerk7, sync = _synchronized_rest(qf - q0, vmax, amax, jmax)
    check_duration(Tmin, 'scurve_batch')
    dur = np.zeros((N, n, 9))
    jerk = np.zeros((N, n, 9))
    dur[:, :, 2:], jerk[:, :, 2:] = dur7, jerk7
    brake = np.zeros(N)
    inexact = np.zeros(shape, dtype=bool)
    notes = [''] * N
    T = np.array(T, dtype=float)
    names = [f'joint{i + 1}' for i in range(n)]
    solver = RuckigSolver(n, vmax[0], amax[0], jmax[0]) if general.any() else None
    for i in np.nonzero(general)[0]:
        solver.set_limits(vmax[i], amax[i], jmax[i])
        T[i], dur[i], jerk[i], br, inexact[i] = solver.tables(
            q0[i], v0[i], a0[i], qf[i], vf[i], af[i], who=f'scurve_batch: plan {i}')
        brake[i] = br.max()
        notes[i] = outside_note(v0[i], a0[i], vmax[i], amax[i], br, names)
    sync = sync & ~general
    check_duration(T, 'scurve_batch')
    return ScurveBatch(t0, T, dur, jerk, (q0, v0, a0), (qf, vf, af), sync, brake, notes,
                       inexact, (vmax, amax, jmax))


def scurve_chain(q, v, a, vmax, amax, jmax, t0=0.0, times=None, joint_names=None,
                 solver=None):
    """Time-optimal jerk-limited segments chained through the states (q, v, a) (N, n) each.

    Segment k goes from (q[k], v[k], a[k]) to (q[k + 1], v[k + 1], a[k + 1]) in Ruckig's
    synchronized minimum time, or in exactly ``times[k + 1] - times[k]`` when ``times`` (N,) is
    given (refused with :class:`InfeasibleError` where the limits need longer). The chain is C2
    and passes every waypoint state exactly. Returns a Trajectory with ``waypoint_times`` (N,);
    every via state must be inside the limits (the caller's job; check_limits tells).
    """
    N, n = q.shape
    solver = solver or RuckigSolver(n, vmax, amax, jmax)
    pieces = []
    tk = [float(t0) if times is None else float(times[0])]
    for k in range(N - 1):
        h = None if times is None else float(times[k + 1] - times[k])
        who = f'scurve: segment {k}'
        T, dur, jerk, _, inexact = solver.tables(q[k], v[k], a[k], q[k + 1], v[k + 1],
                                                 a[k + 1], min_duration=h, who=who)
        if h is not None:
            if T > h * (1.0 + 1e-12):
                raise InfeasibleError(f'scurve: segment {k} [{times[k]:g}, {times[k + 1]:g}] '
                                      f's needs at least {T:.12g} s under the limits, not '
                                      f'{h:.12g} s; lengthen the times or omit them')
            end = float(times[k + 1])
        else:
            end = tk[-1] + T
        if not end > tk[-1]:
            raise PlanningError(f'scurve: segment {k} has no duration (waypoints {k} and '
                                f'{k + 1} are the same state)')
        pieces.append(_build(tk[-1], end, dur, jerk, (q[k], v[k], a[k]),
                             (q[k + 1], v[k + 1], a[k + 1]), inexact, (vmax, amax, jmax), who))
        tk.append(end)
    x = np.concatenate([pieces[0].x] + [pp.x[1:] for pp in pieces[1:]])
    k1 = max(pp.c.shape[0] for pp in pieces)            # 4, or 6 with a quintic replacement
    c = np.concatenate([np.concatenate([np.zeros((k1 - pp.c.shape[0],) + pp.c.shape[1:]),
                                        pp.c]) for pp in pieces], axis=1)
    traj = Trajectory(PPoly.construct_fast(c, x), joint_names)
    traj.waypoint_times = np.array(tk)
    traj.brake_time, traj.note = 0.0, ''
    return traj
