"""End-effector paths p(s) over a scalar path parameter s in [0, S].

s is the arc length (m) for :class:`LinePath`, :class:`CubicPath` and (chord length)
:class:`SplinePath`, the angle (rad) for :class:`CirclePath`, and a dimensionless u in [0, 1] for
:class:`SinusoidPath` (the lecture's parametric x/y example). Every path returns p, dp/ds and
d2p/ds2 exactly (``evaluate``).
"""

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import SpecError
from .values import _fmt, _s_array, _vec3

__all__ = ['LinePath', 'CirclePath', 'SinusoidPath', 'SplinePath', 'CubicPath',
           'cubic_path_coefficients', 'fit_circle', 'circle_angle']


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


class _Prefix(_Path):
    """The part s in [0, length] of a path."""

    def __init__(self, path, length):
        self.base, self.length, self.unit = path, float(length), path.unit

    def evaluate(self, s):
        """The base path's p, dp/ds, d2p/ds2."""
        return self.base.evaluate(np.clip(_s_array(s), 0.0, self.length))


def fit_circle(points):
    """The circle through 3-D points (N, 3) (m), least squares: the plane of the points' two
    principal directions, then the algebraic (Kasa) circle in that plane.

    Returns (center (3,), normal (3,) unit, radius, off) with ``off`` the largest distance of a
    point from the circle (m), or None for fewer than 3 points or collinear ones. The normal's
    sign makes the angle swept from the first point to the next ones positive (right-hand rule).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(P) < 3:
        return None
    mean = P.mean(axis=0)
    _, sv, vt = np.linalg.svd(P - mean, full_matrices=False)
    if not sv[1] > 1e-9 * max(sv[0], 1e-300):
        return None
    e1, e2 = vt[0], vt[1]
    n = np.cross(e1, e2)                                   # (e1, e2, n) right-handed
    xy = np.stack(((P - mean) @ e1, (P - mean) @ e2), axis=1)
    A = np.column_stack((2 * xy, np.ones(len(P))))
    (cx, cy, c), *_ = np.linalg.lstsq(A, (xy ** 2).sum(axis=1), rcond=None)
    r = float(np.sqrt(max(c + cx * cx + cy * cy, 0.0)))
    center = mean + cx * e1 + cy * e2
    d = P - center
    off = float(np.sqrt((np.linalg.norm(d - np.outer(d @ n, n), axis=1) - r) ** 2
                        + (d @ n) ** 2).max())
    ang = np.unwrap(np.arctan2(xy[:, 1] - cy, xy[:, 0] - cx))
    if ang[-1] - ang[0] < 0 or (ang[-1] == ang[0] and ang[1] < ang[0]):
        n = -n
    return center, n, r, off


def circle_angle(points, center, normal, velocities=None):
    """Angle theta (rad) of points (N, 3) about ``center`` counter-clockwise about ``normal``
    (right-hand rule), unwrapped, from the first point (theta[0] = 0), and with ``velocities``
    (N, 3) (m/s) of those points its rate (n . (u x v)) / |u|^2 (rad/s), u the in-plane offset
    from the center. Returns theta, or (theta, theta_dot)."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    u = P - np.asarray(center, dtype=float)
    u = u - np.outer(u @ n, n)
    e1 = u[0] / np.linalg.norm(u[0])
    e2 = np.cross(n, e1)
    theta = np.unwrap(np.arctan2(u @ e2, u @ e1))
    theta = theta - theta[0]
    if velocities is None:
        return theta
    v = np.asarray(velocities, dtype=float).reshape(-1, 3)
    return theta, np.cross(u, v) @ n / (u * u).sum(axis=1)
