"""The services of the kinematics and planner nodes: request message -> :mod:`~..queries` ->
response (trajectory_planner_interfaces ComputeFK, ComputeIK, PlanTrajectory).

:func:`callback` wraps a ``fill(node, request, response)`` into a service callback that never
raises: a refused request (any ValueError: the core's errors) is answered with ``success`` false
and the message, logged and reported as ERROR ``'<node>: <service>'`` on ``/diagnostics``; an
unexpected exception (a bug) is answered, logged with its traceback and reported the same way,
and the node keeps serving. A kinematics node still waiting for its robot_description refuses
every request. The fill functions read from the node: ``robot``, ``joint_names``,
``base_frame``, ``position_limits`` and ``check_limits`` (kinematics; ``state_q``, the latest
accepted ``joint_states``, seeds IK), the ``max_points`` parameter (planner).
"""

import array
import math
import traceback

import numpy as np

from .. import queries
from ..errors import PlanningError
from . import convert

__all__ = ['callback', 'fill_compute_fk', 'fill_compute_ik', 'fill_plan', 'plan_fields']


def callback(node, what, fill):
    """Service callback ``(request, response) -> response`` running ``fill(node, request,
    response)``; see the module docstring for refusals."""
    def serve(request, response):
        try:
            if getattr(node, 'robot', '') is None:      # robot_source topic, none arrived yet
                raise PlanningError(f'{what}: no robot yet (waiting for robot_description)')
            fill(node, request, response)
            return response
        except ValueError as exc:
            text = str(exc)
            node.diag.reject(what, text)
        except Exception as exc:  # noqa: BLE001 - a bug must not take the node down
            text = f'internal error: {type(exc).__name__}: {exc}'
            node.get_logger().error(f'{what}: {traceback.format_exc()}')
            node.diag.error(what, text)
        refused = type(response)()
        refused.success = False
        refused.message = text
        return refused
    return serve


def _limits(node):
    return node.position_limits if node.check_limits else None


def _check_frame(node, header, where):
    if header.frame_id and header.frame_id != node.base_frame:
        raise PlanningError(f'{where}.header.frame_id: {header.frame_id!r} is not the base frame '
                            f'{node.base_frame!r} (poses are in the base frame; empty = it)')


def _doubles(a):
    return array.array('d', np.ascontiguousarray(a, dtype=float).tobytes())


def fill_compute_fk(node, request, response):
    """ComputeFK: pose, Jacobian (row-major), singularity measures, link frames."""
    q = convert.named_positions(request.joint_names, request.positions, node.joint_names)
    a = queries.fk_answer(node.robot, q, _limits(node), request.all_links)
    response.success = True
    response.message = ''
    response.pose = convert.pose_stamped(a.T, node.base_frame)
    response.joint_names = list(node.joint_names)
    response.jacobian = _doubles(a.J.ravel())
    s = a.singularity
    response.manipulability = float(s.manipulability)
    response.condition_number = float(s.condition)
    response.singular = bool(s.singular)
    if a.frames is not None:
        response.link_names = list(node.robot.link_names)
        response.link_poses = [convert.pose_stamped(F, node.base_frame) for F in a.frames]


def fill_compute_ik(node, request, response):
    """ComputeIK: the best configuration, residual and iterations; success as Robot.ik's."""
    _check_frame(node, request.target.header, 'target')
    mode = request.mode
    if mode >= len(queries.IK_MODES):
        raise PlanningError(f'mode: {mode} is not one of POSE (0), POSITION (1), PLANAR (2)')
    mode = queries.IK_MODES[mode]
    position, quaternion = convert.convert_pose(request.target.pose, 'target.pose')
    target = queries.ik_target(node.robot, mode, position, quaternion)
    if len(request.seed) or len(request.seed_names):
        q0 = convert.named_positions(request.seed_names, request.seed, node.joint_names,
                                     'seed', 'seed_names')
    else:
        q0 = node.state_q
    res = queries.ik_answer(node.robot, mode, target, q0, request.tolerance, request.seeds,
                            request.max_iterations)
    response.success = bool(res.success)
    response.message = res.message
    response.joint_names = list(node.joint_names)
    response.positions = _doubles(res.q)
    response.residual = float(res.residual)
    response.position_error = float(res.position_error)
    response.orientation_error = math.nan if res.orientation_error is None else \
        float(res.orientation_error)
    response.iterations = int(res.iterations)
    response.seeds_tried = int(res.seeds)
    if not res.success:
        node.diag.warn('compute_ik', res.message)


def plan_fields(request, max_points):
    """The spec fields a PlanTrajectory request sets (name -> value as a spec file has them);
    more than ``max_points`` waypoints are refused before they are read."""
    fields = {}
    for key in ('profile', 'robot', 'via_velocities', 'timing'):
        if getattr(request, key):
            fields[key] = getattr(request, key)
    wp = request.waypoints
    if len(wp.joint_names):
        fields['joint_names'] = list(wp.joint_names)
    points = wp.points
    if len(points) > max_points:
        raise PlanningError(f'waypoints: {len(points)} points, more than the maximum of '
                            f'{max_points}')
    if len(points):
        times = [convert.duration_to_sec(p.time_from_start) for p in points]
        timed = any(t != 0.0 for t in times)
        out = []
        for t, p in zip(times, points):
            w = {'time': t} if timed else {}
            w['positions'] = list(p.positions)
            for key in ('velocities', 'accelerations'):
                if len(getattr(p, key)):
                    w[key] = list(getattr(p, key))
            out.append(w)
        fields['waypoints'] = out
    limits = {}
    for key, name in (('velocity', 'max_velocity'), ('acceleration', 'max_acceleration'),
                      ('jerk', 'max_jerk')):
        v = list(getattr(request, name))
        if v:
            limits[key] = v[0] if len(v) == 1 else v
    if limits:
        fields['limits'] = limits
    if len(request.cruise_velocity):
        fields['cruise_velocity'] = list(request.cruise_velocity)
    return fields


def fill_plan(node, request, response):
    """PlanTrajectory: the spec (text + fields) planned and sampled at the request's rate."""
    max_points = node.get_parameter('max_points').value
    spec = queries.spec_with_fields(request.spec, plan_fields(request, max_points))
    result, t, s = queries.plan_answer(spec, request.rate, request.allow_violations)
    traj = result.trajectory
    response.success = True
    response.message = ''
    response.warnings = [str(w) for w in result.warnings]
    response.trajectory = convert.samples_to_msg(traj.joint_names, t - traj.t0, s.q, s.qd, s.qdd)
    response.duration = float(traj.duration)
    for w in response.warnings:
        node.get_logger().warning(f'plan: {w}')
