"""Limit-driven timing of via points.

:func:`plan_via` builds any via method on given times (and checks them against the limits), or
picks the shortest synchronized waypoint times that keep every joint within its velocity and
acceleration limits; :func:`limit_ratio_function` screens candidate times in closed form.
"""

import warnings

import numpy as np

from ..errors import InfeasibleError, LimitError, PlanningError
from ..limits import as_limit, as_vector
from ..timing import check_duration, check_limits
from .lspb import lspb_ratios, lspb_via
from .methods import (
    _as_waypoints,
    _hermite_traj,
    _heuristic_interior,
    _spline_velocities,
    _via_velocities,
    piecewise_cubic,
    piecewise_quintic,
    polynomial,
)
from .peaks import _hermite_ratios, segment_peaks
from .scurve import scurve_via
from .topp import time_optimal_via

METHODS = ('polynomial', 'cubic', 'spline', 'quintic', 'lspb', 'time_optimal', 'scurve')


def _builder(method, q, v0, vf, a0, af, names, kwargs, amax):
    """(build(times) -> Trajectory, blend acceleration or None, fast ratios(times) or None).

    ``fast(times, vmax, amax)`` gives the per-segment limit ratios of ``build(times)`` in closed
    form; it takes the same times (not durations) so that both see the same rounded segment
    durations np.diff(times), which matters at large t0.
    """
    who = 'plan_via'
    if method == 'polynomial':
        def build(t):
            # the timing loop builds many candidates: one ill-conditioning warning is enough,
            # plan_via re-issues it for the returned trajectory
            with warnings.catch_warnings():
                warnings.simplefilter('ignore', UserWarning)
                return polynomial(t, q, v0, vf, a0, af, names)
        return build, None, None
    if method == 'cubic':
        vel = kwargs.pop('velocities', 'heuristic')
        fast = None
        if isinstance(vel, str) and vel in ('heuristic', 'zero'):
            # the timing loop's hot path (the planner's default): the knot velocities of
            # heuristic_velocities (shared arithmetic, without re-validating q at every candidate)
            dq = np.diff(q, axis=0)
            heuristic = vel == 'heuristic'

            def knots(h):
                v = np.empty_like(q)
                v[0], v[-1] = v0, vf
                if heuristic:
                    v[1:-1] = _heuristic_interior(dq / h[:, None])
                else:
                    v[1:-1] = 0.0
                return v

            def fast(tk, vmax, amax):
                h = np.diff(tk)
                return _hermite_ratios(h, q, knots(h), vmax, amax, dq)

            def build(t):
                t = np.asarray(t, dtype=float)
                return _hermite_traj(t, q, knots(np.diff(t)), names, dq)
            return build, None, fast
        if isinstance(vel, str) and vel in ('spline', 'continuous'):
            def fast(tk, vmax, amax):
                return _hermite_ratios(np.diff(tk), q, _via_velocities(vel, tk, q, v0, vf, who),
                                       vmax, amax)
        return (lambda t: piecewise_cubic(t, q, vel, v0, vf, names)), None, fast
    if method == 'spline':
        dq = np.diff(q, axis=0)

        def fast(tk, vmax, amax):
            h = np.diff(tk)
            return _hermite_ratios(h, q, _spline_velocities(h, q, v0, vf, dq), vmax, amax, dq)

        def build(t):
            # the clamped C2 spline from its knot velocities (same as cubic_spline, less overhead)
            return _hermite_traj(t, q, _spline_velocities(np.diff(t), q, v0, vf, dq), names, dq)
        return build, None, fast
    if method == 'quintic':
        vel = kwargs.pop('velocities', 'spline')
        accs = kwargs.pop('accelerations', None)
        return ((lambda t: piecewise_quintic(t, q, v0, vf, a0, af, vel, accs, names)), None,
                None)
    if method == 'lspb':
        acc = kwargs.pop('acceleration', amax)
        if acc is None:
            raise PlanningError(f"{who}: method 'lspb' needs a blend acceleration "
                                f"(acceleration=... or amax=...)")
        if vf.any() or a0.any() or af.any():
            raise PlanningError(f"{who}: method 'lspb' ends at rest and starts from (q0, v0): "
                                f"vf, a0, af must be 0")
        through = kwargs.pop('through', False)
        fast = None
        if not through:
            # closed form (the pseudo via points of through=True move the lines)
            def fast(tk, vmax, amax):
                return lspb_ratios(tk, q, acc, vmax, v0)
        return (lambda t: lspb_via(t, q, acc, names, through, v0)), acc, fast
    raise PlanningError(f'{who}: unknown method {method!r}; expected one of {", ".join(METHODS)}')


def _ratios(traj, times, vmax, amax):
    """Per via segment max over joints of max(peak_v/vmax, sqrt(peak_a/amax)) -> (m,)."""
    f = np.zeros(times.size - 1)
    if vmax is not None:
        f = (segment_peaks(traj, 1, times) / vmax).max(axis=1)
    if amax is not None:
        f = np.maximum(f, np.sqrt((segment_peaks(traj, 2, times) / amax).max(axis=1)))
    return f


def _limit_violation(traj, times, vmax, amax, tol=1e-9):
    """LimitError text naming joint, segment, peak and limit for the worst violation, or None."""
    worst = (1.0 + tol, None)
    for name, lim, order in (('velocity', vmax, 1), ('acceleration', amax, 2)):
        if lim is None:
            continue
        r = segment_peaks(traj, order, times) / lim
        s, j = np.unravel_index(np.argmax(r), r.shape)
        if r[s, j] > worst[0]:
            worst = (r[s, j], (name, s, j, r[s, j] * lim[j], lim[j]))
    if worst[1] is None:
        return None
    name, s, j, peak, lim = worst[1]
    return (f'plan_via: {traj.joint_names[j]} {name} peak {peak:.9g} exceeds its limit {lim:.9g} '
            f'(ratio {peak / lim:.6g}) in segment {s} [{times[s]:g}, {times[s + 1]:g}] s')


def plan_via(q, times=None, method='spline', vmax=None, amax=None, jmax=None, v0=0.0, vf=0.0,
             a0=0.0, af=0.0, t0=0.0, joint_names=None, max_iter=30, rtol=1e-3, **method_kwargs):
    """Plan through waypoints ``q`` (N, n) with ``method``; choose the times from limits if omitted.

    ``method``: 'polynomial' (:func:`polynomial`), 'cubic' (:func:`piecewise_cubic`, kwarg
    ``velocities``), 'spline' (:func:`cubic_spline`), 'quintic' (:func:`piecewise_quintic`, kwargs
    ``velocities``, ``accelerations``), 'lspb' (:func:`lspb_via`, kwarg ``acceleration``,
    default ``amax``, and ``through``; from (q0, v0) to rest), 'time_optimal'
    (:func:`~trajectory_planner.multipoint.topp.time_optimal_via`: the fastest motion along the
    C2 path through the waypoints, times never given, from rest or ``v0`` to rest; kwargs
    ``resolution``, ``turn``, ``order``),
    'scurve' (:func:`~trajectory_planner.multipoint.scurve.scurve_via`:
    jerk-limited, needs ``vmax``, ``amax`` and ``jmax``; time-optimal S-curve segments through
    via states the planner chooses, C2, from (q0, v0, a0) to (qf, vf, af); kwarg
    ``max_sweeps``). ``jmax`` (units/s^3) with another method is a check: a result over it is
    refused with a :class:`LimitError` (their pieces are not jerk-limited by construction; a
    trapezoid-like corner is infinite jerk). ``a0``/``af`` are imposed by 'polynomial',
    'quintic' and 'scurve' only; the cubic methods ('cubic', 'spline') cannot impose end
    accelerations, so a non-zero ``a0``/``af`` with them is refused rather than dropped.

    With ``times`` given, the trajectory is built on them; when limits are given too it is checked
    and a :class:`LimitError` names joint, segment, peak and limit of the worst violation (nothing
    is clamped). With ``times=None``, ``vmax`` (units/s) and/or ``amax`` (units/s^2) per joint are
    required, no waypoint may repeat its predecessor (see :func:`repeated_waypoint`), and the
    times start at ``t0``: the segment durations are found by iterated
    per-segment stretching from the exact peaks (all joints share the times, so they are
    synchronized), then scaled uniformly so the binding limit is met exactly (peak/limit = 1 for
    the binding joint, up to the resolution of the times at large t0; every peak/limit
    <= 1 + 1e-9, verified with :func:`~trajectory_planner.timing.check_limits` on the returned
    trajectory for every method, any t0). The stretching stops when
    an iteration shortens the total duration by less than ``rtol`` (relative) or after
    ``max_iter`` iterations; the result approximates a local optimum of the segment durations
    (a smaller ``rtol``, e.g. 1e-6, iterates closer to it).
    """
    who = 'plan_via'
    if method == 'scurve':
        return _plan_scurve(q, times, vmax, amax, jmax, v0, vf, a0, af, t0, joint_names,
                            method_kwargs)
    traj = _plan_via(q, times, method, vmax, amax, v0, vf, a0, af, t0, joint_names, max_iter,
                     rtol, method_kwargs)
    if jmax is not None:
        rep = check_limits(traj, jmax=as_limit(jmax, traj.n_joints, 'jmax'))
        if not rep.ok:
            raise LimitError(f"{who}: method {method!r} exceeds the jerk limit ({rep.worst}); "
                             f"method 'scurve' plans within jmax")
    return traj


def _plan_via(q, times, method, vmax, amax, v0, vf, a0, af, t0, joint_names, max_iter, rtol,
              method_kwargs):
    """plan_via for every method but 'scurve', without the jerk check."""
    who = 'plan_via'
    if method == 'time_optimal':
        return _plan_time_optimal(q, times, vmax, amax, v0, vf, a0, af, t0, joint_names,
                                  method_kwargs)
    given, qq = _as_waypoints(times, q, who=who)
    N, n = qq.shape
    v0, vf, a0, af = (as_vector(v, n, name, who=who)
                      for v, name in ((v0, 'v0'), (vf, 'vf'), (a0, 'a0'), (af, 'af')))
    vmax = None if vmax is None else as_limit(vmax, n, 'vmax')
    amax = None if amax is None else as_limit(amax, n, 'amax')
    if method in ('cubic', 'spline') and (a0.any() or af.any()):
        raise PlanningError(f'{who}: method {method!r} cannot impose end accelerations '
                            f'(a0={a0.tolist()}, af={af.tolist()}); use quintic or polynomial')
    kwargs = dict(method_kwargs)
    build, blend_acc, fast = _builder(method, qq, v0, vf, a0, af, joint_names, kwargs, amax)
    if kwargs:
        raise PlanningError(f'{who}: unexpected arguments for method {method!r}: '
                            f'{", ".join(sorted(kwargs))}')
    if given is not None:
        traj = polynomial(given, qq, v0, vf, a0, af, joint_names) if method == 'polynomial' \
            else build(given)
        if vmax is not None or amax is not None:
            msg = _limit_violation(traj, given, vmax, amax)
            if msg:
                raise LimitError(msg + '; lengthen the times or omit them to have them chosen')
        return traj
    if vmax is None and amax is None:
        raise LimitError(f'{who}: times omitted: give vmax and/or amax to choose them')
    if not np.isfinite(t0):
        raise PlanningError(f'{who}: t0 is not finite: {t0}')
    _refuse_repeat(who, qq, v0, vf)
    # end conditions must themselves be within the limits
    uses_acc = method in ('polynomial', 'quintic')
    ends = [('v0', v0, vmax), ('vf', vf, vmax)]
    if uses_acc:
        ends += [('a0', a0, amax), ('af', af, amax)]
    for name, val, lim in ends:
        if lim is not None and (np.abs(val) > lim).any():
            j = int(np.argmax(np.abs(val) > lim))
            raise LimitError(f'{who}: {name}[{j}] = {val[j]:g} exceeds the limit {lim[j]:g}')
    # stretching all times by s maps the trajectory to q(t0 + (t - t0)/s) exactly when nothing
    # fixed in absolute units is imposed: rest ends and via values derived from the times
    fixed = [method_kwargs.get(k) for k in ('velocities', 'accelerations')]
    covariant = (method != 'lspb' and not (v0.any() or vf.any())
                 and not (uses_acc and (a0.any() or af.any()))
                 and not any(f is not None and not isinstance(f, str) for f in fixed))
    with np.errstate(over='ignore'):
        h = _initial_durations(qq, vmax, amax)
        if method == 'lspb':
            h = _initial_lspb(qq, vmax, blend_acc)
    check_duration(h.sum(), who)
    h_floor = 1e-6 * h.sum()
    best_h, best_total, best_f = None, np.inf, None

    # LSPB blends use the acceleration limit by construction: only the velocities shape its times
    amax_loop = None if method == 'lspb' else amax
    if method == 'lspb' and amax is not None:
        acc = np.broadcast_to(np.asarray(blend_acc, dtype=float), qq.shape)
        over = acc > amax * (1 + 1e-12)
        if over.any():
            i, j = np.argwhere(over)[0]
            raise LimitError(f'{who}: blend acceleration[{i}][{j}] = {acc[i, j]:g} exceeds amax '
                             f'{amax[j]:g}')

    def ratios(h):
        times_k = t0 + np.concatenate([[0.0], np.cumsum(h)])
        if fast is not None:
            return fast(times_k, vmax, amax)
        return _ratios(build(times_k), times_k, vmax, amax_loop)

    def equalized(h_best, f_best, gamma):
        # segments with slack shrink, binding ones keep their (scaled) length (at most 4x per
        # step, by (f/s)^gamma); for an isolated segment peak|qd| ~ 1/h, sqrt(peak|qdd|) ~ 1/h
        return np.maximum(h_best * np.clip(f_best, 0.25, 1.0) ** gamma, h_floor)

    gamma = 1.0          # step exponent: halved when a step does not shorten the total
    for _ in range(max_iter):
        try:
            f = ratios(h)
        except InfeasibleError:
            h = h * 1.5
            continue
        s = f.max()
        if s == 0:                                   # no joint moves at all
            best_h, best_total = h, h.sum()
            break
        # uniform scaling by s makes this candidate binding: exactly for scale-covariant
        # methods, approximately otherwise (_final_scale then bisects on the exact peaks)
        total = s * h.sum()
        if total >= best_total:
            # coupled segments (a shorter one raises its neighbours' peaks) can undo a full
            # equalization step: retry milder ones from the best times before stopping
            if gamma <= 0.125:
                break
            gamma *= 0.5
            h = equalized(best_h, best_f, gamma)
            continue
        improved = total < best_total * (1 - rtol)
        best_h, best_total, best_f = h * s, total, f / s
        if not improved:
            break
        h = equalized(best_h, best_f, gamma)
    if best_h is None:
        best_h = h
    traj, rep = _final_scale(build, best_h, t0, vmax, amax, covariant, fast)
    if method == 'polynomial':
        polynomial(traj.waypoint_times, qq, v0, vf, a0, af, joint_names)     # warns if needed
    if rep is None:
        # cubic methods were scaled on their closed-form peaks: verify the trajectory itself
        traj, rep = _verify_scaled(build, traj, t0, vmax, amax)
    if not rep.ok:
        raise InfeasibleError(f'{who}: could not meet the limits: {rep.worst}')
    return traj


def _plan_scurve(q, times, vmax, amax, jmax, v0, vf, a0, af, t0, joint_names, kwargs):
    """plan_via(method='scurve'): validation, then :func:`scurve_via`."""
    who = "plan_via(method='scurve')"
    given, qq = _as_waypoints(times, q, who=who)
    N, n = qq.shape
    v0, vf, a0, af = (as_vector(v, n, name, who=who)
                      for v, name in ((v0, 'v0'), (vf, 'vf'), (a0, 'a0'), (af, 'af')))
    if given is None:
        if not np.isfinite(t0):
            raise PlanningError(f'{who}: t0 is not finite: {t0}')
        _refuse_repeat(who, qq, v0, vf)
    if vmax is None or amax is None or jmax is None:
        raise LimitError(f'{who}: needs vmax, amax and jmax')
    vmax, amax, jmax = (as_limit(x, n, name) for x, name in
                        ((vmax, 'vmax'), (amax, 'amax'), (jmax, 'jmax')))
    for name, v, a in (('start', v0, a0), ('end', vf, af)):
        over = (np.abs(a) > amax) | (np.abs(v) + a * a / (2.0 * jmax) > vmax)
        if over.any():
            j = int(np.argmax(over))
            raise LimitError(f'{who}: the {name} state of joint {j} (qd = {v[j]:g}, qdd = '
                             f'{a[j]:g}) is outside the limits: |qdd| <= amax = {amax[j]:g} and '
                             f'|qd| + qdd^2/(2 jmax) <= vmax = {vmax[j]:g} are needed')
    unknown = sorted(set(kwargs) - {'max_sweeps'})
    if unknown:
        raise PlanningError(f'{who}: unexpected arguments: {", ".join(unknown)}')
    traj = scurve_via(qq, given, vmax, amax, jmax, v0, vf, a0, af, t0, joint_names, **kwargs)
    rep = check_limits(traj, vmax, amax, jmax)
    if not rep.ok:
        raise InfeasibleError(f'{who}: could not meet the limits: {rep.worst}')
    return traj


def _plan_time_optimal(q, times, vmax, amax, v0, vf, a0, af, t0, joint_names, kwargs):
    """plan_via(method='time_optimal'): refuses what the method cannot honour."""
    who = "plan_via(method='time_optimal')"
    if times is not None:
        raise PlanningError(f'{who}: the time law along the path sets the times; omit them '
                            f'(or use another method on given times)')
    for name, val in (('vf', vf), ('a0', a0), ('af', af)):
        if np.any(val):
            raise PlanningError(f'{who}: {name} must be zero: the motion ends at rest and its '
                                f'start acceleration follows from the path; got {name}={val}')
    unknown = sorted(set(kwargs) - {'resolution', 'turn', 'order'})
    if unknown:
        raise PlanningError(f'{who}: unexpected arguments: {", ".join(unknown)}')
    return time_optimal_via(q, vmax, amax, v0=v0, t0=t0, joint_names=joint_names, **kwargs)


def limit_ratio_function(q, method, vmax=None, amax=None, v0=0.0, vf=0.0, **method_kwargs):
    """``f(times)``: per-segment limit ratios of ``plan_via(q, times, method, vmax, amax, v0,
    vf, **method_kwargs)`` in closed form, or None where the method has none.

    Ratio of segment k: max over joints of max(peak|qd|/vmax, sqrt(peak|qdd|/amax)); the plan
    keeps the limits when every ratio is at most 1. Closed forms exist for 'cubic' (heuristic,
    zero or spline via velocities) and 'spline' (rest or given end velocities); 'polynomial',
    'quintic', 'lspb' and given via velocities return None. A screen for candidate times that
    costs no trajectory; plan_via with the chosen times still verifies exactly.
    """
    qq = np.asarray(q, dtype=float)
    qq = qq[:, None] if qq.ndim == 1 else qq
    n = qq.shape[1]
    v0, vf = (as_vector(v, n, name, who='limit_ratio_function')
              for v, name in ((v0, 'v0'), (vf, 'vf')))
    vmax = None if vmax is None else as_limit(vmax, n, 'vmax')
    amax = None if amax is None else as_limit(amax, n, 'amax')
    if method not in ('cubic', 'spline'):
        return None
    kwargs = dict(method_kwargs)
    zeros = np.zeros(n)
    _, _, fast = _builder(method, qq, v0, vf, zeros, zeros, None, kwargs, amax)
    if fast is None or kwargs:
        return None
    return lambda times: fast(np.asarray(times, dtype=float), vmax, amax)


def _verify_scaled(build, traj, t0, vmax, amax):
    """check_limits on ``traj``; if rounding put a peak over (ratio R > 1 + 1e-9), stretch the
    segment durations by R**(1/order) plus a margin that grows (ulp(t0) errors in the times
    at large t0) until it passes. Returns (trajectory, report)."""
    rep = check_limits(traj, vmax, amax)
    margin = 1e-12
    for _ in range(8):
        if rep.ok:
            break
        s = 1.0
        if vmax is not None:
            s = max(s, float(np.max(rep.peak_velocity / vmax)))
        if amax is not None:
            s = max(s, float(np.sqrt(np.max(rep.peak_acceleration / amax))))
        h = np.diff(traj.waypoint_times) * s * (1.0 + margin)
        traj = build(t0 + np.concatenate([[0.0], np.cumsum(h)]))
        rep = check_limits(traj, vmax, amax)
        margin *= 10.0
    return traj, rep


def repeated_waypoint(q, v0=0.0, vf=0.0):
    """Index k of the first waypoint equal to its predecessor (all joints), or None.

    The rule for untimed via points (:func:`plan_via` with ``times=None``): a segment between two
    identical waypoints has no motion and hence no duration the limits could choose, so it is
    refused -- whether it is the only segment, one of several, or all of them. The first (last)
    segment is exempt when v0 (vf) is not zero: the arm then has to come back to the point,
    which is a motion.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[:, None]
    same = np.all(q[1:] == q[:-1], axis=1)
    if same.size and np.any(v0):
        same[0] = False
    if same.size and np.any(vf):
        same[-1] = False
    return int(np.argmax(same)) + 1 if same.any() else None


def _refuse_repeat(who, q, v0, vf):
    """PlanningError naming the first :func:`repeated_waypoint` of untimed via points."""
    k = repeated_waypoint(q, v0, vf)
    if k is not None:
        raise PlanningError(f'{who}: waypoint {k} repeats waypoint {k - 1} (q[{k}] == q[{k - 1}]): '
                            f'with times omitted a segment with no motion has no duration for '
                            f'the limits to set; give the times (a dwell) or remove the repeat')


def _initial_durations(q, vmax, amax):
    """Per segment: the synchronized rest-to-rest cubic minimum time (lab: max of 3|dq|/(2 vmax)
    and sqrt(6|dq|/amax) over joints)."""
    dq = np.abs(np.diff(q, axis=0))
    h = np.zeros(dq.shape[0])
    if vmax is not None:
        h = np.maximum(h, (1.5 * dq / vmax).max(axis=1))
    if amax is not None:
        h = np.maximum(h, np.sqrt(6 * dq / amax).max(axis=1))
    # segments with (almost) no motion get a small share of the longest one, so that no
    # duration falls below the resolution of the times
    return np.maximum(h, 1e-3 * h.max()) if h.max() > 0 else np.full(h.size, 0.1)


def _initial_lspb(q, vmax, acc):
    dq = np.abs(np.diff(q, axis=0))
    acc = np.broadcast_to(np.asarray(acc, dtype=float), q.shape)
    a_min = np.minimum(acc[:-1], acc[1:])
    h = 2 * np.sqrt(dq / a_min) * 2
    if vmax is not None:
        h = np.maximum(h, dq / vmax + 2 * vmax / a_min)
    h = h.max(axis=1)
    return np.maximum(h, 1e-3 * h.max()) if h.max() > 0 else np.full(h.size, 0.1)


def _final_scale(build, h, t0, vmax, amax, covariant, fast=None):
    """Smallest uniform scale s of the durations h with every limit ratio <= 1.

    R(s) = max(peak|qd|/vmax, sqrt(peak|qdd|/amax)) from exact peaks: the closed form of the
    cubic methods (``fast``) or :func:`timing.check_limits`. Scale-covariant methods (rest ends)
    divide qd by s and qdd by s^2 when the times are stretched by s, so s = R is exact; the
    others bisect. Returns (trajectory, check_limits report or None when ``fast`` verified it).
    """
    cache = {}

    def times(s):
        return t0 + np.concatenate([[0.0], np.cumsum(h * s)])

    def evaluate(s):
        if fast is not None:
            return fast(times(s), vmax, amax).max()
        try:
            tr = build(times(s))
        except InfeasibleError:
            return np.inf
        rep = check_limits(tr, vmax, amax)
        R = 0.0
        if vmax is not None:
            R = (rep.peak_velocity / vmax).max()
        if amax is not None:
            R = max(R, np.sqrt((rep.peak_acceleration / amax).max()))
        cache[s] = (tr, rep)
        return R

    def result(s):
        if s in cache:
            return cache[s]
        return build(times(s)), None

    s = 1.0
    R = evaluate(s)
    if R == 0:
        return result(s)
    if covariant:
        for _ in range(4):
            if 1.0 - 1e-10 <= R <= 1.0:
                return result(s)
            s = s * R * (1 + 1e-15)
            R = evaluate(s)
        if R <= 1.0:
            return result(s)
    # not scale-covariant (end velocities/accelerations, LSPB blends): bracket and bisect
    if R <= 1:
        hi = s
        lo = s * 0.5
        while lo > 1e-9:
            if evaluate(lo) > 1:
                break
            hi = lo
            lo *= 0.5
    else:
        lo = s
        hi = s * (R if np.isfinite(R) else 2.0)
        for _ in range(60):
            if evaluate(hi) <= 1:
                break
            lo, hi = hi, hi * 2
        else:
            raise InfeasibleError('plan_via: no uniform time scaling meets the limits '
                                  '(end conditions too close to the limits?)')
    while hi - lo > 1e-10 * hi:
        mid = 0.5 * (lo + hi)
        if evaluate(mid) <= 1:
            hi = mid
        else:
            lo = mid
    return result(hi)
