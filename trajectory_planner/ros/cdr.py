"""Serialized (CDR) trajectory_msgs/JointTrajectory straight from numpy arrays.

The planner publishes long plans; building a Python message object per point and letting rclpy
convert and serialize it costs about 3 us per point (a 1600-point plan: 5 ms). This writes the
serialized message with a few vectorized numpy assignments, and ``Publisher.publish`` accepts
the bytes as they are. The bytes are those of the rosbags library's CDR serializer for the same
message (tested byte for byte) and decode with rclpy to the same message; rclpy's own
``serialize_message`` differs only in what it leaves in the padding and after the end.

The format: XCDR1 little endian, as rmw_fastrtps_cpp writes it: a 4-byte encapsulation header
(00 01 00 00), then the fields in declaration order, every primitive aligned to its size
(at most 8) counted from the end of the header; a string is a uint32 length including the
terminating NUL, then the bytes and the NUL; a sequence is a uint32 count, then the elements
(aligned to their size only when there is at least one element).
"""

import struct

import numpy as np

_HEADER = b'\x00\x01\x00\x00'


def split_seconds(t):
    """(sec, nanosec) int64 arrays of the times t (s): nanoseconds rounded, carried into the
    seconds (0.9999999999 s -> (1, 0)), negative times as builtin_interfaces counts them
    (-0.25 s -> (-1, 750000000))."""
    sec = np.floor(t)
    ns = np.rint((t - sec) * 1e9).astype(np.int64)
    carry = ns >= 1_000_000_000
    sec = sec.astype(np.int64) + carry
    ns[carry] -= 1_000_000_000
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


_STAMP = struct.Struct('<iI')
