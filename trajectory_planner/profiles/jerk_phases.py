"""Integration of phases of constant jerk (the S-curves' phase tables, any number of joints)."""

import numpy as np

__all__ = ['boundary_states', 'integrate']


def integrate(p, v, a, j, h):
    """State after h s of constant jerk j from (p, v, a) (h < 0: before)."""
    return (p + h * (v + h * (0.5 * a + h * j / 6.0)), v + h * (a + 0.5 * h * j), a + h * j)


def boundary_states(state, jerk, dur):
    """(q, qd, qdd) at every phase boundary, (3, n, K + 1), from ``state`` (each (n,)) through
    phases of constant jerk (n, K) lasting dur (n, K) (negative: backwards in time)."""
    n = jerk.shape[0]
    z = np.zeros((n, 1))
    jh = jerk * dur
    a = np.asarray(state[2], dtype=float)[:, None] + np.concatenate([z, np.cumsum(jh, 1)], 1)
    dv = dur * (a[:, :-1] + 0.5 * jh)
    v = np.asarray(state[1], dtype=float)[:, None] + np.concatenate([z, np.cumsum(dv, 1)], 1)
    dp = dur * (v[:, :-1] + dur * (0.5 * a[:, :-1] + jh / 6.0))
    p = np.asarray(state[0], dtype=float)[:, None] + np.concatenate([z, np.cumsum(dp, 1)], 1)
    return np.stack([p, v, a])
