"""Joint-space profiles of a plan spec: validation of the request, planning, limit checks.

Profile mapping (2 waypoints = point-to-point law, more = via-point method):

- ``cubic``: ``profiles.cubic``; via points: ``multipoint.piecewise_cubic`` with
  ``via_velocities`` (heuristic (default) | zero | given; ``continuous`` = the C2 cubic spline).
- ``quintic``: ``profiles.quintic``; via points: ``multipoint.piecewise_quintic`` (via qd/qdd
  from the C2 spline by default = ``continuous``; heuristic | zero | given: via qdd = 0 unless
  every via gives ``accelerations``).
- ``sinusoidal``: ``profiles.sinusoidal``; point-to-point only.
- ``lspb``: ``profiles.lspb`` with ``cruise_velocity`` V (times needed), else
  ``profiles.trapezoidal`` (time-optimal, or stretched to the given tf); via points:
  ``multipoint.lspb_via`` with blend acceleration = the acceleration limit (passes near vias).
- ``trapezoidal``: ``profiles.trapezoidal`` (needs limits); via points as ``lspb``.
- ``spline``: ``multipoint.cubic_spline`` (C2, clamped end velocities).
- ``polynomial``: ``multipoint.polynomial`` (one polynomial through all waypoints).
- ``scurve``: the time-optimal jerk-limited S-curve, ``profiles.scurve_from_state`` (any end
  velocities and accelerations) or with times ``profiles.scurve`` (rest to rest, stretched to
  tf); via points: ``multipoint.plan_via(method='scurve')``. Needs velocity, acceleration and
  jerk limits (``limits.jerk`` or the robot's).

``via_velocities`` applies to cubic and quintic with via points only; given anywhere else it is
refused (SpecError on the field). ``cruise_velocity`` beside another profile than lspb is reported
as a warning, never silently used or dropped.

Times omitted (all of them): ``multipoint.plan_via`` / the profiles' limit-driven timing pick
the shortest synchronized times (velocity and acceleration limits both required). Times given
with limits in force: the result is checked (:func:`enforce_limits`), never clamped. Jerk is
checked against ``limits.jerk`` whatever the profile (a law whose acceleration steps is then
refused), and against the robot's jerk limits for ``scurve``, the law that keeps them.
"""

import math
from dataclasses import dataclass

import numpy as np

from .. import multipoint, profiles, timing
from ..errors import InfeasibleError, LimitError, PlanningError, SpecError
from ..limits import (
    number,
    position_violation,
    trajectory_position_violation,
    vector,
    within_by_construction,
)
from ..peaks import derivative_jumps, peak_abs
from .parse import PlanResult, Waypoints, check_fields, choice, mapping, parse_waypoints, robot_name

__all__ = [
    'JOINT_PROFILE_FIELDS', 'VIA_VELOCITY_MODES', 'GUARDED_FIELDS', 'JointRequest',
    'parse_joint_request', 'plan_joint_request', 'plan_joint', 'check_finite', 'enforce_limits',
]

JOINT_PROFILE_FIELDS = ('waypoints', 'via_velocities', 'cruise_velocity', 'guarded', 'timing')
VIA_VELOCITY_MODES = ('heuristic', 'zero', 'continuous', 'given')
TIMINGS = ('knots', 'optimal')
GUARDED_FIELDS = ('lift_off', 'set_down', 'fraction', 'slow')

# per profile: (nonzero end velocities ok, end accelerations ok, via points ok)
_JOINT_RULES = {
    'cubic': (True, False, True),
    'quintic': (True, True, True),
    'sinusoidal': (False, False, False),
    'lspb': (False, False, True),
    'trapezoidal': (False, False, True),
    'spline': (True, False, True),
    'polynomial': (True, True, True),
    'scurve': (True, True, True),
}
# spec via_velocities -> multipoint's `velocities` argument
_VIA_MODE_ARG = {'heuristic': 'heuristic', 'zero': 'zero', 'continuous': 'spline'}


@dataclass
class JointRequest:
    """A validated joint-space request (what :func:`plan_joint_request` plans)."""

    profile: str
    names: list
    wp: Waypoints
    vmax: object
    amax: object
    v0: np.ndarray
    vf: np.ndarray
    a0: np.ndarray
    af: np.ndarray
    method: str                  # plan_via method for 3+ waypoints ('cubic', 'spline', ...)
    method_kwargs: dict
    cruise: object = None        # lspb V (n,) or None
    guarded: object = None       # dict of profiles.guarded keyword arguments, or None
    jmax: object = None          # jerk limits (n,) in force, or None


def _check_ends(profile, wp, rules):
    """Refuse end velocities/accelerations the profile cannot honour (nothing is dropped)."""
    end_vel, end_acc, _ = rules
    for i in (0, wp.m - 1):
        v, a = wp.qd[i], wp.qdd[i]
        if v is not None and not end_vel and np.any(v != 0):
            raise SpecError(f'waypoints[{i}].velocities',
                            f'the {profile} profile starts and ends at rest; nonzero end '
                            f'velocities need cubic, quintic, spline or polynomial')
        if a is not None and not end_acc:
            raise SpecError(f'waypoints[{i}].accelerations',
                            f'the {profile} profile cannot prescribe accelerations '
                            f'(quintic and polynomial can)')


def _via_method(profile, spec, wp, v0, vf, a0, af, ctx):
    """The plan_via method and its kwargs for the via points (validates via_velocities and
    timing)."""
    law = spec.get('timing')
    if law is not None:
        choice(law, 'timing', TIMINGS)
    if law == 'optimal':
        if profile != 'spline':
            raise SpecError('timing', f'optimal: the time-optimal law runs along the C2 spline '
                                      f'path through the waypoints; use profile: spline, not '
                                      f'{profile}')
        if wp.times is not None:
            raise SpecError('timing', 'optimal: the time law along the path sets the times; '
                                      'omit the waypoint times')
        if np.any(vf):
            raise SpecError(f'waypoints[{wp.m - 1}].velocities',
                            'timing optimal ends at rest; give zero end velocities')
        if spec.get('via_velocities') is not None:
            raise SpecError('via_velocities', 'timing optimal follows the path; remove it')
        return 'time_optimal', {}
    mode = spec.get('via_velocities')
    if mode is not None:
        choice(mode, 'via_velocities', VIA_VELOCITY_MODES)
        if profile not in ('cubic', 'quintic'):
            raise SpecError('via_velocities', f'applies to the cubic and quintic profiles only, '
                                              f'not {profile}; remove it')
        if wp.m == 2:
            raise SpecError('via_velocities', 'there are no via points (2 waypoints); remove it '
                                              'or add via points')
    if mode is None and profile in ('cubic', 'quintic'):
        mode = 'heuristic' if profile == 'cubic' else 'continuous'
    vias = list(range(1, wp.m - 1))
    kw = {}
    if mode == 'given':
        missing = [i for i in vias if wp.qd[i] is None]
        if missing:
            raise SpecError(f'waypoints[{missing[0]}].velocities',
                            "missing; via_velocities is 'given', so every via point needs them")
        kw['velocities'] = np.array([v0] + [wp.qd[i] for i in vias] + [vf])
    else:
        given = [i for i in vias if wp.qd[i] is not None]
        if given:
            why = (f"via_velocities is '{mode}'" if mode else
                   f'the {profile} profile derives them')
            raise SpecError(f'waypoints[{given[0]}].velocities',
                            f"{why}; set via_velocities: given to use the waypoints' velocities")
        if mode is not None:
            kw['velocities'] = _VIA_MODE_ARG[mode]
    acc = [i for i in vias if wp.qdd[i] is not None]
    if acc:
        if profile != 'quintic':
            raise SpecError(f'waypoints[{acc[0]}].accelerations',
                            f'via accelerations are only used by the quintic profile, not '
                            f'{profile}')
        if len(acc) != len(vias):
            i = next(i for i in vias if wp.qdd[i] is None)
            raise SpecError(f'waypoints[{i}].accelerations',
                            'missing; give accelerations at every via point or at none')
        kw['accelerations'] = np.array([a0] + [wp.qdd[i] for i in vias] + [af])
    if profile == 'cubic':
        if isinstance(kw.get('velocities'), str) and kw['velocities'] == 'spline':
            return 'spline', {}
        return 'cubic', kw
    if profile == 'quintic':
        return 'quintic', kw
    return {'spline': 'spline', 'polynomial': 'polynomial', 'lspb': 'lspb',
            'trapezoidal': 'lspb', 'sinusoidal': None, 'scurve': 'scurve'}[profile], kw


def _need_limits(vmax, amax, why, need=('velocity', 'acceleration'), jmax=None):
    missing = [k for k, v in (('velocity', vmax), ('acceleration', amax), ('jerk', jmax))
               if v is None and k in need]
    if missing:
        keys = ', '.join(f'{k}: ...' for k in need)
        raise SpecError('limits', f'{why} needs {" and ".join(missing)} limits for every joint '
                                  f'(give limits: {{{keys}}} or a robot that has them)')


def _parse_guarded(value, profile, wp, n, vmax, amax):
    if value is None or value is False:
        return None
    if value is True:
        value = {}
    mapping(value, 'guarded')
    check_fields(value, GUARDED_FIELDS, 'guarded')
    if wp.m != 2:
        raise SpecError('guarded', f'guarded motion is point-to-point: expected 2 waypoints, '
                                   f'got {wp.m}')
    if wp.times is not None:
        raise SpecError('guarded', 'guarded motion is timed by the limits (slow lift-off and '
                                   'set-down, fast free motion); omit the waypoint times')
    legs = {'lspb': 'trapezoidal', 'trapezoidal': 'trapezoidal', 'cubic': 'cubic',
            'quintic': 'quintic', 'sinusoidal': 'sinusoidal'}
    if profile not in legs:
        raise SpecError('guarded', f'the legs use a point-to-point law: profile must be one of '
                                   f'{", ".join(legs)}, got {profile}')
    _need_limits(vmax, amax, 'guarded motion')
    kw = {'profile': legs[profile]}
    for key in ('lift_off', 'set_down'):
        if value.get(key) is not None:
            kw[key] = vector(value[key], f'guarded.{key}', n, broadcast=True)
    if value.get('fraction') is not None:
        f = number(value['fraction'], 'guarded.fraction', nonnegative=True)
        if not f < 0.5:
            raise SpecError('guarded.fraction', f'must be in [0, 0.5), got {f:g}')
        kw['fraction'] = f
    if value.get('slow') is not None:
        s = number(value['slow'], 'guarded.slow', positive=True)
        if s > 1:
            raise SpecError('guarded.slow', f'must be in (0, 1] (a fraction of the limits), '
                                            f'got {s:g}')
        kw['slow'] = s
    return kw


def parse_joint_request(spec, ctx):
    """Validate the joint-space fields of ``spec``; returns a :class:`JointRequest`."""
    profile = spec['profile']
    rules = _JOINT_RULES[profile]
    if spec.get('waypoints') is None:
        raise SpecError('waypoints', 'missing (a list of at least 2 waypoints)')
    wp = parse_waypoints(spec['waypoints'], _common_length(spec['waypoints'], ctx))
    n = wp.q.shape[1]
    names = ctx.joint_names(n)
    vmax, amax = ctx.limits(n)
    jmax = ctx.jerk_limit(n, robot=profile == 'scurve')
    _check_position_limits(ctx, wp)
    _check_ends(profile, wp, rules)
    if wp.m > 2 and not rules[2]:
        raise SpecError('waypoints', f'the {profile} profile is point-to-point (2 waypoints), '
                                     f'got {wp.m}; use cubic, quintic, spline, polynomial or '
                                     f'lspb for via points')
    v0, vf = _zeros_if_none(wp.qd[0], n), _zeros_if_none(wp.qd[-1], n)
    a0, af = _zeros_if_none(wp.qdd[0], n), _zeros_if_none(wp.qdd[-1], n)
    method, kw = _via_method(profile, spec, wp, v0, vf, a0, af, ctx)
    cruise = spec.get('cruise_velocity')
    if cruise is not None and profile != 'lspb':
        # an annotated spec may list cruise_velocity beside another profile: it still plans,
        # and the field is reported (never silently dropped), not refused
        ctx.warn(f"cruise_velocity: applies to the lspb profile only (the lecture's V); "
                 f'not used by {profile}')
        cruise = None
    if cruise is not None:
        cruise = vector(cruise, 'cruise_velocity', n, broadcast=True)
        if wp.m != 2:
            raise SpecError('cruise_velocity', f'lspb through {wp.m} waypoints blends at the '
                                               f'acceleration limits; cruise_velocity is for 2 '
                                               f'waypoints')
    if cruise is not None:
        if wp.times is None:
            raise SpecError('cruise_velocity', 'needs waypoint times (V and tf together fix '
                                               'the blend time); without times the limits set '
                                               'the motion')
    guarded = _parse_guarded(spec.get('guarded'), profile, wp, n, vmax, amax)
    for i, key, value, lim in ((0, 'velocities', v0, vmax), (wp.m - 1, 'velocities', vf, vmax),
                               (0, 'accelerations', a0, amax),
                               (wp.m - 1, 'accelerations', af, amax)):
        if lim is not None and np.any(np.abs(value) > lim):
            j = int(np.argmax(np.abs(value) > lim))
            what = 'velocity' if key == 'velocities' else 'acceleration'
            raise SpecError(f'waypoints[{i}].{key}[{j}]',
                            f'{value[j]:.6g} exceeds the {what} limit {lim[j]:.6g} of '
                            f'{names[j]}')
    if wp.times is None:
        _need_limits(vmax, amax, 'limit-driven timing (waypoint times omitted)')
        k = None if guarded is not None else multipoint.repeated_waypoint(wp.q, v0, vf)
        if k is not None:
            raise SpecError(f'waypoints[{k}].positions',
                            f'equal to waypoints[{k - 1}].positions: with times omitted a '
                            f'segment with no motion has no duration for the limits to set; '
                            f'give times (a dwell) or remove the repeated waypoint')
    if profile == 'trapezoidal' and wp.m == 2:
        _need_limits(vmax, amax, 'the trapezoidal profile')
    if method == 'lspb' and wp.m > 2:
        _need_limits(vmax, amax, f'the {profile} profile through via points (blend '
                                 f'acceleration)', need=('acceleration',))
    if profile == 'scurve':
        _need_limits(vmax, amax, 'the scurve profile', ('velocity', 'acceleration', 'jerk'),
                     jmax)
        if wp.times is not None and wp.m == 2:
            for i, key, value in ((0, 'velocities', v0), (1, 'velocities', vf),
                                  (0, 'accelerations', a0), (1, 'accelerations', af)):
                if np.any(value):
                    raise SpecError(f'waypoints[{i}].{key}', 'with waypoint times the scurve '
                                    'profile is rest to rest; omit the times to start or end '
                                    'moving (the limits then set the time)')
        kw['jmax'] = jmax
    return JointRequest(profile, names, wp, vmax, amax, v0, vf, a0, af, method, kw, cruise,
                        guarded, jmax)


def _common_length(waypoints, ctx):
    """Joint count: the most common positions length (so the odd field out gets the error)."""
    if not isinstance(waypoints, (list, tuple)):
        return ctx.n_joints()
    lengths = [len(w['positions']) for w in waypoints if isinstance(w, dict)
               and isinstance(w.get('positions'), (list, tuple)) and w['positions']]
    if not lengths:
        return ctx.n_joints()
    counts, first = {}, {}
    for i, k in enumerate(lengths):
        counts[k] = counts.get(k, 0) + 1
        first.setdefault(k, i)
    return max(counts, key=lambda k: (counts[k], -first[k]))


def _zeros_if_none(value, n):
    return np.zeros(n) if value is None else value


def plan_joint_request(req):
    """Plan a :class:`JointRequest`; times given: built on them (limits checked afterwards)."""
    wp, names = req.wp, req.names
    q0, qf = wp.q[0], wp.q[-1]
    vmax, amax = req.vmax, req.amax
    rest = not (req.v0.any() or req.vf.any() or req.a0.any() or req.af.any())
    if req.guarded is not None:
        return profiles.guarded(q0, qf, vmax, amax, joint_names=names, **req.guarded)
    if wp.m == 2 and req.profile == 'scurve':
        if wp.times is None:
            return _field_errors('waypoints', profiles.scurve_from_state, q0, req.v0, req.a0, qf,
                                 vmax, amax, req.jmax, req.vf, req.af, joint_names=names)
        return _field_errors('waypoints[1].time', profiles.scurve, q0, qf, vmax, amax, req.jmax,
                             *wp.times, joint_names=names)
    if wp.m == 2 and req.profile in ('cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal'):
        if wp.times is None:
            if req.profile in ('lspb', 'trapezoidal'):
                return profiles.trapezoidal(q0, qf, vmax, amax, joint_names=names)
            if req.profile == 'sinusoidal' or rest:
                fn = getattr(profiles, req.profile)
                kw = {} if req.profile == 'sinusoidal' else {'v0': req.v0, 'vf': req.vf}
                return fn(q0, qf, 0.0, None, vmax=vmax, amax=amax, joint_names=names, **kw)
            # non-zero end conditions: iterate on the time like the via methods do
        else:
            t0, tf = wp.times
            if req.profile == 'cubic':
                return profiles.cubic(q0, qf, t0, tf, v0=req.v0, vf=req.vf, joint_names=names)
            if req.profile == 'quintic':
                return profiles.quintic(q0, qf, t0, tf, v0=req.v0, vf=req.vf, a0=req.a0,
                                        af=req.af, joint_names=names)
            if req.profile == 'sinusoidal':
                return profiles.sinusoidal(q0, qf, t0, tf, joint_names=names)
            if req.profile == 'lspb' and req.cruise is not None:
                return _field_errors('cruise_velocity', profiles.lspb, q0, qf, t0, tf,
                                     V=req.cruise, joint_names=names)
            # lspb without V, trapezoidal: the synchronized trapezoid stretched to tf
            _need_limits(vmax, amax, f'the {req.profile} profile without cruise_velocity')
            return _field_errors('waypoints[1].time', profiles.trapezoidal, q0, qf, vmax, amax,
                                 t0, tf, joint_names=names)
    kw = dict(req.method_kwargs)
    method = req.method
    if wp.m == 2 and method in ('cubic', 'quintic'):
        kw.pop('velocities', None)
    if method in ('quintic', 'polynomial', 'scurve'):
        kw.update(a0=req.a0, af=req.af)
    if method == 'scurve' and wp.times is not None:
        kw.update(vmax=vmax, amax=amax)        # it plans within them on the given times too
    field_name = 'waypoints'
    if method == 'lspb':
        kw['acceleration'] = amax
        field_name = 'limits.acceleration'         # the blend acceleration is the limit
    if wp.times is not None:
        # build on the given times; limits are checked by the caller (so they can be waived)
        return _field_errors(field_name, multipoint.plan_via, wp.q, wp.times, method=method,
                             v0=req.v0, vf=req.vf, joint_names=names, **kw)
    return _field_errors(field_name, multipoint.plan_via, wp.q, None, method=method, vmax=vmax,
                         amax=amax, v0=req.v0, vf=req.vf, joint_names=names, **kw)


def plan_joint(spec, ctx):
    """Handler of the joint-space profiles (see the module docstring for the mapping).

    The request is validated first, so a :class:`PlanningError` left over concerns the waypoints
    (or the limits) as a whole and becomes a :class:`SpecError` on that field.
    """
    try:
        return _plan_joint(spec, ctx)
    except SpecError:
        raise
    except PlanningError as exc:
        raise SpecError('limits' if isinstance(exc, LimitError) else 'waypoints',
                        str(exc)) from None


def _plan_joint(spec, ctx):
    req = parse_joint_request(spec, ctx)
    traj = plan_joint_request(req)
    info = {'profile': req.profile, 'timing': 'given' if req.wp.times is not None else 'limits',
            'method': req.method if req.wp.m > 2 else req.profile,
            'guarded': req.guarded is not None}
    check_finite(traj)
    result = PlanResult(traj, vmax=req.vmax, amax=req.amax, info=info, jmax=req.jmax)
    enforce_limits(ctx, result, hint=_min_time_hint(req))
    return result


def check_finite(traj, field_name='waypoints'):
    """Refuse a trajectory whose coefficients or values overflowed (extreme numbers or times)."""
    c = getattr(traj.curve, 'c', None)
    ok = c is None or bool(np.all(np.isfinite(c)))
    if ok:
        t = np.union1d(np.linspace(traj.t0, traj.tf, 257), traj.breakpoints)
        with np.errstate(over='ignore', invalid='ignore'):
            ok = all(np.all(np.isfinite(traj.evaluate(t, k))) for k in (0, 1, 2))
    if not ok:
        raise SpecError(field_name, 'the planned trajectory is not finite (positions, '
                                    'velocities or times too extreme to represent)')


def _min_time_hint(req):
    """For rest-to-rest point-to-point moves: the shortest duration the limits allow (text)."""
    if req.wp.times is None or req.wp.m != 2 or req.vmax is None or req.amax is None:
        return ''
    if req.v0.any() or req.vf.any() or req.a0.any() or req.af.any():
        return ''
    q0, qf = req.wp.q
    try:
        if req.profile in ('cubic', 'quintic', 'sinusoidal'):
            T = float(np.max(timing.min_times_rest_to_rest(q0, qf, req.vmax, req.amax,
                                                           profile=req.profile)))
        elif req.profile in ('lspb', 'trapezoidal') and req.cruise is None:
            T = float(np.max(profiles.trapezoid_min_times(q0, qf, req.vmax, req.amax)))
        else:
            return ''
    except (AttributeError, ValueError):
        return ''
    return f' (the shortest {req.profile} duration for these limits is {T:.6g} s)'


def _field_errors(field_name, fn, *args, **kwargs):
    """Call a planner; InfeasibleError becomes a SpecError on ``field_name`` (message kept)."""
    try:
        return fn(*args, **kwargs)
    except SpecError:
        raise
    except InfeasibleError as exc:
        raise SpecError(field_name, str(exc)) from None


def _position_limits(ctx):
    robot = ctx.robot
    rl = getattr(robot, 'limits', None) if robot is not None else None
    pos = getattr(rl, 'position', None) if rl is not None else None
    if pos is None:
        return None
    pos = np.asarray(pos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2 or np.isnan(pos).any():
        return None
    return pos


def _check_position_limits(ctx, wp):
    pos = _position_limits(ctx)
    if pos is None or pos.shape[0] != wp.q.shape[1]:
        return
    bad = position_violation(wp.q, pos, tol=1e-12)
    if bad is not None:
        i, j = bad
        names = list(ctx.robot.joint_names)
        raise SpecError(f'waypoints[{i}].positions[{j}]',
                        f'{wp.q[i, j]:.6g} is outside the position limits [{pos[j, 0]:.6g}, '
                        f'{pos[j, 1]:.6g}] of {names[j]} ({robot_name(ctx.robot)})')


def enforce_limits(ctx, result, hint=''):
    """Check ``result.trajectory`` against the limits in force; a violation raises SpecError.

    Velocity/acceleration/jerk peaks are exact for polynomial trajectories
    (timing.check_limits; an acceleration step is an infinite jerk, named with its time); the
    robot's position limits at the exact extremes of every segment. With
    ``ctx.allow_violations`` the violation becomes a warning instead.
    """
    traj = result.trajectory
    problems = []
    jmax = getattr(result, 'jmax', None)
    if ((result.vmax is not None or result.amax is not None or jmax is not None)
            and not within_by_construction(traj, result.vmax, result.amax, jmax)):
        rep = timing.check_limits(traj, result.vmax, result.amax, jmax)
        if not rep.ok:
            worst = None
            for key, lim, peak in (('velocity', result.vmax, rep.peak_velocity),
                                   ('acceleration', result.amax, rep.peak_acceleration),
                                   ('jerk', jmax, None)):
                if lim is None:
                    continue
                peak = peak_abs(traj, 3) if peak is None else peak
                r = np.asarray(peak) / lim
                j = int(np.argmax(r))
                if worst is None or r[j] > worst[0]:
                    worst = (float(r[j]), key, j, float(peak[j]), float(lim[j]))
            ratio, key, j, peak, lim = worst
            src = getattr(ctx, 'limit_source', {}).get(key, f'limits.{key}')
            field_name = src if src.startswith('limits') else 'robot'
            where = '' if field_name.startswith('limits') else f' ({src})'
            if math.isinf(peak):         # an acceleration step: say where
                step, t = derivative_jumps(traj, 2)
                text = (f'{traj.joint_names[j]} jerk is infinite: its acceleration steps by '
                        f'{step[j]:.6g} at t = {t[j]:.6g} s (limit {lim:.6g}{where})')
                hint = ''                # no timing removes a step: another law does
            else:
                text = (f'{traj.joint_names[j]} {key} peaks at {peak:.6g}, over its limit '
                        f'{lim:.6g}{where} ({ratio:.4g}x)')
            problems.append((field_name, text))
    pos = _position_limits(ctx)
    if pos is not None and pos.shape[0] == traj.n_joints:
        bad = trajectory_position_violation(traj, pos, tol=1e-9)    # exact, the earliest
        if bad is not None:
            t, q, j = bad
            problems.append(('waypoints', f'{traj.joint_names[j]} reaches {q:.6g} at t = '
                                          f'{t:.6g} s, outside its position limits '
                                          f'[{pos[j, 0]:.6g}, {pos[j, 1]:.6g}] '
                                          f'({robot_name(ctx.robot)})'))
    if not problems:
        return
    if ctx.allow_violations:
        for field_name, text in problems:
            result.warnings.append(f'{field_name}: {text} (allowed by --allow-violations)')
        return
    field_name, text = problems[0]
    fix = ('use the scurve profile (jerk-limited)' if 'jerk is infinite' in text else
           'give later waypoint times, omit the times so that the limits set them')
    raise SpecError(field_name, f'{text}{hint}; {fix}, or pass --allow-violations')
