"""Task-space plans from goals: a straight line to an end-effector pose (:func:`plan_ee_goal`),
a spline through a list of poses (:func:`plan_ee_path`), both for the planner node, and the
lab's three circles (:func:`lab_circle_plan`).
"""

import numpy as np

from ..errors import SpecError
from ..kinematics import load_robot
from ..kinematics.rotations import matrix_from_quaternion
from .ik_path import controlled_rows
from .paths import CirclePath, LinePath, SplinePath
from .plan import plan_path
from .time_laws import LAB_CIRCLE
from .values import _vec3

__all__ = ['plan_ee_goal', 'plan_ee_path', 'lab_circle_plan']


def lab_circle_plan(rate=100.0, robot=None, **kwargs):
    """:class:`TaskPlan` of :data:`LAB_CIRCLE` (for ``demo --scenario circle``)."""
    robot = load_robot('lab_3dof') if robot is None else robot
    q0 = np.array(LAB_CIRCLE['start']['positions'], dtype=float)
    circ = CirclePath(LAB_CIRCLE['center'], LAB_CIRCLE['normal'], robot.fk(q0)[:3, 3],
                      turns=LAB_CIRCLE['turns'])
    return plan_path(robot, q0, circ, time_law='lspb', path_velocity=2 * np.pi / 5,
                     path_acceleration=2 * np.pi / 25, rate=rate, **kwargs)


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
            return pos, matrix_from_quaternion(quat)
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


def _orientation_mode(robot, orientation, R, field):
    """(orientation mode, goal orientation or None) for a goal whose orientation is R (or None).

    'auto' turns the orientation to R (slerp) when one is given and the arm has the freedom,
    else holds it; 'slerp' needs R (SpecError naming ``field``); other modes pass through.
    """
    if orientation == 'auto':
        _, mode = controlled_rows(robot, 'auto')
        if R is not None and mode == 'hold':
            return 'slerp', R
        return orientation, None
    if orientation == 'slerp':
        if R is None:
            raise SpecError(field, 'orientation slerp needs a goal orientation')
        return orientation, R
    return orientation, None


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
    orientation, goal_orientation = _orientation_mode(robot, orientation, R, 'goal.orientation')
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
    orientation, goal_orientation = _orientation_mode(robot, orientation, parts[-1][1],
                                                      f'poses[{len(parts) - 1}].orientation')
    path = LinePath(P[0], P[1]) if P.shape[0] == 2 else SplinePath(P)
    kwargs = _default_timing(dict(kwargs, time_law=time_law))
    return plan_path(robot, q_start, path, orientation=orientation,
                     goal_orientation=goal_orientation, **kwargs)
