"""Inverse kinematics along a path: the task definition (which twist rows are controlled,
orientation held / interpolated / free), batched Gauss-Newton steps, and the continuation from
s = 0 to S that seeds each solution by the previous one and refuses branch jumps, singularities
and unreachable points with the place they happen.
"""

import math

import numpy as np

from ..errors import PlanningError, SpecError
from ..kinematics.rotations import expm_so3, matrix_from_quaternion, planar_angle, rotation_vector
from .values import _fmt, _s_array

__all__ = ['ORIENTATIONS', 'controlled_rows']


ORIENTATIONS = ('auto', 'hold', 'slerp', 'free')


def controlled_rows(robot, orientation='auto'):
    """(rows, orientation) of the task for ``robot``: the rows of the geometric Jacobian the task
    controls and the orientation mode that ``'auto'`` resolves to.

    Planar arms (all axes along the base z) control (vx, vy) and, with orientation, wz (the angle
    phi of the tool x axis); spatial arms control (vx, vy, vz) and, with orientation, (wx, wy, wz).
    ``'auto'`` holds the orientation when the arm has the joints for it (n >= 3 planar, n >= 6
    spatial) and leaves it free otherwise; ``'hold'``/``'slerp'`` on an arm without that freedom
    raise :class:`PlanningError`.
    """
    if orientation not in ORIENTATIONS:
        raise SpecError('orientation', f'unknown value {orientation!r}; expected one of: '
                                       f'{", ".join(ORIENTATIONS)}')
    planar = bool(getattr(robot, 'planar', False))
    pos, rot = ([0, 1], [5]) if planar else ([0, 1, 2], [3, 4, 5])
    full = len(pos) + len(rot)
    if orientation == 'auto':
        orientation = 'hold' if robot.n >= full else 'free'
    if orientation != 'free' and robot.n < full:
        raise PlanningError(f'orientation {orientation}: robot {robot.name!r} has {robot.n} '
                            f'joints, {full} are needed to control position and orientation '
                            f'({"planar" if planar else "spatial"} arm); use orientation: free')
    return (pos + rot if orientation != 'free' else pos), orientation


class _Task:
    """Targets x(s), x'(s), x''(s) and the task error for the IK along a path."""

    def __init__(self, robot, path, q_start, orientation='auto', goal_orientation=None):
        self.robot, self.path = robot, path
        self.rows, self.orientation = controlled_rows(robot, orientation)
        self.planar = bool(getattr(robot, 'planar', False))
        self.pos = [0, 1] if self.planar else [0, 1, 2]
        T0 = robot.fk(q_start)
        self.T0 = T0
        S = path.length
        self.rate_rot = np.zeros(1 if self.planar else 3)
        if self.orientation == 'slerp':
            if goal_orientation is None:
                raise SpecError('goal_orientation', 'orientation slerp needs a goal orientation')
            if self.planar:
                g = float(np.ravel(goal_orientation)[0]) if np.size(goal_orientation) == 1 \
                    else float(planar_angle(np.asarray(goal_orientation, dtype=float)))
                d = np.remainder(g - planar_angle(T0) + np.pi, 2 * np.pi) - np.pi
                self.rate_rot = np.array([d / S])
            else:
                R1 = np.asarray(goal_orientation, dtype=float)
                if R1.shape == (4,):
                    R1 = matrix_from_quaternion(R1)
                self.rate_rot = T0[:3, :3] @ rotation_vector(T0[:3, :3].T @ R1) / S
        self.m = len(self.rows)
        if self.planar:
            p0 = path.start
            if abs(p0[2] - T0[2, 3]) > 1e-6:
                raise PlanningError(f'the path lies at z = {p0[2]:.6g} m, but robot '
                                    f'{robot.name!r} is planar and moves in z = {T0[2, 3]:.6g} m')

    def targets(self, s):
        """p (N,3), x' (N,m), x'' (N,m) at path parameters s, plus the orientation targets."""
        p, dp, ddp = self.path.evaluate(s)
        N = p.shape[0]
        x1 = np.zeros((N, self.m))
        x2 = np.zeros((N, self.m))
        np_ = len(self.pos)
        x1[:, :np_] = dp[:, self.pos]
        x2[:, :np_] = ddp[:, self.pos]
        if self.orientation != 'free':
            x1[:, np_:] = self.rate_rot
        return p, x1, x2

    def orientation_target(self, s):
        """phi(s) (N,) for planar arms, R(s) (N,3,3) for spatial; None when free."""
        s = _s_array(s)
        if self.orientation == 'free':
            return None
        if self.planar:
            return planar_angle(self.T0) + self.rate_rot[0] * s
        return expm_so3(s[:, None] * self.rate_rot[None]) @ self.T0[:3, :3]

    def error(self, T, p, orient):
        """Task error (N, m) between poses T (N,4,4) and targets (position p, orientation)."""
        N = T.shape[0]
        e = np.empty((N, self.m))
        np_ = len(self.pos)
        e[:, :np_] = p[:, self.pos] - T[:, self.pos, 3]
        if self.orientation != 'free':
            if self.planar:
                e[:, np_] = np.remainder(orient - planar_angle(T) + np.pi, 2 * np.pi) - np.pi
            else:
                E = orient @ np.transpose(T[:, :3, :3], (0, 2, 1))
                e[:, np_:] = 0.5 * np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0],
                                             E[:, 1, 0] - E[:, 0, 1]], axis=1)
        return e


def _solve(J, e, damping=0.0):
    """Batched J^+ e: (N,m,n) x (N,m) -> (N,n); right pseudo-inverse (m <= n), else lstsq."""
    N, m, n = J.shape
    if m == n == 3 and damping == 0.0 and N > 8:
        return np.einsum('nij,nj->ni', _inv3(J)[0], e)
    if m == n and damping == 0.0:
        return np.linalg.solve(J, e[..., None])[..., 0]
    Jt = np.transpose(J, (0, 2, 1))
    if m <= n:
        A = J @ Jt + (damping ** 2 + 1e-14) * np.eye(m)
        return (Jt @ np.linalg.solve(A, e[..., None]))[..., 0]
    A = Jt @ J + (damping ** 2 + 1e-14) * np.eye(n)
    return np.linalg.solve(A, (Jt @ e[..., None]))[..., 0]


def _where(path, law, s, p=None):
    """Text locating path parameter s: 's = ... rad (t = ... s), position [...]'."""
    if p is None:
        p = path.position(s)[0]
    t = None
    if law is not None:
        tt = np.linspace(law.t0, law.tf, 4001)
        ss = law.position(tt)[:, 0]
        t = float(np.interp(s, ss, tt))
    ts = f', t = {t:.6g} s' if t is not None else ''
    return f'path parameter s = {s:.6g} {path.unit}{ts}, position {_fmt(p)} m'


def _newton(task, q, s, p, orient, iters=20, tol=1e-12, damping=0.0, with_jacobian=False):
    """Batched Gauss-Newton from q (N, n) onto the targets at s.

    Returns (q, |e|_inf per row) and, with ``with_jacobian``, the task Jacobian at the final q.
    """
    robot = task.robot
    for _ in range(iters + 1):
        T, J = robot.fk_jacobian_batch(q)
        Jt = J[:, task.rows]
        e = task.error(T, p, orient)
        r = np.abs(e).max(axis=1)
        if r.max() <= tol:
            break
        if _ == iters:
            break
        q = q + _solve(Jt, e, damping)
    return (q, r, Jt) if with_jacobian else (q, r)


def _inv3(J):
    """Batched inverse of 3x3 matrices by the adjugate (N, 3, 3); also returns det."""
    a, b, c = J[:, 0, 0], J[:, 0, 1], J[:, 0, 2]
    d, e, f = J[:, 1, 0], J[:, 1, 1], J[:, 1, 2]
    g, h, i = J[:, 2, 0], J[:, 2, 1], J[:, 2, 2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    inv = np.empty_like(J)
    inv[:, 0, 0], inv[:, 1, 0], inv[:, 2, 0] = A, B, C
    inv[:, 0, 1], inv[:, 1, 1], inv[:, 2, 1] = c * h - b * i, a * i - c * g, b * g - a * h
    inv[:, 0, 2], inv[:, 1, 2], inv[:, 2, 2] = b * f - c * e, c * d - a * f, a * e - b * d
    with np.errstate(divide='ignore', invalid='ignore'):
        inv /= det[:, None, None]
    return inv, det


def _pinv(J):
    """Batched right pseudo-inverse (N, n, m) of task Jacobians J (N, m, n), m <= n."""
    N, m, n = J.shape
    if m == n == 3:
        return _inv3(J)[0]
    if m == n:
        return np.linalg.inv(J)
    Jt = np.transpose(J, (0, 2, 1))
    if m < n:
        return Jt @ np.linalg.inv(J @ Jt + 1e-14 * np.eye(m))
    return np.linalg.inv(Jt @ J + 1e-14 * np.eye(n)) @ Jt


def _sigma_ratio(J):
    sv = np.linalg.svd(J, compute_uv=False)
    return sv[..., -1] / np.maximum(sv[..., 0], 1e-300)


def _newton1(task, q, p, orient, iters=12, tol=1e-12, damping=0.0):
    """Gauss-Newton for one target (scalar FK/Jacobian calls); returns (q (1,n), residual,
    task Jacobian (1, m, n) at q)."""
    robot = task.robot
    q = q[0].copy()
    rows = task.rows
    m, n = len(rows), robot.n
    planar3 = task.planar and m == 3
    if planar3:                                   # scalar task error (x, y, phi)
        px, py, phi_d = float(p[0, 0]), float(p[0, 1]), float(np.ravel(orient)[0])
    for k in range(iters + 1):
        T, J = robot.fk_jacobian(q)
        Jt = J[rows]
        if planar3:
            dphi = math.remainder(phi_d - math.atan2(T[1, 0], T[0, 0]), 2 * math.pi)
            e = np.array([px - T[0, 3], py - T[1, 3], dphi])
        else:
            e = task.error(T[None], p, orient)[0]
        r = float(np.abs(e).max())
        if r <= tol or k == iters:
            break
        if m == n and damping == 0.0:
            q = q + np.linalg.solve(Jt, e)
        else:
            A = Jt @ Jt.T + (damping ** 2 + 1e-14) * np.eye(m)
            q = q + Jt.T @ np.linalg.solve(A, e)
    return q[None], r, Jt[None]


def _first_unreachable(task, q, s_a, s_b, n=32, tol=1e-8):
    """(s, position, residual) of the first of n path points in (s_a, s_b] that no joint
    configuration reaches (damped Newton from q, residual above ``tol``), else None."""
    ss = np.linspace(s_a, s_b, n + 1)[1:]
    p, _, _ = task.targets(ss)
    qs = np.repeat(np.asarray(q, dtype=float).reshape(1, -1), ss.size, axis=0)
    o = task.orientation_target(ss)
    # light damping converges fast next to singular (reachable) points, heavy damping gives a
    # sensible best residual beyond the boundary: the better of the two
    r = np.minimum(_newton(task, qs, ss, p, o, iters=200, damping=1e-4)[1],
                   _newton(task, qs, ss, p, o, iters=200, damping=1e-2)[1])
    bad = np.flatnonzero(r > tol)
    if bad.size == 0:
        return None
    i = int(bad[0])
    return float(ss[i]), p[i], float(r[i])


def _raise_unreachable(task, law, hit, why):
    s, p, r = hit
    raise PlanningError(f'the path leaves the workspace at {_where(task.path, law, s, p)}: no '
                        f'joint configuration reaches it (best IK residual {r:.3g} m/rad); '
                        f'{why}')


def _raise_singular(task, law, s, q, ratio, singular_tol, ik_tol):
    """Raise for a singular configuration at s: at the workspace boundary when the path goes on
    to unreachable points right after it, at the end of the path, else a singularity inside
    the workspace."""
    path = task.path
    ahead = min(path.length, s + 0.05 * path.length)
    if ahead > s:
        hit = _first_unreachable(task, q, s, ahead, tol=max(ik_tol, 1e-8))
        if hit is not None:
            _raise_unreachable(task, law, hit, f'the arm is stretched or folded to a singularity '
                                               f'just before, at {_where(path, law, s)} '
                                               f'(sigma_min/sigma_max = {ratio:.3g})')
    if s >= path.length * (1 - 1e-12):
        raise PlanningError(f'the path ends at a singular configuration (on the workspace '
                            f'boundary) at {_where(path, law, s)}: sigma_min/sigma_max = '
                            f'{ratio:.3g} < {singular_tol:g}; end it inside the workspace')
    raise PlanningError(f'the path crosses a singularity at {_where(path, law, s)}: '
                        f'sigma_min/sigma_max = {ratio:.3g} < {singular_tol:g} (joint velocities '
                        f'would grow without bound)')


def _continuation(task, q_start, law, ik_tol, jump_tol, singular_tol, h0=None,
                  start_tol=1e-6):
    """IK at adaptive path parameters from 0 to S, each seeded by the previous solution.

    Returns knots s (K,), q (K, n), q' (K, n). Refuses branch jumps (a corrector step larger
    than ``jump_tol`` rad after halving the step down to S*1e-7), singular configurations
    (sigma_min/sigma_max < ``singular_tol``) and unreachable targets.
    """
    path, robot = task.path, task.robot
    S = path.length
    h = S / 64 if h0 is None else h0
    h_min = S * 1e-7
    s = 0.0
    q = np.asarray(q_start, dtype=float)[None]
    p, x1, _ = task.targets(np.array([0.0]))
    o = task.orientation_target(np.array([0.0]))
    off = float(np.abs(task.error(robot.fk_batch(q), p, o)).max())
    if off > start_tol:
        ee = robot.fk(q[0])[:3, 3]
        raise PlanningError(f'the path does not start at the arm: it starts at '
                            f'{_where(path, law, 0.0)}, the end effector is at {_fmt(ee)} m '
                            f'(FK of q_start; task error {off:.3g} m/rad)')
    q, r = _newton(task, q, np.array([0.0]), p, o)
    T, J = robot.fk_jacobian_batch(q)
    Jt = J[:, task.rows]
    if _sigma_ratio(Jt)[0] < singular_tol:
        raise PlanningError(f'singular start: q_start is at a singularity '
                            f'(sigma_min/sigma_max = {_sigma_ratio(Jt)[0]:.3g}) at '
                            f'{_where(path, law, 0.0)}')
    qp = _solve(Jt, x1)
    S_, Q_, QP_ = [0.0], [q[0]], [qp[0]]
    det_sign = np.sign(np.linalg.det(Jt[0])) if Jt.shape[1] == Jt.shape[2] else 0.0
    s1 = np.array([0.0])
    try:
        while s < S * (1 - 1e-14):
            h = min(h, S - s)
            s1 = np.array([s + h])
            p, x1, _ = task.targets(s1)
            o = task.orientation_target(s1)
            pred = q + qp * h
            q1, r1, Jt = _newton1(task, pred, p, o)
            corr = float(np.abs(q1 - pred).max())
            step = float(np.abs(q1 - q).max())
            ok = r1 <= ik_tol and step <= jump_tol and corr <= max(0.5 * step, 1e-6)
            if ok:
                J0 = Jt[0]
                m_, n_ = J0.shape
                if m_ <= n_:
                    Jinv = np.linalg.inv(J0) if m_ == n_ else J0.T @ np.linalg.inv(J0 @ J0.T)
                    # cheap lower bound of sigma_min/sigma_max: 1/(|J|_F |J^+|_F); SVD only below
                    est = 1.0 / (np.sqrt((J0 * J0).sum()) * np.sqrt((Jinv * Jinv).sum()))
                    ratio = _sigma_ratio(Jt)[0] if est < singular_tol else est
                    qp1 = (Jinv @ x1[0])[None]
                else:
                    ratio = _sigma_ratio(Jt)[0]
                    qp1 = np.linalg.lstsq(J0, x1[0], rcond=None)[0][None]
                if ratio < singular_tol:
                    _raise_singular(task, law, s1[0], q1, ratio, singular_tol, ik_tol)
                if det_sign:
                    sg = np.sign(np.linalg.det(J0))
                    if sg != det_sign:
                        hit = _first_unreachable(task, q, s, s1[0], tol=max(ik_tol, 1e-8))
                        if hit is not None:
                            _raise_unreachable(task, law, hit, 'the path passes outside the '
                                                               'reachable workspace there')
                        raise PlanningError(f'the path crosses a singularity between s = {s:.6g} '
                                            f'and {_where(path, law, s1[0])}: det J changes sign')
            if not ok:
                if h > h_min:
                    h *= 0.5
                    continue
                # classify: unreachable (residual stays) or branch jump / singularity
                qd, rd = _newton(task, pred, s1, p, o, iters=200, damping=1e-3)
                Jd = robot.jacobian_batch(qd)[:, task.rows]
                if rd[0] > ik_tol:
                    raise PlanningError(f'the path leaves the workspace at '
                                        f'{_where(path, law, s1[0], p[0])}: no joint configuration '
                                        f'reaches it (best IK residual {rd[0]:.3g} m/rad, '
                                        f'sigma_min/sigma_max {_sigma_ratio(Jd)[0]:.3g} there)')
                raise PlanningError(f'IK would jump between branches at '
                                    f'{_where(path, law, s1[0], p[0])}: the solution seeded by the '
                                    f'previous one moves {corr:.3g} rad off the predicted one')
            s, q, qp = float(s1[0]), q1, qp1
            S_.append(s)
            Q_.append(q[0])
            QP_.append(qp[0])
            h = min(h * 1.5, S / 16)
    except PlanningError as exc:
        exc.path_s = float(s1[0])               # where it failed, and the knots before it
        exc.partial = (np.array(S_), np.array(Q_), np.array(QP_))
        raise
    return np.array(S_), np.array(Q_), np.array(QP_)
