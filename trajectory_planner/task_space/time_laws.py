"""Time laws s(t) on a path parameter: the point-to-point profiles (cubic, quintic, sinusoidal,
LSPB, trapezoidal) applied to s, a constant-rate law, and the time-optimal one (:mod:`.topp`);
plus the lab's three-circle law.

A law is a one-joint :class:`~trajectory_planner.trajectory.Trajectory` (joint ``'s'``) from 0 to
the path length S, at rest at both ends except for ``linear``.
"""

import numpy as np

from .. import profiles
from ..errors import InfeasibleError, PlanningError, SpecError
from ..timing import time_scale
from ..trajectory import Trajectory
from .topp import time_optimal_law
from .values import _positive

__all__ = ['TIME_LAWS', 'make_time_law', 'lspb_switch_times', 'lab_circle_law', 'LAB_CIRCLE']


TIME_LAWS = ('linear', 'cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal', 'time_optimal')
"""Time laws s(t) accepted by :func:`make_time_law`."""

# peak |sd| and |sdd| of the rest-to-rest laws over a unit move in unit time
_PEAK_V = {'cubic': 1.5, 'quintic': 15.0 / 8.0, 'sinusoidal': np.pi / 2}
_PEAK_A = {'cubic': 6.0, 'quintic': 10.0 / np.sqrt(3.0), 'sinusoidal': np.pi ** 2 / 2}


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
FK(0, 1.2, 0.3), phi held; LSPB switches at 5 s and 15 s, rest at 20 s."""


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
