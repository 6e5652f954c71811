"""Rotations and elementary transforms: 4x4 homogeneous matrices, DH link transforms, URDF
``rpy``, quaternions ``(x, y, z, w)``, rotation vectors and the exponential map of so(3).

Angles in radians, lengths in metres. The functions that take a rotation accept a 3x3 matrix or
the rotation part of a 4x4 transform; those marked so also take a batch (leading axis N).
"""

import math

import numpy as np

__all__ = ['rot_x', 'rot_z', 'trans', 'rpy_matrix', 'xyz_rpy', 'dh_modified', 'dh_standard',
           'quaternion_from_matrix', 'matrix_from_quaternion', 'rotation_vector', 'expm_so3',
           'planar_angle']


def rot_x(a):
    """4x4 rotation about x by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(a):
    """4x4 rotation about z by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x=0.0, y=0.0, z=0.0):
    """4x4 translation."""
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def rpy_matrix(roll, pitch, yaw):
    """3x3 rotation of URDF ``rpy``: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (fixed axes x, y, z)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def rpy_from_matrix(R):
    """URDF ``rpy`` (roll, pitch, yaw) of a 3x3 rotation: the inverse of :func:`rpy_matrix`.

    At pitch = +-pi/2 (gimbal lock) roll is 0 and yaw takes the whole rotation about z.
    """
    R = np.asarray(R, dtype=float)
    cp = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cp)
    if cp > 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])


def xyz_rpy(xyz, rpy):
    """4x4 transform of a URDF ``<origin xyz rpy>``."""
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(*rpy)
    t[:3, 3] = xyz
    return t


def dh_modified(alpha, a, theta, d):
    """Craig's link transform ``Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``."""
    return rot_x(alpha) @ trans(x=a) @ rot_z(theta) @ trans(z=d)


def dh_standard(theta, d, a, alpha):
    """Standard DH link transform ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``."""
    return rot_z(theta) @ trans(z=d) @ trans(x=a) @ rot_x(alpha)


def quaternion_from_matrix(T):
    """Unit quaternion ``(x, y, z, w)`` of the rotation part of a 3x3 or 4x4 matrix, w >= 0;
    of a batch (N, 3, 3) or (N, 4, 4) -> (N, 4)."""
    m = np.asarray(T, dtype=float)
    if m.ndim > 2:
        return _quaternions(m)
    r00, r01, r02 = m[0, 0], m[0, 1], m[0, 2]
    r10, r11, r12 = m[1, 0], m[1, 1], m[1, 2]
    r20, r21, r22 = m[2, 0], m[2, 1], m[2, 2]
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s)
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = (0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s)
    elif r11 >= r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = ((r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = ((r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s)
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def _quaternions(m):
    """:func:`quaternion_from_matrix` of a batch (N, 3|4, 3|4), the same case split, vectorized."""
    R = m[..., :3, :3]
    d0, d1, d2 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # the four candidates 4 x^2, 4 y^2, 4 z^2, 4 w^2 (scaled): the largest is the stable one
    big = np.stack([1.0 + d0 - d1 - d2, 1.0 + d1 - d0 - d2, 1.0 + d2 - d0 - d1,
                    1.0 + d0 + d1 + d2], axis=-1)
    case = np.where(big[..., 3] > 1.0, 3, np.where((d0 >= d1) & (d0 >= d2), 0,
                                                     np.where(d1 >= d2, 1, 2)))
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(big, case[..., None], -1)[..., 0], 1e-300))
    a, b, c = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    e, f, g = R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1]
    rows = np.stack([np.stack([0.25 * s, e / s, f / s, a / s], -1),
                     np.stack([e / s, 0.25 * s, g / s, b / s], -1),
                     np.stack([f / s, g / s, 0.25 * s, c / s], -1),
                     np.stack([a / s, b / s, c / s, 0.25 * s], -1)], -2)
    q = np.take_along_axis(rows, case[..., None, None], -2)[..., 0, :]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:] < 0, -q, q)


def matrix_from_quaternion(q):
    """3x3 rotation matrix of a quaternion ``(x, y, z, w)`` (normalized first; any sign)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_vector(R):
    """Rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix (3, 3) or of a batch
    (N, 3, 3) -> (3,) or (N, 3); the inverse of :func:`expm_so3`.

    Near pi the axis comes from the symmetric part ((R + R^T)/2 ~ u u^T there), its sign from the
    skew part, so the result stays continuous up to the half turn.
    """
    R = np.asarray(R, dtype=float)
    if R.ndim > 2:
        return _rotation_vectors(R)
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin(th) u
    c = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    th = math.acos(c)
    if th < 1e-7:
        return v
    if th < math.pi - 1e-4:
        return (th / math.sin(th)) * v
    # near pi: R ~ 2 u u^T - I, so (R + I) / 2 ~ u u^T; take its largest column
    B = 0.5 * (R + R.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    u = B[:, k] / math.sqrt(max(B[k, k], 1e-300))
    u /= np.linalg.norm(u)
    if np.dot(u, v) < 0:
        u = -u
    return th * u


def _rotation_vectors(R):
    """:func:`rotation_vector` of a batch (N, 3, 3), the same case split, vectorized."""
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                        R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    c = np.clip(0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    th = np.arccos(c)
    out = v.copy()
    mid = (th >= 1e-7) & (th < math.pi - 1e-4)
    out[mid] *= (th[mid] / np.sin(th[mid]))[:, None]
    near = th >= math.pi - 1e-4
    if near.any():
        Rn, cn = R[near], c[near]
        B = 0.5 * (Rn + np.swapaxes(Rn, -1, -2)) - cn[:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        idx = np.arange(k.size)
        u = B[idx, :, k] / np.sqrt(np.maximum(B[idx, k, k], 1e-300))[:, None]
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        u[np.einsum('ni,ni->n', u, v[near]) < 0] *= -1.0
        out[near] = th[near][:, None] * u
    return out


def expm_so3(w):
    """Rotation matrix exp([w]x) of a rotation vector w (3,) -> (3, 3), or of a batch (N, 3) ->
    (N, 3, 3) (Rodrigues' formula)."""
    w = np.asarray(w, dtype=float)
    if w.ndim == 1:
        return expm_so3(w[None])[0]
    th = np.linalg.norm(w, axis=1)
    small = th < 1e-12
    k = w / np.where(small, 1.0, th)[:, None]
    K = np.zeros((w.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(th)[:, None, None], (1 - np.cos(th))[:, None, None]
    return np.eye(3) + s * K + c * (K @ K)


def planar_angle(T):
    """Angle phi (rad) of the x axis of rotation(s) T (..., 3, 3) or (..., 4, 4) in the base xy
    plane: the orientation coordinate of planar arms."""
    T = np.asarray(T, dtype=float)
    return np.arctan2(T[..., 1, 0], T[..., 0, 0])
