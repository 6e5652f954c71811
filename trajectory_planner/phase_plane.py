"""The phase-plane method: time-optimal x = sd^2 on a grid of the path parameter s.

One home for the forward/backward integration used by every time-optimal parameterization in
the package (joint-space paths: :mod:`.multipoint.topp`; Cartesian paths:
:mod:`.task_space.topp`). On each grid interval [s_k, s_{k+1}] the path acceleration u = sdd is
constant, so x is linear in s (x_{k+1} = x_k + 2 ds u) and s(t) is quadratic in t.

- :func:`integrate`: the backward pass (the largest x from which the end can still be reached)
  and the forward pass (accelerate as hard as allowed, never above it); the constraints come in
  as two small scalar step functions, so the sequential passes stay tiny per grid point.
- :func:`box_rows`, :func:`integrate_box`, :func:`box_max_velocity`: the same passes,
  vectorized over the grid, and the maximum velocity curve, for constraints linear in (u, x)
  on every interval, |a u + b x_k| <= c (joint accelerations q' sdd + q'' sd^2 over the whole
  interval): every step is then a minimum of affine maps, and compositions of such maps are
  evaluated by a doubling scan instead of a loop.
- :func:`time_optimal_grid`: general constraints (boxes and Euclidean norms, e.g. Cartesian
  acceleration), rest to rest.
- :func:`interval_durations`, :func:`law_from_grid`: the time law s(t) that results.
"""

import math

import numpy as np

from .errors import InfeasibleError
from .trajectory import Trajectory

__all__ = ['box_max_velocity', 'box_rows', 'integrate', 'integrate_box', 'integrate_two_point',
           'interval_durations', 'law_from_grid', 'node_rows', 'step_rows', 'time_optimal_grid']


def integrate(xcap, brake, accelerate, x_start=0.0, x_end=0.0):
    """Time-optimal x = sd^2 (G,) on a grid under the cap ``xcap`` (G,) (maximum velocity curve).

    ``brake(k, x1)``: the largest x_k from which interval k can brake to x_{k+1} = x1 (inf: no
    bound); ``accelerate(k, x0)``: the largest x_{k+1} reachable from x_k = x0. Returns
    (x (G,) array, x0_max): the backward pass bounds x_0 by ``x0_max``; x[0] is ``x_start``, and
    a start above ``x0_max`` (cannot reach ``x_end``) is left for the caller to refuse.
    """
    x = [float(v) for v in xcap]
    G = len(x)
    x[-1] = float(x_end)
    for k in range(G - 2, -1, -1):
        b = brake(k, x[k + 1])
        if b < x[k]:
            x[k] = b if b > 0.0 else 0.0
    x0_max = x[0]
    x[0] = float(x_start)
    for k in range(G - 1):
        a = accelerate(k, x[k])
        if a < x[k + 1]:
            x[k + 1] = a if a > 0.0 else 0.0
    return np.array(x), x0_max


# -- per-component (box) constraints |a u + b x| <= c ----------------------------------------
def box_rows(ds, a, b, c, eps=1e-12):
    """The passes' steps under interval constraints |a u + b x_k| <= c, as affine rows.

    ``ds`` (M,) interval lengths; ``a``, ``b``, ``c`` (M, R): R rows per interval, linear in the
    interval's constant u and its start value x_k (joint space: the Bernstein coefficients of
    q'(s) u + q''(s) x(s) over the interval, see :mod:`.multipoint.topp`). Forward (x_k known):
    u <= c/|a| - (b/a) x_k, so the largest x_{k+1} = x_k + 2 ds u is min_r (alpha_r + beta_r x_k).
    Backward (x_{k+1} known, x_k = x_{k+1} - 2 ds u): the rows read |(a - 2 ds b) u + b x_{k+1}|
    <= c and the largest x_k is again a minimum of affine functions, of x_{k+1}. Returns
    ((alpha, beta) forward, (alpha, beta) backward), each (M, R).
    """
    g = 2.0 * np.asarray(ds, dtype=float)[:, None]

    def rows(A, B, sign):
        big = np.abs(A) > eps
        Aw = np.where(big, A, 1.0)
        return (np.where(big, g * c / np.abs(Aw), np.inf),
                1.0 + sign * np.where(big, g * B / Aw, 0.0))
    return rows(a, b, -1.0), rows(a - g * b, b, 1.0)


def _monotone(alpha, beta, iters=32):
    """Backward rows with a negative slope (a joint's q' changes sign inside the interval) made
    monotone, so that every step is increasing in the known x_{k+1}.

    Landing below the known x_{k+1} is allowed, so the best x_k for a landing bound X is
    F(min(X, y*)) with F(y) = min_r (alpha_r + beta_r y) concave and y* its maximizer: the
    negative rows become the constant max_y F, found by bisection on the sign of F's slope.
    """
    neg = beta < 0
    if not neg.any():
        return alpha, beta
    rows = np.nonzero(neg.any(axis=1))[0]
    al, be, ng = alpha[rows], beta[rows], neg[rows]
    up = np.where(ng, np.inf, al)                     # increasing part L(y)
    down = np.where(ng, al, np.inf)                   # decreasing part D(y)
    lo = np.zeros(rows.size)
    with np.errstate(divide='ignore', invalid='ignore'):
        hi = np.nanmax(np.where(ng, np.abs(al / be), 0.0), axis=1) + 1.0
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        rising = np.min(up + be * mid[:, None], axis=1) < np.min(down + be * mid[:, None], axis=1)
        lo, hi = np.where(rising, mid, lo), np.where(rising, hi, mid)
    fmax = np.min(al + be * lo[:, None], axis=1)
    alpha, beta = alpha.copy(), beta.copy()
    alpha[rows] = np.where(ng, fmax[:, None], al)
    beta[rows] = np.where(ng, 0.0, be)
    return alpha, beta


def _compose_scan(A, B, C):
    """Prefix compositions P_k = m_k o ... o m_0 of the maps m_k(x) = min(C_k, A_k + B_k x)
    (B_k >= 0; closed under composition), in log2(L) vectorized doubling steps."""
    A, B = A.copy(), B.copy()
    C = np.minimum(C, 1e300)              # finite, so that 0 * C is 0 (no caps: no bound)
    d = 1
    with np.errstate(over='ignore'):
        while d < A.size:
            Ad, Bd = A[d:], B[d:]
            C2 = np.minimum(C[d:], Ad + Bd * C[:-d])
            A[d:], B[d:], C[d:] = Ad + Bd * A[:-d], Bd * B[:-d], C2
            d *= 2
    return A, B, C


def _sweep(alpha, beta, cap, x0, rounds=24):
    """x_{k+1} = min(cap_k, min_r (alpha_kr + beta_kr x_k)), k = 0..M-1, from x_0 = ``x0``.

    Vectorized: pick the active row of every step at a guess of x, solve the recurrence with
    those rows by a composition scan, and repeat at the result until it is consistent (every
    step equal to its minimum over all rows): it then solves the recurrence exactly (up to
    rounding). Steps after the first one still inconsistent after ``rounds`` rounds are
    finished by the plain sequential loop.
    """
    M = alpha.shape[0]
    idx = np.arange(M)
    x = np.concatenate([[x0], cap])
    vals = np.empty_like(alpha)
    for _ in range(rounds):
        np.multiply(beta, x[:-1, None], out=vals)
        vals += alpha
        r = np.argmin(vals, axis=1)
        step = np.minimum(cap, vals[idx, r])
        with np.errstate(invalid='ignore'):             # inf == inf is consistent
            bad = (step != x[1:]) & ~(np.abs(step - x[1:]) <= 1e-12 * np.abs(step))
        if not bad.any():
            return x
        A, B = alpha[idx, r], beta[idx, r]
        # an active row that decreases in x: its value at the guess, as a constant
        A, B = np.where(B < 0, A + B * x[:-1], A), np.maximum(B, 0.0)
        PA, PB, PC = _compose_scan(A, B, cap)
        x = np.concatenate([[x0], np.minimum(PC, PA + PB * x0)])
    first = int(np.argmax(bad))
    al, be = alpha[first:].tolist(), beta[first:].tolist()
    xs = x[:first + 1].tolist() + [0.0] * (M - first)
    for j, (cl, a_, b_) in enumerate(zip(cap[first:].tolist(), al, be)):
        v = min([p + q * xs[first + j] for p, q in zip(a_, b_)])
        xs[first + j + 1] = v if v < cl else cl
    return np.array(xs)


def integrate_box(cap, rows, x_start=0.0, x_end=0.0):
    """:func:`integrate` for affine rows (from :func:`box_rows`), vectorized over the grid.

    Returns (x (G,), x0_max) as :func:`integrate` does; negative-slope backward rows are made
    monotone first (:func:`_monotone`).
    """
    (fa, fb), (ba, bb) = rows
    cap = np.asarray(cap, dtype=float)
    ba, bb = _monotone(ba, bb)
    back = _sweep(ba[::-1], bb[::-1], cap[:-1][::-1], float(x_end))[::-1]
    x = _sweep(fa, fb, back[1:], float(x_start))
    return np.maximum(x, 0.0), float(back[0])


def box_max_velocity(a, b, c, x_hi, eps=1e-12, iters=50):
    """Largest x <= ``x_hi`` (M,) for which some u satisfies |a_r u + b_r x| <= c_r for every
    row r; ``a``, ``b``, ``c``: (M, R).

    With w = c/|a| and r = b/a, row r admits u in [-w_r - r_r x, w_r - r_r x]; the rows meet iff
    F(x) = min_r (w_r - r_r x) - max_r (-w_r - r_r x) >= 0. F is concave and piecewise linear,
    positive at x = 0, so Newton's method from x_hi (where F < 0) moves left monotonically and
    lands exactly on the root after a few pieces. A row with a ~ 0 bounds x by c/|b| alone.
    Where ``x_hi`` is infinite, the closed form over all pairs of rows starts it.
    """
    big = np.abs(a) > eps
    aw = np.where(big, a, 1.0)
    r = np.where(big, b / aw, 0.0)
    w = np.where(big, c / np.abs(aw), np.inf)
    with np.errstate(divide='ignore', invalid='ignore'):
        alone = np.where(~big & (np.abs(b) > 0), c / np.abs(b), np.inf).min(axis=1)
    x = np.minimum(np.asarray(x_hi, dtype=float), alone)
    inf = ~np.isfinite(x)
    if inf.any():
        ri, wi = r[inf], w[inf]
        with np.errstate(divide='ignore', invalid='ignore'):
            d = ri[:, :, None] - ri[:, None, :]
            pair = np.where(d > 0, (wi[:, :, None] + wi[:, None, :]) / d, np.inf)
        x[inf] = np.minimum(x[inf], pair.min(axis=(1, 2)))
    todo = np.nonzero(np.isfinite(x))[0]
    for _ in range(iters):
        rr, ww, xx = r[todo], w[todo], x[todo]
        up = ww - rr * xx[:, None]
        low = -ww - rr * xx[:, None]
        jh, jl = np.argmin(up, axis=1), np.argmax(low, axis=1)
        k = np.arange(todo.size)
        F = up[k, jh] - low[k, jl]
        neg = F < -1e-12 * (np.abs(up[k, jh]) + np.abs(low[k, jl]))
        if not neg.any():
            break
        slope = rr[k, jl] - rr[k, jh]                 # F'(x) < 0 wherever F < 0
        todo, F, slope = todo[neg], F[neg], slope[neg]
        # a hair below the step (a lower cap is the safe side) so rounding cannot stall it
        x[todo] = (x[todo] - F / slope) * (1.0 - 1e-15)
    return np.maximum(x, 0.0)


# -- general constraints (boxes and norms) ---------------------------------------------------
def _u_bounds(x, lin, norms):
    """Bounds on sdd (u) at squared speeds x (G,) under box and norm constraints.

    ``lin``: list of (a (G, m), b (G, m), c (m,)) meaning |a u + b x| <= c per component;
    ``norms``: list of (a (G, 3), b (G, 3), c) meaning ||a u + b x|| <= c. Returns (lo, hi, ok).
    """
    lo = np.full(x.shape, -np.inf)
    hi = np.full(x.shape, np.inf)
    ok = np.ones(x.shape, dtype=bool)
    for a, b, c in lin:
        bx = b * x[:, None]
        big = np.abs(a) > 1e-12
        with np.errstate(divide='ignore', invalid='ignore'):
            l1 = (-c - bx) / a
            h1 = (c - bx) / a
        lo_i = np.where(big, np.minimum(l1, h1), -np.inf)
        hi_i = np.where(big, np.maximum(l1, h1), np.inf)
        ok &= np.all(big | (np.abs(bx) <= c), axis=1)
        lo = np.maximum(lo, lo_i.max(axis=1))
        hi = np.minimum(hi, hi_i.min(axis=1))
    for a, b, c in norms:
        aa = np.einsum('gi,gi->g', a, a)
        ab = np.einsum('gi,gi->g', a, b) * x
        bb = np.einsum('gi,gi->g', b, b) * x * x
        big = aa > 1e-24
        disc = ab * ab - aa * (bb - c * c)
        ok &= np.where(big, disc >= 0, bb <= c * c)
        sq = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide='ignore', invalid='ignore'):
            lo = np.maximum(lo, np.where(big, (-ab - sq) / aa, -np.inf))
            hi = np.minimum(hi, np.where(big, (-ab + sq) / aa, np.inf))
    return lo, hi, ok & (lo <= hi)


def _max_velocity_curve(xcap, lin, norms):
    """Largest feasible x = sd^2 per grid point (<= xcap), by bisection (vectorized)."""
    lo = np.zeros_like(xcap)
    hi = xcap.copy()
    inf = ~np.isfinite(hi)
    if inf.any():
        # expand until infeasible (or a very large number)
        h = np.ones(int(inf.sum()))
        for _ in range(200):
            sub = [(a[inf], b[inf], c) for a, b, c in lin]
            subn = [(a[inf], b[inf], c) for a, b, c in norms]
            feas = _u_bounds(h, sub, subn)[2]
            if not feas.any() or h.max() > 1e30:
                break
            h = np.where(feas, h * 4.0, h)
        hi[inf] = h
    feas = _u_bounds(hi, lin, norms)[2]
    lo = np.where(feas, hi, lo)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        f = _u_bounds(mid, lin, norms)[2]
        lo = np.where(f, mid, lo)
        hi = np.where(f, hi, mid)
        if np.all(hi - lo <= 1e-13 * np.maximum(hi, 1e-300)):
            break
    return lo


def time_optimal_grid(s, xcap, lin, norms, free_ends=(False, False)):
    """Time-optimal x = sd^2 on the grid s (rest to rest) under box and norm constraints.

    ``lin``/``norms`` as in :func:`_u_bounds`; ``xcap`` (G,) caps x (velocity limits).
    ``free_ends``: at an end where the path is stationary (dp/ds = 0 and q' = 0: the end
    effector and the joints are at rest whatever sd is) x starts/ends on the maximum velocity
    curve instead of 0 (e.g. sinusoid_path: there sd is only bounded by |p''| sd^2 <= a_max).
    """
    G = s.size
    ds = np.diff(s)
    mvc = _max_velocity_curve(xcap, lin, norms)
    x0_end = float(mvc[0]) if free_ends[0] else 0.0
    x1_end = float(mvc[-1]) if free_ends[1] else 0.0

    # per grid point, plain floats: the passes are sequential, numpy per point is overhead
    rows = [[] for _ in range(G)]
    for a, b, c in lin:
        cc = np.broadcast_to(np.asarray(c, dtype=float), a.shape[1:]).tolist()
        for k, (ak, bk) in enumerate(zip(a.tolist(), b.tolist())):
            rows[k].extend((0, ai, bi, ci) for ai, bi, ci in zip(ak, bk, cc))
    for a, b, c in norms:
        aa = np.einsum('gi,gi->g', a, a).tolist()
        ab = np.einsum('gi,gi->g', a, b).tolist()
        bb = np.einsum('gi,gi->g', b, b).tolist()
        for k in range(G):
            rows[k].append((1, aa[k], ab[k], bb[k], float(c)))
    inf = float('inf')
    sqrt = math.sqrt

    def bounds(k, x0, g=0.0):
        """[lo, hi] of u = sdd over an interval whose end k has x_k = x0 + g u (g = 0: x_k = x0
        fixed; g = +-2 ds: the other end's x is x0, the interval's x is linear in s).
        An empty norm constraint contributes its least-violating u (lo = hi) and clears ok."""
        lo, hi, ok = -inf, inf, True
        for r in rows[k]:
            if r[0] == 0:
                _, ai, bi, ci = r
                a_ = ai + g * bi                   # |a_ u + bi x0| <= ci
                if abs(a_) > 1e-12:
                    l1, h1 = (-ci - bi * x0) / a_, (ci - bi * x0) / a_
                    if a_ < 0:
                        l1, h1 = h1, l1
                    lo, hi = max(lo, l1), min(hi, h1)
            else:
                _, aa_, ab_, bb_, ci = r
                aa2 = aa_ + g * (2.0 * ab_ + g * bb_)  # ||(a + g b) u + b x0|| <= c
                if aa2 > 1e-24 * max(aa_, bb_, 1e-300):
                    abx = (ab_ + g * bb_) * x0
                    disc = abx * abx - aa2 * (bb_ * x0 * x0 - ci * ci)
                    ok = ok and disc >= 0
                    sq = sqrt(disc) if disc > 0 else 0.0
                    lo, hi = max(lo, (-abx - sq) / aa2), min(hi, (-abx + sq) / aa2)
        return lo, hi, ok

    # The acceleration u is constant on each grid interval (x = sd^2 linear in s) and must be
    # admissible at both of its ends: with x_{k+1} = x_k + 2 ds u that is a bound on u at k
    # (x_k known) and at k+1 (x_{k+1} depending on u). Both sides matter where one end is
    # degenerate (p'(s) = 0 at the ends of sinusoid_path: any u is admissible there).
    # Braking: where no u is admissible at k for the given x_{k+1}, or every admissible u
    # accelerates, the interval is left to the forward pass.
    def brake(k, x1):
        g = 2.0 * ds[k]
        lo1 = bounds(k + 1, x1)[0]
        lo0, _, ok0 = bounds(k, x1, -g)
        lo = max(lo0, lo1) if ok0 else lo1
        return x1 - g * lo if lo < 0 else inf

    def accelerate(k, x0):
        g = 2.0 * ds[k]
        return x0 + g * min(bounds(k, x0)[1], bounds(k + 1, x0, g)[1])

    cap = mvc.copy()
    cap[0] = max(cap[0], x0_end)
    x, _ = integrate(cap, brake, accelerate, x0_end, x1_end)
    if not np.all(x[1:-1] > 0):
        k = int(np.argmax(~(x[1:-1] > 0))) + 1
        raise InfeasibleError(f'time_optimal: the path cannot be traversed at s = {s[k]:.6g} '
                              f'(zero admissible speed under the limits)')
    return x


# -- the resulting time law ------------------------------------------------------------------
def interval_durations(s, x):
    """Duration (s) of every grid interval: 2 ds / (sd_k + sd_{k+1}) (u constant on it)."""
    v = np.sqrt(x)
    return 2.0 * np.diff(s) / (v[:-1] + v[1:])


def law_from_grid(s, x, t0=0.0):
    """Piecewise-quadratic s(t) (one-joint Trajectory) from sd^2 = x on the grid s."""
    v = np.sqrt(x)
    dt = interval_durations(s, x)
    u = (x[1:] - x[:-1]) / (2.0 * np.diff(s))
    tb = t0 + np.concatenate([[0.0], np.cumsum(dt)])
    coeffs = np.stack([s[:-1], v[:-1], 0.5 * u], axis=1)[:, :, None]
    return Trajectory.from_power_coeffs(tb, coeffs, ['s'])


# -- two-point (trapezoidal) steps: u at both ends of every interval --------------------------
def node_rows(a, b, c, eps=1e-12):
    """Node constraints |a u + b x| <= c (G, n) as u <= w - r x (upper) and u >= -w - r x
    (lower): (w, r) each (G, n); a row with a ~ 0 bounds no u (w = inf; its |b x| <= c is the
    maximum velocity curve's)."""
    big = np.abs(a) > eps
    aw = np.where(big, a, 1.0)
    return np.where(big, c / np.abs(aw), np.inf), np.where(big, b / aw, 0.0)


def step_rows(h, w, r):
    """Rows (alpha, beta) of y = min_j (p + h w_j) / (1 + h r_j) over rows with 1 + h r_j > 0
    (the others bound y from below only): the largest y with y <= p + h (w_j - r_j y)."""
    den = 1.0 + h[:, None] * r
    ok = (den > 0) & np.isfinite(w)
    dw = np.where(ok, den, 1.0)
    return np.where(ok, h[:, None] * w / dw, np.inf), np.where(ok, 1.0 / dw, 0.0)


def integrate_two_point(cap, w, r, h, x_start=0.0, x_end=0.0, restart=None, pin=None):
    """:func:`integrate_box` for the two-point rule: on interval k, x_{k+1} = x_k + h_k (u_k+ +
    u_{k+1}-) with the start's sdd u_k+ admissible at node k and the end's u_{k+1}- at node k+1
    (node rows (w, r) (G, n) from :func:`node_rows`, ``h`` (M,) interval lengths). This is the
    trapezoidal rule for dx/ds = 2 sdd: second order, where sdd constant on the interval is
    first order. Forward: z = x_k + h U_k(x_k), then x_{k+1} the largest y <= z + h U_{k+1}(y);
    backward alike with the lower bounds. Both are min-of-affine steps, interleaved and solved
    by the same vectorized sweeps. ``restart`` (M,) bool and ``pin`` (G,): the grid is several
    chains joined at the marked intervals, each with its own end values: across a marked
    interval k the forward pass restarts at pin[k+1] and the backward pass at pin[k] (both
    still under their node's cap). Returns (x (G,), x0_max).
    """
    cap = np.minimum(np.asarray(cap, dtype=float), 1e300)     # finite: 0 * cap is 0
    M = h.size
    inf = np.full(M, 1e300)                 # no cap on the intermediate steps

    def interleave(a1, b1, c1, a2, b2, c2):
        R = max(a1.shape[1], a2.shape[1])
        A = np.full((2 * M, R), np.inf)
        B = np.zeros((2 * M, R))
        A[0::2, :a1.shape[1]], B[0::2, :b1.shape[1]] = a1, b1
        A[1::2, :a2.shape[1]], B[1::2, :b2.shape[1]] = a2, b2
        C = np.empty(2 * M)
        C[0::2], C[1::2] = c1, c2
        # no bound as a huge finite intercept, so that 0 * A is 0 in the compositions
        return np.minimum(A, 1e300), B, C

    hw = h[:, None]
    # backward, from node k+1 to k: y = x_{k+1} - h L_{k+1}(x_{k+1}), then x_k = y - h L_k(x_k)
    wb, rb = w[1:][::-1], r[1:][::-1]
    hb = h[::-1]
    a1, b1 = np.where(np.isfinite(wb), hb[:, None] * wb, np.inf), 1.0 + hb[:, None] * rb
    a1, b1 = _monotone(a1, b1)
    a2, b2 = step_rows(hb, w[:-1][::-1], -r[:-1][::-1])
    A, B, C = interleave(a1, b1, inf, a2, b2, cap[:-1][::-1])
    if restart is not None:
        _restart(A, B, restart[::-1], pin[:-1][::-1])
    back = _sweep(A, B, C, float(x_end))[0::2][::-1]
    # forward, from node k to k+1: z = x_k + h U_k(x_k), then x_{k+1} <= z + h U_{k+1}(x_{k+1})
    a1, b1 = np.where(np.isfinite(w[:-1]), hw * w[:-1], np.inf), 1.0 - hw * r[:-1]
    a2, b2 = step_rows(h, w[1:], r[1:])
    A, B, C = interleave(a1, b1, inf, a2, b2, back[1:])
    if restart is not None:
        _restart(A, B, restart, pin[1:])
    x = _sweep(A, B, C, float(x_start))[0::2]
    return np.maximum(x, 0.0), float(back[0])


def _restart(A, B, mark, value):
    """In interleaved two-point steps (2M, R): the marked intervals' first step the constant
    ``value`` and their second step the identity (its cap still applies)."""
    k = 2 * np.nonzero(mark)[0]
    A[k], B[k] = 1e300, 0.0
    A[k, 0] = value[mark]
    A[k + 1], B[k + 1] = 1e300, 0.0
    A[k + 1, 0], B[k + 1, 0] = 0.0, 1.0
