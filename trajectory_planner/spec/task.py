"""Task-space profiles of a plan spec: line, circle, sinusoid_path and cubic_path.

Each handler validates its fields, builds the Cartesian path from the end-effector position at
``start`` (forward kinematics of ``start.positions``) and plans it with
:func:`~trajectory_planner.task_space.plan_path` under the spec's limits; every output point
carries the end-effector position (``ee_position``). Planning errors become
:class:`~trajectory_planner.errors.SpecError` on the field they concern.
"""

import numpy as np

from ..errors import LimitError, PlanningError, SpecError
from ..kinematics.rotations import matrix_from_quaternion
from ..limits import number, vector
from ..task_space import TIME_LAWS, CirclePath, CubicPath, LinePath, SinusoidPath, plan_path
from ..task_space.values import _fmt, _vec3
from ..trajectory import Trajectory
from .joint import enforce_limits
from .parse import PlanResult, check_fields, choice, mapping

__all__ = ['TIMING_FIELDS', 'plan_line', 'plan_circle', 'plan_sinusoid_path', 'plan_cubic_path']

TIMING_FIELDS = ('start', 'time_law', 'duration', 'path_velocity', 'path_acceleration',
                 'cartesian_velocity', 'cartesian_acceleration', 'orientation', 'ik_rate')
"""Fields shared by the task-space profiles (see the README)."""


def _start(spec, ctx, robot):
    start = mapping(spec.get('start'), 'start') if 'start' in spec else None
    if start is None:
        raise SpecError('start', 'missing: the joint configuration the motion starts from, '
                                 '{positions: [...]}')
    check_fields(start, ('positions',), 'start')
    if 'positions' not in start:
        raise SpecError('start.positions', 'missing')
    return vector(start['positions'], 'start.positions', robot.n)


def _need_robot(ctx, profile):
    robot = ctx.robot
    if robot is None:
        raise SpecError('robot', f'profile {profile} is a task-space path: name the robot '
                                 f'(builtin name or robot file)')
    return robot


def _timing(spec, default_law='quintic', default_duration=None):
    law = spec.get('time_law', default_law)
    choice(law, 'time_law', TIME_LAWS)
    kw = {'time_law': law}
    for key, name in (('duration', 'duration'), ('path_velocity', 'path_velocity'),
                      ('path_acceleration', 'path_acceleration'),
                      ('cartesian_velocity', 'cartesian_velocity'),
                      ('cartesian_acceleration', 'cartesian_acceleration')):
        if spec.get(key) is not None:
            kw[name] = number(spec[key], key, positive=True)
    if default_duration is not None and law != 'time_optimal' and all(kw.get(k) is None for k in
                                            ('duration', 'path_velocity', 'path_acceleration')):
        kw['duration'] = default_duration
    if law != 'time_optimal' and all(kw.get(k) is None for k in
                                     ('duration', 'path_velocity', 'path_acceleration')):
        kw['duration'] = 1.0
        kw['fit_to_limits'] = True
    kw['rate'] = number(spec.get('ik_rate', 100.0), 'ik_rate', positive=True)
    orient = spec.get('orientation', 'auto')
    choice(orient, 'orientation', ('auto', 'hold', 'free'))
    kw['orientation'] = orient
    return kw


def _result(ctx, robot, q0, path, kw, field_):
    vmax, amax = ctx.limits(robot.n)
    names = ctx.joint_names(robot.n)
    try:
        plan = plan_path(robot, q0, path, vmax=vmax, amax=amax, **kw)
    except SpecError:
        raise
    except LimitError as exc:
        raise SpecError('limits', str(exc)) from None
    except PlanningError as exc:
        raise SpecError(field_, str(exc)) from None
    for w in plan.warnings:
        ctx.warn(w)
    info = dict(plan.info, slowdown=plan.slowdown, path_length=path.length, path_unit=path.unit)
    traj = plan.trajectory if names == list(robot.joint_names) else \
        Trajectory(plan.trajectory.curve, names)
    jmax = ctx.jerk_limit(robot.n)           # the time laws are not jerk-limited: checked
    if jmax is not None:
        enforce_limits(ctx, PlanResult(traj, jmax=jmax))
    return PlanResult(traj, extra={'ee_position': plan.ee_position}, vmax=vmax, amax=amax,
                      info=info, jmax=jmax)


def plan_line(spec, ctx):
    """``profile: line``: a straight EE line from FK(start) to ``goal`` (position or joints)."""
    robot = _need_robot(ctx, 'line')
    q0 = _start(spec, ctx, robot)
    p0 = robot.fk(q0)[:3, 3]
    goal = spec.get('goal')
    if goal is None:
        raise SpecError('goal', 'missing: the end position [x, y, z] (m) or {positions: q}')
    goal_rot = None
    if isinstance(goal, dict):
        check_fields(goal, ('position', 'positions', 'orientation', 'phi'), 'goal')
        if goal.get('orientation') is not None:
            quat = vector(goal['orientation'], 'goal.orientation', 4)
            if not np.linalg.norm(quat) > 1e-9:
                raise SpecError('goal.orientation', 'expected a non-zero quaternion x, y, z, w')
            goal_rot = matrix_from_quaternion(quat)
        if goal.get('phi') is not None:
            goal_rot = np.array([number(goal['phi'], 'goal.phi')])
        if 'positions' in goal:
            if goal_rot is not None:
                raise SpecError('goal', 'give positions (joint values) or position with an '
                                        'orientation, not both')
            goal_rot = robot.fk(vector(goal['positions'], 'goal.positions', robot.n))[:3, :3]
            pf = robot.fk(vector(goal['positions'], 'goal.positions', robot.n))[:3, 3]
        elif 'position' in goal:
            pf = _vec3(vector(goal['position'], 'goal.position'), 'goal.position')
        else:
            raise SpecError('goal', 'give position [x, y, z] or positions (joint values)')
    else:
        pf = _vec3(vector(goal, 'goal'), 'goal')
    if robot.planar and abs(pf[2] - p0[2]) > 1e-9 and np.size(goal) == 2:
        pf[2] = p0[2]
    kw = _timing(spec)
    if goal_rot is not None:
        if kw['orientation'] == 'free':
            raise SpecError('orientation', 'free, but the goal gives an orientation')
        if robot.planar and goal_rot.shape == (3, 3):
            goal_rot = np.array([np.arctan2(goal_rot[1, 0], goal_rot[0, 0])])
        kw['orientation'] = 'slerp'
        kw['goal_orientation'] = goal_rot
    return _result(ctx, robot, q0, LinePath(p0, pf), kw, 'goal')


def plan_circle(spec, ctx):
    """``profile: circle``: a circle about ``center`` or an arc through ``via`` and ``goal``."""
    robot = _need_robot(ctx, 'circle')
    q0 = _start(spec, ctx, robot)
    p0 = robot.fk(q0)[:3, 3]
    if spec.get('via') is not None or spec.get('goal') is not None:
        for key in ('center', 'normal', 'radius', 'turns', 'angle'):
            if spec.get(key) is not None:
                raise SpecError(key, 'not with via/goal (the arc through start, via and goal '
                                     'defines the circle)')
        if spec.get('via') is None or spec.get('goal') is None:
            raise SpecError('via' if spec.get('via') is None else 'goal',
                            'missing: an arc through points needs both via and goal [x, y, z]')
        path = CirclePath.through(p0, _vec3(vector(spec['via'], 'via'), 'via'),
                                  _vec3(vector(spec['goal'], 'goal'), 'goal'))
        return _result(ctx, robot, q0, path, _timing(spec, 'lspb'), 'via')
    if spec.get('center') is None:
        raise SpecError('center', 'missing: the circle centre [x, y, z] (m)')
    c = _vec3(vector(spec['center'], 'center'), 'center')
    n = _vec3(vector(spec.get('normal', [0, 0, 1]), 'normal'), 'normal')
    radius = None if spec.get('radius') is None else number(spec['radius'], 'radius',
                                                               positive=True)
    turns = angle = None
    if spec.get('angle') is not None:
        angle = number(spec['angle'], 'angle')
    if spec.get('turns') is not None or angle is None:
        turns = number(spec.get('turns', 1), 'turns')
    if turns is not None and angle is not None:
        raise SpecError('angle', 'give turns or angle, not both')
    path = CirclePath(c, n, p0, turns=turns, angle=angle, radius=radius)
    return _result(ctx, robot, q0, path, _timing(spec, 'lspb'), 'center')


def plan_sinusoid_path(spec, ctx):
    """``profile: sinusoid_path``: the lecture's parametric x/y path p0 + A (1 - cos(pi k u))/2."""
    robot = _need_robot(ctx, 'sinusoid_path')
    q0 = _start(spec, ctx, robot)
    p0 = robot.fk(q0)[:3, 3]
    if spec.get('amplitude') is None:
        raise SpecError('amplitude', 'missing: per-axis displacement [ax, ay, az] (m)')
    amp = _vec3(vector(spec['amplitude'], 'amplitude'), 'amplitude')
    k = spec.get('half_periods', 1)
    k = vector(k, 'half_periods', None, positive=True, broadcast=True)
    path = SinusoidPath(p0, amp, k if k.size == 3 else float(k[0]))
    return _result(ctx, robot, q0, path, _timing(spec, 'linear', 1.0), 'amplitude')


def plan_cubic_path(spec, ctx):
    """``profile: cubic_path``: the lecture's cubic y(x) from the end points and slopes."""
    robot = _need_robot(ctx, 'cubic_path')
    q0 = _start(spec, ctx, robot)
    p0 = robot.fk(q0)[:3, 3]
    for key in ('xf', 'yf', 'slope0', 'slopef'):
        if spec.get(key) is None:
            raise SpecError(key, 'missing (cubic_path needs xf, yf, slope0, slopef)')
    xf, yf = number(spec['xf'], 'xf'), number(spec['yf'], 'yf')
    m0, mf = number(spec['slope0'], 'slope0'), number(spec['slopef'], 'slopef')
    for key, val in (('x0', p0[0]), ('y0', p0[1])):
        if spec.get(key) is not None and abs(number(spec[key], key) - val) > 1e-6:
            raise SpecError(key, f'{number(spec[key], key):.9g} does not match the start EE '
                                 f'position {_fmt(p0)} (FK of start.positions)')
    path = CubicPath(p0[0], p0[1], xf, yf, m0, mf, origin=(0.0, 0.0, p0[2]))
    return _result(ctx, robot, q0, path, _timing(spec), 'xf')
