"""From the IK continuation knots to a joint trajectory: dense IK at the sample times of a time
law (q, q' = J^+ x', q'' = J^+ (x'' - J' q')), quintic-Hermite interpolation, and the deviation
of the result from the path between samples.
"""

import numpy as np
from scipy.interpolate import CubicSpline, PPoly

from ..errors import PlanningError
from ..trajectory import Trajectory
from .ik_path import _newton, _pinv, _sigma_ratio, _where

__all__ = ['quintic_hermite']


def quintic_hermite(t, q, qd, qdd, joint_names=None, qdd_left=None):
    """Piecewise-quintic Trajectory through samples (t (N,), q/qd/qdd (N, n)), vectorized.

    Each segment matches position, velocity and acceleration at both of its ends (C2). Where the
    acceleration jumps (e.g. at an LSPB switch), ``qdd_left`` (N, n) gives the value reached from
    the left; segments then end on it and the next one starts from ``qdd``.
    """
    t = np.asarray(t, dtype=float)
    h = np.diff(t)[:, None]
    qdd_left = qdd if qdd_left is None else qdd_left
    q0, q1, v0, v1, a0, a1 = q[:-1], q[1:], qd[:-1], qd[1:], qdd[:-1], qdd_left[1:]
    dq = q1 - q0
    # PPoly layout: c[5 - k] is the coefficient of (t - t_i)^k, shape (6, segments, joints)
    c = np.empty((6, h.shape[0], q.shape[1]))
    c[5], c[4], c[3] = q0, v0, 0.5 * a0
    h2 = h * h
    h3 = h2 * h
    c[2] = (20 * dq - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h2) / (2 * h3)
    c[1] = (-30 * dq + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h2) / (2 * h3 * h)
    c[0] = (12 * dq - 6 * (v1 + v0) * h + (a1 - a0) * h2) / (2 * h3 * h2)
    return Trajectory(PPoly(c, t), joint_names)


def _midpoint_deviation(task, traj, law, most=2048):
    """Estimated max EE position deviation (m) of ``traj`` from the path: FK at the midpoints of
    (at most ``most``, evenly spread) segments against p(s(t))."""
    x = traj.breakpoints
    idx = np.arange(x.size - 1)
    if idx.size > most:
        idx = np.unique(np.linspace(0, x.size - 2, most).round().astype(int))
    tm = 0.5 * (x[idx] + x[idx + 1])
    p = task.path.position(np.clip(law.position(tm)[:, 0], 0.0, task.path.length))
    ee = task.robot.fk_batch(traj.position(tm))[:, :3, 3]
    return float(np.abs(ee - p)[:, task.pos].max())


def _knot_interpolant(task, ks, kq, kqp):
    """Quintic Hermite q(s) through the continuation knots (q, q', q'' exact at each knot)."""
    _, x1, x2 = task.targets(ks)
    J = task.robot.jacobian_batch(kq)[:, task.rows]
    Jinv = _pinv(J)
    qpp = np.einsum('nij,nj->ni', Jinv, x2 - _jdot_qp(task, kq, kqp))
    return quintic_hermite(ks, kq, kqp, qpp)


def _jdot_qp(task, q, qp):
    """(dJ/ds) q' = directional derivative of the task Jacobian along q', times q' (central
    difference, step 1e-5 rad in the largest joint)."""
    nrm = np.maximum(np.abs(qp).max(axis=1, keepdims=True), 1e-12)
    eps = 1e-5 / nrm
    Jp = task.robot.jacobian_batch(q + eps * qp)[:, task.rows]
    Jm = task.robot.jacobian_batch(q - eps * qp)[:, task.rows]
    return np.einsum('nij,nj->ni', (Jp - Jm), qp) / (2 * eps)


def _dense_ik(task, ks, kq, kqp, s, ik_tol, jump_tol, law, singular_tol=None, seed=None):
    """IK (q, q', q'') at path parameters s from the continuation knots (batched Newton).

    q' = J^+ x'(s) and q'' = J^+ (x''(s) - (dJ/ds) q'), with dJ/ds q' the directional derivative
    of J along q' (central difference). With ``singular_tol`` samples whose sigma_min/sigma_max
    (bounded below cheaply by 1/(|J|_F |J^-1|_F), confirmed by an SVD) is below it are refused.
    """
    s = np.clip(s, 0.0, task.path.length)
    guess = (seed if seed is not None else _knot_interpolant(task, ks, kq, kqp)).position(s)
    p, x1, x2 = task.targets(s)
    if task.planar:
        dz = np.abs(p[:, 2] - task.T0[2, 3])
        if dz.max() > 1e-9:
            i = int(np.argmax(dz > 1e-9))
            where = _where(task.path, law, s[i], p[i])
            raise PlanningError(f'the path leaves the plane z = {task.T0[2, 3]:.6g} m of planar '
                                f'robot {task.robot.name!r} at {where}')
    o = task.orientation_target(s)
    q, r, J = _newton(task, guess, s, p, o, iters=8, tol=ik_tol, with_jacobian=True)
    bad = (r > ik_tol) | (np.abs(q - guess).max(axis=1) > jump_tol)
    if bad.any():
        i = int(np.argmax(bad))
        raise PlanningError(f'IK failed between continuation knots at '
                            f'{_where(task.path, law, s[i], p[i])}: residual {r[i]:.3g}, '
                            f'moved {np.abs(q[i] - guess[i]).max():.3g} rad from the '
                            f'interpolated seed')
    Jinv = _pinv(J)
    if singular_tol is not None:
        est = 1.0 / np.sqrt(np.einsum('nij,nij->n', J, J) * np.einsum('nij,nij->n', Jinv, Jinv))
        est = np.where(np.isfinite(est), est, 0.0)
        cand = np.flatnonzero(est < singular_tol)
        if cand.size:
            ratio = _sigma_ratio(J[cand])
            badr = ratio < singular_tol
            if badr.any():
                i = int(cand[np.argmax(badr)])
                raise PlanningError(f'the path crosses a singularity at '
                                    f'{_where(task.path, law, s[i], p[i])}: sigma_min/sigma_max '
                                    f'= {_sigma_ratio(J[i:i + 1])[0]:.3g} < {singular_tol:g}')
    qp = np.einsum('nij,nj->ni', Jinv, x1)
    if seed is not None and task.m == task.robot.n:
        # q'' of the seed (quintic in s through exact q, q', q'' samples, 16 per knot interval;
        # relative error ~1e-7 on the lab circle against closed-form IK, vs ~1e-9 for the J-dot
        # difference): saves that difference's two Jacobian evaluations per sample
        qpp = seed.acceleration(s)
    else:
        qpp = np.einsum('nij,nj->ni', Jinv, x2 - _jdot_qp(task, q, qp))
    return q, qp, qpp


def _law_acceleration_sides(law, t):
    """sdd at t from the right and from the left (they differ at the law's breakpoints)."""
    right = law.acceleration(t)[:, 0]
    curve = law.curve
    if not law.is_polynomial:
        return right, right
    x = curve.x
    i = np.clip(np.searchsorted(x, t, side='left') - 1, 0, x.size - 2)
    c = curve.derivative(2).c[:, i, 0]              # (k+1, N) descending, local time
    dt = t - x[i]
    left = np.zeros_like(t)
    for row in c:
        left = left * dt + row
    at_break = np.isin(t, x[1:-1])
    return right, np.where(at_break, left, right)


def _joint_trajectory(task, ks, kq, kqp, law, rate, ik_tol, jump_tol, singular_tol):
    t = np.union1d(law.times(rate), law.breakpoints)
    s = np.clip(law.position(t)[:, 0], 0.0, task.path.length)
    sd = law.velocity(t)[:, 0]
    sdd, sdd_left = _law_acceleration_sides(law, t)
    seed = None
    if s.size > 24 * ks.size:
        # two levels: exact IK on 16 points per knot interval, then its quintic interpolant
        # (error ~1e-12) seeds the dense samples, which then need no Newton step
        u = np.linspace(0.0, 1.0, 17)[:-1]
        sm = np.append((ks[:-1, None] + np.diff(ks)[:, None] * u).ravel(), ks[-1])
        qm, qpm, qppm = _dense_ik(task, ks, kq, kqp, sm, ik_tol, jump_tol, law)
        seed = quintic_hermite(sm, qm, qpm, qppm)
    q, qp, qpp = _dense_ik(task, ks, kq, kqp, s, ik_tol, jump_tol, law, singular_tol, seed)
    if task.m < task.robot.n:
        # redundant task (orientation free): J^+ x' is one of many velocities consistent with
        # the task, not necessarily the derivative of these IK samples; a C2 spline through
        # the samples keeps positions and velocities consistent (clamped to J^+ xd at the ends)
        ends = ((1, qp[0] * sd[0]), (1, qp[-1] * sd[-1]))
        return Trajectory(CubicSpline(t, q, bc_type=ends), task.robot.joint_names)
    qd = qp * sd[:, None]
    base = qpp * sd[:, None] ** 2
    return quintic_hermite(t, q, qd, base + qp * sdd[:, None], task.robot.joint_names,
                           qdd_left=base + qp * sdd_left[:, None])
