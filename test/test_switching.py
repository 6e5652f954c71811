"""Switching times of sampled motions, and the circle through end-effector points.

Every expected value is a closed form: the lecture's LSPB blend time t_b = (q0 - qf + V tf) / V,
an S-curve's phase switches as the running sum of its phase durations (the motion integrated
here, phase by phase, from its jerk table), the via time of two cubics joined with an
acceleration step, and points on a known circle.
"""

import numpy as np
import pytest

from trajectory_planner.switching import blend_labels, breaks, switching_times
from trajectory_planner.task_space import circle_angle, fit_circle


def _ns(t):
    """Times as time_from_start carries them: whole nanoseconds."""
    return np.round(np.asarray(t) * 1e9) / 1e9


def lspb(t, q0, qf, V, tf):
    """The lecture's LSPB (q, qd, qdd) and its blend time."""
    tb = (q0 - qf + V * tf) / V
    a = V / tb
    q = np.where(t < tb, q0 + 0.5 * a * t ** 2,
                 np.where(t < tf - tb, q0 + 0.5 * a * tb ** 2 + V * (t - tb),
                          qf - 0.5 * a * (tf - t) ** 2))
    qd = np.where(t < tb, a * t, np.where(t < tf - tb, V, a * (tf - t)))
    qdd = np.where(t < tb, a, np.where(t < tf - tb, 0.0, -a))
    return q, qd, qdd, tb


def jerk_motion(t, jerks, durations):
    """q, qd, qdd at t of the motion from rest with jerk ``jerks[i]`` for ``durations[i]`` s."""
    edges = np.concatenate(([0.0], np.cumsum(durations)))
    state = [np.zeros(3)]
    for j, d in zip(jerks, durations):                     # exact: constant jerk per phase
        a, v, p = state[-1]
        state.append(np.array([a + j * d, v + a * d + j * d ** 2 / 2,
                               p + v * d + a * d ** 2 / 2 + j * d ** 3 / 6]))
    k = np.clip(np.searchsorted(edges, t, side='right') - 1, 0, len(jerks) - 1)
    a, v, p = np.array(state)[k].T
    j = np.asarray(jerks)[k]
    u = t - edges[k]
    return (p + v * u + a * u ** 2 / 2 + j * u ** 3 / 6, v + a * u + j * u ** 2 / 2, a + j * u,
            edges[1:-1])


@pytest.mark.parametrize('n', [173, 201, 1001])
def test_lspb_blend_times_from_samples(n):
    t = _ns(np.linspace(0.0, 3.0, n))
    q, qd, qdd, tb = lspb(t, 0.2, 1.7, 0.9, 3.0)
    (times, steps, flat), = switching_times(t, qd[:, None], qdd[:, None])
    np.testing.assert_allclose(times, [tb, 3.0 - tb], atol=1e-8)
    assert steps.all() and flat                              # qdd constant between them
    assert blend_labels(times, 0.0, 3.0, flat) == ['$t_b$', '$t_f - t_b$']


def test_scurve_phase_switches_from_samples():
    # 7 phases: +j, 0, -j, cruise, -j, 0, +j (accelerating to 1.2 rad/s at 2 rad/s^2, j = 10)
    d = [0.2, 0.4, 0.2, 0.77, 0.2, 0.4, 0.2]
    jerks = [10.0, 0.0, -10.0, 0.0, -10.0, 0.0, 10.0]
    t = _ns(np.linspace(0.0, sum(d), 137))                # switches off the sample grid
    q, qd, qdd, expected = jerk_motion(t, jerks, d)
    (times, steps, flat), = switching_times(t, qd[:, None], qdd[:, None])
    np.testing.assert_allclose(times, expected, atol=1e-8)
    assert not steps.any() and not flat                     # qdd is continuous, not constant
    assert blend_labels(times, 0.0, sum(d), flat) == [f'$t_{{{k}}}$' for k in range(1, 7)]


def test_cubics_joined_with_an_acceleration_step():
    tv = 1.25                                               # on a sample, halfway
    t = _ns(np.linspace(0.0, 2.5, 251))
    a, b, c, d = 0.8, -0.3, -0.6, 0.25                     # qdd: 1.6 - 1.8 t, then 2c + 6d u
    u = t - tv                                              # q = a t^2 + b t^3, then C1 on
    qd_v = 2 * a * tv + 3 * b * tv ** 2
    qd = np.where(t < tv, 2 * a * t + 3 * b * t ** 2, qd_v + 2 * c * u + 3 * d * u ** 2)
    qdd = np.where(t < tv, 2 * a + 6 * b * t, 2 * c + 6 * d * u)
    times, steps, flat = breaks(t, qdd, qd)
    np.testing.assert_allclose(times, [tv], atol=1e-7)
    assert steps.all() and not flat
    assert blend_labels(times, 0.0, 2 * tv, flat) == ['$t_{1}$']     # a via point, no blend
    times, _, _ = breaks(t + 0.003, qdd, qd)                         # off the sample grid
    np.testing.assert_allclose(times, [tv + 0.003], atol=1e-7)
    # a single cubic: one line of qdd, no switch; a quintic's qdd is no line: None
    assert breaks(t[t < tv], qdd[t < tv], qd[t < tv])[0].size == 0
    s = t / 2.5
    assert breaks(t, 60 * s - 180 * s ** 2 + 120 * s ** 3, 30 * s ** 2 - 60 * s ** 3
                  + 30 * s ** 4) is None


def test_circle_fit_and_angle():
    c = np.array([0.3, -0.2, 0.5])
    n = np.array([1.0, -2.0, 2.0]) / 3.0
    e1 = np.cross(n, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    r = 0.17
    s = np.linspace(0.0, 3 * np.pi, 400) ** 1.3 / (3 * np.pi) ** 0.3     # 1.5 turns, uneven
    sd = 1.3 * np.linspace(0.0, 3 * np.pi, 400) ** 0.3 / (3 * np.pi) ** 0.3
    P = c + r * (np.cos(s)[:, None] * e1 + np.sin(s)[:, None] * e2)
    V = r * sd[:, None] * (-np.sin(s)[:, None] * e1 + np.cos(s)[:, None] * e2)
    center, normal, radius, off = fit_circle(P)
    np.testing.assert_allclose(center, c, atol=1e-12)
    np.testing.assert_allclose(normal, n, atol=1e-12)     # counter-clockwise about n
    assert radius == pytest.approx(r, abs=1e-12) and off < 1e-12
    theta, rate = circle_angle(P, center, normal, V)
    np.testing.assert_allclose(theta, s, atol=1e-10)
    np.testing.assert_allclose(rate, sd, atol=1e-10)
    # clockwise: the normal turns over and the angle still grows
    center, normal, _, _ = fit_circle(P[::-1])
    np.testing.assert_allclose(normal, -n, atol=1e-12)
    np.testing.assert_allclose(circle_angle(P[::-1], center, normal), s[-1] - s[::-1],
                               atol=1e-10)
    assert fit_circle(np.outer(np.linspace(0, 1, 5), [1.0, 2.0, 3.0])) is None
    assert fit_circle(P[:2]) is None
