"""Inverse kinematics of a :class:`~.robot.Robot`: damped least squares (Levenberg-Marquardt)
within the joint position limits, restarted from random seeds until the residual is within
tolerance. :meth:`Robot.ik <.robot.Robot.ik>` calls :func:`solve_ik`.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import KinematicsError
from ..limits import position_violation
from .rotations import rotation_vector

__all__ = ['IKResult', 'solve_ik']

#: Damping of the fallback pass that takes every clipped step (see :func:`solve_ik`).
PLAIN_DAMPING = 1e-2


@dataclass(frozen=True, eq=False, repr=False)
class IKResult:
    """Outcome of :func:`solve_ik`.

    ``success`` is True only when ``residual <= tol``. ``q`` is the best configuration found
    (smallest residual over all seeds, within the joint limits), ``residual`` the norm of the
    task error at ``q`` (position in m, orientation as a rotation vector in rad, ``phi`` in rad),
    with ``position_error`` and ``orientation_error`` reported separately (``orientation_error``
    is None for position-only IK). ``iterations`` counts iterations over all seeds and passes
    tried.
    """

    success: bool
    q: np.ndarray
    residual: float
    iterations: int
    position_error: float
    orientation_error: float
    seeds: int
    mode: str
    message: str

    def __repr__(self):
        return (f'IKResult(success={self.success}, q={np.round(self.q, 9).tolist()}, '
                f'residual={self.residual:.3g}, iterations={self.iterations}, '
                f'seeds={self.seeds}, message={self.message!r})')


def _seed_box(robot):
    """Box (lower, upper) the random IK seeds are drawn from: the position limits, 2 pi wide
    (2 m for prismatic joints) where a joint is not limited."""
    lo = robot.limits.position[:, 0].copy()
    hi = robot.limits.position[:, 1].copy()
    span = np.where(np.array(robot.joint_types) == 'prismatic', 1.0, math.pi)
    lo = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * span, -span))
    hi = np.where(np.isfinite(hi), hi, lo + 2 * span)
    return lo, hi


def solve_ik(robot, target, q0=None, mode=None, tol=1e-6, max_iter=200, seeds=50, rng=0,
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
    seed's descent ends after ``max_iter`` iterations or when ``stall_iter`` iterations lower
    the squared error by less than 1 %; if it has not converged, a second pass from the same
    seed takes every clipped step of ``(A + PLAIN_DAMPING I)^-1 Jt^T e`` for up to
    ``max_iter`` iterations (the plain damped solver, which walks along limits where the
    descent stalls with joints pinned), and the better of the two counts. The orientation
    error is weighted by ``orientation_weight`` (m per rad) in the step; the reported residual
    is unweighted.
    Returns an :class:`IKResult`.
    """
    target = np.asarray(target, dtype=float)
    if mode is None:
        mode = 'pose' if target.shape == (4, 4) else 'position'
    if mode == 'pose':
        if target.shape != (4, 4) or not np.all(np.isfinite(target)):
            raise KinematicsError(f'{robot.name}: pose target must be a finite 4x4 matrix')
        if np.max(np.abs(target[3] - [0.0, 0.0, 0.0, 1.0])) > 1e-9:
            raise KinematicsError(f'{robot.name}: pose target bottom row must be [0, 0, 0, 1] '
                                  f'(a homogeneous transform), got {target[3].tolist()}')
        rows = list(range(6))
        Rt = target[:3, :3]
        if np.max(np.abs(Rt @ Rt.T - np.eye(3))) > 1e-6 or np.linalg.det(Rt) < 0:
            raise KinematicsError(f'{robot.name}: pose target rotation is not a rotation')
    elif mode == 'position':
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise KinematicsError(f'{robot.name}: position target must be 3 finite values')
        rows = [0, 1, 2]
    elif mode == 'planar':
        robot._require_planar('planar IK')
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise KinematicsError(f'{robot.name}: planar target must be finite (x, y, phi)')
        rows = robot.task_rows()  # (vx, vy, wz)
    else:
        raise KinematicsError(f"ik mode must be 'pose', 'position' or 'planar', got {mode!r}")
    if not (tol > 0 and max_iter >= 1 and seeds >= 1):
        raise KinematicsError('ik: tol must be > 0, max_iter and seeds >= 1')
    lo, hi = robot.limits.position[:, 0], robot.limits.position[:, 1]
    w = np.ones(len(rows))
    if mode == 'pose':
        w[3:] = orientation_weight

    def error(q):
        T, J = robot.fk_jacobian(q.tolist())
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
    blo, bhi = _seed_box(robot)
    if q0 is None:
        q0 = 0.5 * (blo + bhi)
    q0 = np.asarray(robot.check_q(q0), dtype=float)
    slack = 1e-12 * (1.0 + np.abs(np.where(np.isfinite(lo), lo, 0.0)) +
                     np.abs(np.where(np.isfinite(hi), hi, 0.0)))
    out = position_violation(q0, np.column_stack((lo, hi)), slack)
    if out is not None:
        j = out[1]
        raise KinematicsError(f'{robot.name}: ik q0[{j}] ({robot.joint_names[j]}) = {q0[j]:.6g} '
                              f'is outside its position limits [{lo[j]:.6g}, {hi[j]:.6g}]; '
                              f'give a start inside the limits (IK keeps every iterate '
                              f'within them)')
    best = None
    total = 0
    eye = np.eye(robot.n)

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

    def plain(q, e, J):
        # fixed damping, every (clipped) step taken: slower, but it walks along the limits
        # where the descent above stalls with joints pinned (it then restarts from the seed)
        best_q, best_e, best_J = q, e, J
        best_f = float(np.dot(w * e, w * e))
        n_it = 0
        while n_it < max_iter and math.sqrt(float(np.dot(e, e))) > tol:
            n_it += 1
            Jw = J * w[:, None]
            dq = np.linalg.solve(Jw.T @ Jw + PLAIN_DAMPING * eye, Jw.T @ (w * e))
            q = np.clip(q + dq, lo, hi)
            e, J = error(q)
            f = float(np.dot(w * e, w * e))
            if f < best_f:
                best_q, best_e, best_J, best_f = q, e, J, f
        return best_q, best_e, best_J, best_f, n_it

    for k in range(seeds):
        q = q_seed = np.clip(q0 if k == 0 else gen.uniform(blo, bhi), lo, hi)
        e, J = e_seed, J_seed = error(q)
        f = float(np.dot(w * e, w * e))
        lam = damping
        it = 0
        f_ref, it_ref = f, 0
        while it < max_iter and math.sqrt(float(np.dot(e, e))) > tol:
            it += 1
            if it - it_ref >= stall_iter:
                if f > 0.99 * f_ref:
                    break  # stalled (local minimum or pinned at a limit)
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
        if math.sqrt(float(np.dot(e, e))) > tol:
            qp, ep, Jp, fp, n_it = plain(q_seed, e_seed, J_seed)
            it += n_it
            if fp < f:
                q, e, J, f = qp, ep, Jp, fp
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
