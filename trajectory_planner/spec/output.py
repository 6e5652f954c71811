"""Output of a planned spec: the sample times and the JSON-ready dict or CSV text of a result.

Times are on the spec's clock (the waypoint times): exactly the ``--at`` times when given, else
uniform at ``--rate`` Hz with both ends included. Non-finite samples are refused with a
:class:`~trajectory_planner.errors.SpecError`, never written.
"""

import math

import numpy as np

from ..errors import SpecError
from ..limits import number

__all__ = ['MAX_SAMPLES', 'parse_times', 'sample_times', 'finite_samples', 'trajectory_to_dict',
           'result_to_dict', 'result_to_csv']


def parse_times(text, field_name='--at'):
    """Parse ``"0,1.25,2.5"`` (numbers or pi expressions) into a float array."""
    parts = [p for p in str(text).replace(' ', ',').split(',') if p != '']
    if not parts:
        raise SpecError(field_name, 'expected comma-separated times, got nothing')
    return np.array([number(p, f'{field_name}[{i}]') for i, p in enumerate(parts)])


MAX_SAMPLES = 1e6
"""Largest number of uniform samples :func:`sample_times` produces (a guard against typos: 1e7
samples of three joints were 1.8 GB of CSV and 130 s; 1e6 is 10,000 s at 100 Hz)."""


def sample_times(traj, at=None, rate=100.0, field='--rate', max_samples=MAX_SAMPLES):
    """Output times: exactly ``at`` when given, else uniform at ``rate`` Hz incl. both ends.

    More than ``max_samples`` uniform samples are refused; ``field`` names the rate in
    messages (the planner's ``plan`` service passes its own field and bound).
    """
    if at is not None:
        t = np.asarray(at, dtype=float).ravel()
        if t.size == 0 or not np.all(np.isfinite(t)):
            raise SpecError('--at', 'times must be finite numbers')
        return t
    if rate is None or not (math.isfinite(rate) and rate > 0):
        raise SpecError(field, f'must be a positive number of Hz, got {rate}')
    count = traj.duration * rate
    if count > max_samples:
        raise SpecError(field, f'{rate:g} Hz over {traj.duration:g} s would give '
                               f'{count:.3g} samples (at most {max_samples:g}); lower the rate')
    return traj.times(rate)


def _extra_values(extra, t):
    out = {}
    for key, fn in (extra or {}).items():
        v = np.asarray(fn(t), dtype=float)
        out[key] = v.reshape(t.size, -1)
    return out


def finite_samples(traj, t):
    """``traj.sample_at(t)`` (t, q, qd, qdd), refused (SpecError) where a value is not finite."""
    s = traj.sample_at(t)
    for name, v in (('positions', s.q), ('velocities', s.qd), ('accelerations', s.qdd)):
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise SpecError('waypoints', f'the trajectory {name} are not finite at t = '
                                         f'{t[i]:g} s (numbers too extreme to represent)')
    return s


def trajectory_to_dict(traj, times, extra=None):
    """JointTrajectory-shaped dict: joint_names, duration, points with time_from_start, q, qd, qdd.

    ``times`` are on the spec's clock (the waypoint times; ``--at``/``--rate``). As in
    trajectory_msgs, ``time_from_start`` counts from the start of the trajectory:
    ``t - t0`` with t0 the first waypoint's time (negative for an ``--at`` time before it);
    ``duration`` is tf - t0. ``extra`` (name -> f(t) -> (N, k)) adds a field to every point.
    """
    t = np.asarray(times, dtype=float).ravel()
    s = finite_samples(traj, t)
    ex = {k: v.tolist() for k, v in _extra_values(extra, t).items()}
    q, qd, qdd, tl = s.q.tolist(), s.qd.tolist(), s.qdd.tolist(), (t - traj.t0).tolist()
    points = []
    for i in range(t.size):
        p = {'time_from_start': tl[i], 'positions': q[i], 'velocities': qd[i],
             'accelerations': qdd[i]}
        for k, v in ex.items():
            p[k] = v[i]
        points.append(p)
    return {'joint_names': list(traj.joint_names), 'duration': float(traj.duration),
            'points': points}


def result_to_dict(result, times):
    """:func:`trajectory_to_dict` for a :class:`PlanResult` (includes its extra fields)."""
    return trajectory_to_dict(result.trajectory, times, result.extra)


_AXES = ('x', 'y', 'z')


def result_to_csv(result, times):
    """CSV text: header ``t,<joint>_q,<joint>_qd,<joint>_qdd,...`` (per joint), one row per time.

    ``t`` is on the spec's clock (the waypoint times), unlike JSON's ``time_from_start``.

    Extra fields follow as ``<name>_x,<name>_y,<name>_z`` (3 columns) or ``<name>_<i>``.
    """
    traj = result.trajectory
    t = np.asarray(times, dtype=float).ravel()
    s = finite_samples(traj, t)
    n = traj.n_joints
    cols = [t[:, None]]
    header = ['t']
    block = np.stack([s.q, s.qd, s.qdd], axis=2).reshape(t.size, 3 * n)   # per joint q, qd, qdd
    cols.append(block)
    for name in traj.joint_names:
        header += [f'{name}_q', f'{name}_qd', f'{name}_qdd']
    for key, v in _extra_values(result.extra, t).items():
        k = v.shape[1]
        header += [f'{key}_{_AXES[i]}' if k == 3 else f'{key}_{i}' for i in range(k)]
        cols.append(v)
    data = np.hstack(cols)
    lines = [','.join(header)]
    lines += [','.join(map(repr, row)) for row in data.tolist()]
    return '\n'.join(lines) + '\n'
