"""Serial kinematic chains: DH and URDF loaders, FK, Jacobian, singularities and IK.

A chain is a sequence of fixed transforms and joint motions (revolute or prismatic about/along
any axis). Loaders build one from a modified DH table (Craig: ``alpha_{i-1}, a_{i-1}, d_i,
theta_i``), a standard DH table (``theta_i, d_i, a_i, alpha_i``) or a URDF serial chain.

Conventions: lengths in metres, angles in radians, transforms are 4x4 homogeneous matrices of a
frame in the base frame, quaternions are ``(x, y, z, w)``. The geometric Jacobian is 6 x n with
rows ``vx vy vz wx wy wz`` (tool-frame origin velocity and angular velocity, both in the base
frame).

Speed: each joint axis is rotated onto its local z so that every joint motion is ``Rz(q)`` or
``Tz(q)``; all fixed transforms between joints are multiplied out once, and a straight-line Python
function is generated per robot with zero/one entries folded away. The same code runs on floats
(``math``, one configuration: a few microseconds) and on numpy columns (``N`` configurations at
once: no Python loop over ``N``).
"""

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import yaml

from .errors import KinematicsError

ROBOTS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'robots')

#: Default relative tolerance of the ``singular`` flag: singular when
#: ``sigma_min <= SINGULAR_TOL * sigma_max`` (condition number >= 1e6).
SINGULAR_TOL = 1e-6

#: Rows per vectorized block in the batch functions (keeps temporaries in cache).
BATCH_BLOCK = 4096

_SNAP = 1e-13
_PLANAR_ROWS = (0, 1, 5)


# --------------------------------------------------------------------------------------------
# elementary transforms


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
    """Unit quaternion ``(x, y, z, w)`` of the rotation part of a 3x3 or 4x4 matrix, w >= 0."""
    m = np.asarray(T, dtype=float)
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


def rotation_vector(R):
    """Rotation vector (axis * angle, angle in [0, pi]) of a 3x3 rotation matrix."""
    R = np.asarray(R, dtype=float)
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


def _snap(m):
    m = np.array(m, dtype=float)
    m[np.abs(m) < _SNAP] = 0.0
    m[np.abs(m - 1.0) < _SNAP] = 1.0
    m[np.abs(m + 1.0) < _SNAP] = -1.0
    return m


def _z_to_axis(u):
    """Rotation (4x4) whose z column is the unit vector u."""
    u = np.asarray(u, dtype=float)
    if np.allclose(u, (0, 0, 1), atol=1e-12):
        return np.eye(4)
    if np.allclose(u, (0, 0, -1), atol=1e-12):
        return np.diag([1.0, -1.0, -1.0, 1.0])
    k = np.cross((0.0, 0.0, 1.0), u)
    s = np.linalg.norm(k)
    k /= s
    th = math.atan2(s, u[2])
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R = np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * (K @ K)
    A = np.eye(4)
    A[:3, :3] = R
    return _snap(A)


# --------------------------------------------------------------------------------------------
# code generation: polynomials in named variables with float coefficients


class _Gen:
    """Straight-line code emitter; expressions are dicts {monomial (tuple of names): coef}."""

    def __init__(self):
        self.lines = []
        self.count = 0

    @staticmethod
    def const(c):
        return {(): float(c)} if c != 0.0 else {}

    @staticmethod
    def var(name):
        return {(name,): 1.0}

    @staticmethod
    def add(*polys):
        out = {}
        for p in polys:
            for k, v in p.items():
                out[k] = out.get(k, 0.0) + v
        return {k: v for k, v in out.items() if v != 0.0}

    @staticmethod
    def scale(p, c):
        c = float(c)
        return {k: v * c for k, v in p.items()} if c != 0.0 else {}

    @staticmethod
    def mul(a, b):
        out = {}
        for ka, va in a.items():
            for kb, vb in b.items():
                k = tuple(sorted(ka + kb))
                out[k] = out.get(k, 0.0) + va * vb
        return {k: v for k, v in out.items() if v != 0.0}

    @staticmethod
    def expr(p):
        if not p:
            return '0.0'
        terms = []
        for mono, c in p.items():
            c = float(c)
            if not mono:
                terms.append(repr(c))
                continue
            prod = '*'.join(mono)
            if c == 1.0:
                terms.append(prod)
            elif c == -1.0:
                terms.append('-' + prod)
            else:
                terms.append(f'{c!r}*{prod}')
        s = ' + '.join(terms).replace('+ -', '- ')
        return s

    def mat(self, p):
        """Materialize p into a temporary unless it is 0, a constant or +-one variable."""
        if len(p) == 0:
            return p
        if len(p) == 1:
            (mono, c), = p.items()
            if not mono or (len(mono) == 1 and abs(c) == 1.0):
                return p
        name = f't{self.count}'
        self.count += 1
        self.lines.append(f'{name} = {self.expr(p)}')
        return self.var(name)

    def times_const(self, M, F):
        """M (3x4 symbolic, homogeneous) @ F (4x4 constant)."""
        out = [[None] * 4 for _ in range(3)]
        for r in range(3):
            for c in range(4):
                terms = [self.scale(M[r][j], F[j, c]) for j in range(3)]
                if c == 3:
                    terms.append(M[r][3])
                out[r][c] = self.mat(self.add(*terms))
        return out


def _generate(pres, types, post, tool):
    """Generate the body of FK/Jacobian code; returns (lines, T, frames, J) symbolic."""
    g = _Gen()
    n = len(types)
    M = [[g.const(v) for v in row] for row in np.eye(4)[:3]]
    frames, axes, origins = [], [], []
    for i in range(n):
        M = g.times_const(M, pres[i])
        if types[i] == 'prismatic':
            qi = g.var(f'q{i}')
            for r in range(3):
                M[r][3] = g.mat(g.add(M[r][3], g.mul(qi, M[r][2])))
        else:
            g.lines.append(f'c{i} = cos(q{i})')
            g.lines.append(f's{i} = sin(q{i})')
            C, S = g.var(f'c{i}'), g.var(f's{i}')
            for r in range(3):
                x, y = M[r][0], M[r][1]
                M[r][0] = g.mat(g.add(g.mul(C, x), g.mul(S, y)))
                M[r][1] = g.mat(g.add(g.mul(C, y), g.scale(g.mul(S, x), -1.0)))
        axes.append([M[r][2] for r in range(3)])
        origins.append([M[r][3] for r in range(3)])
        frames.append((M, post[i]))
    T = g.times_const(M, tool)
    g.n_fk_lines = len(g.lines)
    pe = [T[r][3] for r in range(3)]
    J = [[None] * n for _ in range(6)]
    for i in range(n):
        z = axes[i]
        if types[i] == 'prismatic':
            for r in range(3):
                J[r][i] = z[r]
                J[r + 3][i] = {}
            continue
        d = [g.mat(g.add(pe[r], g.scale(origins[i][r], -1.0))) for r in range(3)]
        cr = [g.add(g.mul(z[1], d[2]), g.scale(g.mul(z[2], d[1]), -1.0)),
              g.add(g.mul(z[2], d[0]), g.scale(g.mul(z[0], d[2]), -1.0)),
              g.add(g.mul(z[0], d[1]), g.scale(g.mul(z[1], d[0]), -1.0))]
        for r in range(3):
            J[r][i] = cr[r]
            J[r + 3][i] = z[r]
    return g, T, frames, J


def _compile(pres, types, post, tool):
    """Build the scalar and batch FK / FK+Jacobian / frames functions of a chain."""
    n = len(types)
    g, T, frames, J = _generate(pres, types, post, tool)
    body = g.lines
    body_fk = g.lines[:g.n_fk_lines]
    ex = _Gen.expr
    t_entries = [ex(T[r][c]) for r in range(3) for c in range(4)]
    j_entries = [ex(J[r][i]) for r in range(6) for i in range(n)]
    # frames: each link frame = canonical frame @ post (constant), computed after the body
    g2 = _Gen()
    g2.count = g.count
    frame_entries = []
    for M, P in frames:
        F = g2.times_const(M, P)
        frame_entries.append([ex(F[r][c]) for r in range(3) for c in range(4)])
    qs = ', '.join(f'q{i}' for i in range(n)) + (',' if n == 1 else '')
    src = []
    ind = '    '
    tail16 = ['0.0', '0.0', '0.0', '1.0']
    # scalar
    src.append('def fk(q):')
    src.append(f'{ind}{qs} = q')
    src += [ind + s for s in body_fk]
    src.append(f'{ind}return ({", ".join(t_entries + tail16)})')
    src.append('def fkj(q):')
    src.append(f'{ind}{qs} = q')
    src += [ind + s for s in body]
    src.append(f'{ind}return ({", ".join(t_entries + tail16 + j_entries)})')
    src.append('def frames(q):')
    src.append(f'{ind}{qs} = q')
    src += [ind + s for s in body_fk + g2.lines]
    allf = []
    for fe in frame_entries:
        allf += fe + tail16
    src.append(f'{ind}return ({", ".join(allf + t_entries + tail16)},)')
    # batch
    for name, what in (('fk_b', 'T'), ('fkj_b', 'TJ'), ('frames_b', 'F')):
        args = {'T': 'Q, T', 'TJ': 'Q, T, J', 'F': 'Q, F'}[what]
        src.append(f'def {name}({args}):')
        src.append(f'{ind}{qs} = ascontiguousarray(Q.T)')
        src += [ind + s for s in (body if what == 'TJ' else body_fk)]
        if what == 'F':
            src += [ind + s for s in g2.lines]
            for k, fe in enumerate(frame_entries + [t_entries]):
                for e, v in enumerate(fe):
                    src.append(f'{ind}F[:, {k}, {e // 4}, {e % 4}] = {v}')
            continue
        for e, v in enumerate(t_entries):
            src.append(f'{ind}T[:, {e // 4}, {e % 4}] = {v}')
        if what == 'TJ':
            for e, v in enumerate(j_entries):
                src.append(f'{ind}J[:, {e // n}, {e % n}] = {v}')
    code = '\n'.join(src) + '\n'
    scalar_ns = {'cos': math.cos, 'sin': math.sin}
    batch_ns = {'cos': np.cos, 'sin': np.sin, 'ascontiguousarray': np.ascontiguousarray}
    exec(compile(code, '<kinematics-generated>', 'exec'), scalar_ns)  # noqa: S102
    exec(compile(code, '<kinematics-generated>', 'exec'), batch_ns)  # noqa: S102
    return scalar_ns, batch_ns, code


# --------------------------------------------------------------------------------------------
# results


class Limits:
    """Joint limits: ``position`` (n, 2) [lower, upper], ``velocity`` (n,), ``acceleration`` (n,).

    Units rad, rad/s, rad/s^2 (m, m/s, m/s^2 for prismatic joints). ``inf`` means not limited
    (continuous joints; limits a file does not give).
    """

    def __init__(self, position, velocity, acceleration):
        self.position = np.asarray(position, dtype=float).reshape(-1, 2)
        self.velocity = np.asarray(velocity, dtype=float).reshape(-1)
        self.acceleration = np.asarray(acceleration, dtype=float).reshape(-1)

    def __repr__(self):
        return (f'Limits(position={self.position.tolist()}, velocity={self.velocity.tolist()}, '
                f'acceleration={self.acceleration.tolist()})')


class Singularity:
    """Singularity measures of the task Jacobian ``Jt`` (rows ``rows`` of the geometric one).

    - ``manipulability``: Yoshikawa ``sqrt(det(Jt Jt^T))`` (product of the singular values;
      ``sqrt(det(Jt^T Jt))`` when there are fewer joints than rows),
    - ``condition``: ``sigma_max / sigma_min`` (``inf`` when ``sigma_min`` is 0),
    - ``sigma_min`` and ``lost_direction``: the smallest singular value and its left singular
      vector, i.e. the task-space direction (in ``rows``) that the arm moves worst or not at all,
    - ``singular``: ``sigma_min <= tol * sigma_max`` (``tol`` defaults to ``SINGULAR_TOL``).
    """

    def __init__(self, manipulability, condition, sigma_min, lost_direction, singular, rows,
                 singular_values):
        self.manipulability = manipulability
        self.condition = condition
        self.sigma_min = sigma_min
        self.lost_direction = lost_direction
        self.singular = singular
        self.rows = rows
        self.singular_values = singular_values

    def __repr__(self):
        return (f'Singularity(manipulability={self.manipulability:.6g}, '
                f'condition={self.condition:.6g}, sigma_min={self.sigma_min:.6g}, '
                f'lost_direction={np.round(self.lost_direction, 6).tolist()}, '
                f'singular={self.singular})')


class IKResult:
    """Outcome of :meth:`Robot.ik`.

    ``success`` is True only when ``residual <= tol``. ``q`` is the best configuration found
    (smallest residual over all seeds, within the joint limits), ``residual`` the norm of the
    task error at ``q`` (position in m, orientation as a rotation vector in rad, ``phi`` in rad),
    with ``position_error`` and ``orientation_error`` reported separately (``orientation_error``
    is None for position-only IK). ``iterations`` counts iterations over all seeds tried.
    """

    def __init__(self, success, q, residual, iterations, position_error, orientation_error,
                 seeds, mode, message):
        self.success = success
        self.q = q
        self.residual = residual
        self.iterations = iterations
        self.position_error = position_error
        self.orientation_error = orientation_error
        self.seeds = seeds
        self.mode = mode
        self.message = message

    def __repr__(self):
        return (f'IKResult(success={self.success}, q={np.round(self.q, 9).tolist()}, '
                f'residual={self.residual:.3g}, iterations={self.iterations}, '
                f'seeds={self.seeds}, message={self.message!r})')


# --------------------------------------------------------------------------------------------
# the robot


class Robot:
    """A serial chain of fixed transforms and joint motions.

    ``elements`` is a list of ``('fixed', T4x4)``, ``('joint', name, type, axis, (lower,
    upper), velocity, acceleration)`` with type ``revolute``, ``continuous`` or ``prismatic``,
    and ``('frame',)`` marking where the reported frame of the previous joint's link is. What
    follows the last joint is the tool transform. Use :func:`load_robot` or the ``from_*``
    constructors instead of building elements by hand.
    """

    def __init__(self, name, elements, source=None):
        self.name = name
        self.source = source
        joints = [e for e in elements if e[0] == 'joint']
        if not joints:
            raise KinematicsError(f'robot {name!r}: the chain has no movable joint')
        self.n = len(joints)
        self.joint_names = [j[1] for j in joints]
        if len(set(self.joint_names)) != self.n:
            raise KinematicsError(f'robot {name!r}: duplicate joint names {self.joint_names}')
        self.joint_types = [j[2] for j in joints]
        self.limits = Limits([j[4] for j in joints], [j[5] for j in joints],
                             [j[6] for j in joints])
        pres, post, types, axes_fix = [], [], [], []
        acc = np.eye(4)
        for e in elements:
            if e[0] == 'fixed':
                acc = acc @ np.asarray(e[1], dtype=float)
            elif e[0] == 'joint':
                A = _z_to_axis(e[3])
                pres.append(_snap(acc @ A))
                acc = A.T.copy()
                post.append(acc.copy())
                types.append('prismatic' if e[2] == 'prismatic' else 'revolute')
                axes_fix.append(A)
            elif e[0] == 'frame':
                if post:
                    post[-1] = acc.copy()
            else:
                raise KinematicsError(f'robot {name!r}: unknown chain element {e[0]!r}')
        self._pres = pres
        self._post = [_snap(p) for p in post]
        self._tool = _snap(acc)
        self._scalar, self._batch, self.generated_code = _compile(
            pres, types, self._post, self._tool)
        self._fk = self._scalar['fk']
        self._fkj = self._scalar['fkj']
        self.planar = self._detect_planar()

    # -- construction helpers ----------------------------------------------------------------

    @classmethod
    def from_dh(cls, joints, convention='modified', tool=None, base=None, name='robot'):
        """Chain from a DH table: ``joints`` is a list of dicts (see :func:`robot_from_dict`)."""
        return robot_from_dict({'name': name, 'convention': convention, 'joints': joints,
                                'tool': tool or {}, 'base': base}, where=name)

    @classmethod
    def from_urdf(cls, source, base_link=None, tip_link=None, name=None):
        """Chain from a URDF file path or XML string (see :func:`load_urdf`)."""
        return load_urdf(source, base_link, tip_link, name=name)

    def _detect_planar(self):
        """True when rows vz, wx, wy of the Jacobian vanish (all motion in the base xy plane)."""
        rng = np.random.default_rng(12345)
        for _ in range(3):
            J = self.jacobian(rng.uniform(-math.pi, math.pi, self.n))
            # tolerance: angles typed with 8 digits (3.14159265) tilt the axes by ~4e-9
            if np.max(np.abs(J[2:5])) > 1e-7 * max(1.0, np.max(np.abs(J))):
                return False
        return True

    # -- input checks ------------------------------------------------------------------------

    def check_q(self, q):
        """Validate one configuration (n finite values); returns it as a list of floats."""
        try:
            qa = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise KinematicsError(f'{self.name}: q must be {self.n} numbers ({exc})') from None
        if qa.shape != (self.n,):
            raise KinematicsError(
                f'{self.name}: expected {self.n} joint values '
                f'({", ".join(self.joint_names)}), got '
                f'{qa.size if qa.ndim == 1 else "shape " + str(qa.shape)}')
        if not np.all(np.isfinite(qa)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(qa))]
            raise KinematicsError(f'{self.name}: q is not finite at joint(s) {", ".join(bad)}')
        return qa.tolist()

    def _check_batch(self, Q):
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.n:
            raise KinematicsError(
                f'{self.name}: expected an (N, {self.n}) array of configurations, '
                f'got shape {Q.shape}')
        if not np.all(np.isfinite(Q)):
            rows = np.flatnonzero(~np.all(np.isfinite(Q), axis=1))
            raise KinematicsError(f'{self.name}: configurations not finite at rows '
                                  f'{rows[:5].tolist()}{"..." if len(rows) > 5 else ""}')
        return Q

    def _fast_q(self, q):
        """Cheap path for the per-call functions: list of n finite floats, else full check."""
        if type(q) is np.ndarray and q.shape == (self.n,) and q.dtype == np.float64:
            ql = q.tolist()
        elif type(q) in (list, tuple) and len(q) == self.n:
            ql = q
        else:
            return self.check_q(q)
        try:
            s = math.fsum(ql)
        except TypeError:
            return self.check_q(q)
        if s - s != 0.0:
            return self.check_q(q)
        return ql

    # -- forward kinematics ------------------------------------------------------------------

    def fk(self, q):
        """Tool pose (4x4) in the base frame at joint configuration ``q`` (n,)."""
        return np.array(self._fk(self._fast_q(q))).reshape(4, 4)

    def fk_frames(self, q):
        """All frames at ``q``: (n + 2, 4, 4) = base (identity), link 1..n, tool."""
        f = np.array(self._scalar['frames'](self.check_q(q))).reshape(self.n + 1, 4, 4)
        return np.concatenate([np.eye(4)[None], f])

    def _run_batch(self, fname, Q, shapes):
        """Run a generated batch function block by block (BATCH_BLOCK rows: cache-sized
        vector operations, no loop over single configurations)."""
        Q = self._check_batch(Q)
        N = Q.shape[0]
        outs = [np.zeros((N,) + s) for s in shapes]
        outs[0][..., 3, 3] = 1.0
        f = self._batch[fname]
        for i in range(0, N, BATCH_BLOCK):
            f(Q[i:i + BATCH_BLOCK], *(o[i:i + BATCH_BLOCK] for o in outs))
        return outs

    def fk_batch(self, Q):
        """Tool poses (N, 4, 4) for configurations ``Q`` (N, n), vectorized over N."""
        return self._run_batch('fk_b', Q, [(4, 4)])[0]

    def fk_frames_batch(self, Q):
        """All frames for ``Q`` (N, n): (N, n + 2, 4, 4) = base (identity), link 1..n, tool."""
        F = self._run_batch('frames_b', Q, [(self.n + 1, 4, 4)])[0]
        base = np.broadcast_to(np.eye(4), (F.shape[0], 1, 4, 4))
        return np.concatenate([base, F], axis=1)

    def position_quaternion(self, q):
        """Tool position (3,) and orientation quaternion (x, y, z, w) at ``q``."""
        T = self.fk(q)
        return T[:3, 3].copy(), quaternion_from_matrix(T)

    # -- Jacobians -------------------------------------------------------------------------

    def fk_jacobian(self, q):
        """Tool pose (4x4) and geometric Jacobian (6, n) at ``q`` in one evaluation."""
        a = np.array(self._fkj(self._fast_q(q)))
        return a[:16].reshape(4, 4), a[16:].reshape(6, self.n)

    def jacobian(self, q):
        """Geometric Jacobian (6, n) in the base frame: rows vx vy vz wx wy wz.

        Column i is ``[z_i x (p_tool - p_i); z_i]`` for a revolute joint and ``[z_i; 0]`` for a
        prismatic one, with ``z_i`` the joint axis and ``p_i`` a point on it, in the base frame.
        """
        return np.array(self._fkj(self._fast_q(q))[16:]).reshape(6, self.n)

    def jacobian_batch(self, Q):
        """Geometric Jacobians (N, 6, n) for configurations ``Q`` (N, n)."""
        return self.fk_jacobian_batch(Q)[1]

    def fk_jacobian_batch(self, Q):
        """Tool poses (N, 4, 4) and Jacobians (N, 6, n) for ``Q`` (N, n)."""
        T, J = self._run_batch('fkj_b', Q, [(4, 4), (6, self.n)])
        return T, J

    def _require_planar(self, what):
        if not self.planar:
            raise KinematicsError(f'{self.name}: {what} is defined for planar arms only '
                                  '(all joint axes parallel to the base z axis)')

    def task_pose(self, q):
        """Planar arms: ``(x, y, phi)`` with phi the angle of the tool x axis in the base xy."""
        self._require_planar('task_pose')
        T = self.fk(q)
        return np.array([T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0])])

    def task_jacobian(self, q):
        """Planar arms: the 3 x n Jacobian of ``(x, y, phi)`` (rows vx, vy, wz of the geometric)."""
        self._require_planar('task_jacobian')
        return self.jacobian(q)[list(_PLANAR_ROWS)]

    def task_jacobian_batch(self, Q):
        """Planar arms: (N, 3, n) Jacobians of ``(x, y, phi)``."""
        self._require_planar('task_jacobian_batch')
        return self.jacobian_batch(Q)[:, list(_PLANAR_ROWS)]

    # -- singularities -----------------------------------------------------------------------

    def task_rows(self, rows=None):
        """Rows of the geometric Jacobian used for singularity measures.

        ``None``/``'task'``: (vx, vy, wz) for planar arms, all six otherwise; ``'position'``:
        (vx, vy, vz); ``'full'``: all six; or an explicit sequence of row indices.
        """
        if rows is None or rows == 'task':
            return list(_PLANAR_ROWS) if self.planar else list(range(6))
        if rows == 'position':
            return [0, 1] if self.planar else [0, 1, 2]
        if rows == 'full':
            return list(range(6))
        rows = [int(r) for r in rows]
        if not rows or any(r < 0 or r > 5 for r in rows):
            raise KinematicsError(f'{self.name}: rows must be indices 0..5, got {rows}')
        return rows

    def manipulability(self, q, rows=None):
        """Yoshikawa manipulability ``sqrt(det(Jt Jt^T))`` of the task Jacobian at ``q``.

        ``q`` may be (n,) or (N, n); see :meth:`task_rows` for ``rows``.
        """
        r = self.task_rows(rows)
        qa = np.asarray(q, dtype=float)
        if qa.ndim == 2:
            s = np.linalg.svd(self.jacobian_batch(qa)[:, r], compute_uv=False)
            return np.prod(s, axis=1)
        return float(np.prod(np.linalg.svd(self.jacobian(q)[r], compute_uv=False)))

    def singularity(self, q, rows=None, tol=SINGULAR_TOL):
        """Singularity measures at ``q`` (see :class:`Singularity`)."""
        r = self.task_rows(rows)
        J = self.jacobian(q)[r]
        U, s, _ = np.linalg.svd(J)
        k = len(s) - 1
        smax, smin = float(s[0]), float(s[k])
        lost = U[:, k].copy()
        i = int(np.argmax(np.abs(lost)))
        if lost[i] < 0:
            lost = -lost
        return Singularity(manipulability=float(np.prod(s)),
                           condition=smax / smin if smin > 0 else math.inf,
                           sigma_min=smin, lost_direction=lost,
                           singular=bool(smin <= tol * smax), rows=r, singular_values=s)

    # -- inverse kinematics ------------------------------------------------------------------

    def _seed_box(self):
        lo = self.limits.position[:, 0].copy()
        hi = self.limits.position[:, 1].copy()
        span = np.where(np.array(self.joint_types) == 'prismatic', 1.0, math.pi)
        lo = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * span, -span))
        hi = np.where(np.isfinite(hi), hi, lo + 2 * span)
        return lo, hi

    def ik(self, target, q0=None, mode=None, tol=1e-6, max_iter=200, seeds=50, rng=0,
           orientation_weight=1.0, damping=1e-3, stall_iter=10):
        """Inverse kinematics by damped least squares (Levenberg-Marquardt), with restarts.

        ``target``: a 4x4 pose (``mode='pose'``, default for 4x4), a position (3,)
        (``mode='position'``, default for 3 values) or, for planar arms, ``(x, y, phi)``
        (``mode='planar'``). Iterates ``dq = (A + lam (I + diag A))^-1 Jt^T e``, ``A = Jt^T Jt``,
        with ``lam`` adapted (halved after a step that lowers the error, quadrupled and the
        step rejected otherwise); every step is projected onto the position limits, and joints
        pinned at a limit by the step are left out of it. Starts from ``q0`` (or the middle of
        the limits; a ``q0`` outside the position limits raises :class:`KinematicsError` naming
        the joint -- it is not clipped -- beyond a rounding slack of 1e-12 (1 + |limit|)), then
        from up to ``seeds - 1`` random configurations within the limits
        (``rng``: seed or Generator); stops at the first seed whose residual is ``<= tol``. A
        seed is abandoned after ``max_iter`` iterations or when ``stall_iter`` iterations lower
        the squared error by less than 1 %. The orientation error is weighted by
        ``orientation_weight`` (m per rad) in the step; the reported residual is unweighted.
        Returns an :class:`IKResult`.
        """
        target = np.asarray(target, dtype=float)
        if mode is None:
            mode = 'pose' if target.shape == (4, 4) else 'position'
        if mode == 'pose':
            if target.shape != (4, 4) or not np.all(np.isfinite(target)):
                raise KinematicsError(f'{self.name}: pose target must be a finite 4x4 matrix')
            if np.max(np.abs(target[3] - [0.0, 0.0, 0.0, 1.0])) > 1e-9:
                raise KinematicsError(f'{self.name}: pose target bottom row must be [0, 0, 0, 1] '
                                      f'(a homogeneous transform), got {target[3].tolist()}')
            rows = list(range(6))
            Rt = target[:3, :3]
            if np.max(np.abs(Rt @ Rt.T - np.eye(3))) > 1e-6 or np.linalg.det(Rt) < 0:
                raise KinematicsError(f'{self.name}: pose target rotation is not a rotation')
        elif mode == 'position':
            if target.shape != (3,) or not np.all(np.isfinite(target)):
                raise KinematicsError(f'{self.name}: position target must be 3 finite values')
            rows = [0, 1, 2]
        elif mode == 'planar':
            self._require_planar('planar IK')
            if target.shape != (3,) or not np.all(np.isfinite(target)):
                raise KinematicsError(f'{self.name}: planar target must be finite (x, y, phi)')
            rows = list(_PLANAR_ROWS)
        else:
            raise KinematicsError(f"ik mode must be 'pose', 'position' or 'planar', got {mode!r}")
        if not (tol > 0 and max_iter >= 1 and seeds >= 1):
            raise KinematicsError('ik: tol must be > 0, max_iter and seeds >= 1')
        lo, hi = self.limits.position[:, 0], self.limits.position[:, 1]
        w = np.ones(len(rows))
        if mode == 'pose':
            w[3:] = orientation_weight

        def error(q):
            T, J = self.fk_jacobian(q.tolist())
            if mode == 'pose':
                e = np.empty(6)
                e[:3] = target[:3, 3] - T[:3, 3]
                e[3:] = rotation_vector(Rt @ T[:3, :3].T)
            elif mode == 'position':
                e = target - T[:3, 3]
            else:
                e = np.array([target[0] - T[0, 3], target[1] - T[1, 3],
                              math.remainder(target[2] - math.atan2(T[1, 0], T[0, 0]),
                                             2 * math.pi)])
            return e, J[rows]

        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        blo, bhi = self._seed_box()
        if q0 is None:
            q0 = 0.5 * (blo + bhi)
        q0 = np.asarray(self.check_q(q0), dtype=float)
        slack = 1e-12 * (1.0 + np.abs(np.where(np.isfinite(lo), lo, 0.0)) +
                         np.abs(np.where(np.isfinite(hi), hi, 0.0)))
        out = (q0 < lo - slack) | (q0 > hi + slack)
        if out.any():
            j = int(np.argmax(out))
            raise KinematicsError(f'{self.name}: ik q0[{j}] ({self.joint_names[j]}) = {q0[j]:.6g} '
                                  f'is outside its position limits [{lo[j]:.6g}, {hi[j]:.6g}]; '
                                  f'give a start inside the limits (IK keeps every iterate '
                                  f'within them)')
        best = None
        total = 0
        eye = np.eye(self.n)

        def step(q, e, J, lam):
            Jw = J * w[:, None]
            A = Jw.T @ Jw
            dq = np.linalg.solve(A + lam * (eye + np.diag(np.diag(A))), Jw.T @ (w * e))
            pinned = ((q <= lo) & (dq < 0)) | ((q >= hi) & (dq > 0))
            if pinned.any():
                # joints at a limit that the step pushes outward: solve without them
                Jf = Jw * ~pinned
                A = Jf.T @ Jf
                dq = np.linalg.solve(A + lam * (eye + np.diag(np.diag(A))), Jf.T @ (w * e))
                dq[pinned] = 0.0
            return dq

        for k in range(seeds):
            q = np.clip(q0 if k == 0 else gen.uniform(blo, bhi), lo, hi)
            e, J = error(q)
            f = float(np.dot(w * e, w * e))
            lam = damping
            it = 0
            f_ref, it_ref = f, 0
            while it < max_iter and math.sqrt(float(np.dot(e, e))) > tol:
                it += 1
                if it - it_ref >= stall_iter:
                    if f > 0.99 * f_ref:
                        break  # stalled (local minimum or pinned at a limit): next seed
                    f_ref, it_ref = f, it
                dq = step(q, e, J, lam)
                qn = np.clip(q + dq, lo, hi)
                en, Jn = error(qn)
                fn = float(np.dot(w * en, w * en))
                if fn < f:
                    q, e, J, f = qn, en, Jn, fn
                    lam = max(lam * 0.5, 1e-12)
                else:
                    lam *= 4.0
                    if lam > 1e8:
                        break
            if math.sqrt(float(np.dot(e, e))) <= tol:
                for _ in range(2):  # polish: near a solution each step gains digits cheaply
                    qn = np.clip(q + step(q, e, J, 1e-12), lo, hi)
                    en, Jn = error(qn)
                    fn = float(np.dot(w * en, w * en))
                    if not fn < f:
                        break
                    q, e, J, f = qn, en, Jn, fn
                    it += 1
            total += it
            res = math.sqrt(float(np.dot(e, e)))
            if best is None or res < best[1]:
                best = (q.copy(), res, e.copy())
            if res <= tol:
                break
        q, res, e = best
        if mode == 'pose':
            perr, oerr = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        elif mode == 'position':
            perr, oerr = res, None
        else:
            perr, oerr = float(np.linalg.norm(e[:2])), abs(float(e[2]))
        ok = res <= tol
        msg = 'converged' if ok else (f'no solution within tol={tol:g} after {k + 1} seed(s); '
                                      f'best residual {res:.3g}')
        return IKResult(success=ok, q=q, residual=res, iterations=total, position_error=perr,
                        orientation_error=oerr, seeds=k + 1, mode=mode, message=msg)

    def __repr__(self):
        return f'Robot({self.name!r}, n={self.n}, joints={self.joint_names})'


# --------------------------------------------------------------------------------------------
# loaders


def _num(d, key, where, default=None):
    if key not in d:
        if default is None:
            raise KinematicsError(f'{where}: missing field {key!r}')
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise KinematicsError(f'{where}.{key}: expected a finite number, got {v!r}')
    return float(v)


def _limits(d, where, jtype):
    lim = d.get('limits', {}) or {}
    if not isinstance(lim, dict):
        raise KinematicsError(f'{where}.limits: expected a mapping')
    unknown = set(lim) - {'position', 'velocity', 'acceleration'}
    if unknown:
        raise KinematicsError(f'{where}.limits: unknown field(s) {sorted(unknown)}')
    pos = lim.get('position', [-math.inf, math.inf])
    if jtype == 'continuous':
        pos = [-math.inf, math.inf]
    try:
        lo, hi = (float(x) for x in pos)
    except (TypeError, ValueError):
        raise KinematicsError(f'{where}.limits.position: expected [lower, upper], '
                              f'got {pos!r}') from None
    if math.isnan(lo) or math.isnan(hi) or not lo < hi:
        raise KinematicsError(f'{where}.limits.position: need lower < upper, got {pos!r}')
    out = [(lo, hi)]
    for key in ('velocity', 'acceleration'):
        v = lim.get(key, math.inf)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise KinematicsError(f'{where}.limits.{key}: expected a positive number, got {v!r}')
        out.append(float(v))
    return out


_DH_COMMON_KEYS = {'name', 'type', 'alpha', 'a', 'limits'}
#: DH fields accepted per joint type. Revolute (and continuous): theta = q + theta_offset, d fixed.
#: Prismatic: d = q + d_offset (``d`` is accepted as the same offset, not both), theta fixed.
_DH_KEYS = {
    'revolute': _DH_COMMON_KEYS | {'d', 'theta_offset'},
    'continuous': _DH_COMMON_KEYS | {'d', 'theta_offset'},
    'prismatic': _DH_COMMON_KEYS | {'d', 'd_offset', 'theta'},
}
_DH_WRONG_KEY = {
    'theta': "a revolute joint's theta is its variable q; give a constant offset as theta_offset",
    'd_offset': "a revolute joint's d is fixed: give it as d",
    'theta_offset': "a prismatic joint's theta is fixed: give it as theta",
}


def robot_from_dict(data, where='robot', base_dir=None):
    """Robot from a parsed robot file (DESIGN.md format), DH table or URDF reference.

    DH joints: ``{name, type: revolute|continuous|prismatic (default revolute), alpha, a,
    limits}`` plus, for revolute joints, ``d`` (fixed) and ``theta_offset`` (theta = q +
    theta_offset, default 0), for prismatic joints ``theta`` (fixed, default 0) and ``d_offset``
    (d = q + d_offset; ``d`` is accepted with the same meaning, not both). A field that does not
    apply to the joint's type (``theta`` on a revolute joint, ``theta_offset`` on a prismatic
    one, ...) is refused with its path ``joints[i].field``. ``tool: {alpha, a, d, theta}`` is the
    fixed frame
    after the last joint (same convention), ``base: {xyz, rpy}`` an optional base transform.
    URDF-backed files: ``{name, urdf: path, base_link, tip_link, limits: {acceleration: [..],
    velocity: [..]}}`` (lists override the URDF's values per joint).
    """
    if not isinstance(data, dict):
        raise KinematicsError(f'{where}: robot file must be a mapping, got {type(data).__name__}')
    name = data.get('name', 'robot')
    if 'urdf' in data:
        path = data['urdf']
        if base_dir and not os.path.isabs(path):
            path = os.path.join(base_dir, path)
        robot = load_urdf(path, data.get('base_link'), data.get('tip_link'), name=name)
        over = data.get('limits') or {}
        for key in ('velocity', 'acceleration'):
            if key in over:
                vals = np.asarray(over[key], dtype=float).reshape(-1)
                if vals.shape != (robot.n,) or not np.all(vals > 0):
                    raise KinematicsError(f'{where}.limits.{key}: expected {robot.n} positive '
                                          f'values, got {over[key]!r}')
                setattr(robot.limits, key, vals)
        return robot
    conv = data.get('convention')
    if conv not in ('modified', 'standard'):
        raise KinematicsError(f"{where}.convention: expected 'modified' or 'standard', "
                              f'got {conv!r}')
    joints = data.get('joints')
    if not isinstance(joints, list) or not joints:
        raise KinematicsError(f'{where}.joints: expected a non-empty list of joints')
    elements = []
    base = data.get('base')
    if base:
        elements.append(('fixed', xyz_rpy(base.get('xyz', [0, 0, 0]),
                                          base.get('rpy', [0, 0, 0]))))
    for i, j in enumerate(joints):
        w = f'{where}.joints[{i}]'
        if not isinstance(j, dict):
            raise KinematicsError(f'{w}: expected a mapping with alpha, a, d')
        jtype = j.get('type', 'revolute')
        if jtype not in _DH_KEYS:
            raise KinematicsError(f'{w}.type: expected revolute, continuous or prismatic, got '
                                  f'{jtype!r}')
        for key in j:
            if key in _DH_KEYS[jtype]:
                continue
            why = _DH_WRONG_KEY.get(key) if key in set().union(*_DH_KEYS.values()) else None
            raise KinematicsError(f'{w}.{key}: ' + (why or f'unknown field (a {jtype} joint has '
                                                          f'{", ".join(sorted(_DH_KEYS[jtype]))})'))
        if jtype == 'prismatic' and 'd' in j and 'd_offset' in j:
            raise KinematicsError(f'{w}.d_offset: give the prismatic offset (d = q + offset) as d '
                                  f'or as d_offset, not both')
        dkey = 'd_offset' if jtype == 'prismatic' and 'd_offset' in j else 'd'
        alpha, a, d = _num(j, 'alpha', w), _num(j, 'a', w), _num(j, dkey, w)
        jname = str(j.get('name', f'joint{i + 1}'))
        lims = _limits(j, w, jtype)
        if jtype == 'prismatic':
            theta = _num(j, 'theta', w, 0.0)
            jel = ('joint', jname, 'prismatic', (0, 0, 1), *lims)
            if conv == 'modified':
                elements += [('fixed', dh_modified(alpha, a, theta, d)), jel, ('frame',)]
            else:
                elements += [('fixed', dh_standard(theta, d, 0.0, 0.0)), jel,
                             ('fixed', dh_standard(0.0, 0.0, a, alpha)), ('frame',)]
        else:
            th0 = _num(j, 'theta_offset', w, 0.0)
            jel = ('joint', jname, jtype, (0, 0, 1), *lims)
            if conv == 'modified':
                elements += [('fixed', dh_modified(alpha, a, th0, d)), jel, ('frame',)]
            else:
                elements += [('fixed', rot_z(th0)), jel,
                             ('fixed', dh_standard(0.0, d, a, alpha)), ('frame',)]
    tool = data.get('tool') or {}
    if not isinstance(tool, dict):
        raise KinematicsError(f'{where}.tool: expected a mapping with alpha, a, d, theta')
    w = f'{where}.tool'
    ta, tA, td, tt = (_num(tool, k, w, 0.0) for k in ('alpha', 'a', 'd', 'theta'))
    if conv == 'modified':
        elements.append(('fixed', dh_modified(ta, tA, tt, td)))
    else:
        elements.append(('fixed', dh_standard(tt, td, tA, ta)))
    return Robot(str(name), elements, source=where)


def _floats(text, count, where):
    try:
        vals = [float(x) for x in text.split()]
    except ValueError:
        raise KinematicsError(f'{where}: expected {count} numbers, got {text!r}') from None
    if len(vals) != count or not all(math.isfinite(v) for v in vals):
        raise KinematicsError(f'{where}: expected {count} finite numbers, got {text!r}')
    return vals


def load_urdf(source, base_link=None, tip_link=None, name=None):
    """Robot from a URDF (path or XML string): the serial chain from ``base_link`` to ``tip_link``.

    Joint types revolute, continuous, prismatic and fixed; ``<origin xyz rpy>`` (rpy = fixed-axis
    roll, pitch, yaw), ``<axis xyz>`` (default 1 0 0), ``<limit lower upper velocity>``
    (required for revolute and prismatic). URDF has no acceleration limits: they are ``inf``
    unless a robot YAML wrapping the URDF gives them. ``base_link`` defaults to the root of the
    tree, ``tip_link`` to its only leaf. The tool frame is the tip link frame; link frames are
    the child links of the movable joints.
    """
    try:
        if isinstance(source, str) and source.lstrip().startswith('<'):
            root = ET.fromstring(source)
            where = name or 'urdf'
        else:
            root = ET.parse(source).getroot()
            where = os.path.basename(str(source))
    except ET.ParseError as exc:
        raise KinematicsError(f'URDF {source if len(str(source)) < 80 else ""}: not valid XML '
                              f'({exc})') from None
    except OSError as exc:
        raise KinematicsError(f'URDF {source}: cannot read ({exc.strerror})') from None
    if root.tag != 'robot':
        raise KinematicsError(f'{where}: root element must be <robot>, got <{root.tag}>')
    links = {el.get('name') for el in root.findall('link')}
    parent_of = {}
    for el in root.findall('joint'):
        jn = el.get('name')
        jt = el.get('type')
        p, c = el.find('parent'), el.find('child')
        if jn is None or jt is None or p is None or c is None:
            raise KinematicsError(f'{where}: joint {jn!r} needs name, type, <parent> and <child>')
        pl, cl = p.get('link'), c.get('link')
        for lk in (pl, cl):
            if lk not in links:
                raise KinematicsError(f'{where}: joint {jn!r} refers to unknown link {lk!r}')
        if cl in parent_of:
            raise KinematicsError(f'{where}: link {cl!r} has two parent joints '
                                  f'({parent_of[cl][0].get("name")!r} and {jn!r}): '
                                  'the URDF has a loop or is not a tree')
        parent_of[cl] = (el, pl)
    for start in sorted(parent_of):  # a URDF is a tree: following parents must end at a root
        link, seen = start, {start}
        while link in parent_of:
            link = parent_of[link][1]
            if link in seen:
                raise KinematicsError(f'{where}: the URDF has a loop through link {link!r} '
                                      f'(joint {parent_of[link][0].get("name")!r})')
            seen.add(link)
    roots = sorted(links - set(parent_of))
    children = {pl for _, pl in parent_of.values()}
    leaves = sorted(links - children)
    if base_link is None:
        if len(roots) != 1:
            raise KinematicsError(f'{where}: cannot pick a base link, roots are {roots} '
                                  '(a loop leaves no root); give base_link')
        base_link = roots[0]
    if base_link not in links:
        raise KinematicsError(f'{where}: base link {base_link!r} not found')
    if tip_link is None:
        if len(leaves) != 1:
            raise KinematicsError(f'{where}: tip link not given and the tree has leaves '
                                  f'{leaves}; give tip_link (fk: --tip)')
        tip_link = leaves[0]
    if tip_link not in links:
        raise KinematicsError(f'{where}: tip link {tip_link!r} not found')
    chain = []
    link = tip_link
    seen = {link}
    while link != base_link:
        if link not in parent_of:
            raise KinematicsError(f'{where}: tip link {tip_link!r} is not below base link '
                                  f'{base_link!r}')
        el, link = parent_of[link]
        if link in seen:
            raise KinematicsError(f'{where}: the URDF has a loop through link {link!r}')
        seen.add(link)
        chain.append(el)
    chain.reverse()
    elements = []
    for el in chain:
        jn, jt = el.get('name'), el.get('type')
        w = f'{where}: joint {jn!r}'
        org = el.find('origin')
        xyz = _floats(org.get('xyz', '0 0 0'), 3, f'{w} origin xyz') if org is not None else [0] * 3
        rpy = _floats(org.get('rpy', '0 0 0'), 3, f'{w} origin rpy') if org is not None else [0] * 3
        elements.append(('fixed', xyz_rpy(xyz, rpy)))
        if jt == 'fixed':
            continue
        if jt not in ('revolute', 'continuous', 'prismatic'):
            raise KinematicsError(f'{w}: joint type {jt!r} not supported '
                                  '(revolute, continuous, prismatic, fixed)')
        ax = el.find('axis')
        axis = np.array(_floats(ax.get('xyz', '1 0 0'), 3, f'{w} axis')
                        if ax is not None else [1.0, 0.0, 0.0])
        norm = np.linalg.norm(axis)
        if norm < 1e-12:
            raise KinematicsError(f'{w}: axis is zero')
        axis = axis / norm
        lim = el.find('limit')
        if lim is None and jt != 'continuous':
            raise KinematicsError(f'{w}: {jt} joint without <limit>')
        lims = {}
        if lim is not None:
            try:
                if jt != 'continuous':
                    lims['position'] = [float(lim.get('lower', 0.0)), float(lim.get('upper', 0.0))]
                if lim.get('velocity') is not None:
                    lims['velocity'] = float(lim.get('velocity'))
            except ValueError:
                raise KinematicsError(f'{w}: <limit> values must be numbers') from None
        lo_hi, vel, accel = _limits({'limits': lims}, w, jt)
        elements += [('joint', jn, jt, tuple(axis), lo_hi, vel, accel), ('frame',)]
    rname = name or root.get('name') or 'robot'
    return Robot(rname, elements, source=where)


def builtin_robots():
    """Names of the builtin robot files in ``trajectory_planner/robots``."""
    if not os.path.isdir(ROBOTS_DIR):
        return []
    return sorted(os.path.splitext(f)[0] for f in os.listdir(ROBOTS_DIR)
                  if f.endswith(('.yaml', '.yml')))


_CACHE = {}


def load_robot(name_or_path):
    """Robot from a builtin name (``lab_3dof``, ``puma560``, ``ur5e``) or a file path.

    Files: robot YAML (DESIGN.md format) or ``.urdf``. Builtin robots are cached (the
    returned object is shared; treat it as read-only).
    """
    if isinstance(name_or_path, Robot):
        return name_or_path
    key = str(name_or_path)
    if key in builtin_robots():
        if key not in _CACHE:
            _CACHE[key] = _load_file(os.path.join(ROBOTS_DIR, key + '.yaml'))
        return _CACHE[key]
    if os.path.isfile(key):
        return _load_file(key)
    raise KinematicsError(f'unknown robot {key!r}: not a builtin ({", ".join(builtin_robots())}) '
                          'and no such file')


def _load_file(path):
    if path.endswith('.urdf') or path.endswith('.xml'):
        return load_urdf(path)
    where = os.path.basename(path)
    try:
        with open(path, encoding='utf-8') as fh:
            text = fh.read()
    except OSError as exc:
        raise KinematicsError(f'{where}: cannot read ({exc.strerror})') from None
    if text.lstrip().startswith('<'):
        return load_urdf(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, 'problem_mark', None), 'line', None)
        at = f' at line {line + 1}' if line is not None else ''
        raise KinematicsError(f'{where}: not valid YAML{at}') from None
    return robot_from_dict(data, where=where, base_dir=os.path.dirname(os.path.abspath(path)))
