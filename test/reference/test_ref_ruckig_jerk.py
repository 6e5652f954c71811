"""Cross-check of the jerk-limited S-curves (profiles/scurve.py) against Ruckig.

Rest to rest (our own closed form, the batch): durations of 10,000 seeded random 6-joint moves
per kind (rest, tiny and zero moves, limits decades apart per joint, the case boundaries reach
vmax / reach amax; there Ruckig itself fails on about 12% of the moves, which are left out)
must equal Ruckig's to 1e-9 relative (the issue asks 1e-6), synchronized and per joint; 2,000
of each are built as trajectories and checked for exact peaks within v/a/j limits and exact
end states.

From a moving state (Ruckig computes the profile, we convert it): 2,000 cases per kind (moving
start, moving target, start velocity over vmax, start acceleration over amax, limits decades
apart, tiny and zero moves from tiny or small velocities): the trajectory lasts Ruckig's
duration (to 1e-12: the refinement of the phase durations keeps it), starts and ends on the
given states to ~1e-12 relative, has |jerk| <= jmax everywhere (so q, qd, qdd are continuous: a
step would be an infinite peak) and is within vmax and amax from its ``brake_time`` on, exactly
(peaks.peak_abs / check_limits at 1 + 1e-9). On tiny moves Ruckig's profile can miss the target
by ~1e-8 (its tolerance); such a joint gets the quintic between its states, and where that
would exceed a limit (at most 2% of the tiny moves) the plan is refused.
"""

import numpy as np
import pytest
from scipy.interpolate import PPoly

from trajectory_planner import profiles
from trajectory_planner.errors import InfeasibleError
from trajectory_planner.limits import check_limits
from trajectory_planner.peaks import peak_abs
from trajectory_planner.trajectory import Trajectory

ruckig = pytest.importorskip('ruckig')

N_REST = 10_000
N_STATE = 2_000
REST_KINDS = ['rest', 'tiny_zero', 'spread', 'boundary']
STATE_KINDS = ['moving_start', 'moving_target', 'over_vmax', 'over_amax', 'spread_moving',
               'tiny_moving']


class Ref:
    """One Ruckig instance for n joints; ``solve`` returns (duration, per-joint minimum
    durations) or None where Ruckig finds no solution."""

    def __init__(self, n):
        self.otg, self.inp, self.out = (ruckig.Ruckig(n), ruckig.InputParameter(n),
                                        ruckig.Trajectory(n))

    def solve(self, q0, v0, a0, qf, vf, af, vmax, amax, jmax):
        inp = self.inp
        inp.current_position, inp.current_velocity = list(q0), list(v0)
        inp.current_acceleration = list(a0)
        inp.target_position, inp.target_velocity = list(qf), list(vf)
        inp.target_acceleration = list(af)
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = list(vmax), list(amax), list(jmax)
        try:
            self.otg.calculate(inp, self.out)
        except (ruckig.RuckigError, ValueError):
            return None
        return self.out.duration, np.array(self.out.independent_min_durations)


def _limits(rng, shape, spread=False):
    if spread:
        return (10.0 ** rng.uniform(-1.0, 1.5, shape), 10.0 ** rng.uniform(-1.0, 2.0, shape),
                10.0 ** rng.uniform(-0.5, 3.0, shape))
    return (rng.uniform(0.1, 3.0, shape), rng.uniform(0.1, 10.0, shape),
            rng.uniform(0.5, 60.0, shape))


def _rest_cases(kind, rng, N, n=6):
    vmax, amax, jmax = _limits(rng, (N, n), spread=kind == 'spread')
    q0 = rng.uniform(-3, 3, (N, n))
    qf = rng.uniform(-3, 3, (N, n))
    if kind == 'tiny_zero':
        step = rng.choice([0.0, 1e-12, 1e-9, 1e-6, 1e-3], (N, n)) * rng.choice([-1, 1], (N, n))
        qf = q0 + step
    elif kind == 'boundary':
        # |dq| at the distance where the profile reaches vmax (d_V) or amax (2 A^3 / J^2),
        # exactly or within 1e-12 .. 1e-6 relative
        A, V, J = amax, vmax, jmax
        tj = np.where(V * J >= A * A, A / J, np.sqrt(V / J))
        ta = np.maximum(V / A - A / J, 0.0) * (V * J >= A * A)
        d = np.where(rng.uniform(size=(N, n)) < 0.5, V * (2 * tj + ta), 2 * A ** 3 / J ** 2)
        rel = rng.choice([-1, 0, 1], (N, n)) * rng.choice([1e-12, 1e-9, 1e-6], (N, n))
        qf = q0 + rng.choice([-1, 1], (N, n)) * d * (1 + rel)
    return q0, qf, vmax, amax, jmax


@pytest.mark.parametrize('kind', REST_KINDS)
def test_rest_to_rest_closed_form_equals_ruckig(kind):
    rng = np.random.default_rng(REST_KINDS.index(kind) + 120)
    q0, qf, vmax, amax, jmax = _rest_cases(kind, rng, N_REST)
    batch = profiles.scurve_batch(q0, qf, vmax, amax, jmax)
    ref = Ref(q0.shape[1])
    zero = [0.0] * q0.shape[1]
    worst_T = worst_own = 0.0
    compared = 0
    for i in range(N_REST):
        got = ref.solve(q0[i], zero, zero, qf[i], zero, zero, vmax[i], amax[i], jmax[i])
        if got is None:
            continue
        compared += 1
        T_ref, own_ref = got
        if T_ref == 0.0:
            assert batch.duration[i] == 0.0
            continue
        worst_T = max(worst_T, abs(batch.duration[i] - T_ref) / T_ref)
        own = profiles.scurve_min_times(q0[i], qf[i], vmax[i], amax[i], jmax[i])
        moving = own_ref > 0
        worst_own = max(worst_own, float(np.max(np.abs(own - own_ref)[moving] / own_ref[moving],
                                                initial=0.0)))
    # Ruckig's step 1 fails on some moves exactly at its case boundaries (about 2% of single
    # joints here, 12% of 6-joint moves): those are compared where it solves them
    assert compared >= (0.8 if kind == 'boundary' else 0.99) * N_REST
    assert worst_T <= 1e-9, f'{kind}: synchronized durations differ by {worst_T:.3g} (rel)'
    assert worst_own <= 1e-9, f'{kind}: per-joint minimum times differ by {worst_own:.3g}'
    # the trajectories themselves: exact peaks within the limits, exact end states
    checked = 0
    for i in range(N_STATE):
        if not batch.duration[i] > 0:
            continue
        tr = batch.trajectory(i)
        rep = check_limits(tr, vmax[i], amax[i], jmax[i])
        assert rep.ok, f'{kind} plan {i}: {rep.worst}'
        scale = 1e-12 * max(1.0, np.abs(qf[i]).max())
        assert np.abs(tr.curve(tr.tf) - qf[i]).max() <= scale
        assert np.abs(tr.curve(tr.t0) - q0[i]).max() <= scale
        for order in (1, 2):
            assert np.abs(tr.curve([tr.t0, tr.tf], order)).max() <= 1e-12 * max(1, vmax[i].max())
        assert tr.duration == batch.duration[i]
        checked += 1
    assert checked >= 0.9 * N_STATE


def _state_cases(kind, rng, N, n=4):
    for _ in range(N):
        vmax, amax, jmax = _limits(rng, n, spread=kind == 'spread_moving')
        q0 = rng.uniform(-3, 3, n)
        qf = rng.uniform(-3, 3, n)
        z = np.zeros(n)
        v0, a0, vf, af = z, z, z, z
        if kind in ('moving_start', 'spread_moving'):
            v0 = rng.uniform(-1, 1, n) * vmax
            a0 = rng.uniform(-1, 1, n) * np.minimum(amax, np.sqrt(2 * jmax * (vmax - abs(v0))))
        elif kind == 'moving_target':
            vf = rng.uniform(-1, 1, n) * vmax
            af = rng.uniform(-1, 1, n) * np.minimum(amax, np.sqrt(2 * jmax * (vmax - abs(vf))))
            v0 = rng.uniform(-0.5, 0.5, n) * vmax
        elif kind == 'over_vmax':
            v0 = rng.choice([-1, 1], n) * rng.uniform(1.0, 2.0, n) * vmax
            a0 = rng.uniform(-0.5, 0.5, n) * amax
        elif kind == 'over_amax':
            a0 = rng.choice([-1, 1], n) * rng.uniform(1.0, 2.0, n) * amax
            v0 = rng.uniform(-0.5, 0.5, n) * vmax
        elif kind == 'tiny_moving':
            # tiny and zero moves from tiny or small start velocities (the joint must come back)
            qf = q0 + rng.choice([0.0, 1e-12, 1e-6, 1e-3], n) * rng.choice([-1, 1], n)
            v0 = rng.choice([0.0, 1e-9, 1e-6, 1e-2], n) * rng.choice([-1, 1], n) * vmax
            a0 = rng.choice([0.0, 1e-9, 1e-3], n) * rng.choice([-1, 1], n) * amax
        yield q0, v0, a0, qf, vf, af, vmax, amax, jmax


def _after(traj, t):
    """The part of ``traj`` on [t, tf], exact: its pieces after t and the piece around t
    re-expanded at t."""
    pp = traj.curve
    i = int(np.searchsorted(pp.x, t, side='right')) - 1
    first = np.array([pp(t, nu) / f for nu, f in ((3, 6.0), (2, 2.0), (1, 1.0), (0, 1.0))])
    c = np.concatenate([first[:, None, :], pp.c[:, i + 1:]], axis=1)
    return Trajectory(PPoly.construct_fast(c, np.concatenate([[t], pp.x[i + 1:]])))


@pytest.mark.parametrize('kind', STATE_KINDS)
def test_from_state_keeps_ruckig_duration_exact_states_and_limits(kind):
    rng = np.random.default_rng(STATE_KINDS.index(kind) + 220)
    ref = Ref(4)
    compared = braked = refused = 0
    worst_T = worst_end = 0.0
    for q0, v0, a0, qf, vf, af, vmax, amax, jmax in _state_cases(kind, rng, N_STATE):
        got = ref.solve(q0, v0, a0, qf, vf, af, vmax, amax, jmax)
        if got is None:                      # Ruckig finds none (e.g. over its 7.6e3 s bound)
            with pytest.raises(ValueError):
                profiles.scurve_from_state(q0, v0, a0, qf, vmax, amax, jmax, vf, af)
            continue
        compared += 1
        try:
            tr = profiles.scurve_from_state(q0, v0, a0, qf, vmax, amax, jmax, vf, af, t0=1.5)
        except InfeasibleError as exc:
            # Ruckig's profile misses the target (a tiny move ending 1e-8 off) and the quintic
            # that replaces it would exceed a limit: refused, never returned over a limit
            assert 'the quintic that replaces it exceeds' in str(exc), exc
            refused += 1
            continue
        T_ref = got[0]
        worst_T = max(worst_T, abs(tr.duration - T_ref) / T_ref)
        for order, (start, end) in enumerate(((q0, qf), (v0, vf), (a0, af))):
            s, e = tr.curve([tr.t0, tr.tf], order)
            scale = max(1.0, np.abs(start).max(), np.abs(end).max())
            worst_end = max(worst_end, np.abs(s - start).max() / scale,
                            np.abs(e - end).max() / scale)
        assert np.all(peak_abs(tr, 3) <= jmax * (1 + 1e-9)), kind
        outside = np.any((np.abs(v0) > vmax) | (np.abs(a0) > amax)
                         | (np.abs(v0 + a0 * np.abs(a0) / (2 * jmax)) > vmax))
        if outside:
            braked += 1
            assert tr.brake_time > 0 and 'outside the limits' in tr.note
            part = _after(tr, tr.t0 + tr.brake_time)
        else:
            assert tr.brake_time == 0.0 and tr.note == ''
            part = tr
        rep = check_limits(part, vmax, amax, jmax)
        assert rep.ok, f'{kind}: {rep.worst}'
    assert compared >= 0.95 * N_STATE
    assert refused <= (0.02 * compared if kind == 'tiny_moving' else 0), refused
    if kind.startswith('over'):
        assert braked == compared
    assert worst_T <= 1e-12, f'{kind}: durations differ from Ruckig by {worst_T:.3g} (rel)'
    assert worst_end <= 1e-12, f'{kind}: end states off by {worst_end:.3g} (rel)'


def test_rest_batch_equals_single_plans():
    rng = np.random.default_rng(5)
    q0, qf, vmax, amax, jmax = _rest_cases('rest', rng, 50)
    b = profiles.scurve_batch(q0, qf, vmax, amax, jmax, t0=0.5)
    for i in range(0, 50, 7):
        single = profiles.scurve(q0[i], qf[i], vmax[i], amax[i], jmax[i], t0=0.5)
        tr = b.trajectory(i)
        t = np.linspace(single.t0, single.tf, 101)
        for order in range(4):
            np.testing.assert_array_equal(tr.evaluate(t, order), single.evaluate(t, order))
