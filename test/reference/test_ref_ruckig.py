"""Standing cross-check of the trapezoid against Ruckig (second order: max_jerk = inf).

Seeded random cases: rest to rest, moving starts (also over vmax), tiny and zero moves, and
distances at the reach-vmax boundary d = vmax^2/amax (from rest) and its moving-start form.
Durations must agree to 1e-9 relative, per joint (Ruckig's independent minimum durations) and
synchronized; the binding joint's peak velocity must equal Ruckig's profile's.
"""

import math

import numpy as np
import pytest

from trajectory_planner import profiles
from trajectory_planner.peaks import peak_abs

ruckig = pytest.importorskip('ruckig')

N_JOINTS = 6
CASES = 1500
KINDS = ['rest', 'moving', 'over_vmax', 'tiny', 'boundary', 'moving_boundary', 'spread']


def _ruckig(otg, inp, out, q0, v0, qf, vmax, amax):
    """Ruckig's synchronized duration, or None where its own synchronization gives up."""
    n = len(q0)
    inp.current_position = list(q0)
    inp.current_velocity = list(v0)
    inp.current_acceleration = [0.0] * n
    inp.target_position = list(qf)
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = list(vmax)
    inp.max_acceleration = list(amax)
    inp.max_jerk = [math.inf] * n
    try:
        res = otg.calculate(inp, out)
    except ruckig.RuckigError:          # Ruckig's own synchronization fails on a few extremes
        return None
    assert res in (ruckig.Result.Working, ruckig.Result.Finished), res
    return out.duration


def _cases(kind, count, rng):
    n = N_JOINTS
    for _ in range(count):
        vmax = rng.uniform(0.1, 3.0, n)
        amax = rng.uniform(0.1, 10.0, n)
        q0 = rng.uniform(-3, 3, n)
        qf = rng.uniform(-3, 3, n)
        v0 = np.zeros(n)
        if kind == 'moving':
            v0 = rng.uniform(-1, 1, n) * vmax
        elif kind == 'over_vmax':
            v0 = rng.choice([-1, 1], n) * rng.uniform(1.0, 2.0, n) * vmax
        elif kind == 'tiny':
            qf = q0 + rng.choice([0.0, 1e-12, 1e-6, 1e-3], n) * rng.choice([-1, 1], n)
            v0 = rng.choice([0.0, 1e-9], n) * vmax
        elif kind == 'boundary':
            # |dq| at vmax^2 / amax, exactly or within 1e-15..1e-6: reach-vmax meets triangle
            rel = rng.choice([-1, 0, 1], n) * rng.choice([1e-15, 1e-12, 1e-8, 1e-6], n)
            qf = q0 + rng.choice([-1, 1], n) * vmax ** 2 / amax * (1.0 + rel)
        elif kind == 'moving_boundary':
            # from v0 towards the goal the peak sqrt(amax d + v0^2/2) reaches vmax at
            # d = (vmax^2 - v0^2/2) / amax
            v0 = rng.uniform(0, 1, n) * vmax
            rel = rng.choice([-1, 0, 1], n) * rng.choice([1e-15, 1e-12, 1e-8, 1e-6], n)
            sgn = rng.choice([-1, 1], n)
            v0 = sgn * v0
            qf = q0 + sgn * (vmax ** 2 - 0.5 * v0 ** 2) / amax * (1.0 + rel)
        elif kind == 'spread':
            # limits four decades apart (Ruckig refuses durations over 7,600 s)
            vmax = 10.0 ** rng.uniform(-1.5, 2, n)
            amax = 10.0 ** rng.uniform(-1, 3, n)
            v0 = rng.uniform(-1, 1, n) * vmax
        yield q0, v0, qf, vmax, amax


@pytest.mark.parametrize('kind', KINDS)
def test_durations_and_peaks_equal_ruckig(kind):
    rng = np.random.default_rng(KINDS.index(kind) + 14)
    otg, inp, out = (ruckig.Ruckig(N_JOINTS), ruckig.InputParameter(N_JOINTS),
                     ruckig.Trajectory(N_JOINTS))
    worst_T = worst_own = worst_peak = 0.0
    compared = 0
    for q0, v0, qf, vmax, amax in _cases(kind, CASES, rng):
        if not np.any(qf != q0) and not np.any(v0):
            continue
        tr = profiles.trapezoid_from_state(q0, v0, qf, vmax, amax)
        T_ref = _ruckig(otg, inp, out, q0, v0, qf, vmax, amax)
        # exact start and end states, and limits kept (a start over vmax only comes down)
        np.testing.assert_array_equal(tr.curve(tr.t0, 1), v0)
        assert np.all(tr.curve(tr.tf, 1) == 0.0)
        np.testing.assert_allclose(tr.curve(tr.tf), qf, rtol=0,
                                   atol=16e-16 * max(1, np.abs(qf).max()))
        pv, pa = peak_abs(tr, 1), peak_abs(tr, 2)
        assert np.all(pa <= amax * (1 + 1e-12))
        assert np.all(pv <= np.maximum(vmax, np.abs(v0)) * (1 + 1e-12))
        if T_ref is None:
            continue
        compared += 1
        worst_T = max(worst_T, abs(tr.duration - T_ref) / T_ref)
        own = profiles.trapezoid_min_times(q0, qf, vmax, amax, v0)
        own_ref = np.array(out.independent_min_durations)
        worst_own = max(worst_own, float(np.max(np.abs(own - own_ref)
                                                / np.maximum(own_ref, 1e-300))))
        # the binding joint's profile is unique: its peak |qd| is Ruckig's
        j = int(np.argmax(own_ref))
        p = out.profiles[0][j]
        peak_ref = max(abs(v0[j]), max(abs(v) for v in p.v))
        worst_peak = max(worst_peak, abs(pv[j] - peak_ref) / peak_ref)
    assert compared >= 0.95 * CASES
    assert worst_T <= 1e-9, f'{kind}: synchronized durations differ by {worst_T:.3g} (rel)'
    assert worst_own <= 1e-9, f'{kind}: per-joint minimum times differ by {worst_own:.3g}'
    assert worst_peak <= 1e-9, f'{kind}: binding peak velocities differ by {worst_peak:.3g}'


def test_zero_moves_take_no_time_like_ruckig():
    otg, inp, out = ruckig.Ruckig(3), ruckig.InputParameter(3), ruckig.Trajectory(3)
    q = [0.3, -1.0, 2.0]
    T_ref = _ruckig(otg, inp, out, q, [0.0] * 3, q, [1.0] * 3, [2.0] * 3)
    assert T_ref == 0.0
    assert np.all(profiles.trapezoid_min_times(q, q, 1.0, 2.0) == 0.0)
    # a Trajectory lasts > 0 s: with a minimum duration the arm holds q exactly
    tr = profiles.trapezoid_from_state(q, [0.0] * 3, q, [1.0] * 3, [2.0] * 3, min_duration=1e-3)
    t = np.linspace(tr.t0, tr.tf, 11)
    np.testing.assert_array_equal(tr.position(t), np.tile(q, (11, 1)))
    np.testing.assert_array_equal(tr.velocity(t), 0.0)
    # one joint at rest on its goal, the others moving: it stays put for the whole move
    tr = profiles.trapezoid_from_state(q, [0.0, 0.5, 0.0], [0.3, 0.0, 2.5], [1.0] * 3,
                                       [2.0] * 3)
    T_ref = _ruckig(otg, inp, out, q, [0.0, 0.5, 0.0], [0.3, 0.0, 2.5], [1.0] * 3, [2.0] * 3)
    assert tr.duration == pytest.approx(T_ref, rel=1e-12)
    t = np.linspace(tr.t0, tr.tf, 101)
    np.testing.assert_array_equal(tr.position(t)[:, 0], 0.3)


def test_batch_equals_single_plans_and_ruckig():
    rng = np.random.default_rng(3)
    N = 300
    q0 = rng.uniform(-2, 2, (N, N_JOINTS))
    qf = rng.uniform(-2, 2, (N, N_JOINTS))
    vmax = rng.uniform(0.2, 2.0, N_JOINTS)
    amax = rng.uniform(0.5, 5.0, N_JOINTS)
    v0 = rng.uniform(-1, 1, (N, N_JOINTS)) * vmax
    b = profiles.trapezoid_batch(q0, qf, vmax, amax, v0=v0, t0=2.0)
    t = 2.0 + np.linspace(0, b.duration.max(), 257)
    for order in (0, 1, 2):
        got = b.evaluate(t, order)
        for i in range(0, N, 37):
            ref = profiles.trapezoid_from_state(q0[i], v0[i], qf[i], vmax, amax, t0=2.0)
            np.testing.assert_allclose(got[i], ref.evaluate(t, order), rtol=1e-12, atol=1e-12)
    otg, inp, out = (ruckig.Ruckig(N_JOINTS), ruckig.InputParameter(N_JOINTS),
                     ruckig.Trajectory(N_JOINTS))
    for i in range(0, N, 11):
        T_ref = _ruckig(otg, inp, out, q0[i], v0[i], qf[i], vmax, amax)
        assert T_ref is not None and b.duration[i] == pytest.approx(T_ref, rel=1e-12)
