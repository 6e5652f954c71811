"""Linear segments with parabolic blends through via points (:func:`lspb_via`, Craig sec. 7.3)."""

import numpy as np
from scipy.interpolate import PPoly

from ..errors import InfeasibleError, LimitError, PlanningError
from .methods import _as_waypoints, _traj


def lspb_via(times, q, acceleration, joint_names=None, through=False, v0=None):
    """Linear segments with parabolic blends through via points (Craig, sec. 7.3), rest to rest.

    The motion starts at q_0 at times[0] and stops at q_N-1 at times[-1], both at rest. Between
    waypoints each joint moves at constant velocity; at every waypoint it blends from one linear
    velocity to the next with a parabola of constant acceleration magnitude
    ``acceleration`` (scalar, (n,) per joint, or (N, n) per waypoint and joint, units/s^2). The
    blend at an interior via point is centred on its time, so **the trajectory passes near, not
    through, interior via points** (it cuts the corner; the closer the larger the acceleration).
    The first and last points are reached exactly.

    ``through=True`` makes it pass *through* every interior via point at its time: the straight
    lines are laid through pseudo via points p_k instead, shifted so that each blend, centred on
    t_k, reaches q_k (the blend's value at t_k is the lines' corner p_k plus dv |dv|/(8 a));
    found by fixed-point iteration p_k += q_k - q(t_k) to 1e-12. The blends then overshoot
    the corner the other way, and the linear velocities change accordingly.

    ``v0`` (n,) starts it moving (a replan from a moving state; default rest): the first blend
    then takes the velocity from v0 to the first linear velocity, which the first segment's
    position condition fixes (``|dq - v0 h|`` takes the place of ``|dq|`` below); q and qd are
    continuous at t_0. The motion still ends at rest; a single segment from a moving start is
    refused (that is :func:`~trajectory_planner.profiles.trapezoid_from_state`).

    Raises :class:`InfeasibleError` naming joint and segment when an acceleration is too small:
    the first/last segment needs ``acc >= 2 |dq| / h^2`` (h its duration), and adjacent blends must
    not overlap (a linear part of negative duration).
    """
    if through:
        t, q = _as_waypoints(times, q, who='lspb_via')
        p = q.copy()
        tr = lspb_via(t, p, acceleration, joint_names, v0=v0)
        scale = max(1.0, np.abs(q).max())
        for _ in range(100):
            if q.shape[0] < 3:
                break
            err = q[1:-1] - tr.position(t[1:-1])
            if np.abs(err).max() <= 1e-12 * scale:
                break
            p[1:-1] += err
            tr = lspb_via(t, p, acceleration, joint_names, v0=v0)
        else:
            raise InfeasibleError('lspb_via: through=True did not converge (blends too long for '
                                  'their segments); raise the blend acceleration')
        tr.pseudo_via_points = p
        return tr
    who = 'lspb_via'
    t, q = _as_waypoints(times, q, who=who)
    N, n = q.shape
    acc = np.asarray(acceleration, dtype=float)
    if acc.ndim == 0 or acc.shape == (n,):
        acc = np.broadcast_to(acc, (N, n))
    if acc.shape != (N, n):
        raise PlanningError(f'{who}: acceleration must be a scalar, {n} values or ({N}, {n}), '
                            f'got shape {acc.shape}')
    bad = ~(np.isfinite(acc) & (acc > 0))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise LimitError(f'{who}: acceleration[{i}][{j}] must be positive and finite, '
                         f'got {acc[i, j]}')
    names = list(joint_names) if joint_names is not None and len(joint_names) == n \
        else [f'joint{j + 1}' for j in range(n)]
    v0 = np.zeros(n) if v0 is None else np.broadcast_to(np.asarray(v0, dtype=float), (n,))
    m = N - 1
    if m == 1 and v0.any():
        raise PlanningError(f'{who}: one segment from a moving start (v0 = {v0.tolist()}) is the '
                            f'trapezoid from a state: use profiles.trapezoid_from_state')
    td = np.diff(t)[:, None] * np.ones((1, n))        # (m, n) segment durations

    def fail(j, s, msg):
        raise InfeasibleError(f'{who}: {names[j]}, segment {s} [{t[s]:g}, {t[s + 1]:g}] s: {msg}')

    vel, tb, ab, lin, need = _blends(td, np.diff(q, axis=0), acc, v0)
    dq = np.diff(q, axis=0)
    for s_, a_k in ((0, acc[0]), (m - 1, acc[-1])):
        badj = need[s_] > 1 + 1e-12
        if badj.any():
            j = int(np.argmax(badj))
            if m == 1:
                fail(j, 0, f'blend accelerations {acc[0, j]:.6g}, {acc[-1, j]:.6g} are too small '
                           f'for |dq| = {abs(dq[0, j]):.6g} in {td[0, j]:.6g} s (equal ones need '
                           f'>= 4|dq|/h^2 = {4 * abs(dq[0, j]) / td[0, j] ** 2:.6g})')
            what = '2|dq - v0 h|/h^2' if s_ == 0 and v0.any() else '2|dq|/h^2'
            fail(j, s_, f'blend acceleration {a_k[j]:.6g} is below the minimum '
                        f'{need[s_, j] * a_k[j]:.6g} ({what}) for this segment')
    badl = lin < -1e-12 * td
    if badl.any():
        s_, j = np.argwhere(badl)[0]
        fail(j, s_, f'the blends at its ends overlap (linear part {lin[s_, j]:.6g} s); raise the '
                    f'blend acceleration at waypoints {s_} and {s_ + 1} or lengthen the segment')
    lin = np.maximum(lin, 0.0)
    # per joint piece boundaries: [blend 0, lin 0, blend 1, lin 1, ..., blend N-1]
    bstart = t[:, None] - 0.5 * tb
    bstart[0] = t[0]
    bstart[-1] = t[-1] - tb[-1]
    bend = bstart + tb
    # pieces per joint: start time, start velocity, constant acceleration and duration; the
    # positions follow by integrating from q_0 (exact: each piece is a parabola or a line)
    P = 2 * N - 1
    starts = np.empty((P, n))
    starts[0::2] = bstart
    starts[1::2] = bend[:-1]
    pacc = np.zeros((P, n))
    pacc[0::2] = ab
    pvel = np.zeros((P, n))
    pvel[1::2] = vel
    pvel[2::2] = vel                              # velocity at the start of blend k (k >= 1)
    pvel[0] = v0
    dur = np.empty((P, n))
    dur[0::2] = tb
    dur[1::2] = lin
    # positions at piece starts by accumulating q += v d + a d^2 / 2 (exact for each piece)
    inc = pvel * dur + 0.5 * pacc * dur ** 2
    ppos = q[0] + np.vstack([np.zeros((1, n)), np.cumsum(inc[:-1], axis=0)])
    # common breakpoints: union over joints, near-duplicates merged
    x = np.unique(np.concatenate([starts.ravel(), t[[0, -1]]]))
    tol = 1e-12 * max(1.0, abs(t[-1]))
    keep = np.concatenate([[True], np.diff(x) > tol])
    x = x[keep]
    x[-1] = t[-1]
    x = x[(x >= t[0]) & (x <= t[-1])]
    mids = 0.5 * (x[:-1] + x[1:])
    piece = _column_searchsorted(starts, mids)                  # (M, n) piece of each segment
    piece = np.clip(piece - 1, 0, P - 1)
    flat = piece * n + np.arange(n)                             # one gather index for all four
    d = x[:-1, None] - starts.ravel()[flat]
    a_ = pacc.ravel()[flat]
    v_ = pvel.ravel()[flat]
    c = np.empty((3, x.size - 1, n))
    c[0] = 0.5 * a_
    c[1] = v_ + a_ * d
    c[2] = ppos.ravel()[flat] + v_ * d + 0.5 * a_ * d ** 2
    return _traj(PPoly(c, x), joint_names, t)


def _blends(td, dq, acc, v0):
    """Linear velocities vel (m, n), blend durations tb and signed accelerations ab (N, n),
    linear durations lin (m, n; negative where blends overlap) and the end segments' need
    ratios (m, n; > 1 where the blend acceleration cannot reach the line: row 0 and m-1 set)
    for segment durations td (m, n), steps dq (m, n), blend accelerations acc (N, n) and the
    start velocity v0 (n,). Nothing is raised: callers judge feasibility."""
    m, n = dq.shape
    vel = np.empty((m, n))
    need = np.zeros((m, n))
    if m == 1:
        # one segment: v (h - v/(2 a_0) - v/(2 a_1)) = |dq| -> the smaller root of a quadratic
        k2 = 0.5 / acc[0] + 0.5 / acc[-1]
        need[0] = 4 * k2 * np.abs(dq[0]) / td[0] ** 2
        disc = td[0] ** 2 - 4 * k2 * np.abs(dq[0])
        speed = (td[0] - np.sqrt(np.maximum(disc, 0))) / (2 * k2)
        vel[0] = np.sign(dq[0]) * speed
        tb1, tbn = speed / acc[0], speed / acc[-1]
    else:
        # first and last blends reach the straight line to the neighbour (Craig 7.3); from v0
        # the first blend w = vel_0 - v0 lasts |w|/a and w h - w|w|/(2a) = dq - v0 h =: e
        e = dq[0] - v0 * td[0]
        need[0] = 2 * np.abs(e) / (acc[0] * td[0] ** 2)
        need[-1] = 2 * np.abs(dq[-1]) / (acc[-1] * td[-1] ** 2)
        tb1 = td[0] - np.sqrt(np.maximum(td[0] ** 2 - 2 * np.abs(e) / acc[0], 0))
        tbn = td[-1] - np.sqrt(np.maximum(td[-1] ** 2 - 2 * np.abs(dq[-1]) / acc[-1], 0))
        vel[0] = v0 + np.sign(e) * acc[0] * tb1
        vel[-1] = np.sign(dq[-1]) * acc[-1] * tbn
        vel[1:-1] = dq[1:-1] / td[1:-1]
    N = m + 1
    tb = np.empty((N, n))
    ab = np.empty((N, n))
    tb[0], tb[-1] = tb1, tbn
    ab[0] = np.sign(vel[0] - v0) * acc[0]
    ab[-1] = -np.sign(vel[-1]) * acc[-1]
    dv = vel[1:] - vel[:-1]                                      # (N-2, n)
    ab[1:-1] = np.sign(dv) * acc[1:-1]
    tb[1:-1] = np.abs(dv) / acc[1:-1]
    # linear durations: the first/last blends lie wholly inside their segment
    lin = td - 0.5 * tb[:-1] - 0.5 * tb[1:]
    lin[0] -= 0.5 * tb[0]
    lin[-1] -= 0.5 * tb[-1]
    if m == 1:
        lin[0] = td[0] - tb[0] - tb[-1]
    return vel, tb, ab, lin, need


def lspb_ratios(times, q, acceleration, vmax=None, v0=None):
    """Per-segment limit ratios (m,) of ``lspb_via(times, q, acceleration, v0=v0)`` in closed
    form, without building it; the plan exists and keeps vmax exactly when every ratio is <= 1.

    Ratio of segment k: max over joints of |vel_k|/vmax (the peak |qd| of an LSPB is the largest
    of |v0| and its linear velocities: every blend is monotone), sqrt of the end segments' need
    ratio (the acceleration a blend needs to reach the line, over the one it has) and sqrt of
    the share of the segment its blends take. Stretching the times by s scales the need and the
    share by about 1/s^2 and the velocities by 1/s, so each ratio falls about like 1/s.
    """
    t = np.asarray(times, dtype=float)
    q = np.asarray(q, dtype=float)
    N, n = q.shape
    acc = np.broadcast_to(np.asarray(acceleration, dtype=float), (N, n))
    v0 = np.zeros(n) if v0 is None else np.broadcast_to(np.asarray(v0, dtype=float), (n,))
    td = np.diff(t)[:, None] * np.ones((1, n))
    vel, _, _, lin, need = _blends(td, np.diff(q, axis=0), acc, v0)
    r = np.sqrt(np.maximum(np.maximum(need, 1.0 - lin / td), 0.0))
    if vmax is not None:
        r = np.maximum(r, np.abs(vel) / vmax)
        r[0] = np.maximum(r[0], np.abs(v0) / vmax)
    return r.max(axis=1)


def _column_searchsorted(a, v):
    """``searchsorted(a[:, j], v, side='right')`` for every column j of ``a`` (P, n) at once.

    Each column of ``a`` must be sorted. The values are replaced by their exact ranks in one
    joint sort, and column j's ranks are offset by j * (number of ranks), so one searchsorted
    over the flattened, still sorted, integer keys answers all columns. Returns (len(v), n).
    """
    P, n = a.shape
    _, rank = np.unique(np.concatenate([a.ravel(), v]), return_inverse=True)
    R = int(rank.max()) + 1
    off = np.arange(n, dtype=np.int64) * R
    keys = (rank[:a.size].reshape(P, n) + off).T.ravel()        # column blocks, each sorted
    q = rank[a.size:, None] + off                                # (len(v), n)
    return np.searchsorted(keys, q, side='right') - np.arange(n) * P
