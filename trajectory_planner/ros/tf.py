"""``/tf`` and ``/tf_static`` (tf2_msgs/msg/TFMessage) of a robot, as robot_state_publisher
publishes them: every link frame of its URDF (:class:`~trajectory_planner.kinematics.frames.
FrameTree`), the fixed joints once on ``/tf_static`` (reliable, transient local, depth 1, so
late subscribers get them), the movable joints on ``/tf`` for every JointState, stamped with its
stamp.
"""

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from ..kinematics.rotations import quaternion_from_matrix

#: QoS of /tf_static: robot_state_publisher's (tf2_ros StaticTransformBroadcaster's)
STATIC_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        reliability=ReliabilityPolicy.RELIABLE)
#: QoS of /tf: tf2_ros TransformBroadcaster's (reliable, volatile, keep last 100)
DYNAMIC_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def tf_message(parents, children, T, stamp):
    """TFMessage of transforms ``T`` (k, 4, 4) of ``children[i]`` in ``parents[i]``, all stamped
    ``stamp`` (builtin_interfaces/Time)."""
    T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
    quat = quaternion_from_matrix(T).tolist() if T.shape[0] else []
    xyz = T[:, :3, 3].tolist()
    out = []
    for parent, child, p, qq in zip(parents, children, xyz, quat):
        ts = TransformStamped()
        ts.header.stamp = stamp
        ts.header.frame_id = parent
        ts.child_frame_id = child
        tr, rot = ts.transform.translation, ts.transform.rotation
        tr.x, tr.y, tr.z = p
        rot.x, rot.y, rot.z, rot.w = qq
        out.append(ts)
    return TFMessage(transforms=out)


class TfPublisher:
    """Publishes a :class:`FrameTree` on ``node``: :meth:`publish_static` once, :meth:`publish`
    per JointState."""

    def __init__(self, node, tree):
        self.node = node
        self.tree = tree
        self.static_pub = node.create_publisher(TFMessage, '/tf_static', STATIC_QOS)
        self.pub = node.create_publisher(TFMessage, '/tf', DYNAMIC_QOS)

    def publish_static(self, stamp):
        """The fixed joints on /tf_static, stamped ``stamp``."""
        parents, children, T = zip(*self.tree.static) if self.tree.static else ((), (), [])
        self.static_pub.publish(tf_message(parents, children, np.array(T), stamp))

    def publish(self, names, q, stamp):
        """The movable joints whose positions (or mimic sources) are in ``names`` / ``q`` on /tf,
        stamped ``stamp``; nothing when none is."""
        index, T = self.tree.moving(names, q)
        if index.size == 0:
            return
        tree = self.tree
        self.pub.publish(tf_message([tree.parents[k] for k in index],
                                    [tree.children[k] for k in index], T, stamp))

    def destroy(self):
        """Destroy both publishers."""
        self.node.destroy_publisher(self.pub)
        self.node.destroy_publisher(self.static_pub)
