"""The planner's input topics taken serialized: sizes checked on the bytes, then deserialized.

rclpy deserializes a typed subscription's message in the executor thread before the callback
runs, whatever its size (100k waypoints: about 1 s). The planner therefore subscribes its input
topics raw (the CDR bytes) through :func:`subscribe`, and :class:`Inbound` refuses, before any
deserialization and in time independent of the message's size, a message that

- is larger than its byte limit (:func:`max_bytes`: the largest message of the documented
  limits below on that topic),
- carries more than :data:`MAX_NAMES` joint names, a name or a header ``frame_id`` longer than
  :data:`MAX_STRING` bytes, or more points (``waypoints``) or poses (``ee_path``) than the
  planner's ``max_points``,
- or is not a valid serialized message of the topic's type (garbage bytes).

The refusal is one line: what was wrong, the limit and that the message was not read. Only then
is the message deserialized and handed to the field checks of :mod:`.convert`.
"""

import struct
from collections import namedtuple

from control_msgs.msg import JointTrajectoryControllerState
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..cdr import CdrReader
from ..errors import PlanningError

#: Joint names in one message, and values in one of its arrays (position, velocities, ...).
MAX_NAMES = 64
#: Bytes of one string in a message (a joint name, a header frame_id), the terminator included.
MAX_STRING = 256

_STRING = 4 + MAX_STRING + 3                 # length, bytes, padding to the next field
_HEADER = 8 + _STRING                        # stamp, frame_id
_NAMES = 4 + MAX_NAMES * _STRING             # string[] of at most MAX_NAMES names
_F64SEQ = 8 + 8 * MAX_NAMES                  # float64[]: length, padding to 8, values
_POINT = 4 * _F64SEQ + 8                     # JointTrajectoryPoint: 4 arrays, time_from_start
_POSE_STAMPED = _HEADER + 4 + 7 * 8          # header, padding to 8, position, orientation
# MultiDOFJointTrajectoryPoint: transforms (7 f64), velocities, accelerations (twists: 6 f64)
_MULTI_POINT = 3 * 8 + MAX_NAMES * (7 + 6 + 6) * 8 + 8
_CDR = 4                                     # the encapsulation header

Topic = namedtuple('Topic', 'msg_type per_point counts')
Topic.__doc__ = """One input topic: its message type, the bytes of one point (0: no points) and
what :meth:`Inbound.check` peeks: 'names' (header, names), 'points' (header, names, point count)
or 'poses' (header, pose count)."""

#: The planner's input topics (by role; the topic names may be remapped).
TOPICS = {
    'goal': Topic(JointState, 0, 'names'),
    'joint_states': Topic(JointState, 0, 'names'),
    'waypoints': Topic(JointTrajectory, _POINT, 'points'),
    'ee_goal': Topic(PoseStamped, 0, 'header'),
    'ee_path': Topic(Path, _POSE_STAMPED, 'poses'),
    'controller_state': Topic(JointTrajectoryControllerState, 0, 'names'),
}
_FIXED = {
    'goal': _HEADER + _NAMES + 3 * _F64SEQ,
    'joint_states': _HEADER + _NAMES + 3 * _F64SEQ,
    'waypoints': _HEADER + _NAMES + 4,
    'ee_goal': _POSE_STAMPED,
    'ee_path': _HEADER + 4,
    # joint_names, reference, feedback, error, output, multi_dof_joint_names, 4 multi-DOF points
    'controller_state': _HEADER + 2 * _NAMES + 4 * _POINT + 4 * _MULTI_POINT,
}


def max_bytes(what, max_points):
    """Largest serialized message accepted on input topic ``what`` (bytes), for at most
    ``max_points`` points or poses: every string :data:`MAX_STRING` bytes, every name list and
    array :data:`MAX_NAMES` long, CDR alignment included."""
    return _CDR + _FIXED[what] + TOPICS[what].per_point * max_points


class Inbound:
    """Checks and deserializes the planner's input messages; ``max_points()`` gives the current
    limit on points and poses (the parameter, which may change)."""

    def __init__(self, max_points):
        self.max_points = max_points

    def check(self, what, data):
        """Refuse (PlanningError, one line) serialized ``data`` on ``what`` that is over a
        limit; reads at most the header, MAX_NAMES names and a count."""
        limit = max_bytes(what, self.max_points())
        if len(data) > limit:
            raise PlanningError(f'{what}: message of {len(data):,} bytes, more than the limit '
                                f'of {limit:,} bytes (max_points {self.max_points()}, '
                                f'{MAX_NAMES} names of {MAX_STRING} bytes); not read')
        kind = TOPICS[what].counts
        try:
            r = CdrReader(data)
            r.time()
            self._string(r, what, 'header.frame_id')
            if kind == 'poses':
                self._count(r.u32(), what, 'poses', self.max_points(), 'max_points')
                return
            if kind == 'header':
                return
            names = self._count(r.u32(), what, 'names', MAX_NAMES, 'MAX_NAMES')
            for _ in range(names):
                self._string(r, what, 'name')
            if kind == 'points':
                self._count(r.u32(), what, 'points', self.max_points(), 'max_points')
        except (ValueError, IndexError, struct.error) as exc:
            raise PlanningError(f'{what}: not a valid serialized message ({len(data):,} '
                                f'bytes: {exc}); not read') from None

    @staticmethod
    def _count(n, what, field, most, name):
        if n > most:
            raise PlanningError(f'{what}: {n:,} {field}, more than the maximum of {most} '
                                f'({name}); not read')
        return n

    @staticmethod
    def _string(r, what, field):
        n = r.u32()
        if n > MAX_STRING:
            raise PlanningError(f'{what}: a {field} of {n:,} bytes, more than MAX_STRING '
                                f'({MAX_STRING}); not read')
        if r.pos + n > len(r.buf):
            raise ValueError(f'a {field} runs past the end')
        r.pos += n

    def decode(self, what, data):
        """The message of serialized ``data`` on ``what``, after :meth:`check`."""
        self.check(what, data)
        try:
            return deserialize_message(data, TOPICS[what].msg_type)
        except Exception as exc:   # noqa: BLE001 - rclpy raises several types for bad bytes
            text = str(exc).splitlines()[0][:80] if str(exc) else type(exc).__name__
            raise PlanningError(f'{what}: not a valid serialized message ({len(data):,} bytes: '
                                f'{text}); not read') from None


def subscribe(node, inbound, what, topic, callback, qos, reject):
    """A raw subscription of ``topic`` (input role ``what``): each message is checked and
    deserialized by ``inbound`` and passed to ``callback(msg)``; a refusal goes to
    ``reject(what, reason)``. The callback takes the bytes only (a raw subscription whose
    callback also takes the message info fails in the Jazzy wheels' EventsExecutor)."""
    def on_bytes(data):
        try:
            msg = inbound.decode(what, data)
        except PlanningError as exc:
            reject(what, str(exc))
            return
        callback(msg)
    return node.create_subscription(TOPICS[what].msg_type, topic, on_bytes, qos, raw=True)
