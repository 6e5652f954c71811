"""``kinematics`` node: forward kinematics, Jacobian and markers for every JointState.

For each ``joint_states`` message (joints in any order, names must be the robot's) it publishes

* ``ee_pose`` geometry_msgs/PoseStamped: the tool pose in ``base_frame``, stamped with the input's
  stamp;
* ``jacobian`` std_msgs/Float64MultiArray: the 6 x n geometric Jacobian (rows vx vy vz wx wy wz,
  base frame), row-major, layout ``dim[0] = ('rows', 6, 6 n)``, ``dim[1] = ('cols', n, n)``.
  Float64MultiArray has no header: it is published right after the ``ee_pose`` of the same input;
* ``robot_markers`` visualization_msgs/MarkerArray (input's stamp, ``base_frame``; at most
  ``marker_rate`` Hz of input stamps, 0 = for every message): ``links``
  LINE_STRIP through the frame origins (base, joints, tool), ``joints`` SPHERE_LIST, ``ee``
  SPHERE and ``ee_trail`` LINE_STRIP of the last ``trail_length`` tool positions (a new point when
  the tool moved ``trail_min_distance``), so Foxglove's 3D panel shows the arm moving;
* ``robot_description`` std_msgs/String, transient local (latched), once at start: the URDF of
  the robot (passed through for URDF robots, generated for DH robots: links ``base_link``,
  ``link1`` .. ``linkN``, ``tool0``; see :mod:`trajectory_planner.kinematics.describe`), so that
  RViz, Foxglove and robot_state_publisher can show and use the arm;
* ``/tf`` and ``/tf_static`` tf2_msgs/TFMessage (``publish_tf``), in the role of
  robot_state_publisher: every link frame of that URDF, the movable joints on ``/tf`` for every
  JointState (its stamp), the fixed joints once on ``/tf_static`` (transient local); see
  :mod:`trajectory_planner.ros.tf`;
* ``/diagnostics``: WARN ``singularity`` while the manipulability (task rows; see
  ``Robot.manipulability``) is below ``manipulability_threshold``, OK once it is back above;
  ERROR ``joint_states`` for a rejected message (NaN/inf, names, lengths, outside the position
  limits when ``check_limits``). The node keeps running.

``robot_source: topic`` takes the robot from the ``robot_description`` topic instead (latched
std_msgs/String, e.g. from robot_state_publisher or another kinematics node; read with our URDF
loader, chain ``base_link`` -> ``tip_link``): the node then does not publish
``robot_description`` itself, ignores joint_states until a description arrives, and reports a
description it cannot read as ERROR ``robot_description`` (keeping the robot it had).

Services (trajectory_planner_interfaces; handled in :mod:`.services`): ``~/compute_fk``
(ComputeFK: pose, Jacobian, singularity measures and link frames at any q) and ``~/compute_ik``
(ComputeIK: Robot.ik to a pose, position or planar target, seeded by the request or by the
latest accepted ``joint_states``).
"""

from collections import deque

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, String
from trajectory_planner_interfaces.srv import ComputeFK, ComputeIK
from visualization_msgs.msg import Marker, MarkerArray

from ..errors import KinematicsError, PlanningError
from ..kinematics import load_robot
from ..kinematics.describe import urdf_text
from ..kinematics.frames import FrameTree
from ..kinematics.loaders import load_urdf, urdf_source
from . import runtime, services
from .convert import jacobian_msg, joint_state_to_arrays, pose_stamped
from .diagnostics import Diagnostics
from .params import Param, check, declare, value
from .tf import TfPublisher

DEFAULT_ROBOT = 'lab_3dof'
PARAMETERS = (
    Param('robot', DEFAULT_ROBOT, 'builtin robot name or robot file (YAML/URDF)',
          read_only=True),
    Param('base_frame', 'base_link', 'frame_id of ee_pose and robot_markers'),
    Param('manipulability_threshold', 0.01,
          'WARN on /diagnostics while the manipulability is below this', range=(0.0, 1e3),
          number=True),
    Param('trail_min_distance', 0.001, 'm the tool must move before a new trail point',
          range=(0.0, 10.0), number=True),
    Param('marker_rate', 30.0, 'Hz (input stamps): robot_markers at most this often, 0 = for '
          'every JointState; a 500-point trail costs about 1 ms per MarkerArray',
          range=(0.0, 10000.0), number=True),
    Param('marker_scale', 0.02, 'm: line width; joint spheres are twice this',
          range=(1e-4, 1.0), number=True),
    Param('trail_length', 500, 'number of end-effector positions kept in the ee_trail marker',
          range=(0, 100000)),
    Param('check_limits', True, 'reject joint states outside the position limits'),
    Param('robot_source', 'file', 'file: the robot parameter (and publish robot_description); '
          'topic: the URDF on robot_description', read_only=True,
          constraints='one of file, topic'),
    Param('base_link', '', 'robot_source topic: chain root link (empty: the URDF\'s root)',
          read_only=True),
    Param('tip_link', 'tool0', 'robot_source topic: tool link (the generated URDFs\' and '
          'ROS-Industrial\'s tool0; empty: the URDF\'s only leaf)', read_only=True),
    Param('publish_tf', True, 'publish /tf and /tf_static (robot_state_publisher\'s role)',
          read_only=True),
)


def _point(p):
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


class KinematicsNode(Node):
    """The ``kinematics`` node (see the module docstring)."""

    def __init__(self, node_name='kinematics', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare(self, PARAMETERS)
        p = {name: value(self, spec) for name, spec in self.params.items()}
        self.robot = self.tf = None
        self.publish_tf = p['publish_tf']
        from_topic = p['robot_source'] == 'topic'
        if not from_topic and p['robot_source'] != 'file':
            raise PlanningError(f"robot_source: expected 'file' or 'topic', got "
                                f"{p['robot_source']!r}")
        self.urdf_links = (p['base_link'] or None, p['tip_link'] or None)
        robot = None if from_topic else load_robot(p['robot'])
        self.base_frame = p['base_frame']
        self.threshold = p['manipulability_threshold']
        self.trail_min_distance = p['trail_min_distance']
        self.check_limits = p['check_limits']
        self.scale = p['marker_scale']
        self.marker_rate = p['marker_rate']
        self._last_marker_stamp = None
        self.trail = deque(maxlen=p['trail_length'])
        self._trail_last = None
        self.singular = False
        self.counts = {'received': 0, 'rejected': 0, 'singular': 0}
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.diag = Diagnostics(self, hardware_id='robot_description' if from_topic
                                else robot.name)
        self.pose_pub = self.create_publisher(PoseStamped, 'ee_pose', 10)
        self.jac_pub = self.create_publisher(Float64MultiArray, 'jacobian', 10)
        self.marker_pub = self.create_publisher(MarkerArray, 'robot_markers', 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        if from_topic:
            self.create_subscription(String, 'robot_description', self._on_description, latched)
        else:
            description = urdf_text(robot, urdf_source(p['robot']))
            self.description_pub = self.create_publisher(String, 'robot_description', latched)
            self.description_pub.publish(String(data=description))
            self._use_robot(robot, description)
        self.create_subscription(JointState, 'joint_states', self._on_joint_state, 10)
        self.state_q = None          # the latest accepted joint_states: compute_ik's seed
        self.create_service(ComputeFK, '~/compute_fk',
                            services.callback(self, 'compute_fk', services.fill_compute_fk))
        self.create_service(ComputeIK, '~/compute_ik',
                            services.callback(self, 'compute_ik', services.fill_compute_ik))

    def _use_robot(self, robot, description):
        """Serve ``robot``, whose URDF is ``description`` (its frames go on /tf)."""
        tree = FrameTree.from_urdf(description, robot.name) if self.publish_tf else None
        self.robot = robot
        self.description = description
        self.joint_names = list(robot.joint_names)
        self.rows = robot.task_rows()
        self.position_limits = np.asarray(robot.limits.position, dtype=float)
        self.diag.hardware_id = robot.name
        if tree is not None:
            if self.tf is None:
                self.tf = TfPublisher(self, tree)
            self.tf.tree = tree
            self.tf.publish_static(self.get_clock().now().to_msg())
        self.get_logger().info(f'kinematics: {robot.name} {self.joint_names}, '
                               f'frame {self.base_frame!r}')

    def _on_description(self, msg):
        try:
            robot = load_urdf(msg.data, *self.urdf_links)
            self._use_robot(robot, msg.data)
        except KinematicsError as exc:
            self.diag.reject('robot_description', str(exc))

    def _on_set_parameters(self, params):
        values = {}
        try:
            for p in params:
                if p.name == 'base_frame' and not p.value:
                    raise PlanningError('base_frame: must not be empty')
                values[p.name] = check(self.params.get(p.name), p.value)
        except PlanningError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        for name, v in values.items():
            if name == 'base_frame':
                self.base_frame = v
            elif name == 'manipulability_threshold':
                self.threshold = v
            elif name == 'trail_length':
                self.trail = deque(self.trail, maxlen=v)
            elif name == 'trail_min_distance':
                self.trail_min_distance = v
            elif name == 'check_limits':
                self.check_limits = v
            elif name == 'marker_scale':
                self.scale = v
            elif name == 'marker_rate':
                self.marker_rate = v
        return SetParametersResult(successful=True)

    # -- callback ---------------------------------------------------------------------------
    def _on_joint_state(self, msg):
        self.counts['received'] += 1
        if self.robot is None:
            self.get_logger().warning('joint_states ignored: no robot_description yet',
                                      throttle_duration_sec=5.0)
            return
        try:
            js = joint_state_to_arrays(
                msg, self.joint_names,
                position_limits=self.position_limits if self.check_limits else None)
            T, J = self.robot.fk_jacobian(js.q)
            frames = self.robot.fk_frames(js.q)
        except (PlanningError, KinematicsError) as exc:
            self.counts['rejected'] += 1
            self.diag.reject('joint_states', str(exc))
            return
        self.state_q = js.q
        stamp = msg.header.stamp
        if self.tf is not None:
            self.tf.publish(self.joint_names, js.q, stamp)
        self.pose_pub.publish(self.pose_msg(T, stamp))
        self.jac_pub.publish(jacobian_msg(J))
        self._update_trail(T[:3, 3])
        if self._marker_due(js.stamp):
            self.marker_pub.publish(self.markers_msg(frames, stamp))
        self._check_singularity(js.q, J)

    def _marker_due(self, t):
        """True when robot_markers should go out for an input stamped t (s)."""
        last = self._last_marker_stamp
        if (self.marker_rate <= 0 or last is None or t < last
                or t - last >= 1.0 / self.marker_rate - 1e-9):
            self._last_marker_stamp = t
            return True
        return False

    def pose_msg(self, T, stamp):
        """PoseStamped of a 4x4 pose in base_frame with ``stamp``."""
        return pose_stamped(T, self.base_frame, stamp)

    def _update_trail(self, p):
        if self.trail.maxlen == 0:
            return
        if self._trail_last is None or np.linalg.norm(p - self._trail_last) >= \
                self.trail_min_distance:
            self.trail.append(_point(p))
            self._trail_last = p.copy()

    def _marker(self, mid, ns, kind, stamp, rgba, sx, sy=None, sz=None):
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = self.base_frame
        m.ns = ns
        m.id = mid
        m.type = kind
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = sx
        m.scale.y = sx if sy is None else sy
        m.scale.z = sx if sz is None else sz
        m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
        return m

    def markers_msg(self, frames, stamp):
        """MarkerArray: links, joints, ee and the ee trail (see the module docstring)."""
        s = self.scale
        origins = frames[:, :3, 3]
        links = self._marker(0, 'links', Marker.LINE_STRIP, stamp, (0.2, 0.4, 0.9, 1.0), s)
        links.points = [_point(p) for p in origins]
        joints = self._marker(1, 'joints', Marker.SPHERE_LIST, stamp, (0.9, 0.6, 0.1, 1.0),
                              2 * s)
        joints.points = links.points[1:-1]
        ee = self._marker(2, 'ee', Marker.SPHERE, stamp, (0.1, 0.8, 0.2, 1.0), 2 * s)
        ee.pose.position = _point(origins[-1])
        out = [links, joints, ee]
        if len(self.trail) >= 2:
            trail = self._marker(3, 'ee_trail', Marker.LINE_STRIP, stamp, (0.8, 0.1, 0.1, 0.8),
                                 s / 2)
            trail.points = list(self.trail)
            out.append(trail)
        arr = MarkerArray()
        arr.markers = out
        return arr

    def _check_singularity(self, q, J):
        sv = np.linalg.svd(J[self.rows], compute_uv=False)
        w = float(np.prod(sv))
        if w < self.threshold:
            self.counts['singular'] += 1
            self.singular = True
            self.diag.warn('singularity', 'manipulability below threshold',
                           manipulability=f'{w:.6g}', threshold=f'{self.threshold:g}',
                           sigma_min=f'{sv[-1]:.6g}', q=np.round(q, 6).tolist())
        elif self.singular:
            self.singular = False
            self.diag.ok('singularity', 'manipulability back above threshold', log=True,
                         throttle=False, manipulability=f'{w:.6g}')


def main(args=None):
    """Run the kinematics node until Ctrl-C / SIGTERM; 2 when it cannot start."""
    return runtime.run_node(KinematicsNode, 'kinematics', args)


if __name__ == '__main__':
    raise SystemExit(main())
