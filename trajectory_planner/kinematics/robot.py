"""The serial chain: :class:`Robot` (FK, frames, Jacobians, batch versions, planar task,
singularity measures, IK) and its result type :class:`Singularity`; its limits are a
:class:`~trajectory_planner.limits.JointLimits`.

A chain is a sequence of fixed transforms and joint motions (revolute or prismatic about/along
any axis). On construction each joint axis is rotated onto its local z, the fixed transforms
between joints are multiplied out once and straight-line FK/Jacobian code is generated for the
robot (:mod:`.codegen`). Build robots with :func:`~.loaders.load_robot`, :meth:`Robot.from_dh`
or :meth:`Robot.from_urdf`.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import KinematicsError
from ..limits import JointLimits
from .codegen import compile_chain
from .dh import dh_elements
from .ik import solve_ik
from .rotations import expm_so3, planar_angle, quaternion_from_matrix
from .urdf import urdf_elements

__all__ = ['Robot', 'Singularity', 'SINGULAR_TOL', 'BATCH_BLOCK']

#: Default relative tolerance of the ``singular`` flag: singular when
#: ``sigma_min <= SINGULAR_TOL * sigma_max`` (condition number >= 1e6).
SINGULAR_TOL = 1e-6

#: Rows per vectorized block in the batch functions (keeps temporaries in cache).
BATCH_BLOCK = 4096

_SNAP = 1e-13
_PLANAR_ROWS = (0, 1, 5)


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
    A = np.eye(4)
    A[:3, :3] = expm_so3(k / np.linalg.norm(k) * math.atan2(np.linalg.norm(k), u[2]))
    return _snap(A)


@dataclass(frozen=True, eq=False, repr=False)
class Singularity:
    """Singularity measures of the task Jacobian ``Jt`` (rows ``rows`` of the geometric one).

    - ``manipulability``: Yoshikawa ``sqrt(det(Jt Jt^T))`` (product of the singular values;
      ``sqrt(det(Jt^T Jt))`` when there are fewer joints than rows),
    - ``condition``: ``sigma_max / sigma_min`` (``inf`` when ``sigma_min`` is 0),
    - ``sigma_min`` and ``lost_direction``: the smallest singular value and its left singular
      vector, i.e. the task-space direction (in ``rows``) that the arm moves worst or not at all,
    - ``singular``: ``sigma_min <= tol * sigma_max`` (``tol`` defaults to ``SINGULAR_TOL``).
    """

    manipulability: float
    condition: float
    sigma_min: float
    lost_direction: np.ndarray
    singular: bool
    rows: tuple
    singular_values: np.ndarray

    def __repr__(self):
        return (f'Singularity(manipulability={self.manipulability:.6g}, '
                f'condition={self.condition:.6g}, sigma_min={self.sigma_min:.6g}, '
                f'lost_direction={np.round(self.lost_direction, 6).tolist()}, '
                f'singular={self.singular})')



def _mimic_map(name, chain, names):
    """(M, b) with q_chain = M q + b for a chain with mimic joints (q: the independent joints
    ``names``), or None without. A mimic joint element carries ('mimic', source, multiplier,
    offset) as its 8th field."""
    if all(len(j) < 8 or j[7] is None for j in chain):
        return None
    index = {n: i for i, n in enumerate(names)}
    M = np.zeros((len(chain), len(names)))
    b = np.zeros(len(chain))
    for r, j in enumerate(chain):
        if len(j) < 8 or j[7] is None:
            M[r, index[j[1]]] = 1.0
            continue
        _, src, mult, off = j[7]
        if src not in index:
            raise KinematicsError(f'robot {name!r}: joint {j[1]!r} mimics {src!r}, which is not '
                                  f'an independent joint of the chain')
        M[r, index[src]] = mult
        b[r] = off
    return M, b


class Robot:
    """A serial chain of fixed transforms and joint motions.

    ``elements`` is a list of ``('fixed', T4x4)``, ``('joint', name, type, axis, (lower, upper),
    velocity, acceleration)`` with type ``revolute``, ``continuous`` or ``prismatic``, and
    ``('frame',)`` marking where the reported frame of the previous joint's link is (``('frame',
    link_name)`` names it). What follows the last joint is the tool transform; ``('base',
    name)`` and ``('tool', name)`` name the base and tool frames. A joint may carry an 8th field
    ('mimic', source, multiplier, offset): it is then dependent (q = multiplier q_source +
    offset) and not a DOF; ``('source', name, type, axis, (lower, upper), velocity,
    acceleration)`` adds a mimic source that is not on the chain as a DOF. ``n``,
    ``joint_names`` and ``limits`` are the independent joints; ``chain_joint_names`` all movable
    joints of the chain, one link frame each; ``link_names`` the frames :meth:`fk_frames`
    reports: the base, the link of each chain joint, the tool (default names ``base_link``,
    ``link1`` .., ``tool0``, those of the generated robot_description; a URDF's own names). Use
    :func:`load_robot` or the ``from_*`` constructors instead of building elements by hand.
    """

    def __init__(self, name, elements, source=None):
        self.name = name
        self.source = source
        chain = [e for e in elements if e[0] == 'joint']
        # independent joints: the chain's own, then sources of mimic joints outside the chain
        extra = [e[1:] for e in elements if e[0] == 'source']
        joints = [j for j in chain if len(j) < 8 or j[7] is None] + [('joint',) + e
                                                                      for e in extra]
        if not joints:
            raise KinematicsError(f'robot {name!r}: the chain has no movable joint')
        self.n = len(joints)
        self.joint_names = [j[1] for j in joints]
        if len(set(self.joint_names)) != self.n:
            raise KinematicsError(f'robot {name!r}: duplicate joint names {self.joint_names}')
        self.joint_types = [j[2] for j in joints]
        self.limits = JointLimits([j[4] for j in joints], [j[5] for j in joints],
                             [j[6] for j in joints])
        #: movable joints of the chain (mimic ones included): one link frame each
        self.chain_joint_names = [j[1] for j in chain]
        self.mimic = _mimic_map(name, chain, self.joint_names)
        pres, post, types, axes_fix = [], [], [], []
        names = {'base': 'base_link', 'tool': 'tool0'}
        names.update((f'link{i}', f'link{i}') for i in range(1, len(chain) + 1))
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
                    if len(e) > 1:
                        names[f'link{len(post)}'] = e[1]
            elif e[0] in ('base', 'tool'):
                names[e[0]] = e[1]
            elif e[0] == 'source':
                continue                   # a mimic source off the chain: no motion here
            else:
                raise KinematicsError(f'robot {name!r}: unknown chain element {e[0]!r}')
        self.link_names = [names['base']] + [names[f'link{i}'] for i in
                                             range(1, len(chain) + 1)] + [names['tool']]
        self._pres = pres
        self._post = [_snap(p) for p in post]
        self._tool = _snap(acc)
        self._scalar, self._batch, self.generated_code = compile_chain(
            pres, types, self._post, self._tool)
        if self.mimic is not None:
            self._wrap_mimic()
        self._fk = self._scalar['fk']
        self._fkj = self._scalar['fkj']
        self.planar = self._detect_planar()

    def _wrap_mimic(self):
        """Generated functions of the chain's joints behind q_chain = M q + b (mimic joints),
        Jacobians J = J_chain M."""
        M, b = self.mimic
        nc = M.shape[0]
        fk, fkj, frames = (self._scalar[k] for k in ('fk', 'fkj', 'frames'))

        def expand(q):
            return (M @ np.asarray(q, dtype=float) + b).tolist()

        def fkj_m(q):
            a = np.asarray(fkj(expand(q)))
            return np.concatenate([a[:16], (a[16:].reshape(6, nc) @ M).ravel()]).tolist()

        self._scalar = dict(self._scalar, fk=lambda q: fk(expand(q)), fkj=fkj_m,
                            frames=lambda q: frames(expand(q)))
        batch = self._batch

        def wrap(fname, has_jacobian):
            f = batch[fname]

            def run(Q, *outs):
                Qc = Q @ M.T + b
                if not has_jacobian:
                    return f(Qc, *outs)
                Jc = np.zeros(outs[1].shape[:-1] + (nc,))
                f(Qc, outs[0], Jc)
                outs[1][...] = Jc @ M
            return run
        self._batch = dict(batch, fk_b=wrap('fk_b', False), frames_b=wrap('frames_b', False),
                           fkj_b=wrap('fkj_b', True))

    # -- construction helpers ----------------------------------------------------------------

    @classmethod
    def from_dh(cls, joints, convention='modified', tool=None, base=None, name='robot'):
        """Chain from a DH table: ``joints`` is a list of dicts (see :func:`~.dh.dh_elements`)."""
        data = {'name': name, 'convention': convention, 'joints': joints, 'tool': tool or {},
                'base': base}
        return cls(str(name), dh_elements(data, where=name), source=name)

    @classmethod
    def from_urdf(cls, source, base_link=None, tip_link=None, name=None):
        """Chain from a URDF file path or XML string (see :func:`~.urdf.urdf_elements`)."""
        rname, elements, where = urdf_elements(source, base_link, tip_link, name=name)
        return cls(rname, elements, source=where)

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

    def chain(self):
        """The chain as FK composes it: (pres, post, tool), 4x4 each.

        ``fk(q) = pres[0] M(q0) pres[1] M(q1) ... M(q[n-1]) tool`` with M a rotation about or a
        translation along the local z; link frame i is ``pres[0] M(q0) ... pres[i] M(qi)
        post[i]``.
        """
        return ([p.copy() for p in self._pres], [p.copy() for p in self._post],
                self._tool.copy())

    # -- forward kinematics ------------------------------------------------------------------

    def fk(self, q):
        """Tool pose (4x4) in the base frame at joint configuration ``q`` (n,)."""
        return np.array(self._fk(self._fast_q(q))).reshape(4, 4)

    def fk_frames(self, q):
        """All frames at ``q``: (m + 2, 4, 4) = base (identity), the link of each of the m movable
        joints of the chain (m = n unless there are mimic joints), tool."""
        nf = len(self.chain_joint_names)
        f = np.array(self._scalar['frames'](self.check_q(q))).reshape(nf + 1, 4, 4)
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
        """All frames for ``Q`` (N, n): (N, m + 2, 4, 4) as :meth:`fk_frames`."""
        F = self._run_batch('frames_b', Q, [(len(self.chain_joint_names) + 1, 4, 4)])[0]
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
        return np.array([T[0, 3], T[1, 3], planar_angle(T)])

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

    def ik(self, target, q0=None, mode=None, tol=1e-6, max_iter=200, seeds=50, rng=0,
           orientation_weight=1.0, damping=1e-3, stall_iter=10):
        """Inverse kinematics to ``target`` (4x4 pose, position or planar ``(x, y, phi)``)
        -> :class:`~.ik.IKResult`; see :func:`~.ik.solve_ik` for the method and arguments."""
        return solve_ik(self, target, q0, mode, tol, max_iter, seeds, rng, orientation_weight,
                        damping, stall_iter)

    def __repr__(self):
        return f'Robot({self.name!r}, n={self.n}, joints={self.joint_names})'
