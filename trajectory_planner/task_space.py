"""Task-space (Cartesian) motion: end-effector paths, time laws on their parameter, and the mapping
to joint space.

A *path* is a curve p(s) of the end-effector position (m, base frame) over a scalar path
parameter s in [0, S]: arc length (m) for :class:`LinePath` and :class:`CubicPath`, the angle
(rad) for :class:`CirclePath`, and a dimensionless u in [0, 1] for :class:`SinusoidPath` (the
lecture's parametric x/y example). Every path returns p, dp/ds and d2p/ds2 exactly.

A *time law* s(t) is a one-joint :class:`~trajectory_planner.trajectory.Trajectory` built with
the core point-to-point profiles (cubic, quintic, sinusoidal, LSPB, trapezoidal) applied to the
path parameter, a constant-rate law (``linear``), or the time-optimal law under Cartesian speed
and acceleration limits (:func:`time_optimal_law`). Along the path the EE velocity is
p'(s) sd and the acceleration p''(s) sd^2 + p'(s) sdd.

:func:`plan_path` solves the inverse kinematics along the timed path (each solution seeded by the
previous one, branch jumps refused), builds a quintic-Hermite joint trajectory from the IK samples
with qd = J^-1 xd and qdd = J^-1 (xdd - Jdot qd), slows the law down uniformly when a joint
velocity or acceleration limit would be broken, and raises an error that names the path parameter,
the time and the position when the path leaves the workspace, passes a singularity or a joint
position limit.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InfeasibleError, LimitError, PlanningError, SpecError
from .timing import bernstein_matrix, check_limits, position_extremes
from .trajectory import Trajectory

__all__ = [
    'LinePath', 'CirclePath', 'SinusoidPath', 'CubicPath', 'SplinePath', 'cubic_path_coefficients',
    'TIME_LAWS', 'make_time_law', 'time_optimal_law', 'lspb_switch_times', 'lab_circle_law',
    'LAB_CIRCLE', 'lab_circle_plan', 'quintic_hermite',
    'TaskPlan', 'plan_path', 'plan_ee_goal', 'plan_ee_path', 'task_rows', 'position_extremes',
]

_TOL = 1e-9


def _vec3(value, name):
    v = np.asarray(value, dtype=float).ravel()
    if v.size == 2:                      # planar input: z = 0
        v = np.append(v, 0.0)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise SpecError(name, f'expected 3 finite numbers [x, y, z], got {value!r}')
    return v


def _s_array(s):
    return np.atleast_1d(np.asarray(s, dtype=float)).ravel()


# ---------------------------------------------------------------------------------------------
# paths
# ---------------------------------------------------------------------------------------------
class _Path:
    """Common interface: ``length`` S, ``unit`` of s, ``evaluate(s)`` -> (p, dp/ds, d2p/ds2)."""

    kind = 'path'
    unit = 'm'
    length = 0.0

    def position(self, s):
        """p(s), shape (N, 3) (m)."""
        return self.evaluate(s)[0]

    def evaluate(self, s):
        """p(s), dp/ds and d2p/ds2 at the path parameters s, each of shape (N, 3)."""
        raise NotImplementedError

    @property
    def start(self):
        """p(0) (m)."""
        return self.position(0.0)[0]

    @property
    def end(self):
        """p(S) (m)."""
        return self.position(self.length)[0]

    def __repr__(self):
        return f'{type(self).__name__}(S={self.length:g} {self.unit})'


class LinePath(_Path):
    """Straight line from p0 to p1; s is the arc length in metres, S = |p1 - p0|."""

    kind = 'line'
    unit = 'm'

    def __init__(self, p0, p1):
        self.p0 = _vec3(p0, 'start')
        self.p1 = _vec3(p1, 'goal')
        d = self.p1 - self.p0
        self.length = float(np.linalg.norm(d))
        if not self.length > 1e-12:
            raise SpecError('goal', 'the line has zero length: start and goal positions coincide')
        self.direction = d / self.length

    def evaluate(self, s):
        """p = p0 + s u, dp/ds = u, d2p/ds2 = 0."""
        s = _s_array(s)[:, None]
        p = self.p0 + s * self.direction
        dp = np.broadcast_to(self.direction, p.shape).copy()
        return p, dp, np.zeros_like(p)


class CirclePath(_Path):
    """Circular arc (or full circles) about ``center`` in the plane with normal ``normal``.

    The arc starts at ``start`` (which must lie in that plane); s is the angle (rad) swept
    counter-clockwise about the normal (right-hand rule), S = 2 pi ``turns`` or ``angle``
    (negative: clockwise). ``radius``, when given, must equal |start - center| within ``tol``.
    p(s) = c + r (cos s e1 + sin s e2), e1 = (start - c)/r, e2 = n x e1.
    """

    kind = 'circle'
    unit = 'rad'

    def __init__(self, center, normal, start, turns=None, angle=None, radius=None, tol=1e-6):
        self.center = _vec3(center, 'center')
        n = _vec3(normal, 'normal')
        nn = np.linalg.norm(n)
        if not nn > 1e-12:
            raise SpecError('normal', 'must be a non-zero vector')
        self.normal = n / nn
        p_start = _vec3(start, 'start')
        d = p_start - self.center
        off = float(d @ self.normal)
        if abs(off) > tol:
            raise SpecError('center', f'the start EE position {_fmt(p_start)} is {off:.6g} m off '
                                      f'the circle plane through the centre with normal '
                                      f'{_fmt(self.normal)}')
        d = d - off * self.normal
        r = float(np.linalg.norm(d))
        if not r > 1e-9:
            raise SpecError('center', 'the start EE position is at the centre: radius 0')
        if radius is not None:
            if not (np.isfinite(radius) and radius > 0):
                raise SpecError('radius', f'must be positive, got {radius!r}')
            if abs(float(radius) - r) > tol:
                raise SpecError('radius', f'{float(radius):.9g} m does not match the distance '
                                          f'{r:.9g} m from the centre to the start EE position '
                                          f'{_fmt(p_start)}')
        if (turns is None) == (angle is None):
            raise SpecError('turns', 'give exactly one of turns or angle')
        total = 2.0 * np.pi * float(turns) if turns is not None else float(angle)
        if not (np.isfinite(total) and abs(total) > 1e-12):
            raise SpecError('turns' if turns is not None else 'angle', 'must be non-zero')
        self.radius = r
        self.e1 = d / r
        self.sign = 1.0 if total > 0 else -1.0
        self.e2 = self.sign * np.cross(self.normal, self.e1)
        self.length = abs(total)
        self.turns = total / (2 * np.pi)

    @classmethod
    def through(cls, start, via, end, tol=1e-6):
        """The arc from ``start`` through ``via`` to ``end`` (like a CIRC motion with an interim
        point): centre = circumcentre of the three points, normal (via - start) x (end - start)
        so that the arc runs counter-clockwise about it."""
        a, b, c = (_vec3(v, name) for v, name in ((start, 'start'), (via, 'via'), (end, 'goal')))
        u, v = b - a, c - a
        for vec, name, what in ((v, 'goal', 'start'), (u, 'via', 'start'), (c - b, 'goal', 'via')):
            if float(vec @ vec) <= 1e-18:
                where = _fmt(a if what == 'start' else b)
                raise SpecError(name, f'coincides with the {what} EE position {where}: an arc '
                                      f'through three points needs three distinct points (for '
                                      f'full circles give center and turns)')
        n = np.cross(u, v)
        nn = float(n @ n)
        if nn < 1e-18 * max(1.0, float(u @ u) * float(v @ v)):
            raise SpecError('via', 'start, via and goal are collinear: no circle through them')
        # circumcentre: a + ((|u|^2 v - |v|^2 u) x n) / (2 |n|^2)
        center = a + np.cross(float(u @ u) * v - float(v @ v) * u, n) / (2.0 * nn)
        n = n / np.sqrt(nn)
        e1 = (a - center) / np.linalg.norm(a - center)
        e2 = np.cross(n, e1)
        d = c - center
        angle = float(np.remainder(np.arctan2(d @ e2, d @ e1), 2 * np.pi))
        return cls(center, n, a, angle=angle, tol=tol)

    def evaluate(self, s):
        """p, dp/ds, d2p/ds2 on the circle (s = angle swept, rad)."""
        s = _s_array(s)[:, None]
        c, sn = np.cos(s), np.sin(s)
        re1, re2 = self.radius * self.e1, self.radius * self.e2
        ddp = c * re1
        ddp += sn * re2                      # r (cos s e1 + sin s e2), negated below
        dp = c * re2
        dp -= sn * re1
        p = ddp + self.center
        np.negative(ddp, out=ddp)
        return p, dp, ddp


class SinusoidPath(_Path):
    """The lecture's parametric path, generalised: p_i(u) = p0_i + A_i (1 - cos(pi k_i u)) / 2.

    u in [0, 1] (dimensionless); ``amplitude`` A (m, per axis) and ``half_periods`` k (per axis,
    default 1). With k = 1 each coordinate goes from p0 to p0 + A with zero path slope at both ends;
    the lecture's example is p0 = 0, A = (5, 10, 0) traversed with the ``linear`` law over 1 s:
    x = 5 0.5 (1 - cos(pi t)), y = 10 0.5 (1 - cos(pi t)).
    """

    kind = 'sinusoid_path'
    unit = '1'
    length = 1.0

    def __init__(self, p0, amplitude, half_periods=1.0):
        self.p0 = _vec3(p0, 'start')
        self.amplitude = _vec3(amplitude, 'amplitude')
        k = np.asarray(half_periods, dtype=float)
        k = np.broadcast_to(k, (3,)).astype(float) if k.size in (1, 3) else None
        if k is None or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise SpecError('half_periods', f'expected 1 or 3 positive numbers, got '
                                            f'{half_periods!r}')
        self.half_periods = k
        if not np.any(np.abs(self.amplitude) > 0):
            raise SpecError('amplitude', 'all amplitudes are zero: the path is a point')

    def evaluate(self, s):
        """p, dp/du, d2p/du2 at u = s."""
        u = _s_array(s)[:, None]
        w = np.pi * self.half_periods
        a = 0.5 * self.amplitude
        p = self.p0 + a * (1.0 - np.cos(w * u))
        dp = a * w * np.sin(w * u)
        ddp = a * w ** 2 * np.cos(w * u)
        return p, dp, ddp


class SplinePath(_Path):
    """C2 cubic spline through points (K, 3), parametrized by cumulative chord length (m).

    s is the chord length at the points and interpolated in between (close to the arc length for
    densely given points); the spline passes exactly through every point. Used for end-effector
    paths given as a list of poses (nav_msgs/Path). Clamped to zero slope change at the ends
    ('natural' second derivative = 0).
    """

    kind = 'spline_path'
    unit = 'm'

    def __init__(self, points):
        from scipy.interpolate import CubicSpline
        P = np.asarray(points, dtype=float)
        if P.ndim != 2 or P.shape[1] not in (2, 3) or P.shape[0] < 2:
            raise SpecError('poses', f'expected at least 2 points [x, y, z], got shape {P.shape}')
        if P.shape[1] == 2:
            P = np.column_stack([P, np.zeros(P.shape[0])])
        if not np.all(np.isfinite(P)):
            raise SpecError('poses', 'points must be finite')
        d = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if np.any(d <= 1e-9):
            i = int(np.argmax(d <= 1e-9))
            raise SpecError(f'poses[{i + 1}]', 'coincides with the previous point')
        self.points = P
        self.knots = np.concatenate([[0.0], np.cumsum(d)])
        self.length = float(self.knots[-1])
        self._cs = CubicSpline(self.knots, P, bc_type='natural')

    def evaluate(self, s):
        """p(s), dp/ds, d2p/ds2 of the spline."""
        s = np.clip(_s_array(s), 0.0, self.length)
        return self._cs(s), self._cs(s, 1), self._cs(s, 2)


def cubic_path_coefficients(x0, y0, xf, yf, slope0, slopef):
    """Coefficients (c0, c1, c2, c3) of y(x) = c0 + c1 x + c2 x^2 + c3 x^3 through (x0, y0),
    (xf, yf) with dy/dx = slope0 at x0 and slopef at xf (the lecture's 4x4 system, solved)."""
    if not abs(xf - x0) > 1e-12:
        raise SpecError('xf', f'must differ from x0 ({x0!r})')
    a = np.array([[1.0, x0, x0 ** 2, x0 ** 3],
                  [0.0, 1.0, 2 * x0, 3 * x0 ** 2],
                  [1.0, xf, xf ** 2, xf ** 3],
                  [0.0, 1.0, 2 * xf, 3 * xf ** 2]])
    return np.linalg.solve(a, np.array([y0, slope0, yf, slopef], dtype=float))


class CubicPath(_Path):
    """The lecture's cubic path y(x) in a plane, from end points and end slopes dy/dx.

    The curve lies in the plane z = ``z`` of the base frame (``origin`` shifts it: p = origin +
    (x, y(x), 0)). s is the arc length (m): x(s) is found by Newton's method on the arc-length
    integral (16-point Gauss-Legendre per interval of a fixed x grid), so positions lie exactly on
    y(x) and dp/ds, d2p/ds2 are the unit tangent and curvature vector. The lecture's example is
    x0 = 0, y0 = 0, xf = 1, yf = 2, dy/dx = -1 at x0 and -2 at xf (its listing says ``vf = 2``,
    a typo for yf = 2: yf is used in its right-hand side but never set otherwise).
    """

    kind = 'cubic_path'
    unit = 'm'

    def __init__(self, x0, y0, xf, yf, slope0, slopef, origin=(0.0, 0.0, 0.0), grid=64):
        self.x0, self.xf = float(x0), float(xf)
        self.coeffs = cubic_path_coefficients(float(x0), float(y0), float(xf), float(yf),
                                              float(slope0), float(slopef))
        self.origin = _vec3(origin, 'origin')
        self.dirn = 1.0 if xf > x0 else -1.0
        gx, gw = np.polynomial.legendre.leggauss(16)
        self._gx, self._gw = gx, gw
        self._xg = np.linspace(self.x0, self.xf, grid + 1)
        seg = np.array([self._arc(a, b) for a, b in zip(self._xg[:-1], self._xg[1:])])
        self._sg = np.concatenate([[0.0], np.cumsum(seg)])
        self.length = float(self._sg[-1])

    def y(self, x, order=0):
        """y(x) or its order-th derivative with respect to x."""
        c = np.polynomial.polynomial.polyder(self.coeffs, order) if order else self.coeffs
        return np.polynomial.polynomial.polyval(x, c)

    def _speed(self, x):
        return np.sqrt(1.0 + self.y(x, 1) ** 2)

    def _arc(self, a, b):
        """Arc length from x = a to x = b (signed along the path direction), vectorized."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        h = 0.5 * (b - a)
        xm = 0.5 * (a + b)
        xs = xm[..., None] + h[..., None] * self._gx
        return self.dirn * h * (self._speed(xs) @ self._gw)

    def x_of_s(self, s):
        """x at arc length s (Newton's method from the grid, converged to ~1e-15 m)."""
        s = np.clip(_s_array(s), 0.0, self.length)
        i = np.clip(np.searchsorted(self._sg, s, side='right') - 1, 0, self._xg.size - 2)
        xa, sa = self._xg[i], self._sg[i]
        x = xa + (s - sa) * self.dirn / self._speed(xa)
        for _ in range(30):
            r = sa + self._arc(xa, x) - s
            x = x - self.dirn * r / self._speed(x)
            if np.max(np.abs(r), initial=0.0) < 1e-15 * max(1.0, self.length):
                break
        return x

    def evaluate(self, s):
        """p(s), unit tangent dp/ds and curvature vector d2p/ds2."""
        x = self.x_of_s(s)
        y1, y2 = self.y(x, 1), self.y(x, 2)
        g = np.sqrt(1.0 + y1 ** 2)
        dxds = self.dirn / g
        z = np.zeros_like(x)
        p = self.origin + np.stack([x, self.y(x), z], axis=1)
        dp = np.stack([dxds, y1 * dxds, z], axis=1)
        # d/ds (1/g) = -(y1 y2 / g^3) dx/ds ; d/ds (y1/g) = (y2 / g^3) dx/ds
        d2x = -(y1 * y2 / g ** 3) * dxds * self.dirn
        d2y = (y2 / g ** 3) * dxds * self.dirn
        return p, dp, np.stack([d2x, d2y, z], axis=1)


def _fmt(v):
    return '[' + ', '.join(f'{x:.6g}' for x in np.ravel(v)) + ']'


# ---------------------------------------------------------------------------------------------
# time laws on the path parameter
# ---------------------------------------------------------------------------------------------
TIME_LAWS = ('linear', 'cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal', 'time_optimal')
"""Time laws s(t) accepted by :func:`make_time_law`."""

# peak |sd| and |sdd| of the rest-to-rest laws over a unit move in unit time
_PEAK_V = {'cubic': 1.5, 'quintic': 15.0 / 8.0, 'sinusoidal': np.pi / 2}
_PEAK_A = {'cubic': 6.0, 'quintic': 10.0 / np.sqrt(3.0), 'sinusoidal': np.pi ** 2 / 2}


def _positive(value, name):
    if value is None:
        return None
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise SpecError(name, f'must be a positive number, got {value!r}')
    return v


def lspb_switch_times(S, velocity, acceleration):
    """Blend time tb, cruise end tf - tb and tf of a rest-to-rest LSPB over S (any units).

    Accelerating at ``acceleration`` to ``velocity`` takes tb = V/a and covers V^2/(2a); the cruise
    covers S - V^2/a at V, so tf = S/V + V/a. Raises :class:`InfeasibleError` when S < V^2/a (the
    cruise velocity is never reached).
    """
    V = _positive(velocity, 'path_velocity')
    a = _positive(acceleration, 'path_acceleration')
    S = float(S)
    if S < V * V / a * (1.0 - 1e-12):
        raise InfeasibleError(f'lspb: cruise velocity {V:g} is not reached over the path '
                              f'({S:g}): accelerating to it and braking again at {a:g} needs '
                              f'V^2/a = {V * V / a:g}; lower path_velocity or raise '
                              f'path_acceleration')
    tb = V / a
    tf = S / V + tb
    return tb, tf - tb, tf


def lab_circle_law():
    """The lab's three circles: the angle accelerates at 2 pi/25 rad/s^2 to 2 pi/5 rad/s,
    cruises and brakes to rest after 6 pi (switches at 5 s and 15 s, end at 20 s)."""
    return make_time_law('lspb', 6 * np.pi, velocity=2 * np.pi / 5, acceleration=2 * np.pi / 25)


LAB_CIRCLE = {
    'robot': 'lab_3dof', 'profile': 'circle', 'center': [0.55, -0.48, 0.0], 'normal': [0, 0, 1],
    'turns': 3, 'time_law': 'lspb', 'path_velocity': '2*pi/5', 'path_acceleration': '2*pi/25',
    'start': {'positions': [0.0, 1.2, 0.3]},
}
"""Plan spec of the lab's circle on the builtin lab_3dof: three turns of radius 0.1429 m through
FK(0, 1.2, 0.3), phi held; LSPB switches at 5 s and 15 s, rest at 20 s. (DESIGN.md's example
centre [0.6, 0.2, 0] is out of this arm's reach.)"""


def lab_circle_plan(rate=100.0, robot=None, **kwargs):
    """:class:`TaskPlan` of :data:`LAB_CIRCLE` (for ``demo --scenario circle``)."""
    from .kinematics import load_robot
    robot = load_robot('lab_3dof') if robot is None else robot
    q0 = np.array(LAB_CIRCLE['start']['positions'], dtype=float)
    circ = CirclePath(LAB_CIRCLE['center'], LAB_CIRCLE['normal'], robot.fk(q0)[:3, 3],
                      turns=LAB_CIRCLE['turns'])
    return plan_path(robot, q0, circ, time_law='lspb', path_velocity=2 * np.pi / 5,
                     path_acceleration=2 * np.pi / 25, rate=rate, **kwargs)


def make_time_law(kind, S, duration=None, velocity=None, acceleration=None, t0=0.0, path=None,
                  cartesian_velocity=None, cartesian_acceleration=None, grid=2000):
    """A rest-to-rest time law s(t) from 0 to S as a one-joint :class:`Trajectory` (joint 's').

    ``kind`` is one of :data:`TIME_LAWS`. ``duration`` (s) fixes tf - t0; otherwise the shortest
    duration that keeps |sd| <= ``velocity`` and |sdd| <= ``acceleration`` is used (units of s per
    second: rad/s for circles, m/s for lines). ``lspb`` cruises at ``velocity`` and blends at
    ``acceleration`` (both given, tf = S/V + V/a), or cruises at ``velocity`` with a given
    ``duration`` (the lecture's LSPB); with only a ``duration`` (also for ``trapezoidal``) the
    blends take a third of it each (cruise 1.5 S/T). ``trapezoidal`` is the time-optimal
    trapezoid under the two limits (a triangle when the cruise is not reached). ``linear`` is
    sd = S/T constant (T = duration or S/velocity; not rest-to-rest: refused by
    :func:`plan_path` unless the path is at rest at both ends). ``time_optimal`` needs
    ``path`` and the Cartesian limits (m/s, m/s^2) and calls :func:`time_optimal_law`.
    """
    from . import profiles
    if kind not in TIME_LAWS:
        raise SpecError('time_law', f'unknown value {kind!r}; expected one of: '
                                    f'{", ".join(TIME_LAWS)}')
    S = float(S)
    if not (np.isfinite(S) and S > 0):
        raise PlanningError(f'time law: the path length must be positive, got {S!r}')
    T = _positive(duration, 'duration')
    V = _positive(velocity, 'path_velocity')
    A = _positive(acceleration, 'path_acceleration')
    _check_law_fields(kind, V, A, cartesian_velocity, cartesian_acceleration)
    t0 = float(t0)
    names = ['s']
    if kind == 'time_optimal':
        if path is None:
            raise PlanningError('time_optimal: needs the path')
        law = time_optimal_law(path, cartesian_velocity, cartesian_acceleration, grid=grid,
                               path_velocity=V, path_acceleration=A)
        if T is not None and T < law.duration * (1 - 1e-9):
            raise InfeasibleError(f'time_optimal: duration {T:g} s is shorter than the minimum '
                                  f'{law.duration:.6g} s under the Cartesian limits')
        if T is not None:
            from .timing import time_scale
            law = time_scale(law, T / law.duration)
        return law.shifted(t0) if t0 else law
    if kind == 'linear':
        if T is None:
            if V is None:
                raise SpecError('duration', 'linear time law: give duration or path_velocity')
            T = S / V
        elif V is not None and S / T > V * (1 + 1e-12):
            raise InfeasibleError(f'linear: S/duration = {S / T:g} exceeds path_velocity {V:g}')
        return Trajectory.from_power_coeffs([t0, t0 + T], [[[0.0], [S / T]]], names)
    if kind in _PEAK_V:
        if T is None:
            if V is None and A is None:
                raise SpecError('duration', f'{kind} time law: give duration, or path_velocity '
                                            f'and/or path_acceleration')
            T = max(_PEAK_V[kind] * S / V if V else 0.0,
                    np.sqrt(_PEAK_A[kind] * S / A) if A else 0.0)
        else:
            _check_peak(kind, S, T, V, A)
        fn = getattr(profiles, kind)
        return fn([0.0], [S], t0=t0, tf=t0 + T, joint_names=names)
    if kind in ('lspb', 'trapezoidal') and V is None and A is None and T is not None:
        # only a duration: the usual LSPB with blends of a third of it (cruise 1.5 S/T)
        return profiles.lspb([0.0], [S], t0=t0, tf=t0 + T, V=1.5 * S / T, joint_names=names)
    if kind == 'lspb':
        if V is None:
            raise SpecError('path_velocity', 'lspb: the cruise velocity is required (with '
                                             'path_acceleration or duration), or give only '
                                             'a duration (blends of a third of it)')
        if A is not None:
            tb, _, tf = lspb_switch_times(S, V, A)
            if T is not None and abs(T - tf) > 1e-9 * max(1.0, tf):
                raise InfeasibleError(f'lspb: duration {T:g} s contradicts path_velocity {V:g} '
                                      f'and path_acceleration {A:g} (they give {tf:.9g} s); '
                                      f'give two of the three')
            T = tf
        elif T is None:
            raise SpecError('duration', 'lspb: give path_acceleration or duration with '
                                        'path_velocity')
        return profiles.lspb([0.0], [S], t0=t0, tf=t0 + T, V=V, joint_names=names)
    # trapezoidal: time-optimal trapezoid, stretched to the duration if given
    if V is None or A is None:
        raise SpecError('path_velocity', 'trapezoidal: needs path_velocity and '
                                         'path_acceleration')
    return profiles.trapezoidal([0.0], [S], V, A, t0=t0,
                                tf=None if T is None else t0 + T, joint_names=names)


def _check_law_fields(kind, velocity=None, acceleration=None, cartesian_velocity=None,
                      cartesian_acceleration=None):
    """Refuse timing fields the chosen law would not use (nothing is silently ignored)."""
    if kind != 'time_optimal':
        for name, v in (('cartesian_velocity', cartesian_velocity),
                        ('cartesian_acceleration', cartesian_acceleration)):
            if v is not None:
                raise SpecError(name, f'only used by time_law time_optimal, not {kind}: use '
                                      f'time_optimal, or bound the path parameter with '
                                      f'path_velocity/path_acceleration (m/s, m/s^2 along '
                                      f'lines and cubic paths, where s is the arc length)')
    if kind == 'linear' and acceleration is not None:
        raise SpecError('path_acceleration', 'not used by time_law linear (constant path '
                                             'speed); give duration or path_velocity')


def _check_peak(kind, S, T, V, A):
    pv, pa = _PEAK_V[kind] * S / T, _PEAK_A[kind] * S / T ** 2
    if V is not None and pv > V * (1 + 1e-9):
        raise InfeasibleError(f'{kind}: over {T:g} s the path speed peaks at {pv:.6g}, above '
                              f'path_velocity {V:g}; allow at least {_PEAK_V[kind] * S / V:.6g} s')
    if A is not None and pa > A * (1 + 1e-9):
        raise InfeasibleError(f'{kind}: over {T:g} s the path acceleration peaks at {pa:.6g}, '
                              f'above path_acceleration {A:g}; allow at least '
                              f'{np.sqrt(_PEAK_A[kind] * S / A):.6g} s')


def _u_bounds(x, lin, norms):
    """Bounds on sdd (u) at squared speeds x (G,) under box and norm constraints.

    ``lin``: list of (a (G, m), b (G, m), c (m,)) meaning |a u + b x| <= c per component;
    ``norms``: list of (a (G, 3), b (G, 3), c) meaning ||a u + b x|| <= c. Returns (lo, hi, ok).
    """
    lo = np.full(x.shape, -np.inf)
    hi = np.full(x.shape, np.inf)
    ok = np.ones(x.shape, dtype=bool)
    for a, b, c in lin:
        bx = b * x[:, None]
        big = np.abs(a) > 1e-12
        with np.errstate(divide='ignore', invalid='ignore'):
            l1 = (-c - bx) / a
            h1 = (c - bx) / a
        lo_i = np.where(big, np.minimum(l1, h1), -np.inf)
        hi_i = np.where(big, np.maximum(l1, h1), np.inf)
        ok &= np.all(big | (np.abs(bx) <= c), axis=1)
        lo = np.maximum(lo, lo_i.max(axis=1))
        hi = np.minimum(hi, hi_i.min(axis=1))
    for a, b, c in norms:
        aa = np.einsum('gi,gi->g', a, a)
        ab = np.einsum('gi,gi->g', a, b) * x
        bb = np.einsum('gi,gi->g', b, b) * x * x
        big = aa > 1e-24
        disc = ab * ab - aa * (bb - c * c)
        ok &= np.where(big, disc >= 0, bb <= c * c)
        sq = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide='ignore', invalid='ignore'):
            lo = np.maximum(lo, np.where(big, (-ab - sq) / aa, -np.inf))
            hi = np.minimum(hi, np.where(big, (-ab + sq) / aa, np.inf))
    return lo, hi, ok & (lo <= hi)


def _max_velocity_curve(xcap, lin, norms):
    """Largest feasible x = sd^2 per grid point (<= xcap), by bisection (vectorized)."""
    lo = np.zeros_like(xcap)
    hi = xcap.copy()
    inf = ~np.isfinite(hi)
    if inf.any():
        # expand until infeasible (or a very large number)
        h = np.ones(int(inf.sum()))
        for _ in range(200):
            sub = [(a[inf], b[inf], c) for a, b, c in lin]
            subn = [(a[inf], b[inf], c) for a, b, c in norms]
            feas = _u_bounds(h, sub, subn)[2]
            if not feas.any() or h.max() > 1e30:
                break
            h = np.where(feas, h * 4.0, h)
        hi[inf] = h
    feas = _u_bounds(hi, lin, norms)[2]
    lo = np.where(feas, hi, lo)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        f = _u_bounds(mid, lin, norms)[2]
        lo = np.where(f, mid, lo)
        hi = np.where(f, hi, mid)
        if np.all(hi - lo <= 1e-13 * np.maximum(hi, 1e-300)):
            break
    return lo


def _topp(s, xcap, lin, norms, free_ends=(False, False)):
    """Time-optimal x = sd^2 on the grid s (rest to rest) by forward/backward integration.

    ``free_ends``: at an end where the path is stationary (dp/ds = 0 and q' = 0: the end
    effector and the joints are at rest whatever sd is) x starts/ends on the maximum velocity
    curve instead of 0 (e.g. sinusoid_path: there sd is only bounded by |p''| sd^2 <= a_max).
    """
    G = s.size
    ds = np.diff(s)
    mvc = _max_velocity_curve(xcap, lin, norms)
    x = mvc.copy()
    x0_end = float(mvc[0]) if free_ends[0] else 0.0
    x[0] = x0_end
    x[-1] = float(mvc[-1]) if free_ends[1] else 0.0

    # per grid point, plain floats: the passes are sequential, numpy per point is overhead
    rows = [[] for _ in range(G)]
    for a, b, c in lin:
        cc = np.broadcast_to(np.asarray(c, dtype=float), a.shape[1:]).tolist()
        for k, (ak, bk) in enumerate(zip(a.tolist(), b.tolist())):
            rows[k].extend((0, ai, bi, ci) for ai, bi, ci in zip(ak, bk, cc))
    for a, b, c in norms:
        aa = np.einsum('gi,gi->g', a, a).tolist()
        ab = np.einsum('gi,gi->g', a, b).tolist()
        bb = np.einsum('gi,gi->g', b, b).tolist()
        for k in range(G):
            rows[k].append((1, aa[k], ab[k], bb[k], float(c)))
    inf = float('inf')
    sqrt = math.sqrt

    def bounds(k, x0, g=0.0):
        """[lo, hi] of u = sdd over an interval whose end k has x_k = x0 + g u (g = 0: x_k = x0
        fixed; g = +-2 ds: the other end's x is x0, the interval's x is linear in s).
        An empty norm constraint contributes its least-violating u (lo = hi) and clears ok."""
        lo, hi, ok = -inf, inf, True
        for r in rows[k]:
            if r[0] == 0:
                _, ai, bi, ci = r
                a_ = ai + g * bi                   # |a_ u + bi x0| <= ci
                if abs(a_) > 1e-12:
                    l1, h1 = (-ci - bi * x0) / a_, (ci - bi * x0) / a_
                    if a_ < 0:
                        l1, h1 = h1, l1
                    lo, hi = max(lo, l1), min(hi, h1)
            else:
                _, aa_, ab_, bb_, ci = r
                aa2 = aa_ + g * (2.0 * ab_ + g * bb_)  # ||(a + g b) u + b x0|| <= c
                if aa2 > 1e-24 * max(aa_, bb_, 1e-300):
                    abx = (ab_ + g * bb_) * x0
                    disc = abx * abx - aa2 * (bb_ * x0 * x0 - ci * ci)
                    ok = ok and disc >= 0
                    sq = sqrt(disc) if disc > 0 else 0.0
                    lo, hi = max(lo, (-abx - sq) / aa2), min(hi, (-abx + sq) / aa2)
        return lo, hi, ok

    # The acceleration u is constant on each grid interval (x = sd^2 linear in s) and must be
    # admissible at both of its ends: with x_{k+1} = x_k + 2 ds u that is a bound on u at k
    # (x_k known) and at k+1 (x_{k+1} depending on u). Both sides matter where one end is
    # degenerate (p'(s) = 0 at the ends of sinusoid_path: any u is admissible there).
    # backward: the largest x from which the arm can still brake to rest at the end
    # (where no u is admissible at k for the given x_{k+1}, or every admissible u accelerates,
    # the interval is left to the forward pass)
    for k in range(G - 2, -1, -1):
        g = 2.0 * ds[k]
        lo1 = bounds(k + 1, x[k + 1])[0]
        lo0, _, ok0 = bounds(k, x[k + 1], -g)
        lo = max(lo0, lo1) if ok0 else lo1
        if lo < 0:                  # a braking bound (lo > 0: no braking, forward pass's case)
            x[k] = min(x[k], x[k + 1] - g * lo)
    x[0] = x0_end
    # forward: accelerate as hard as allowed, never above the backward curve
    for k in range(G - 1):
        g = 2.0 * ds[k]
        hi0 = bounds(k, x[k])[1]
        hi1 = bounds(k + 1, x[k], g)[1]
        x[k + 1] = min(x[k + 1], max(x[k] + g * min(hi0, hi1), 0.0))
    if not np.all(x[1:-1] > 0):
        k = int(np.argmax(~(x[1:-1] > 0))) + 1
        raise InfeasibleError(f'time_optimal: the path cannot be traversed at s = {s[k]:.6g} '
                              f'(zero admissible speed under the limits)')
    return x


def _law_from_grid(s, x, t0=0.0):
    """Piecewise-quadratic s(t) (one-joint Trajectory) from sd^2 = x on the grid s."""
    v = np.sqrt(x)
    ds = np.diff(s)
    dt = 2.0 * ds / (v[:-1] + v[1:])
    u = (x[1:] - x[:-1]) / (2.0 * ds)
    tb = t0 + np.concatenate([[0.0], np.cumsum(dt)])
    coeffs = np.stack([s[:-1], v[:-1], 0.5 * u], axis=1)[:, :, None]
    return Trajectory.from_power_coeffs(tb, coeffs, ['s'])


def time_optimal_law(path, cartesian_velocity=None, cartesian_acceleration=None, grid=2000,
                     joint_constraints=None, path_velocity=None, path_acceleration=None):
    """Shortest rest-to-rest law s(t) along ``path`` under Cartesian limits.

    |p'(s) sd| <= ``cartesian_velocity`` (m/s) and ||p''(s) sd^2 + p'(s) sdd|| <=
    ``cartesian_acceleration`` (m/s^2), plus optional ``joint_constraints`` = (s_grid, q' (G, n),
    q'' (G, n), vmax (n,), amax (n,)) for joint velocity/acceleration limits along the path,
    and optional bounds |sd| <= ``path_velocity``, |sdd| <= ``path_acceleration`` on the path
    parameter itself.
    Solved on a grid of ``grid`` intervals by forward/backward integration of sd^2 (the
    phase-plane method, the constant sdd of each interval admissible at both of its ends); the
    result is piecewise quadratic in time and, after a final uniform slow-down that absorbs the
    discretization, respects the Cartesian limits at the grid points and at 3 points inside
    every interval (the joint limits at the grid points). At an end where the path is
    stationary (p'(s) = 0, e.g. sinusoid_path) the EE is at rest for any sd, so sd starts (ends)
    at the largest value the acceleration limit allows there instead of 0.
    """
    vc = _positive(cartesian_velocity, 'cartesian_velocity')
    ac = _positive(cartesian_acceleration, 'cartesian_acceleration')
    Vs = _positive(path_velocity, 'path_velocity')
    As = _positive(path_acceleration, 'path_acceleration')
    if joint_constraints is None and (vc is None and Vs is None or ac is None and As is None):
        raise SpecError('cartesian_velocity', 'time_optimal: give cartesian_velocity and '
                                              'cartesian_acceleration (or path_velocity and '
                                              'path_acceleration)')
    if joint_constraints is not None:
        s = np.asarray(joint_constraints[0], dtype=float)
    else:
        s = np.linspace(0.0, path.length, int(grid) + 1)
    _, dp, ddp = path.evaluate(s)
    xcap = np.full(s.size, np.inf)
    lin, norms = [], []
    sp2 = np.einsum('gi,gi->g', dp, dp)
    if vc is not None:
        with np.errstate(divide='ignore'):
            xcap = np.minimum(xcap, np.where(sp2 > 1e-24, vc * vc / sp2, np.inf))
    if ac is not None:
        norms.append((dp, ddp, ac))
    if joint_constraints is not None:
        _, q1, q2, vmax, amax = joint_constraints
        with np.errstate(divide='ignore', over='ignore'):
            r = np.where(np.abs(q1) > 1e-12, (vmax / np.maximum(np.abs(q1), 1e-300)) ** 2,
                         np.inf)
        xcap = np.minimum(xcap, r.min(axis=1))
        lin.append((q1, q2, np.asarray(amax, dtype=float)))
    if Vs is not None:
        xcap = np.minimum(xcap, Vs * Vs)
    if As is not None:
        lin.append((np.ones((s.size, 1)), np.zeros((s.size, 1)), np.array([As])))
    # stationary ends: the EE (and the joints) are at rest there for any sd
    still = sp2[[0, -1]] <= 1e-20 * max(1.0, float(sp2.max()))
    if joint_constraints is not None:
        still &= np.abs(q1[[0, -1]]).max(axis=1) <= 1e-10 * max(1.0, float(np.abs(q1).max()))
    x = _topp(s, xcap, lin, norms, tuple(bool(v) for v in still))
    if not np.all(np.isfinite(x)):
        raise InfeasibleError('time_optimal: unbounded path speed at a stationary end of the '
                              'path (no acceleration limit bounds it); give '
                              'cartesian_acceleration')
    law = _law_from_grid(s, x)
    # verify at the grid points (both one-sided accelerations) and absorb the discretization
    u = np.diff(x) / (2.0 * np.diff(s))
    ratio = 1.0
    for uu, sl in ((np.append(u, u[-1]), slice(None)), (np.insert(u, 0, u[0]), slice(None))):
        if ac is not None:
            acc = np.linalg.norm(ddp[sl] * x[:, None] + dp[sl] * uu[:, None], axis=1)
            ratio = max(ratio, np.sqrt(acc.max() / ac))
        if joint_constraints is not None:
            qa = np.abs(q2 * x[:, None] + q1 * uu[:, None]) / amax
            ratio = max(ratio, np.sqrt(qa.max()))
    if vc is not None:
        ratio = max(ratio, float(np.max(np.sqrt(sp2 * x)) / vc))
    if As is not None:
        ratio = max(ratio, float(np.sqrt(np.abs(u).max() / As)))
    if Vs is not None:
        ratio = max(ratio, float(np.sqrt(x.max())) / Vs)
    if vc is not None or ac is not None:
        # and inside the intervals (x linear in s there, u constant): 3 points each
        w = np.array([0.25, 0.5, 0.75])
        sm = (s[:-1, None] + np.diff(s)[:, None] * w).ravel()
        xm = (x[:-1, None] + np.diff(x)[:, None] * w).ravel()
        _, dpm, ddpm = path.evaluate(sm)
        if vc is not None:
            ratio = max(ratio, float(np.sqrt(np.max(np.einsum('gi,gi->g', dpm, dpm) * xm))) / vc)
        if ac is not None:
            um = np.repeat(u, w.size)
            acc = np.linalg.norm(ddpm * xm[:, None] + dpm * um[:, None], axis=1)
            ratio = max(ratio, float(np.sqrt(acc.max() / ac)))
    if ratio > 1.0:
        law = law.scaled(ratio * (1 + 1e-12))
    return law


# ---------------------------------------------------------------------------------------------
# task definition: which twist rows are controlled, orientation held / interpolated / free
# ---------------------------------------------------------------------------------------------
ORIENTATIONS = ('auto', 'hold', 'slerp', 'free')


def task_rows(robot, orientation='auto'):
    """(rows, orientation) of the task for ``robot``.

    Planar arms (all axes along the base z) control (vx, vy) and, with orientation, wz (the angle
    phi of the tool x axis); spatial arms control (vx, vy, vz) and, with orientation, (wx, wy, wz).
    ``'auto'`` holds the orientation when the arm has the joints for it (n >= 3 planar, n >= 6
    spatial) and leaves it free otherwise; ``'hold'``/``'slerp'`` on an arm without that freedom
    raise :class:`PlanningError`.
    """
    if orientation not in ORIENTATIONS:
        raise SpecError('orientation', f'unknown value {orientation!r}; expected one of: '
                                       f'{", ".join(ORIENTATIONS)}')
    planar = bool(getattr(robot, 'planar', False))
    pos, rot = ([0, 1], [5]) if planar else ([0, 1, 2], [3, 4, 5])
    full = len(pos) + len(rot)
    if orientation == 'auto':
        orientation = 'hold' if robot.n >= full else 'free'
    if orientation != 'free' and robot.n < full:
        raise PlanningError(f'orientation {orientation}: robot {robot.name!r} has {robot.n} '
                            f'joints, {full} are needed to control position and orientation '
                            f'({"planar" if planar else "spatial"} arm); use orientation: free')
    return (pos + rot if orientation != 'free' else pos), orientation


def _phi(T):
    return np.arctan2(T[..., 1, 0], T[..., 0, 0])


def _rotvec(R):
    """Rotation vector of a rotation matrix (3,) (angle in [0, pi])."""
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    th = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        return 0.5 * v
    if np.pi - th < 1e-6:
        w, V = np.linalg.eigh(0.5 * (R + R.T))
        axis = V[:, np.argmax(w)]
        return th * axis
    return th / (2.0 * np.sin(th)) * v


def _expm_batch(w):
    """Rotation matrices exp([w]x) for rotation vectors w (N, 3) (Rodrigues)."""
    th = np.linalg.norm(w, axis=1)
    small = th < 1e-12
    k = w / np.where(small, 1.0, th)[:, None]
    K = np.zeros((w.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(th)[:, None, None], (1 - np.cos(th))[:, None, None]
    return np.eye(3) + s * K + c * (K @ K)


class _Task:
    """Targets x(s), x'(s), x''(s) and the task error for the IK along a path."""

    def __init__(self, robot, path, q_start, orientation='auto', goal_orientation=None):
        self.robot, self.path = robot, path
        self.rows, self.orientation = task_rows(robot, orientation)
        self.planar = bool(getattr(robot, 'planar', False))
        self.pos = [0, 1] if self.planar else [0, 1, 2]
        T0 = robot.fk(q_start)
        self.T0 = T0
        S = path.length
        self.rate_rot = np.zeros(1 if self.planar else 3)
        if self.orientation == 'slerp':
            if goal_orientation is None:
                raise SpecError('goal_orientation', 'orientation slerp needs a goal orientation')
            if self.planar:
                g = float(np.ravel(goal_orientation)[0]) if np.size(goal_orientation) == 1 \
                    else float(_phi(np.asarray(goal_orientation, dtype=float)))
                d = np.remainder(g - _phi(T0) + np.pi, 2 * np.pi) - np.pi
                self.rate_rot = np.array([d / S])
            else:
                R1 = np.asarray(goal_orientation, dtype=float)
                if R1.shape == (4,):
                    R1 = _quat_matrix(R1)
                self.rate_rot = T0[:3, :3] @ _rotvec(T0[:3, :3].T @ R1) / S
        self.m = len(self.rows)
        if self.planar:
            p0 = path.start
            if abs(p0[2] - T0[2, 3]) > 1e-6:
                raise PlanningError(f'the path lies at z = {p0[2]:.6g} m, but robot '
                                    f'{robot.name!r} is planar and moves in z = {T0[2, 3]:.6g} m')

    def targets(self, s):
        """p (N,3), x' (N,m), x'' (N,m) at path parameters s, plus the orientation targets."""
        p, dp, ddp = self.path.evaluate(s)
        N = p.shape[0]
        x1 = np.zeros((N, self.m))
        x2 = np.zeros((N, self.m))
        np_ = len(self.pos)
        x1[:, :np_] = dp[:, self.pos]
        x2[:, :np_] = ddp[:, self.pos]
        if self.orientation != 'free':
            x1[:, np_:] = self.rate_rot
        return p, x1, x2

    def orientation_target(self, s):
        """phi(s) (N,) for planar arms, R(s) (N,3,3) for spatial; None when free."""
        s = _s_array(s)
        if self.orientation == 'free':
            return None
        if self.planar:
            return _phi(self.T0) + self.rate_rot[0] * s
        return _expm_batch(s[:, None] * self.rate_rot[None]) @ self.T0[:3, :3]

    def error(self, T, p, orient):
        """Task error (N, m) between poses T (N,4,4) and targets (position p, orientation)."""
        N = T.shape[0]
        e = np.empty((N, self.m))
        np_ = len(self.pos)
        e[:, :np_] = p[:, self.pos] - T[:, self.pos, 3]
        if self.orientation != 'free':
            if self.planar:
                e[:, np_] = np.remainder(orient - _phi(T) + np.pi, 2 * np.pi) - np.pi
            else:
                E = orient @ np.transpose(T[:, :3, :3], (0, 2, 1))
                e[:, np_:] = 0.5 * np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0],
                                             E[:, 1, 0] - E[:, 0, 1]], axis=1)
        return e


def _quat_matrix(qxyzw):
    x, y, z, w = np.asarray(qxyzw, dtype=float) / np.linalg.norm(qxyzw)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _solve(J, e, damping=0.0):
    """Batched J^+ e: (N,m,n) x (N,m) -> (N,n); right pseudo-inverse (m <= n), else lstsq."""
    N, m, n = J.shape
    if m == n == 3 and damping == 0.0 and N > 8:
        return np.einsum('nij,nj->ni', _inv3(J)[0], e)
    if m == n and damping == 0.0:
        return np.linalg.solve(J, e[..., None])[..., 0]
    Jt = np.transpose(J, (0, 2, 1))
    if m <= n:
        A = J @ Jt + (damping ** 2 + 1e-14) * np.eye(m)
        return (Jt @ np.linalg.solve(A, e[..., None]))[..., 0]
    A = Jt @ J + (damping ** 2 + 1e-14) * np.eye(n)
    return np.linalg.solve(A, (Jt @ e[..., None]))[..., 0]


# ---------------------------------------------------------------------------------------------
# IK along the path
# ---------------------------------------------------------------------------------------------
def _where(path, law, s, p=None):
    """Text locating path parameter s: 's = ... rad (t = ... s), position [...]'."""
    if p is None:
        p = path.position(s)[0]
    t = None
    if law is not None:
        tt = np.linspace(law.t0, law.tf, 4001)
        ss = law.position(tt)[:, 0]
        t = float(np.interp(s, ss, tt))
    ts = f', t = {t:.6g} s' if t is not None else ''
    return f'path parameter s = {s:.6g} {path.unit}{ts}, position {_fmt(p)} m'


def _newton(task, q, s, p, orient, iters=20, tol=1e-12, damping=0.0, with_jacobian=False):
    """Batched Gauss-Newton from q (N, n) onto the targets at s.

    Returns (q, |e|_inf per row) and, with ``with_jacobian``, the task Jacobian at the final q.
    """
    robot = task.robot
    for _ in range(iters + 1):
        T, J = robot.fk_jacobian_batch(q)
        Jt = J[:, task.rows]
        e = task.error(T, p, orient)
        r = np.abs(e).max(axis=1)
        if r.max() <= tol:
            break
        if _ == iters:
            break
        q = q + _solve(Jt, e, damping)
    return (q, r, Jt) if with_jacobian else (q, r)


def _inv3(J):
    """Batched inverse of 3x3 matrices by the adjugate (N, 3, 3); also returns det."""
    a, b, c = J[:, 0, 0], J[:, 0, 1], J[:, 0, 2]
    d, e, f = J[:, 1, 0], J[:, 1, 1], J[:, 1, 2]
    g, h, i = J[:, 2, 0], J[:, 2, 1], J[:, 2, 2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    inv = np.empty_like(J)
    inv[:, 0, 0], inv[:, 1, 0], inv[:, 2, 0] = A, B, C
    inv[:, 0, 1], inv[:, 1, 1], inv[:, 2, 1] = c * h - b * i, a * i - c * g, b * g - a * h
    inv[:, 0, 2], inv[:, 1, 2], inv[:, 2, 2] = b * f - c * e, c * d - a * f, a * e - b * d
    with np.errstate(divide='ignore', invalid='ignore'):
        inv /= det[:, None, None]
    return inv, det


def _pinv(J):
    """Batched right pseudo-inverse (N, n, m) of task Jacobians J (N, m, n), m <= n."""
    N, m, n = J.shape
    if m == n == 3:
        return _inv3(J)[0]
    if m == n:
        return np.linalg.inv(J)
    Jt = np.transpose(J, (0, 2, 1))
    if m < n:
        return Jt @ np.linalg.inv(J @ Jt + 1e-14 * np.eye(m))
    return np.linalg.inv(Jt @ J + 1e-14 * np.eye(n)) @ Jt


def _sigma_ratio(J):
    sv = np.linalg.svd(J, compute_uv=False)
    return sv[..., -1] / np.maximum(sv[..., 0], 1e-300)


def _newton1(task, q, p, orient, iters=12, tol=1e-12, damping=0.0):
    """Gauss-Newton for one target (scalar FK/Jacobian calls); returns (q (1,n), residual,
    task Jacobian (1, m, n) at q)."""
    robot = task.robot
    q = q[0].copy()
    rows = task.rows
    m, n = len(rows), robot.n
    planar3 = task.planar and m == 3
    if planar3:                                   # scalar task error (x, y, phi)
        px, py, phi_d = float(p[0, 0]), float(p[0, 1]), float(np.ravel(orient)[0])
    for k in range(iters + 1):
        T, J = robot.fk_jacobian(q)
        Jt = J[rows]
        if planar3:
            dphi = math.remainder(phi_d - math.atan2(T[1, 0], T[0, 0]), 2 * math.pi)
            e = np.array([px - T[0, 3], py - T[1, 3], dphi])
        else:
            e = task.error(T[None], p, orient)[0]
        r = float(np.abs(e).max())
        if r <= tol or k == iters:
            break
        if m == n and damping == 0.0:
            q = q + np.linalg.solve(Jt, e)
        else:
            A = Jt @ Jt.T + (damping ** 2 + 1e-14) * np.eye(m)
            q = q + Jt.T @ np.linalg.solve(A, e)
    return q[None], r, Jt[None]


def _first_unreachable(task, q, s_a, s_b, n=32, tol=1e-8):
    """(s, position, residual) of the first of n path points in (s_a, s_b] that no joint
    configuration reaches (damped Newton from q, residual above ``tol``), else None."""
    ss = np.linspace(s_a, s_b, n + 1)[1:]
    p, _, _ = task.targets(ss)
    qs = np.repeat(np.asarray(q, dtype=float).reshape(1, -1), ss.size, axis=0)
    o = task.orientation_target(ss)
    # light damping converges fast next to singular (reachable) points, heavy damping gives a
    # sensible best residual beyond the boundary: the better of the two
    r = np.minimum(_newton(task, qs, ss, p, o, iters=200, damping=1e-4)[1],
                   _newton(task, qs, ss, p, o, iters=200, damping=1e-2)[1])
    bad = np.flatnonzero(r > tol)
    if bad.size == 0:
        return None
    i = int(bad[0])
    return float(ss[i]), p[i], float(r[i])


def _raise_unreachable(task, law, hit, why):
    s, p, r = hit
    raise PlanningError(f'the path leaves the workspace at {_where(task.path, law, s, p)}: no '
                        f'joint configuration reaches it (best IK residual {r:.3g} m/rad); '
                        f'{why}')


def _raise_singular(task, law, s, q, ratio, singular_tol, ik_tol):
    """Raise for a singular configuration at s: at the workspace boundary when the path goes on
    to unreachable points right after it, at the end of the path, else a singularity inside
    the workspace."""
    path = task.path
    ahead = min(path.length, s + 0.05 * path.length)
    if ahead > s:
        hit = _first_unreachable(task, q, s, ahead, tol=max(ik_tol, 1e-8))
        if hit is not None:
            _raise_unreachable(task, law, hit, f'the arm is stretched or folded to a singularity '
                                               f'just before, at {_where(path, law, s)} '
                                               f'(sigma_min/sigma_max = {ratio:.3g})')
    if s >= path.length * (1 - 1e-12):
        raise PlanningError(f'the path ends at a singular configuration (on the workspace '
                            f'boundary) at {_where(path, law, s)}: sigma_min/sigma_max = '
                            f'{ratio:.3g} < {singular_tol:g}; end it inside the workspace')
    raise PlanningError(f'the path crosses a singularity at {_where(path, law, s)}: '
                        f'sigma_min/sigma_max = {ratio:.3g} < {singular_tol:g} (joint velocities '
                        f'would grow without bound)')


def _continuation(task, q_start, law, ik_tol, jump_tol, singular_tol, h0=None,
                  start_tol=1e-6):
    """IK at adaptive path parameters from 0 to S, each seeded by the previous solution.

    Returns knots s (K,), q (K, n), q' (K, n). Refuses branch jumps (a corrector step larger
    than ``jump_tol`` rad after halving the step down to S*1e-7), singular configurations
    (sigma_min/sigma_max < ``singular_tol``) and unreachable targets.
    """
    path, robot = task.path, task.robot
    S = path.length
    h = S / 64 if h0 is None else h0
    h_min = S * 1e-7
    s = 0.0
    q = np.asarray(q_start, dtype=float)[None]
    p, x1, _ = task.targets(np.array([0.0]))
    o = task.orientation_target(np.array([0.0]))
    off = float(np.abs(task.error(robot.fk_batch(q), p, o)).max())
    if off > start_tol:
        ee = robot.fk(q[0])[:3, 3]
        raise PlanningError(f'the path does not start at the arm: it starts at '
                            f'{_where(path, law, 0.0)}, the end effector is at {_fmt(ee)} m '
                            f'(FK of q_start; task error {off:.3g} m/rad)')
    q, r = _newton(task, q, np.array([0.0]), p, o)
    T, J = robot.fk_jacobian_batch(q)
    Jt = J[:, task.rows]
    if _sigma_ratio(Jt)[0] < singular_tol:
        raise PlanningError(f'singular start: q_start is at a singularity '
                            f'(sigma_min/sigma_max = {_sigma_ratio(Jt)[0]:.3g}) at '
                            f'{_where(path, law, 0.0)}')
    qp = _solve(Jt, x1)
    S_, Q_, QP_ = [0.0], [q[0]], [qp[0]]
    det_sign = np.sign(np.linalg.det(Jt[0])) if Jt.shape[1] == Jt.shape[2] else 0.0
    s1 = np.array([0.0])
    try:
        while s < S * (1 - 1e-14):
            h = min(h, S - s)
            s1 = np.array([s + h])
            p, x1, _ = task.targets(s1)
            o = task.orientation_target(s1)
            pred = q + qp * h
            q1, r1, Jt = _newton1(task, pred, p, o)
            corr = float(np.abs(q1 - pred).max())
            step = float(np.abs(q1 - q).max())
            ok = r1 <= ik_tol and step <= jump_tol and corr <= max(0.5 * step, 1e-6)
            if ok:
                J0 = Jt[0]
                m_, n_ = J0.shape
                if m_ <= n_:
                    Jinv = np.linalg.inv(J0) if m_ == n_ else J0.T @ np.linalg.inv(J0 @ J0.T)
                    # cheap lower bound of sigma_min/sigma_max: 1/(|J|_F |J^+|_F); SVD only below
                    est = 1.0 / (np.sqrt((J0 * J0).sum()) * np.sqrt((Jinv * Jinv).sum()))
                    ratio = _sigma_ratio(Jt)[0] if est < singular_tol else est
                    qp1 = (Jinv @ x1[0])[None]
                else:
                    ratio = _sigma_ratio(Jt)[0]
                    qp1 = np.linalg.lstsq(J0, x1[0], rcond=None)[0][None]
                if ratio < singular_tol:
                    _raise_singular(task, law, s1[0], q1, ratio, singular_tol, ik_tol)
                if det_sign:
                    sg = np.sign(np.linalg.det(J0))
                    if sg != det_sign:
                        hit = _first_unreachable(task, q, s, s1[0], tol=max(ik_tol, 1e-8))
                        if hit is not None:
                            _raise_unreachable(task, law, hit, 'the path passes outside the '
                                                               'reachable workspace there')
                        raise PlanningError(f'the path crosses a singularity between s = {s:.6g} '
                                            f'and {_where(path, law, s1[0])}: det J changes sign')
            if not ok:
                if h > h_min:
                    h *= 0.5
                    continue
                # classify: unreachable (residual stays) or branch jump / singularity
                qd, rd = _newton(task, pred, s1, p, o, iters=200, damping=1e-3)
                Jd = robot.jacobian_batch(qd)[:, task.rows]
                if rd[0] > ik_tol:
                    raise PlanningError(f'the path leaves the workspace at '
                                        f'{_where(path, law, s1[0], p[0])}: no joint configuration '
                                        f'reaches it (best IK residual {rd[0]:.3g} m/rad, '
                                        f'sigma_min/sigma_max {_sigma_ratio(Jd)[0]:.3g} there)')
                raise PlanningError(f'IK would jump between branches at '
                                    f'{_where(path, law, s1[0], p[0])}: the solution seeded by the '
                                    f'previous one moves {corr:.3g} rad off the predicted one')
            s, q, qp = float(s1[0]), q1, qp1
            S_.append(s)
            Q_.append(q[0])
            QP_.append(qp[0])
            h = min(h * 1.5, S / 16)
    except PlanningError as exc:
        exc.path_s = float(s1[0])               # where it failed, and the knots before it
        exc.partial = (np.array(S_), np.array(Q_), np.array(QP_))
        raise
    return np.array(S_), np.array(Q_), np.array(QP_)


def quintic_hermite(t, q, qd, qdd, joint_names=None, qdd_left=None):
    """Piecewise-quintic Trajectory through samples (t (N,), q/qd/qdd (N, n)), vectorized.

    Each segment matches position, velocity and acceleration at both of its ends (C2). Where the
    acceleration jumps (e.g. at an LSPB switch), ``qdd_left`` (N, n) gives the value reached from
    the left; segments then end on it and the next one starts from ``qdd``.
    """
    t = np.asarray(t, dtype=float)
    h = np.diff(t)[:, None]
    qdd_left = qdd if qdd_left is None else qdd_left
    q0, q1, v0, v1, a0, a1 = q[:-1], q[1:], qd[:-1], qd[1:], qdd[:-1], qdd_left[1:]
    dq = q1 - q0
    # PPoly layout: c[5 - k] is the coefficient of (t - t_i)^k, shape (6, segments, joints)
    c = np.empty((6, h.shape[0], q.shape[1]))
    c[5], c[4], c[3] = q0, v0, 0.5 * a0
    h2 = h * h
    h3 = h2 * h
    c[2] = (20 * dq - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h2) / (2 * h3)
    c[1] = (-30 * dq + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h2) / (2 * h3 * h)
    c[0] = (12 * dq - 6 * (v1 + v0) * h + (a1 - a0) * h2) / (2 * h3 * h2)
    from scipy.interpolate import PPoly
    return Trajectory(PPoly(c, t), joint_names)


@dataclass
class TaskPlan:
    """Result of :func:`plan_path`.

    ``trajectory``: joint trajectory (quintic Hermite through the IK samples); ``law``: the time
    law s(t) actually used (after any slow-down); ``slowdown``: the uniform time-scaling factor
    applied to the requested law (1 = as requested, > 1 slower because of joint limits, < 1 when
    the law was fitted to the limits); ``limits``: the final :data:`~.timing.LimitReport` (None
    without limits); ``info``: switch times, knot counts, IK residuals; ``warnings``: text.
    """

    trajectory: Trajectory
    law: Trajectory
    path: object
    robot: object
    task: object = None
    slowdown: float = 1.0
    limits: object = None
    info: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    def ee_position(self, t):
        """Actual EE position FK(q(t)) (N, 3) of the joint trajectory at times t."""
        q = self.trajectory.position(np.atleast_1d(np.asarray(t, dtype=float)))
        return self.robot.fk_batch(q)[:, :3, 3]

    def ee_desired(self, t):
        """Desired EE position p(s(t)) (N, 3) on the path."""
        s = self.law.position(np.atleast_1d(np.asarray(t, dtype=float)))[:, 0]
        return self.path.position(np.clip(s, 0.0, self.path.length))

    def ee_desired_state(self, t):
        """Desired task position, velocity and acceleration (p, pd, pdd), each (N, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = np.clip(self.law.position(t)[:, 0], 0.0, self.path.length)
        sd, sdd = self.law.velocity(t)[:, 0], self.law.acceleration(t)[:, 0]
        p, dp, ddp = self.path.evaluate(s)
        return p, dp * sd[:, None], ddp * sd[:, None] ** 2 + dp * sdd[:, None]


def _limit_arrays(robot, vmax, amax):
    n = robot.n
    lim = getattr(robot, 'limits', None)
    out = []
    for given, key in ((vmax, 'velocity'), (amax, 'acceleration')):
        if given is not None:
            from .timing import as_limit
            out.append(as_limit(given, n, f'limits.{key}'))
            continue
        arr = None if lim is None else np.asarray(getattr(lim, key, None), dtype=float)
        out.append(arr if arr is not None and arr.shape == (n,) and np.all(np.isfinite(arr))
                   and np.all(arr > 0) else None)
    return out


def plan_path(robot, q_start, path, time_law='quintic', duration=None, path_velocity=None,
              path_acceleration=None, cartesian_velocity=None, cartesian_acceleration=None,
              orientation='auto', goal_orientation=None, vmax=None, amax=None, rate=100.0,
              fit_to_limits=False, ik_tol=1e-10, jump_tol=0.3, singular_tol=1e-3, t0=0.0,
              verify=True, path_tol=1e-6):
    """Map a timed Cartesian path to a limit-respecting joint trajectory.

    Parameters
    ----------
    robot : kinematics.Robot
    q_start : (n,)
        Joint configuration at the start; FK(q_start) must be the path's start point.
    path : LinePath | CirclePath | SinusoidPath | CubicPath | any object with ``length``,
        ``unit`` and ``evaluate(s) -> (p, dp/ds, d2p/ds2)``.
    time_law, duration, path_velocity, path_acceleration, cartesian_velocity,
    cartesian_acceleration : see :func:`make_time_law`.
    orientation : 'auto' | 'hold' | 'slerp' | 'free'
        See :func:`task_rows`; 'slerp' goes to ``goal_orientation`` (quaternion x, y, z, w or a
        3x3 rotation; for planar arms the angle phi in rad) with the same law as the position.
    vmax, amax : per-joint limits (default: the robot's). When the mapped trajectory would break
        them, the law is slowed down uniformly (time scaling), never clipped.
    rate : float
        IK samples per second along the motion (the joint trajectory interpolates them exactly
        with quintic Hermite segments from q, qd = J^-1 xd and qdd = J^-1 (xdd - Jdot qd)).
    fit_to_limits : bool
        Also speed the law up until the first joint limit is reached (shortest uniformly scaled
        motion); used when no timing is given.
    path_tol : float
        Largest EE position deviation (m) of the joint trajectory from the path between the IK
        samples, estimated at segment midpoints (at most 2048 of them, evenly spread); when
        it is exceeded the IK rate is doubled (up to 64x, reported as a warning) until it holds.
    verify : bool
        Take the slow-down factor from the exact peaks (:func:`~.timing.check_limits`), check the
        final joint trajectory again and store the report in ``TaskPlan.limits``. Without it the
        factor comes from a rigorous upper bound of every segment's peaks (Bernstein
        coefficients, slightly conservative): faster to compute, the limits hold either way.

    Raises :class:`PlanningError` naming the path parameter, time and position where the path
    leaves the workspace, crosses a singularity, would make the IK jump between branches, or
    leaves the joint position limits.
    """
    q_start = np.asarray(q_start, dtype=float).ravel()
    if q_start.shape != (robot.n,) or not np.all(np.isfinite(q_start)):
        raise SpecError('start.positions', f'expected {robot.n} finite joint values, got '
                                           f'{q_start.size}')
    task = _Task(robot, path, q_start, orientation, goal_orientation)
    vlim, alim = _limit_arrays(robot, vmax, amax)
    info = {'time_law': time_law, 'orientation': task.orientation}
    if time_law in TIME_LAWS:
        _check_law_fields(time_law, path_velocity, path_acceleration, cartesian_velocity,
                          cartesian_acceleration)
    if time_law == 'linear':
        _check_linear_at_rest(task)
    # 1. time law on the path parameter (Cartesian limits only, so far)
    law = None
    if time_law != 'time_optimal' or cartesian_velocity is not None \
            or cartesian_acceleration is not None or path_velocity is not None \
            or path_acceleration is not None:
        law = make_time_law(time_law, path.length, duration=duration, velocity=path_velocity,
                            acceleration=path_acceleration, t0=t0, path=path,
                            cartesian_velocity=cartesian_velocity,
                            cartesian_acceleration=cartesian_acceleration)
    # 2. IK continuation along the geometry (seeded by the previous solution)
    # under joint limits the time-optimal law is only known after the continuation: a failure
    # is then located in time on the time-optimal law of the part before it (not on the
    # Cartesian-only law, which would understate the time)
    joint_topp = time_law == 'time_optimal' and vlim is not None and alim is not None
    try:
        ks, kq, kqp = _continuation(task, q_start, None if joint_topp else law, ik_tol,
                                    jump_tol, singular_tol)
    except PlanningError as exc:
        if (law is None or joint_topp) and getattr(exc, 'path_s', None) is not None:
            t = _time_to_failure(task, exc, path_velocity, path_acceleration,
                                 cartesian_velocity, cartesian_acceleration, vlim, alim,
                                 ik_tol, jump_tol)
            if t is not None:
                # the first location of the message (as _where writes it without a law)
                import re
                msg = re.sub(r'(path parameter s = \S+ ' + re.escape(path.unit) + r')(?!,? t =)',
                             lambda mo: f'{mo.group(1)}, t = {t:.6g} s', str(exc), count=1)
                raise type(exc)(msg) from None
        raise
    info['ik_knots'] = int(ks.size)
    if time_law == 'time_optimal' and vlim is not None and alim is not None:
        # joint limits enter the phase-plane problem: q'(s) and q''(s) at a fine grid
        g = np.linspace(0.0, path.length, max(400, 4 * ks.size))
        qg, qpg, qppg = _dense_ik(task, ks, kq, kqp, g, ik_tol, jump_tol, law)
        law = time_optimal_law(path, cartesian_velocity, cartesian_acceleration,
                               joint_constraints=(g, qpg, qppg, vlim, alim),
                               path_velocity=path_velocity,
                               path_acceleration=path_acceleration)
        if t0:
            law = law.shifted(t0)
        if duration is not None:
            if duration < law.duration * (1 - 1e-9):
                raise InfeasibleError(f'time_optimal: duration {duration:g} s is shorter than '
                                      f'the minimum {law.duration:.6g} s under the limits')
            law = law.scaled(duration / law.duration)
    elif law is None:
        raise SpecError('cartesian_velocity', 'time_optimal: give cartesian_velocity/'
                                              'cartesian_acceleration or joint limits')
    # 3. dense IK at the sample times and the joint trajectory
    traj = _joint_trajectory(task, ks, kq, kqp, law, rate, ik_tol, jump_tol, singular_tol)
    dev = _midpoint_deviation(task, traj, law)
    rate0, dev0 = rate, dev
    while dev > path_tol and rate < 64 * rate0:
        rate *= 2.0
        traj = _joint_trajectory(task, ks, kq, kqp, law, rate, ik_tol, jump_tol, singular_tol)
        dev = _midpoint_deviation(task, traj, law)
    info['ik_rate'] = rate
    info['path_deviation'] = dev
    extra_warnings = []
    if rate != rate0:
        extra_warnings.append(f'ik_rate {rate0:g}/s raised to {rate:g}/s: between the IK samples '
                              f'the end effector was {dev0:.3g} m off the path (now {dev:.3g} m, '
                              f'tolerance {path_tol:g} m)')
    if dev > path_tol:
        extra_warnings.append(f'the end effector stays up to {dev:.3g} m off the path between the '
                              f'IK samples at ik_rate {rate:g}/s (tolerance {path_tol:g} m)')
    _check_position_limits(task, traj, law)
    # 4. joint velocity / acceleration limits: uniform time scaling of the law
    slowdown, report, warnings = 1.0, None, extra_warnings
    if vlim is not None or alim is not None:
        if verify:
            rep0 = check_limits(traj, vlim, alim)          # exact peaks
            pv, pa = rep0.peak_velocity, rep0.peak_acceleration
        else:
            pv, pa = _peak_bounds(traj)
        rv = float(np.max(pv / vlim)) if vlim is not None else 0.0
        ra = float(np.sqrt(np.max(pa / alim))) if alim is not None else 0.0
        k = max(rv, ra) if fit_to_limits else max(1.0, rv, ra)
        if k != 1.0 and k > 0:
            j = int(np.argmax(pv / vlim)) if rv >= ra else int(np.argmax(pa / alim))
            which = 'velocity' if rv >= ra else 'acceleration'
            lim = (vlim if rv >= ra else alim)[j]
            if fit_to_limits:
                # no requested timing to compare with: say what the fitted law is
                warnings.append(f'no timing given: {time_law} law fitted to the joint limits, '
                                f'duration {law.duration * k:.6g} s ({robot.joint_names[j]} '
                                f'{which} at its limit {lim:g})')
                info['fitted_to_limits'] = True
            elif k > 1 + 1e-6:
                warnings.append(f'{time_law} law slowed down {k:.6g}x (duration '
                                f'{law.duration:.6g} s -> {law.duration * k:.6g} s) to keep '
                                f'{robot.joint_names[j]} {which} within {lim:g}')
            k *= 1.0 + 1e-12
            traj = traj.scaled(k)
            law = law.scaled(k)
            slowdown = k
        if verify:
            # the peaks of the uniformly scaled trajectory are exactly pv/k and pa/k^2
            report = _scaled_report(traj, pv / slowdown, pa / slowdown ** 2, vlim, alim) \
                if slowdown != 1.0 else rep0
            if not report.ok:
                raise LimitError(f'joint limits broken after the time scaling: {report.worst}')
    info['duration'] = law.duration
    info['switch_times'] = [float(x) for x in law.breakpoints] if law.breakpoints.size <= 8 \
        else [law.t0, law.tf]
    return TaskPlan(traj, law, path, robot, task, slowdown, report, info, warnings)


class _Prefix(_Path):
    """The part s in [0, length] of a path."""

    def __init__(self, path, length):
        self.base, self.length, self.unit = path, float(length), path.unit

    def evaluate(self, s):
        """The base path's p, dp/ds, d2p/ds2."""
        return self.base.evaluate(np.clip(_s_array(s), 0.0, self.length))


def _time_to_failure(task, exc, V, A, vc, ac, vlim, alim, ik_tol, jump_tol):
    """Time at which the time-optimal law of the path before a failed continuation reaches
    its last good knot (None when that cannot be computed)."""
    ks, kq, kqp = exc.partial
    if ks.size < 2 or ks[-1] <= 0:
        return 0.0
    try:
        g = np.linspace(0.0, ks[-1], 401)
        _, qpg, qppg = _dense_ik(task, ks, kq, kqp, g, ik_tol, jump_tol, None)
        law = time_optimal_law(_Prefix(task.path, ks[-1]), vc, ac,
                               joint_constraints=(g, qpg, qppg, vlim, alim),
                               path_velocity=V, path_acceleration=A)
    except (PlanningError, FloatingPointError):
        return None
    return float(law.tf)


def _midpoint_deviation(task, traj, law, most=2048):
    """Estimated max EE position deviation (m) of ``traj`` from the path: FK at the midpoints of
    (at most ``most``, evenly spread) segments against p(s(t))."""
    x = traj.breakpoints
    idx = np.arange(x.size - 1)
    if idx.size > most:
        idx = np.unique(np.linspace(0, x.size - 2, most).round().astype(int))
    tm = 0.5 * (x[idx] + x[idx + 1])
    p = task.path.position(np.clip(law.position(tm)[:, 0], 0.0, task.path.length))
    ee = task.robot.fk_batch(traj.position(tm))[:, :3, 3]
    return float(np.abs(ee - p)[:, task.pos].max())


def _check_linear_at_rest(task):
    """The linear law starts and ends at full path speed: refuse it unless the task is at rest
    at both ends anyway (dx/ds = 0 there, e.g. sinusoid_path with whole half periods), since a
    robot cannot jump in velocity."""
    S = task.path.length
    _, x1, _ = task.targets(np.array([0.0, S]))
    scale = max(1.0, float(np.abs(task.targets(np.linspace(0.0, S, 33))[1]).max()))
    for i, (where, s) in enumerate((('start', 0.0), ('end', S))):
        slope = float(np.linalg.norm(x1[i]))
        if slope > 1e-9 * scale:
            raise SpecError('time_law', f'linear: the path is not at rest at its {where} '
                                        f'(|dx/ds| = {slope:.6g} at s = {s:.6g} '
                                        f'{task.path.unit}), so a constant path speed would '
                                        f'make the end effector jump in velocity there; use a '
                                        f'rest-to-rest law (quintic, cubic, sinusoidal, lspb, '
                                        f'trapezoidal or time_optimal)')


def _scaled_report(traj, pv, pa, vlim, alim, tol=1e-9):
    """LimitReport (as :func:`~.timing.check_limits` builds it) from given exact peaks."""
    from .timing import LimitReport
    ratio, worst = 0.0, ''
    for name, lim, peak in (('velocity', vlim, pv), ('acceleration', alim, pa)):
        if lim is None:
            continue
        r = peak / lim
        j = int(np.argmax(r))
        if r[j] > ratio:
            ratio = float(r[j])
            worst = f'{traj.joint_names[j]} {name} peak {peak[j]:.9g} vs limit {lim[j]:.9g}'
    return LimitReport(ratio <= 1.0 + tol, pv, pa, ratio, worst)


def _peak_bounds(traj):
    """Upper bounds of max |qd| and max |qdd| per joint over a PPoly trajectory.

    Each segment's derivative is written in the Bernstein basis on [0, 1] (local time / h); the
    largest |Bernstein coefficient| bounds the polynomial there (convex hull property).
    """
    pp = traj.curve
    c = pp.c[::-1]                                   # ascending local powers (k+1, m, n)
    d = c.shape[0] - 1
    h = np.diff(pp.x)[:, None]
    hp = h[None] ** np.arange(d)[:, None, None]      # h^0 .. h^(d-1)
    out = []
    for order in (1, 2):
        k = np.arange(d + 1 - order)
        fac = np.ones(k.size)
        for j in range(1, order + 1):
            fac = fac * (k + j)
        a = c[order:] * fac[:, None, None] * hp[:k.size]
        b = np.einsum('ik,kmn->imn', bernstein_matrix(k.size - 1), a)
        out.append(np.abs(b).max(axis=(0, 1)))
    return out


def _knot_interpolant(task, ks, kq, kqp):
    """Quintic Hermite q(s) through the continuation knots (q, q', q'' exact at each knot)."""
    _, x1, x2 = task.targets(ks)
    J = task.robot.jacobian_batch(kq)[:, task.rows]
    Jinv = _pinv(J)
    qpp = np.einsum('nij,nj->ni', Jinv, x2 - _jdot_qp(task, kq, kqp))
    return quintic_hermite(ks, kq, kqp, qpp)


def _jdot_qp(task, q, qp):
    """(dJ/ds) q' = directional derivative of the task Jacobian along q', times q' (central
    difference, step 1e-5 rad in the largest joint)."""
    nrm = np.maximum(np.abs(qp).max(axis=1, keepdims=True), 1e-12)
    eps = 1e-5 / nrm
    Jp = task.robot.jacobian_batch(q + eps * qp)[:, task.rows]
    Jm = task.robot.jacobian_batch(q - eps * qp)[:, task.rows]
    return np.einsum('nij,nj->ni', (Jp - Jm), qp) / (2 * eps)


def _dense_ik(task, ks, kq, kqp, s, ik_tol, jump_tol, law, singular_tol=None, seed=None):
    """IK (q, q', q'') at path parameters s from the continuation knots (batched Newton).

    q' = J^+ x'(s) and q'' = J^+ (x''(s) - (dJ/ds) q'), with dJ/ds q' the directional derivative
    of J along q' (central difference). With ``singular_tol`` samples whose sigma_min/sigma_max
    (bounded below cheaply by 1/(|J|_F |J^-1|_F), confirmed by an SVD) is below it are refused.
    """
    s = np.clip(s, 0.0, task.path.length)
    guess = (seed if seed is not None else _knot_interpolant(task, ks, kq, kqp)).position(s)
    p, x1, x2 = task.targets(s)
    if task.planar:
        dz = np.abs(p[:, 2] - task.T0[2, 3])
        if dz.max() > 1e-9:
            i = int(np.argmax(dz > 1e-9))
            where = _where(task.path, law, s[i], p[i])
            raise PlanningError(f'the path leaves the plane z = {task.T0[2, 3]:.6g} m of planar '
                                f'robot {task.robot.name!r} at {where}')
    o = task.orientation_target(s)
    q, r, J = _newton(task, guess, s, p, o, iters=8, tol=ik_tol, with_jacobian=True)
    bad = (r > ik_tol) | (np.abs(q - guess).max(axis=1) > jump_tol)
    if bad.any():
        i = int(np.argmax(bad))
        raise PlanningError(f'IK failed between continuation knots at '
                            f'{_where(task.path, law, s[i], p[i])}: residual {r[i]:.3g}, '
                            f'moved {np.abs(q[i] - guess[i]).max():.3g} rad from the '
                            f'interpolated seed')
    Jinv = _pinv(J)
    if singular_tol is not None:
        est = 1.0 / np.sqrt(np.einsum('nij,nij->n', J, J) * np.einsum('nij,nij->n', Jinv, Jinv))
        est = np.where(np.isfinite(est), est, 0.0)
        cand = np.flatnonzero(est < singular_tol)
        if cand.size:
            ratio = _sigma_ratio(J[cand])
            badr = ratio < singular_tol
            if badr.any():
                i = int(cand[np.argmax(badr)])
                raise PlanningError(f'the path crosses a singularity at '
                                    f'{_where(task.path, law, s[i], p[i])}: sigma_min/sigma_max '
                                    f'= {_sigma_ratio(J[i:i + 1])[0]:.3g} < {singular_tol:g}')
    qp = np.einsum('nij,nj->ni', Jinv, x1)
    if seed is not None and task.m == task.robot.n:
        # q'' of the seed (quintic in s through exact q, q', q'' samples, 16 per knot interval;
        # relative error ~1e-7 on the lab circle against closed-form IK, vs ~1e-9 for the J-dot
        # difference): saves that difference's two Jacobian evaluations per sample
        qpp = seed.acceleration(s)
    else:
        qpp = np.einsum('nij,nj->ni', Jinv, x2 - _jdot_qp(task, q, qp))
    return q, qp, qpp


def _law_acceleration_sides(law, t):
    """sdd at t from the right and from the left (they differ at the law's breakpoints)."""
    right = law.acceleration(t)[:, 0]
    curve = law.curve
    if not law.is_polynomial:
        return right, right
    x = curve.x
    i = np.clip(np.searchsorted(x, t, side='left') - 1, 0, x.size - 2)
    c = curve.derivative(2).c[:, i, 0]              # (k+1, N) descending, local time
    dt = t - x[i]
    left = np.zeros_like(t)
    for row in c:
        left = left * dt + row
    at_break = np.isin(t, x[1:-1])
    return right, np.where(at_break, left, right)


def _joint_trajectory(task, ks, kq, kqp, law, rate, ik_tol, jump_tol, singular_tol):
    t = np.union1d(law.times(rate), law.breakpoints)
    s = np.clip(law.position(t)[:, 0], 0.0, task.path.length)
    sd = law.velocity(t)[:, 0]
    sdd, sdd_left = _law_acceleration_sides(law, t)
    seed = None
    if s.size > 24 * ks.size:
        # two levels: exact IK on 16 points per knot interval, then its quintic interpolant
        # (error ~1e-12) seeds the dense samples, which then need no Newton step
        u = np.linspace(0.0, 1.0, 17)[:-1]
        sm = np.append((ks[:-1, None] + np.diff(ks)[:, None] * u).ravel(), ks[-1])
        qm, qpm, qppm = _dense_ik(task, ks, kq, kqp, sm, ik_tol, jump_tol, law)
        seed = quintic_hermite(sm, qm, qpm, qppm)
    q, qp, qpp = _dense_ik(task, ks, kq, kqp, s, ik_tol, jump_tol, law, singular_tol, seed)
    if task.m < task.robot.n:
        # redundant task (orientation free): J^+ x' is one of many velocities consistent with
        # the task, not necessarily the derivative of these IK samples; a C2 spline through
        # the samples keeps positions and velocities consistent (clamped to J^+ xd at the ends)
        from scipy.interpolate import CubicSpline
        ends = ((1, qp[0] * sd[0]), (1, qp[-1] * sd[-1]))
        return Trajectory(CubicSpline(t, q, bc_type=ends), task.robot.joint_names)
    qd = qp * sd[:, None]
    base = qpp * sd[:, None] ** 2
    return quintic_hermite(t, q, qd, base + qp * sdd[:, None], task.robot.joint_names,
                           qdd_left=base + qp * sdd_left[:, None])


def _check_position_limits(task, traj, law):
    """Refuse a joint trajectory that leaves the robot's position limits anywhere (exact
    extrema of each polynomial segment, not only its ends)."""
    lim = getattr(task.robot, 'limits', None)
    if lim is None:
        return
    P = np.asarray(lim.position, dtype=float)
    if P.shape != (traj.n_joints, 2):
        return
    if traj.is_polynomial:
        # cheap screen: |q(t) - q(t_i)| <= sum_k |c_k| h^k on segment i (Horner on |c|)
        c, h = traj.curve.c, np.diff(traj.curve.x)[:, None]
        reach = np.abs(c[0])
        for row in c[1:-1]:
            reach = reach * h + np.abs(row)
        reach = reach * h
        if not np.any((c[-1] - reach < P[:, 0]) | (c[-1] + reach > P[:, 1])):
            return
    lo, tlo, hi, thi = position_extremes(traj)
    over = np.maximum(P[:, 0] - lo, hi - P[:, 1])     # (segments, n)
    bad = over > 1e-12
    if bad.any():
        t_at = np.where(P[:, 0] - lo >= hi - P[:, 1], tlo, thi)
        i, j = min(np.argwhere(bad), key=lambda ij: t_at[ij[0], ij[1]])
        t = float(t_at[i, j])
        qv = float(lo[i, j] if P[j, 0] - lo[i, j] >= hi[i, j] - P[j, 1] else hi[i, j])
        s = float(law.position(t)[0])
        raise LimitError(f'the path leaves the position limits of {task.robot.joint_names[j]} '
                         f'({qv:.6g} outside [{P[j, 0]:.6g}, {P[j, 1]:.6g}]) at '
                         f'{_where(task.path, law, s)}')


# ---------------------------------------------------------------------------------------------
# entry points for the planner node (ee_goal, ee_path)
# ---------------------------------------------------------------------------------------------
def _goal_parts(goal):
    """(position (3,), rotation 3x3 or None) from a 4x4 pose, (position, quaternion) or a
    position."""
    if isinstance(goal, (tuple, list)) and len(goal) == 2 and np.size(goal[0]) == 3:
        pos = _vec3(goal[0], 'goal.position')
        quat = None if goal[1] is None else np.asarray(goal[1], dtype=float).ravel()
        if quat is not None:
            if quat.shape != (4,) or not np.all(np.isfinite(quat)) or \
                    not np.linalg.norm(quat) > 1e-9:
                raise SpecError('goal.orientation', 'expected a non-zero quaternion x, y, z, w')
            return pos, _quat_matrix(quat)
        return pos, None
    g = np.asarray(goal, dtype=float)
    if g.shape == (4, 4):
        return g[:3, 3].copy(), g[:3, :3].copy()
    return _vec3(g, 'goal.position'), None


def _default_timing(kw):
    """Without any timing, plan a nominal 1 s law and fit it to the joint limits."""
    if kw.get('duration') is None and kw.get('path_velocity') is None \
            and kw.get('path_acceleration') is None and kw.get('time_law') != 'time_optimal':
        kw['duration'] = 1.0
        kw['fit_to_limits'] = True
    return kw


def plan_ee_goal(robot, q_start, goal, time_law='quintic', orientation='auto', **kwargs):
    """Straight line of the end effector from FK(q_start) to ``goal`` -> :class:`TaskPlan`.

    ``goal``: 4x4 pose, (position, quaternion x y z w) or a position (3,). The orientation is
    slerped to the goal's (``orientation='auto'`` with a goal orientation and an arm that has the
    freedom: 6+ joints spatial, 3+ planar, where the goal's yaw is used), else held (or free on
    arms without orientation freedom). Other keyword arguments go to :func:`plan_path`
    (duration, path_velocity, path_acceleration, vmax, amax, rate, ...). Without any timing the
    law is fitted to the joint limits (shortest uniformly scaled motion). For the planner node's
    ``ee_goal`` topic (geometry_msgs/PoseStamped).
    """
    q_start = np.asarray(q_start, dtype=float).ravel()
    pos, R = _goal_parts(goal)
    p0 = robot.fk(q_start)[:3, 3]
    if robot.planar:
        pos = pos.copy()
        pos[2] = p0[2]
    goal_orientation = None
    if orientation == 'auto':
        rows, mode = task_rows(robot, 'auto')
        if R is not None and mode == 'hold':
            orientation, goal_orientation = 'slerp', R
    elif orientation == 'slerp':
        if R is None:
            raise SpecError('goal.orientation', 'orientation slerp needs a goal orientation')
        goal_orientation = R
    kwargs = _default_timing(dict(kwargs, time_law=time_law))
    return plan_path(robot, q_start, LinePath(p0, pos), orientation=orientation,
                     goal_orientation=goal_orientation, **kwargs)


def plan_ee_path(robot, q_start, poses, time_law='quintic', orientation='auto', **kwargs):
    """End-effector path through ``poses`` from FK(q_start) -> :class:`TaskPlan`.

    ``poses``: list of 4x4 poses, (position, quaternion) pairs or positions. The current EE
    position is prepended when the first pose is not at it (within 1 mm); the positions are
    joined by a C2 cubic spline (:class:`SplinePath`; two points give a straight line). The
    orientation goes to the last pose's orientation (slerp) when given and the arm has the
    freedom, else it is held. For the planner node's ``ee_path`` topic (nav_msgs/Path).
    """
    q_start = np.asarray(q_start, dtype=float).ravel()
    parts = [_goal_parts(p) for p in poses]
    if not parts:
        raise SpecError('poses', 'the path has no poses')
    p0 = robot.fk(q_start)[:3, 3]
    P = np.array([p for p, _ in parts])
    if robot.planar:
        P[:, 2] = p0[2]
    if np.linalg.norm(P[0] - p0) > 1e-3:
        P = np.vstack([p0, P])
    else:
        P[0] = p0
    R = parts[-1][1]
    goal_orientation = None
    if orientation == 'auto':
        _, mode = task_rows(robot, 'auto')
        if R is not None and mode == 'hold':
            orientation, goal_orientation = 'slerp', R
    elif orientation == 'slerp':
        goal_orientation = R
    path = LinePath(P[0], P[1]) if P.shape[0] == 2 else SplinePath(P)
    kwargs = _default_timing(dict(kwargs, time_law=time_law))
    return plan_path(robot, q_start, path, orientation=orientation,
                     goal_orientation=goal_orientation, **kwargs)
