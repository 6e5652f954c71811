"""What the kinematics and planner services answer, ROS-free: FK with its singularity measures,
IK to a target of one of three kinds, and a plan from spec text and/or spec fields.

Each answer goes through the functions the CLI and the Python API use (``Robot.check_q``,
``limits.check_point_limits``, ``Robot.ik``, ``spec.plan_spec``, ``spec.sample_times``), so a bad
request is refused with the same ValueError subclass and message; the ROS layer
(:mod:`trajectory_planner.ros.services`) reads request messages into the plain values taken here
and writes the answers back. Requests are bounded: IK work (seeds x iterations) by
:data:`MAX_IK_WORK`, spec text by :mod:`trajectory_planner.inputs`, plan samples by
``online.MAX_PLAN_SAMPLES``.
"""

from collections import namedtuple

import numpy as np

from .errors import KinematicsError, SpecError
from .kinematics.rotations import matrix_from_quaternion, planar_angle
from .limits import check_point_limits
from .online import MAX_PLAN_SAMPLES
from .spec import finite_samples, parse_spec_text, plan_spec, sample_times

__all__ = ['IK_MODES', 'IK_DEFAULTS', 'MAX_IK_WORK', 'FKAnswer', 'fk_answer', 'ik_target',
           'ik_answer', 'spec_with_fields', 'plan_answer', 'PLAN_RATE']

#: Target kinds of :func:`ik_target` (``Robot.ik``'s ``mode``), by the services' mode number.
IK_MODES = ('pose', 'position', 'planar')
#: ``Robot.ik``'s defaults, used for a request's 0 (tolerance m/rad, seeds, iterations per seed).
IK_DEFAULTS = {'tol': 1e-6, 'seeds': 50, 'max_iter': 200}
#: Most seeds x iterations per seed an IK request may ask for (the default is 50 x 200 = 10,000;
#: one iteration costs about 20 us, so this bounds a request to a few seconds).
MAX_IK_WORK = 100_000
#: Sample rate (Hz) of a plan request that gives 0: the CLI's ``--rate`` default.
PLAN_RATE = 100.0

FKAnswer = namedtuple('FKAnswer', 'q T J singularity frames')
FKAnswer.__doc__ = ('FK at q (n,): tool pose T (4, 4), Jacobian J (6, n), '
                    ':class:`~.kinematics.robot.Singularity` of the task rows, every link frame '
                    '(m + 2, 4, 4; see Robot.fk_frames) or None.')


def fk_answer(robot, q, position_limits=None, all_links=False):
    """FK, Jacobian and singularity measures at ``q`` (robot order), as ``trajectory-planner fk``.

    ``q`` is checked by ``robot.check_q`` (length, finite) and, with ``position_limits`` (n, 2),
    by ``check_point_limits`` (KinematicsError / PlanningError naming the joint).
    """
    q = robot.check_q(q)
    check_point_limits(np.asarray(q), robot.joint_names, position_limits, 'positions')
    T, J = robot.fk_jacobian(q)
    return FKAnswer(np.asarray(q), T, J, robot.singularity(q),
                    robot.fk_frames(q) if all_links else None)


def ik_target(robot, mode, position, quaternion):
    """The target ``Robot.ik`` takes for ``mode`` (one of :data:`IK_MODES`) from a position (3,)
    and a unit quaternion (x, y, z, w) or None (no orientation given).

    ``pose``: the 4x4 pose; ``position``: the position (the orientation is not used);
    ``planar``: ``(x, y, phi)`` with phi the angle of the orientation's x axis in the base xy
    plane (z not used). A mode that needs an orientation refuses None.
    """
    if mode not in IK_MODES:
        raise KinematicsError(f"ik mode must be 'pose', 'position' or 'planar', got {mode!r}")
    position = np.asarray(position, dtype=float)
    if mode == 'position':
        return position
    if quaternion is None:
        raise KinematicsError(f'target.pose.orientation: all zero (no orientation), but mode '
                              f'{mode} needs one; give a unit quaternion or use mode position')
    R = matrix_from_quaternion(quaternion)
    if mode == 'planar':
        return np.array([position[0], position[1], float(planar_angle(R))])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = position
    return T


def _count(value, name):
    value = int(value)
    if value < 0:
        raise KinematicsError(f'{name}: must not be negative (0 = the default '
                              f'{IK_DEFAULTS["max_iter" if name == "max_iterations" else name]}'
                              f'), got {value}')
    return value


def ik_answer(robot, mode, target, q0=None, tolerance=0.0, seeds=0, max_iterations=0):
    """``robot.ik(target, q0, mode, ...)`` (an IKResult; success only within the tolerance) with
    a request's 0 = :data:`IK_DEFAULTS`; refuses a tolerance that is not a positive finite
    number and more than :data:`MAX_IK_WORK` seeds x iterations."""
    tol = float(tolerance)
    if tol == 0.0:
        tol = IK_DEFAULTS['tol']
    if not (np.isfinite(tol) and tol > 0):
        raise KinematicsError(f'tolerance: must be a positive number of m/rad (0 = the default '
                              f'{IK_DEFAULTS["tol"]:g}), got {tol}')
    seeds = _count(seeds, 'seeds') or IK_DEFAULTS['seeds']
    max_iter = _count(max_iterations, 'max_iterations') or IK_DEFAULTS['max_iter']
    if seeds * max_iter > MAX_IK_WORK:
        raise KinematicsError(f'seeds x max_iterations = {seeds} x {max_iter} = '
                              f'{seeds * max_iter:,}, more than a request may ask for '
                              f'({MAX_IK_WORK:,})')
    return robot.ik(target, q0=q0, mode=mode, tol=tol, max_iter=max_iter, seeds=seeds)


def spec_with_fields(text, fields, where='spec'):
    """The spec of a plan request: ``text`` (YAML or JSON, read as ``trajectory-planner plan``
    reads a file; blank = no fields) with ``fields`` (name -> value, the ones the request sets)
    added. A field in both is refused (SpecError naming it); a ``limits`` mapping in both is
    merged key by key under the same rule."""
    spec = parse_spec_text(text, where) if text.strip() else {}
    for key, value in fields.items():
        if key not in spec:
            spec[key] = value
        elif key == 'limits' and isinstance(spec[key], dict) and isinstance(value, dict):
            for sub, v in value.items():
                if sub in spec[key]:
                    raise SpecError(f'limits.{sub}', f'given both in {where} and as a request '
                                                     f'field')
                spec[key] = dict(spec[key], **{sub: v})
        else:
            raise SpecError(key, f'given both in {where} and as a request field')
    return spec


def plan_answer(spec, rate=0.0, allow_violations=False, max_samples=MAX_PLAN_SAMPLES):
    """Plan ``spec`` (a mapping) as ``trajectory-planner plan --rate RATE`` does: returns
    (PlanResult, t (N,) on the spec clock, Samples t, q, qd, qdd). ``rate`` 0 =
    :data:`PLAN_RATE`; more than ``max_samples`` samples are refused before they are made."""
    result = plan_spec(spec, allow_violations=allow_violations)
    rate = PLAN_RATE if rate == 0 else float(rate)
    t = sample_times(result.trajectory, rate=rate, field='rate', max_samples=max_samples)
    return result, t, finite_samples(result.trajectory, t)
