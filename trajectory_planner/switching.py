"""Switching times of a sampled motion: where its highest piecewise-constant derivative changes.

A recorded plan is only samples (t, q, qd, qdd). An LSPB or trapezoid has a piecewise-constant
qdd (steps at the blend times t_b and t_f - t_b), an S-curve a piecewise-constant jerk (qdd with
kinks at its phase switches); between two switches the signal y = qdd is a line. :func:`breaks`
finds those lines in the samples and puts each switch where the lines on either side meet, which
is exact for such motions whatever the sample times:

* the slope of y over every sample interval (the mean jerk) is constant along a phase; runs of
  at least ``min_run`` intervals with equal slopes (within ``rtol`` of the largest slope) are the
  phases, the intervals between two runs contain the switch;
* when y is continuous there (an S-curve's kink) the switch is where the two lines of y cross;
* when y steps (an LSPB's acceleration step), where the two parabolas of its integral yi (qd)
  meet, qd being continuous;
* a signal whose runs cover less than ``coverage`` of its intervals (a quintic, the joints of a
  Cartesian circle) is not piecewise: no switching times (None).

Phases shorter than ``min_run`` sample intervals are merged into one switch between their
neighbours. Times in s; any units for y and yi (yi's unit x s = y's unit).
"""

from collections import namedtuple

import numpy as np

__all__ = ['Switches', 'breaks', 'switching_times', 'blend_labels']

Switches = namedtuple('Switches', 'times steps flat')
Switches.__doc__ = """Switches of a signal: ``times`` (K,) s, ``steps`` (K,) bool (the signal steps
there rather than bends), ``flat``: every phase of it is constant (slope 0: an LSPB's qdd)."""


def _runs(equal):
    """(start, stop) interval indices of the runs of True-linked intervals: ``equal[k]`` says
    intervals k and k + 1 belong together."""
    cut = np.flatnonzero(~equal) + 1
    starts = np.concatenate(([0], cut))
    stops = np.concatenate((cut, [equal.size + 1]))
    return starts, stops


def _solve_in(coef, lo, hi, slack):
    """Roots of the polynomial ``coef`` (highest power first) in [lo - slack, hi + slack]."""
    coef = np.trim_zeros(np.asarray(coef, dtype=float), 'f')
    if coef.size < 2:
        return np.empty(0)
    r = np.roots(coef)
    r = r[np.abs(r.imag) <= 1e-9 * max(1.0, abs(hi))].real
    return r[(r >= lo - slack) & (r <= hi + slack)]


def breaks(t, y, yi=None, rtol=1e-6, min_run=2, coverage=0.8):
    """Switches of a signal y(t) that is piecewise linear (its slope piecewise constant).

    t: (N,) increasing sample times (s); y: (N,) the samples; yi: (N,) the samples of its
    integral (dyi/dt = y), used to place a switch where y steps. Returns :data:`Switches`, or
    None when y is not piecewise linear (see the module's description).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = np.concatenate(([True], np.diff(t) > 0))       # repeated stamps carry nothing
    t, y = t[keep], y[keep]
    yi = None if yi is None else np.asarray(yi, dtype=float)[keep]
    if t.size < 3:
        return None
    dt = np.diff(t)
    s = np.diff(y) / dt                                    # the slope over each interval
    scale = float(np.abs(s).max())
    if scale == 0.0:                                       # one line
        return Switches(np.empty(0), np.zeros(0, dtype=bool), True)
    tol = rtol * scale
    starts, stops = _runs(np.abs(np.diff(s)) <= tol)
    long = stops - starts >= min_run
    if (stops - starts)[long].sum() < coverage * s.size:
        return None
    starts, stops = starts[long], stops[long]
    flat = all(abs(float(s[a:b].mean())) <= tol for a, b in zip(starts, stops))
    y_tol = rtol * float(np.abs(y).max()) + 1e-12
    yi_tol = None if yi is None else rtol * float(np.abs(yi).max()) + 1e-12
    out, steps = [], []
    for a0, a1, b0, b1 in zip(starts[:-1], stops[:-1], starts[1:], stops[1:]):
        la, lb = float(s[a0:a1].mean()), float(s[b0:b1].mean())
        ia, ib = a1, b0                                    # last sample of A, first of B
        ta, tb = t[ia], t[ib]
        # the lines of y: y_a + la (t - ta) and y_b + lb (t - tb)
        gap = (y[ib] - lb * (tb - ta)) - y[ia]             # B's line minus A's at ta
        if abs(la - lb) <= 2 * tol and abs(gap) <= y_tol:
            continue                                       # the same line: no switch
        slack = 1e-9 * max(1.0, abs(tb))
        if abs(la - lb) > 2 * tol:                         # the lines cross ...
            tx = ta + gap / (la - lb)
            if ta - slack <= tx <= tb + slack:
                ok = yi is None
                if not ok:                                 # ... and the integrals agree there
                    da = yi[ia] + y[ia] * (tx - ta) + 0.5 * la * (tx - ta) ** 2
                    db = yi[ib] + y[ib] * (tx - tb) + 0.5 * lb * (tx - tb) ** 2
                    ok = abs(da - db) <= yi_tol
                if ok:
                    out.append(min(max(tx, ta), tb))
                    steps.append(False)
                    continue
        tx = 0.5 * (ta + tb)
        if yi is not None:                                 # y steps: yi continuous
            # yi_A(t) - yi_B(t) as a polynomial in u = t - ta
            d = tb - ta
            c2 = 0.5 * (la - lb)
            c1 = y[ia] - y[ib] + lb * d
            c0 = yi[ia] - yi[ib] + y[ib] * d - 0.5 * lb * d * d
            r = _solve_in([c2, c1, c0], 0.0, d, slack)
            if r.size:
                tx = ta + float(np.clip(r[np.argmin(np.abs(r - 0.5 * d))], 0.0, d))
        out.append(tx)
        steps.append(True)
    return Switches(np.array(out), np.array(steps, dtype=bool), flat)


def switching_times(t, qd, qdd, rtol=1e-6):
    """Per joint, the switching times of a sampled plan: where its qdd steps (LSPB, trapezoid,
    via points of a cubic) or its jerk changes (S-curve phases), from :func:`breaks` on qdd with
    its integral qd.

    t: (N,) s; qd, qdd: (N, n). Returns a list of n entries, each :data:`Switches` or None for a
    joint whose qdd is not piecewise linear.
    """
    qd = np.asarray(qd, dtype=float).reshape(len(t), -1)
    qdd = np.asarray(qdd, dtype=float).reshape(len(t), -1)
    return [breaks(t, qdd[:, j], qd[:, j], rtol=rtol) for j in range(qdd.shape[1])]


def blend_labels(times, t0, tf, flat):
    """Labels of the switching times ``times`` (s) of a motion over [t0, tf]: the lecture's
    ``t_b`` and ``t_f - t_b`` for the two switches of a symmetric LSPB (``flat``: constant
    acceleration between the switches; each switch its blend time from the nearer end, equal
    within 1e-6 of the duration), else t_1, t_2, ... (mathtext)."""
    times = np.asarray(times, dtype=float)
    if flat and times.size == 2 and \
            abs((times[0] - t0) - (tf - times[1])) <= 1e-6 * max(tf - t0, 1e-9):
        return ['$t_b$', '$t_f - t_b$']
    return [f'$t_{{{k + 1}}}$' for k in range(times.size)]
