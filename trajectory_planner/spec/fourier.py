"""The ``fourier`` profile of a plan spec: fit sampled joint data, regenerate it in the limits.

The data (a CSV file or a bag with ``joint_states``) is fitted with
:func:`~trajectory_planner.fourier.fit_fourier`; the fit's period and errors are reported as
warnings, and the motion is regenerated with the spec's speed, amplitude and cycles, refused or
rescaled when it would break the limits (``on_limit``).
"""

from pathlib import Path

import numpy as np

from ..errors import LimitError, PlanningError, SpecError
from ..fourier import fit_fourier, load_joint_samples
from ..limits import number
from ..trajectory import Trajectory
from .joint import enforce_limits
from .parse import PlanResult, choice

__all__ = ['FOURIER_FIELDS', 'plan_fourier']

FOURIER_FIELDS = ('data', 'topic', 'joints', 'harmonics', 'period', 'speed', 'amplitude',
                  'cycles', 'duration', 'on_limit', 'ramp_cycles')
"""Fields of ``profile: fourier`` (besides profile, robot, joint_names, limits)."""


def plan_fourier(spec, ctx):
    """``profile: fourier`` handler: fit, report the error, regenerate within the limits."""
    if spec.get('data') is None:
        raise SpecError('data', 'missing: a CSV file or a bag with joint_states')
    data = spec['data']
    if not isinstance(data, str):
        raise SpecError('data', 'expected a file path')
    base = getattr(ctx, 'base_dir', None)
    path = Path(data) if Path(data).is_absolute() or base is None else Path(base) / data
    joints = spec.get('joints')
    if joints is not None and (not isinstance(joints, list) or
                               not all(isinstance(j, str) for j in joints)):
        raise SpecError('joints', 'expected a list of joint names')
    t, q, names = load_joint_samples(path, spec.get('topic', 'joint_states'), joints)
    if ctx.robot is not None:
        q, names = _map_to_robot(q, names, ctx.robot, path)
    H = spec.get('harmonics', 5)
    if isinstance(H, bool) or not isinstance(H, int) or H < 1:
        raise SpecError('harmonics', f'expected a positive integer, got {H!r}')
    period = None if spec.get('period') is None else number(spec['period'], 'period',
                                                               positive=True)
    try:
        fit = fit_fourier(t, q, H, period, names)
    except SpecError:
        raise
    except PlanningError as exc:
        raise SpecError('period' if 'period' in str(exc) else 'data', str(exc)) from None
    n = len(names)
    out_names = ctx.joint_names(n) if spec.get('joint_names') is not None else names
    vmax, amax = ctx.limits(n) if (spec.get('limits') is not None or ctx.robot is not None) \
        else (None, None)
    pos = None
    if ctx.robot is not None:
        P = np.asarray(ctx.robot.limits.position, dtype=float)
        pos = P if np.all(np.isfinite(P)) else None
    speed = number(spec.get('speed', 1.0), 'speed', positive=True)
    amp = number(spec.get('amplitude', 1.0), 'amplitude', nonnegative=True)
    if spec.get('cycles') is not None and spec.get('duration') is not None:
        raise SpecError('duration', 'give cycles or duration, not both (duration would '
                                    'override cycles)')
    cycles = number(spec.get('cycles', 1.0), 'cycles', positive=True)
    duration = None if spec.get('duration') is None else number(spec['duration'], 'duration',
                                                                   positive=True)
    ramp_cycles = number(spec.get('ramp_cycles', 1.0), 'ramp_cycles', nonnegative=True)
    on_limit = spec.get('on_limit', 'refuse')
    choice(on_limit, 'on_limit', ('refuse', 'rescale'))
    try:
        traj, notes = fit.regenerate(speed, amp, cycles, duration, vmax, amax, pos, on_limit,
                                     ramp_cycles=ramp_cycles)
    except LimitError as exc:
        raise SpecError('speed', str(exc)) from None
    traj = Trajectory(traj.curve, out_names)
    ctx.warn(f'fourier fit: {H} harmonics, period {fit.period:.6g} s ({fit.period_source}), '
             f'rms error {_fmt(fit.rms_error)}, max error {_fmt(fit.max_error)}')
    for note in notes:
        ctx.warn(f'fourier: {note}')
    extra = {}
    if ctx.robot is not None:
        robot = ctx.robot
        extra['ee_position'] = lambda tt: robot.fk_batch(traj.position(tt))[:, :3, 3]
    info = {'period': fit.period, 'period_source': fit.period_source, 'harmonics': H,
            'rms_error': fit.rms_error.tolist(), 'max_error': fit.max_error.tolist()}
    jmax = ctx.jerk_limit(n) if spec.get('limits') is not None else None
    if jmax is not None:                     # the fit is not jerk-limited: checked
        enforce_limits(ctx, PlanResult(traj, jmax=jmax))
    return PlanResult(traj, extra=extra, vmax=vmax, amax=amax, info=info, jmax=jmax)


def _map_to_robot(q, names, robot, source):
    """Columns of q (N, len(names)) reordered to ``robot.joint_names``; unknown or missing
    names are refused (limits and forward kinematics go by the robot's joint order)."""
    want = list(robot.joint_names)
    unknown = [nm for nm in names if nm not in want]
    missing = [nm for nm in want if nm not in names]
    if unknown or missing:
        parts = []
        if unknown:
            parts.append(f'{unknown} are not joints of robot {robot.name!r}')
        if missing:
            parts.append(f'{missing} are missing')
        raise SpecError('joints', f'{source}: joint names {names} do not match the robot '
                                  f'joints {want}: {"; ".join(parts)} (name the data columns '
                                  f'after the robot joints, or select them with joints:)')
    idx = [names.index(nm) for nm in want]
    return q[:, idx], want


def _fmt(v):
    return '[' + ', '.join(f'{x:.3g}' for x in np.ravel(v)) + ']'
