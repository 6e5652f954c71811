"""Serialized (CDR) ROS messages without ROS: the planner's encoder and the readers' decoder.

Encoding: :func:`encode_joint_trajectory` writes a trajectory_msgs/JointTrajectory straight from
numpy arrays (a few vectorized assignments instead of a Python message object per point) and
:class:`CommandEncoder` fills a one-point template for the setpoint stream; ``Publisher.publish``
takes the bytes as they are. The bytes are those of the rosbags library's CDR serializer for
the same message. Decoding: :func:`decode_joint_state`, :func:`decode_joint_trajectory`,
:func:`decode_pose_stamped` and :func:`header_stamp` read what the bag tools and test clients
need from recorded or raw-subscribed messages. :func:`split_seconds` is the one conversion of
seconds to builtin_interfaces (sec, nanosec).

The format: XCDR1, as rmw_fastrtps_cpp writes it: a 4-byte encapsulation header (00 01 00 00
little endian, 00 00 00 00 big endian), then the fields in declaration order, every primitive
aligned to its size (at most 8) counted from the end of the header; a string is a uint32 length
including the terminating NUL, then the bytes and the NUL; a sequence is a uint32 count, then
the elements (aligned to their size only when there is at least one element).
"""

import struct
from collections import namedtuple

import numpy as np

from .errors import PlanningError

_HEADER = b'\x00\x01\x00\x00'
_STAMP = struct.Struct('<iI')


def split_seconds(t):
    """(sec, nanosec) of the time ``t`` in seconds: Python ints for a scalar, int64 arrays for
    an array. Nanoseconds are rounded and carried into the seconds (0.9999999999 s -> (1, 0)),
    negative times counted as builtin_interfaces does (-0.25 s -> (-1, 750000000)). Raises
    PlanningError for NaN/inf.
    """
    a = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(a)):
        bad = a if a.ndim == 0 else a[~np.isfinite(a)][0]
        raise PlanningError(f'time: not finite ({float(bad)})')
    sec = np.floor(a)
    ns = np.rint((a - sec) * 1e9).astype(np.int64)
    carry = ns >= 1_000_000_000
    sec = sec.astype(np.int64) + carry
    ns = ns - carry * 1_000_000_000
    if a.ndim == 0:
        return int(sec), int(ns)
    return sec, ns


def _align(o, a):
    return (o + a - 1) // a * a


def _string(out, o, s):
    """Append the CDR string ``s`` at offset ``o`` (4-aligned here) to ``out``; new offset."""
    b = s.encode()
    pad = _align(o, 4) - o
    out += b'\x00' * pad + (len(b) + 1).to_bytes(4, 'little') + b + b'\x00'
    return o + pad + 4 + len(b) + 1


def _head(stamp, frame_id, joint_names, N):
    """The body up to the first point: header, joint_names and the number of points."""
    head = bytearray()
    sec, nsec = stamp
    head += int(sec).to_bytes(4, 'little', signed=True) + int(nsec).to_bytes(4, 'little')
    o = _string(head, 8, frame_id)
    pad = _align(o, 4) - o
    head += b'\x00' * pad + len(joint_names).to_bytes(4, 'little')
    o += pad + 4
    for name in joint_names:
        o = _string(head, o, str(name))
    pad = _align(o, 4) - o
    head += b'\x00' * pad + N.to_bytes(4, 'little')
    return head


def _point_layout(phase, counts):
    """Layout of one point starting at ``phase`` (0 or 4 mod 8): (size, seqs, at_duration).

    seqs: for each float64 sequence (positions, velocities, accelerations, effort) the offsets
    of its count and of its first element; at_duration: the offset of time_from_start (all
    relative to the start of the point).
    """
    o = phase
    seqs = []
    for c in counts:
        o = _align(o, 4)
        at_count = o
        o += 4
        if c:
            o = _align(o, 8)
        seqs.append((at_count - phase, o - phase))
        o += 8 * c
    o = _align(o, 4)
    at_duration = o - phase
    return at_duration + 8, seqs, at_duration


def encode_joint_trajectory(joint_names, t, q, qd=None, qdd=None, stamp=(0, 0), frame_id=''):
    """Serialized JointTrajectory: ``t`` (N,) s from start, ``q``/``qd``/``qdd`` (N, n) or None.

    ``stamp``: (sec, nanosec) of the header. The values are written as given (no checks: the
    callers validate); effort is left empty, like qd/qdd when None.
    """
    t = np.asarray(t, dtype=float).ravel()
    N, n = t.size, len(joint_names)
    fields = [None if a is None else np.asarray(a, dtype=float).reshape(N, n)
              for a in (q, qd, qdd)] + [None]
    counts = [0 if a is None else n for a in fields]
    head = _head(stamp, frame_id, joint_names, N)
    o = len(head)
    # each point starts 4-aligned, at 0 or 4 mod 8; the phase of the next follows from the size
    # of this one, so the phases repeat with period 1 or 2 after the first point
    lay = {p: _point_layout(p, counts) for p in (0, 4)}
    p0 = o % 8
    p1 = (p0 + lay[p0][0]) % 8
    p2 = (p1 + lay[p1][0]) % 8
    phase = np.empty(N, dtype=np.int64)
    phase[:1] = p0
    phase[1::2] = p1
    phase[2::2] = p2
    size = np.where(phase == 0, lay[0][0], lay[4][0])
    start = o + np.concatenate([[0], np.cumsum(size[:-1])]) if N else np.zeros(0, np.int64)
    total = o + int(size.sum())
    # payload at an 8-aligned address so that float64 / uint32 views cover it
    raw = np.zeros(8 + _align(total, 8), dtype=np.uint8)
    raw[4:8] = np.frombuffer(_HEADER, dtype=np.uint8)
    body = raw[8:]
    body[:o] = np.frombuffer(bytes(head), dtype=np.uint8)
    u32, f64 = body.view('<u4'), body.view('<f8')
    is0 = phase == 0
    for k, a in enumerate(fields):
        c0, d0 = lay[0][1][k]
        c4, d4 = lay[4][1][k]
        u32[(start + np.where(is0, c0, c4)) // 4] = counts[k]
        if a is not None and n:
            first = (start + np.where(is0, d0, d4)) // 8
            f64[first[:, None] + np.arange(n)] = a
    if N:
        at = (start + np.where(is0, lay[0][2], lay[4][2])) // 4
        ts, ns = split_seconds(t)
        u32[at] = ts.astype('<i4').view('<u4')
        u32[at + 1] = ns.astype('<u4')
    return raw[4:8 + total].tobytes()


class CommandEncoder:
    """Serialized single-point JointTrajectory (the planner's ``joint_command``) for fixed
    joint names: a template message with the values written in place, a few microseconds per
    command instead of the tens that the general encoder's numpy calls cost for one point.

    ``encode(q, qd, qdd, stamp)`` gives the bytes of :func:`encode_joint_trajectory` with
    ``t = [0]`` and the same arguments (qd/qdd None when the encoder was made without them).
    """

    def __init__(self, joint_names, velocities=True, accelerations=True):
        n = len(joint_names)
        zero = np.zeros((1, n))
        self._template = encode_joint_trajectory(
            joint_names, [0.0], zero, zero if velocities else None,
            zero if accelerations else None)
        o = len(_head((0, 0), '', joint_names, 1))
        counts = [n, n if velocities else 0, n if accelerations else 0, 0]
        _, seqs, _ = _point_layout(o % 8, counts)
        # byte offsets (after the 4-byte encapsulation header) of q, qd, qdd in the point
        self._at = [(k, 4 + o + seqs[k][1]) for k in range(3) if counts[k]]
        self._fmt = struct.Struct(f'<{n}d')

    def encode(self, q, qd=None, qdd=None, stamp=(0, 0)):
        """Bytes of the one-point JointTrajectory (time_from_start 0) with these values."""
        buf = bytearray(self._template)
        _STAMP.pack_into(buf, 4, *stamp)
        values = (q, qd, qdd)
        for k, at in self._at:
            self._fmt.pack_into(buf, at, *values[k])
        return bytes(buf)



# -- decoding ---------------------------------------------------------------------------------
JointStateData = namedtuple('JointStateData', 'stamp frame_id name position velocity effort')
JointStateData.__doc__ = ('A decoded sensor_msgs/JointState: stamp in seconds, name a list, '
                          'position/velocity/effort float arrays (empty when not given).')

TrajectoryPointData = namedtuple('TrajectoryPointData',
                                 'positions velocities accelerations effort time_from_start')
TrajectoryPointData.__doc__ = ('A decoded trajectory_msgs/JointTrajectoryPoint: float arrays '
                               '(empty when not given), time_from_start in seconds.')

JointTrajectoryData = namedtuple('JointTrajectoryData', 'stamp frame_id joint_names points')
JointTrajectoryData.__doc__ = ('A decoded trajectory_msgs/JointTrajectory: stamp in seconds, '
                               'joint_names a list, points a list of TrajectoryPointData.')

PoseStampedData = namedtuple('PoseStampedData', 'stamp frame_id position orientation')
PoseStampedData.__doc__ = ('A decoded geometry_msgs/PoseStamped: stamp in seconds, position '
                           '(3,) and orientation x y z w (4,) float arrays.')


class CdrReader:
    """Sequential reader of one serialized message (either byte order), fields in order."""

    def __init__(self, data):
        self.buf = memoryview(data)
        if len(self.buf) < 4:
            raise ValueError(f'CDR message of {len(self.buf)} bytes: shorter than its header')
        self.end = '<' if self.buf[1] & 1 else '>'
        self._u32 = struct.Struct(self.end + 'I')
        self._i32 = struct.Struct(self.end + 'i')
        self.pos = 4                                 # after the encapsulation header

    def _align(self, n):
        self.pos += -(self.pos - 4) % n

    def u32(self):
        """The next uint32."""
        self._align(4)
        v = self._u32.unpack_from(self.buf, self.pos)[0]
        self.pos += 4
        return v

    def i32(self):
        """The next int32."""
        self._align(4)
        v = self._i32.unpack_from(self.buf, self.pos)[0]
        self.pos += 4
        return v

    def time(self):
        """The next builtin_interfaces Time or Duration (int32 sec, uint32 nanosec), seconds."""
        sec = self.i32()
        return sec + self.u32() * 1e-9

    def string(self):
        """The next string (UTF-8; undecodable bytes replaced)."""
        n = self.u32()
        s = bytes(self.buf[self.pos:self.pos + n]).rstrip(b'\0').decode('utf-8', 'replace')
        self.pos += n
        return s

    def strings(self):
        """The next sequence of strings, as a list."""
        return [self.string() for _ in range(self.u32())]

    def f64(self, count):
        """The next ``count`` float64 values (a fixed-size array) as a float array."""
        if count:
            self._align(8)
        v = np.frombuffer(self.buf, dtype=self.end + 'f8', count=count, offset=self.pos)
        self.pos += 8 * count
        return v.astype(float)

    def f64seq(self):
        """The next float64 sequence as a float array."""
        return self.f64(self.u32())

    def header(self):
        """The next std_msgs/Header: (stamp s, frame_id)."""
        return self.time(), self.string()


def header_stamp(data):
    """The header stamp (s) of a serialized message whose first field is a std_msgs/Header."""
    return CdrReader(data).time()


def decode_joint_state(data):
    """:data:`JointStateData` of a serialized sensor_msgs/JointState."""
    r = CdrReader(data)
    stamp, frame_id = r.header()
    names = r.strings()
    return JointStateData(stamp, frame_id, names, r.f64seq(), r.f64seq(), r.f64seq())


def decode_joint_trajectory(data):
    """:data:`JointTrajectoryData` of a serialized trajectory_msgs/JointTrajectory."""
    r = CdrReader(data)
    stamp, frame_id = r.header()
    names = r.strings()
    points = [TrajectoryPointData(r.f64seq(), r.f64seq(), r.f64seq(), r.f64seq(), r.time())
              for _ in range(r.u32())]
    return JointTrajectoryData(stamp, frame_id, names, points)


def decode_pose_stamped(data):
    """:data:`PoseStampedData` of a serialized geometry_msgs/PoseStamped."""
    r = CdrReader(data)
    stamp, frame_id = r.header()
    return PoseStampedData(stamp, frame_id, r.f64(3), r.f64(4))


def decode_controller_state(data):
    """The reference of a serialized control_msgs/JointTrajectoryControllerState, as a
    :data:`JointTrajectoryData` with that one point (header, joint_names, reference; the rest of
    the message is not read)."""
    r = CdrReader(data)
    stamp, frame_id = r.header()
    names = r.strings()
    point = TrajectoryPointData(r.f64seq(), r.f64seq(), r.f64seq(), r.f64seq(), r.time())
    return JointTrajectoryData(stamp, frame_id, names, [point])


DiagnosticStatusData = namedtuple('DiagnosticStatusData', 'level name message hardware_id values')
DiagnosticStatusData.__doc__ = ('One diagnostic_msgs/DiagnosticStatus, its values as a '
                                '{key: value} dict.')


def decode_diagnostics(data):
    """(stamp s, [:data:`DiagnosticStatusData`]) of a serialized diagnostic_msgs/DiagnosticArray."""
    r = CdrReader(data)
    stamp, _ = r.header()
    out = []
    for _ in range(r.u32()):
        level = r.buf[r.pos]
        r.pos += 1
        name, message, hardware_id = r.string(), r.string(), r.string()
        values = {}
        for _ in range(r.u32()):
            key = r.string()
            values[key] = r.string()
        out.append(DiagnosticStatusData(level, name, message, hardware_id, values))
    return stamp, out
