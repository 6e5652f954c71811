"""Limits and the validators of numbers and vectors that every input goes through.

``number``/``vector`` accept numbers and arithmetic text over ``pi``/``tau`` (``"pi/4"``,
``"-2*pi/3"``; a number right before ``pi`` multiplies it, ``"2pi"``) and raise
:class:`~trajectory_planner.errors.SpecError` naming the field; specs, robot files and the CLI
all use them, so every input has one grammar.
"""

import ast
import math
import operator
import re
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from .errors import LimitError, PlanningError, SpecError
from .inputs import shorten
from .peaks import derivative_jumps, peak_abs, position_extremes


def describe_value(value):
    """A short description of a value for error messages ('a list of 3', 'the text \'x\'')."""
    if value is None:
        return 'nothing'
    if isinstance(value, bool):
        return f'a boolean ({value})'
    if isinstance(value, (list, tuple)):
        return f'a list of {len(value)}'
    if isinstance(value, dict):
        return 'a mapping'
    if isinstance(value, str):
        return f'the text {shorten(value)}'
    return f'{type(value).__name__} {shorten(value)}'


_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNOPS = {ast.USub: operator.neg, ast.UAdd: operator.pos}
_NAMES = {'pi': math.pi, 'tau': 2 * math.pi}
# a number written right before a name is their product: 2pi, 0.5 pi, 1e-3tau
_IMPLICIT_PRODUCT = re.compile(r'(?<![\w.])((?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(pi|tau)\b')


def _eval_expr(node):
    if isinstance(node, ast.Expression):
        return _eval_expr(node.body)
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in _NAMES:
        return _NAMES[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_eval_expr(node.left), _eval_expr(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
        return _UNOPS[type(node.op)](_eval_expr(node.operand))
    raise ValueError('unsupported expression')


def number(value, field, positive=False, nonnegative=False):
    """A finite float from a number or an arithmetic string over ``pi`` (``"pi/4"``, ``"2pi"``).

    Booleans, other text, NaN and inf raise :class:`SpecError` naming ``field``.
    """
    if isinstance(value, bool) or value is None or isinstance(value, (list, dict)):
        raise SpecError(field, f'expected a number, got {describe_value(value)}')
    if isinstance(value, str):
        text = value.strip()
        low = text.lower().lstrip('+-')
        if low in ('nan', 'inf', 'infinity', '.nan', '.inf'):
            raise SpecError(field, f'must be finite, got {shorten(value)}')
        try:
            if len(text) > 200:
                raise ValueError('too long')
            x = _eval_expr(ast.parse(_IMPLICIT_PRODUCT.sub(r'\1*\2', text), mode='eval'))
        except (SyntaxError, ValueError, TypeError, ZeroDivisionError, OverflowError):
            raise SpecError(field, f'expected a number (or an expression over pi such as '
                                   f'"pi/4"), got {shorten(value)}') from None
    else:
        try:
            x = float(value)
        except OverflowError:
            raise SpecError(field, f'{shorten(value)} is too large for a number') from None
        except (TypeError, ValueError):
            raise SpecError(field, f'expected a number, got {describe_value(value)}') from None
    if not math.isfinite(x):
        raise SpecError(field, f'must be finite, got {x}')
    if positive and not x > 0:
        raise SpecError(field, f'must be positive, got {x:g}')
    if nonnegative and x < 0:
        raise SpecError(field, f'must not be negative, got {x:g}')
    return x


def vector(value, field, n=None, positive=False, broadcast=False):
    """A float array of ``n`` values (a scalar is broadcast when ``broadcast``); see :func:`number`.

    The message for a wrong length reads ``<field>: expected 3 values, got 2``.
    """
    if broadcast and not isinstance(value, (list, tuple)):
        x = number(value, field, positive=positive)
        if n is None:
            return np.array([x])
        return np.full(n, x)
    if not isinstance(value, (list, tuple)):
        what = f'a list of {n} numbers' if n is not None else 'a list of numbers'
        if broadcast:
            what += ' or one number for all joints'
        raise SpecError(field, f'expected {what}, got {describe_value(value)}')
    if n is not None and len(value) != n:
        raise SpecError(field, f'expected {n} values, got {len(value)}')
    if not value:
        raise SpecError(field, 'expected at least one value, got an empty list')
    return np.array([number(v, f'{field}[{i}]', positive=positive) for i, v in enumerate(value)])


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Per-joint limits: ``position`` (n, 2) [lower, upper], ``velocity``, ``acceleration`` and
    optionally ``jerk`` (n,) magnitudes.

    Units rad, rad/s, rad/s^2, rad/s^3 (m, m/s, ... for prismatic joints). ``inf`` means not
    limited (continuous joints; limits a robot file does not give); ``jerk`` None: no jerk limit.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, 'position', np.asarray(self.position, dtype=float).reshape(-1, 2))
        for name in ('velocity', 'acceleration') + (('jerk',) if self.jerk is not None else ()):
            set_(self, name, np.asarray(getattr(self, name), dtype=float).reshape(-1))

    @property
    def n(self):
        """Number of joints."""
        return self.position.shape[0]

    def __repr__(self):
        jerk = '' if self.jerk is None else f', jerk={self.jerk.tolist()}'
        return (f'JointLimits(position={self.position.tolist()}, '
                f'velocity={self.velocity.tolist()}, '
                f'acceleration={self.acceleration.tolist()}{jerk})')


# -- numeric arrays (the core API) -------------------------------------------------------------

def as_vector(value, n, name, error=PlanningError, who=''):
    """A finite (n,) float array from one number (all joints) or n values.

    ``error`` is the ValueError subclass raised; ``who`` prefixes the message ("via: ...").
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    pre = f'{who}: ' if who else ''
    if arr.shape != (n,):
        raise error(f'{pre}{name}: expected {n} values, got {arr.size}')
    if not math.isfinite(sum(arr.tolist())) and not np.isfinite(arr).all():
        j = int(np.argmax(~np.isfinite(arr)))
        raise error(f'{pre}{name}[{j}]: must be finite, got {arr[j]}')
    return arr


def as_limit(value, n, name, allow_inf=False):
    """A per-joint limit: one positive number (all joints) or n values, as an (n,) array.

    ``allow_inf`` accepts +inf (no limit on that joint). Raises LimitError naming the joint.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise LimitError(f'{name}: expected {n} values, got {arr.size}')
    vals = arr.tolist()
    if n and min(vals) > 0.0 and math.isfinite(sum(vals)):
        return arr
    ok = arr > 0 if allow_inf else np.isfinite(arr) & (arr > 0)
    if not ok.all():
        j = int(np.argmax(~ok))
        what = 'positive (inf: no limit)' if allow_inf else 'positive and finite'
        raise LimitError(f'{name}[{j}]: limits must be {what}, got {arr[j]}')
    return arr


def as_array(value, shape, name, error=PlanningError, who=''):
    """A finite float array of exactly ``shape`` (e.g. per-waypoint velocities (N, n)).

    An entry of ``shape`` may be a name instead of a size (``('N', 'n_joints')``): any size is
    accepted along that axis, and the message shows the name.
    """
    arr = np.asarray(value, dtype=float)
    pre = f'{who}: ' if who else ''
    want = tuple(shape)
    if arr.ndim != len(want) or any(not isinstance(w, str) and w != s
                                    for w, s in zip(want, arr.shape)):
        text = ', '.join(str(w) for w in want) + (',' if len(want) == 1 else '')
        raise error(f'{pre}{name}: expected shape ({text}), got {arr.shape}')
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = ''.join(f'[{i}]' for i in np.argwhere(bad)[0])
        raise error(f'{pre}{name}{idx}: must be finite, got {arr[bad][0]}')
    return arr


def as_endpoints(q0, qf):
    """Start and goal configurations: two finite float vectors of one length (scalar: 1 joint)."""
    q0 = np.asarray(q0, dtype=float)
    if q0.ndim == 0:
        q0 = q0.reshape(1)
    if q0.ndim != 1 or q0.size == 0:
        raise PlanningError(f'q0: expected a vector of joint positions, got shape {q0.shape}')
    return as_vector(q0, q0.size, 'q0'), as_vector(qf, q0.size, 'qf')


def as_time(value, name):
    """A finite number of seconds."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise PlanningError(f'{name}: expected a number of seconds, got {value!r}') from None
    if not math.isfinite(value):
        raise PlanningError(f'{name}: must be finite, got {value}')
    return value


# -- checks of a trajectory against limits ----------------------------------------------------

LimitReport = namedtuple('LimitReport', 'ok peak_velocity peak_acceleration ratio worst')
LimitReport.__doc__ = ('Result of :func:`check_limits`: ok, per-joint peaks |qd| and |qdd|, the '
                       'largest peak/limit ratio, and a text naming the worst joint.')


def within_by_construction(traj, vmax=None, amax=None, jmax=None):
    """True when ``traj`` keeps vmax and amax by construction and no jerk limit is asked for.

    A law that guarantees its limits says so in ``traj.within_limits`` ((vmax, amax) it was
    planned with, None otherwise); limits at least those need no :func:`check_limits`.
    """
    held = getattr(traj, 'within_limits', None)
    if held is None or jmax is not None:
        return False
    return all(lim is None or bool(np.all(np.asarray(lim, dtype=float) >= h))
               for lim, h in zip((vmax, amax), held))


def check_limits(traj, vmax=None, amax=None, jmax=None, tol=1e-9):
    """Check a trajectory against per-joint limits; returns a :data:`LimitReport`.

    ``ok`` is True when every peak/limit ratio is at most ``1 + tol``. Limits left as None are not
    checked.
    """
    n = traj.n_joints
    pv = peak_abs(traj, 1)
    pa = peak_abs(traj, 2)
    ratio, worst = 0.0, ''
    for name, lim, peak, order in (('velocity', vmax, pv, 1), ('acceleration', amax, pa, 2),
                                   ('jerk', jmax, None, 3)):
        if lim is None:
            continue
        lim = as_limit(lim, n, name)
        if peak is None:
            peak = peak_abs(traj, order)
        r = peak / lim
        j = int(np.argmax(r))
        if r[j] > ratio:
            ratio = float(r[j])
            worst = (f'{traj.joint_names[j]} {name} peak {peak[j]:.9g} vs limit {lim[j]:.9g}')
            if np.isinf(peak[j]):
                step, t = derivative_jumps(traj, order - 1)
                lower = ('position', 'velocity', 'acceleration')[order - 1]
                worst += (f' (its {lower} steps by {step[j]:.6g} at t = {t[j]:.6g} s: an '
                          f'impulse of {name})')
    return LimitReport(ratio <= 1.0 + tol, pv, pa, ratio, worst)


def position_violation(q, position_limits, tol=0.0):
    """First (i, j) where positions q ((n,) or (N, n)) leave [lo - tol, hi + tol], or None.

    ``position_limits``: (n, 2) rows [lo, hi] (rad or m). For points (waypoints, commands,
    measured states); :func:`trajectory_position_violation` is the check of a whole motion.
    """
    lim = np.asarray(position_limits, dtype=float)
    Q = np.atleast_2d(q)
    bad = (Q < lim[:, 0] - tol) | (Q > lim[:, 1] + tol)
    if not bad.any():
        return None
    i, j = np.argwhere(bad)[0]
    return int(i), int(j)


def check_point_limits(q, joint_names, position_limits, where='positions', tol=0.0):
    """Raise PlanningError naming the point and the joint when q (n,) or (N, n) leaves
    ``position_limits`` (n, 2); None checks nothing."""
    if position_limits is None:
        return
    bad = position_violation(q, position_limits, tol)
    if bad is None:
        return
    i, j = bad
    lo, hi = np.asarray(position_limits, dtype=float)[j]
    at = f'{where}[{i}]' if np.ndim(q) == 2 else where
    raise PlanningError(f'{at}: {joint_names[j]} = {np.atleast_2d(q)[i, j]:g} is outside its '
                        f'position limits [{lo:g}, {hi:g}]')


def trajectory_position_violation(traj, position_limits, tol=1e-9):
    """The earliest place where ``traj`` leaves the position limits (n, 2): (t, q, j) or None.

    Exact for polynomial trajectories: the extremes of every segment (peaks.position_extremes),
    after a cheap screen (|q(t) - q(t_i)| <= sum_k |c_k| h^k on segment i) that settles most
    motions far from their limits without root finding.
    """
    lim = np.asarray(position_limits, dtype=float)
    lo_lim, hi_lim = lim[:, 0] - tol, lim[:, 1] + tol
    if traj.is_polynomial:
        c, h = traj.curve.c, np.diff(traj.curve.x)[:, None]
        reach = np.abs(c[0])
        for row in c[1:-1]:
            reach = reach * h + np.abs(row)
        reach = reach * h
        if not np.any((c[-1] - reach < lo_lim) | (c[-1] + reach > hi_lim)):
            return None
    lo, tlo, hi, thi = position_extremes(traj)
    below, above = lo_lim - lo, hi - hi_lim                # (segments, n): > 0 is outside
    bad = (below > 0) | (above > 0)
    if not bad.any():
        return None
    low = below >= above
    t_at = np.where(low, tlo, thi)
    i, j = np.argwhere(bad)[np.argmin(t_at[bad])]       # the earliest (row-major as bad)
    return float(t_at[i, j]), float(lo[i, j] if low[i, j] else hi[i, j]), int(j)


def check_position_limits(traj, position_limits, tol=1e-9):
    """Raise PlanningError when ``traj`` leaves the position limits (n, 2) anywhere (exactly:
    see :func:`trajectory_position_violation`), naming the joint, the value and the time."""
    bad = trajectory_position_violation(traj, position_limits, tol)
    if bad is None:
        return
    t, q, j = bad
    lo, hi = np.asarray(position_limits, dtype=float)[j]
    raise PlanningError(f'the planned motion leaves the position limits: '
                        f'{traj.joint_names[j]} reaches {q:.6g} at {t - traj.t0:.3f} s '
                        f'(limits [{lo:g}, {hi:g}])')
