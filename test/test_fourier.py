"""Fourier-series fitting of periodic joint motion and its regeneration."""
import numpy as np
import pytest

from trajectory_planner import fourier
from trajectory_planner.errors import LimitError, PlanningError, SpecError
from trajectory_planner.timing import check_limits

T_TRUE = 2.3
A0 = np.array([0.3, -0.1])
# (harmonic k, joint j) -> cosine / sine coefficient
COS = {(1, 0): 0.5, (3, 0): -0.05, (2, 1): 0.08}
SIN = {(2, 0): 0.2, (1, 1): 0.4, (3, 1): -0.03}


def _signal(t, period=T_TRUE, t0=0.0):
    w = 2 * np.pi / period
    q = np.tile(A0, (t.size, 1)).astype(float)
    for (k, j), c in COS.items():
        q[:, j] += c * np.cos(k * w * (t - t0))
    for (k, j), c in SIN.items():
        q[:, j] += c * np.sin(k * w * (t - t0))
    return q


def _coeff_arrays(H=3):
    a, b = np.zeros((H, 2)), np.zeros((H, 2))
    for (k, j), c in COS.items():
        a[k - 1, j] = c
    for (k, j), c in SIN.items():
        b[k - 1, j] = c
    return a, b


def test_round_trip_with_the_period_given():
    t = np.arange(0, 3 * T_TRUE, 0.01)
    fit = fourier.fit_fourier(t, _signal(t), 3, period=T_TRUE)
    a, b = _coeff_arrays()
    assert np.allclose(fit.a0, A0, atol=1e-12)
    assert np.allclose(fit.a, a, atol=1e-12) and np.allclose(fit.b, b, atol=1e-12)
    assert fit.rms_error.max() < 1e-12 and fit.period_source == 'given'


def test_round_trip_with_the_period_found():
    t = np.arange(0.4, 0.4 + 4.2 * T_TRUE, 0.01)          # not a whole number of periods
    fit = fourier.fit_fourier(t, _signal(t, t0=0.4), 3)
    assert fit.period_source == 'found'
    assert fit.period == pytest.approx(T_TRUE, rel=1e-7)
    a, b = _coeff_arrays()
    assert np.allclose(fit.a, a, atol=1e-6) and np.allclose(fit.b, b, atol=1e-6)
    assert np.allclose(fit.evaluate(t), _signal(t, t0=0.4), atol=1e-6)


def test_noisy_data_fit_error_is_the_noise():
    rng = np.random.default_rng(7)
    t = np.arange(0, 5 * T_TRUE, 0.005)
    sigma = 0.01
    fit = fourier.fit_fourier(t, _signal(t) + sigma * rng.standard_normal((t.size, 2)), 3)
    assert fit.period == pytest.approx(T_TRUE, rel=1e-3)
    assert np.allclose(fit.rms_error, sigma, rtol=0.1)
    # too few harmonics: the error shows the missing third harmonic (amplitude 0.05, 0.03)
    fit2 = fourier.fit_fourier(t, _signal(t), 2, period=T_TRUE)
    assert fit2.rms_error == pytest.approx(np.array([0.05, 0.03]) / np.sqrt(2), rel=1e-3)


def _signal_derivative(t, order, period=T_TRUE):
    """Analytic d^order/dt^order of _signal (d^n cos(x) = cos(x + n pi/2))."""
    w = 2 * np.pi / period
    q = np.zeros((t.size, 2))
    for (k, j), c in COS.items():
        q[:, j] += c * (k * w) ** order * np.cos(k * w * t + order * np.pi / 2)
    for (k, j), c in SIN.items():
        q[:, j] += c * (k * w) ** order * np.sin(k * w * t + order * np.pi / 2)
    return q


def test_speed_factor_two_halves_the_period():
    t = np.arange(0, 3 * T_TRUE, 0.01)
    fit = fourier.fit_fourier(t, _signal(t), 3, period=T_TRUE)
    fast, notes = fit.regenerate(speed=2.0, cycles=2, ramp_cycles=0)
    assert fast.duration == pytest.approx(T_TRUE)            # two cycles of T/2
    assert notes and 'velocity step' in notes[0]             # no ramp: reported
    tt = np.linspace(0, T_TRUE, 1001)
    # against the analytic signal played twice as fast, at many times
    assert np.allclose(fast.position(tt), _signal(2 * tt), atol=1e-11)
    assert np.allclose(fast.velocity(tt), 2 * _signal_derivative(2 * tt, 1), atol=1e-10)
    assert np.allclose(fast.acceleration(tt), 4 * _signal_derivative(2 * tt, 2), atol=1e-9)
    half = tt[tt <= T_TRUE / 2]
    assert np.allclose(fast.position(half + T_TRUE / 2), fast.position(half), atol=1e-11)


def test_regenerated_motion_ramps_from_rest_and_back():
    """Default: the speed ramps over one regenerated period at each end (phase warp)."""
    t = np.arange(0, 3 * T_TRUE, 0.01)
    fit = fourier.fit_fourier(t, _signal(t), 3, period=T_TRUE)
    tr, notes = fit.regenerate(speed=2.0, cycles=3)
    Tr = T_TRUE / 2
    assert tr.duration == pytest.approx(3 * Tr + Tr)          # 3 periods of phase + one ramp
    ends = np.array([tr.t0, tr.tf])
    assert np.allclose(tr.velocity(ends), 0, atol=1e-12)
    assert np.allclose(tr.acceleration(ends), 0, atol=1e-12)
    assert np.allclose(tr.position(ends), _signal(np.zeros(2)), atol=1e-11)
    # steady part: the signal at twice the speed, the phase lagging half a ramp
    ts_ = np.linspace(Tr, tr.tf - Tr, 2001)
    assert np.allclose(tr.position(ts_), _signal(2 * (ts_ - Tr / 2)), atol=1e-11)
    assert np.allclose(tr.velocity(ts_), 2 * _signal_derivative(2 * (ts_ - Tr / 2), 1),
                       atol=1e-10)
    # velocity continuous and never above the steady peak; acceleration finite differences
    dense = np.linspace(tr.t0, tr.tf, 400001)
    v, a = tr.velocity(dense), tr.acceleration(dense)
    steady_peak = 2 * np.abs(_signal_derivative(np.linspace(0, T_TRUE, 100001), 1)).max(axis=0)
    assert np.all(np.abs(v).max(axis=0) <= steady_peak * (1 + 1e-9))
    fd = np.diff(tr.position(dense), axis=0) / np.diff(dense)[:, None]
    assert np.allclose(fd, 0.5 * (v[1:] + v[:-1]), atol=1e-6)
    fda = np.diff(v, axis=0) / np.diff(dense)[:, None]
    assert np.allclose(fda, 0.5 * (a[1:] + a[:-1]), atol=1e-4)
    # limits with the ramps: refused/rescaled on the ramp's bound, and then held everywhere
    pv = np.abs(_signal_derivative(ts_, 1)).max(axis=0)
    vmax, amax = 10 * pv, np.array([1.0, 1.0])
    tr, notes = fit.regenerate(speed=3.0, cycles=2, vmax=vmax, amax=amax, on_limit='rescale')
    assert notes and 'rescaled' in notes[0]
    dense = np.linspace(tr.t0, tr.tf, 400001)
    assert np.abs(tr.acceleration(dense)).max(axis=0).max() <= 1.0 + 1e-9
    assert np.abs(tr.acceleration(dense)).max() > 0.9                # not overly cautious


def test_amplitude_factor_scales_about_the_mean():
    t = np.arange(0, 3 * T_TRUE, 0.01)
    fit = fourier.fit_fourier(t, _signal(t), 3, period=T_TRUE)
    half, _ = fit.regenerate(amplitude=0.5, ramp_cycles=0)
    tt = np.linspace(0, T_TRUE, 50)
    assert np.allclose(half.position(tt) - A0, 0.5 * (_signal(tt) - A0), atol=1e-12)


def _dense_peaks(fit, speed=1.0):
    tr, _ = fit.regenerate(speed=speed, ramp_cycles=0)
    tt = np.linspace(0, tr.tf, 200001)
    return np.abs(tr.velocity(tt)).max(axis=0), np.abs(tr.acceleration(tt)).max(axis=0)


def test_limits_refuse_or_rescale():
    t = np.arange(0, 3 * T_TRUE, 0.01)
    fit = fourier.fit_fourier(t, _signal(t), 3, period=T_TRUE)
    pv, pa = _dense_peaks(fit)
    vmax, amax = np.array([5.0, 5.0]), np.array([20.0, 20.0])
    # largest speed factor c: c pv <= vmax and c^2 pa <= amax
    c_fit = min((vmax / pv).min(), np.sqrt(amax / pa).min())
    assert 1.0 < c_fit < 3.0
    with pytest.raises(LimitError, match='largest speed that fits is'):
        fit.regenerate(speed=3.0, vmax=vmax, amax=amax, ramp_cycles=0)
    tr, notes = fit.regenerate(speed=3.0, vmax=vmax, amax=amax, on_limit='rescale',
                               ramp_cycles=0)
    assert notes and 'rescaled' in notes[0]
    assert T_TRUE / tr.duration == pytest.approx(c_fit, rel=1e-6)
    assert check_limits(tr, vmax, amax).ok
    # position limits and the amplitude
    P = np.array([[-1.0, 1.0], [-0.45, 0.45]])
    with pytest.raises(LimitError, match='position limits'):
        fit.regenerate(amplitude=2.0, position_limits=P)
    tr, notes = fit.regenerate(amplitude=2.0, position_limits=P, on_limit='rescale')
    q = tr.position(np.linspace(0, tr.tf, 20001))
    assert np.all(q >= P[:, 0] - 1e-9) and np.all(q <= P[:, 1] + 1e-9)
    assert np.min(q[:, 1]) == pytest.approx(-0.45, abs=1e-6)   # the binding limit is reached


def test_period_not_found_on_short_data():
    t = np.arange(0, 0.8 * T_TRUE, 0.01)
    with pytest.raises(PlanningError, match='give period'):
        fourier.fit_fourier(t, _signal(t), 3)


def test_csv_input_and_plan_spec(tmp_path):
    from trajectory_planner import spec
    t = np.arange(0, 3 * T_TRUE, 0.01)
    q = _signal(t)
    path = tmp_path / 'motion.csv'
    lines = ['t,joint1,joint2'] + [f'{a:.6f},{b:.12f},{c:.12f}' for a, b, c in
                                   zip(t, q[:, 0], q[:, 1])]
    path.write_text('\n'.join(lines) + '\n')
    tt, qq, names = fourier.load_joint_samples(path)
    assert names == ['joint1', 'joint2'] and np.allclose(qq, q, atol=1e-11)
    res = spec.plan_spec({'profile': 'fourier', 'data': str(path), 'harmonics': 3,
                          'speed': 2.0, 'cycles': 3})
    assert res.info['period'] == pytest.approx(T_TRUE, rel=1e-5)
    # 3 periods of T/2 plus one period for the speed ramps (half at each end)
    assert res.trajectory.duration == pytest.approx(2.0 * T_TRUE, rel=1e-5)
    assert any('rms error' in w for w in res.warnings)
    with pytest.raises(SpecError, match='^speed'):
        spec.plan_spec({'profile': 'fourier', 'data': str(path), 'harmonics': 3,
                        'speed': 50.0, 'limits': {'velocity': 1.0, 'acceleration': 2.0}})


def test_bag_joint_states_input(tmp_path):
    rosbags = pytest.importorskip('rosbags.typesys')
    from trajectory_planner.bag import BagWriter
    store = rosbags.get_typestore(rosbags.Stores.ROS2_JAZZY)
    JS = store.types['sensor_msgs/msg/JointState']
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    t = np.arange(0, 3 * T_TRUE, 0.01)
    q = _signal(t)
    path = tmp_path / 'js.mcap'
    w = BagWriter(str(path))
    w.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    t_base = 1_700_000_000
    for k in range(t.size):
        ns = int(round(t[k] * 1e9))
        msg = JS(header=Header(stamp=Time(sec=t_base + ns // 10**9, nanosec=ns % 10**9),
                               frame_id=''),
                 name=['joint2', 'joint1'], position=np.array([q[k, 1], q[k, 0]]),
                 velocity=np.zeros(2), effort=np.zeros(0))
        w.write('/joint_states', bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState')),
                t_base * 10**9 + ns)
    w.close()
    tt, qq, names = fourier.load_joint_samples(path, joints=['joint1', 'joint2'])
    assert np.allclose(tt, t, atol=1e-6) and np.allclose(qq, q, atol=1e-12)
    fit = fourier.fit_fourier(tt, qq, 3)
    assert fit.period == pytest.approx(T_TRUE, rel=1e-6)


def _puma_csv(path, order):
    """Six-joint signal written with its columns in ``order`` (names joint1..6)."""
    T = 2.0
    t = np.arange(0, 3 * T, 0.01)
    w = 2 * np.pi / T
    base = np.array([-1.5, 1.0, -1.0, 0.2, 0.3, 0.1])      # joint1's mean is below joint2's range
    q = base + 0.1 * np.sin(w * t)[:, None] * np.arange(1, 7) / 6 + \
        0.05 * np.cos(2 * w * t)[:, None]
    names = [f'joint{i}' for i in range(1, 7)]
    lines = ['t,' + ','.join(names[i] for i in order)]
    lines += [f'{t[k]:.4f},' + ','.join(f'{q[k, i]:.12f}' for i in order) for k in range(t.size)]
    path.write_text('\n'.join(lines) + '\n')
    return t, q


def test_data_columns_are_mapped_to_the_robot_joints_by_name(tmp_path):
    from trajectory_planner import spec
    from trajectory_planner.kinematics import load_robot
    path = tmp_path / 'puma.csv'
    t, q = _puma_csv(path, [1, 0, 5, 3, 4, 2])             # joint2 first, joint6 third, ...
    res = spec.plan_spec({'profile': 'fourier', 'robot': 'puma560', 'data': str(path),
                          'harmonics': 3, 'period': 2.0})
    robot = load_robot('puma560')
    assert res.trajectory.joint_names == robot.joint_names
    q_plan = res.trajectory.position(np.array([0.0]))[0]
    assert np.allclose(q_plan, q[0], atol=1e-9)              # robot order, first sample
    ee = res.extra['ee_position'](np.array([0.0]))[0]
    assert np.allclose(ee, robot.fk(q[0])[:3, 3], atol=1e-9)
    tt = np.linspace(0, res.trajectory.tf, 301)
    qq = res.trajectory.position(tt)
    assert np.all(np.abs(qq[:, 0] + 1.5) < 0.2)              # joint1 column is joint1's data
    # an unknown and a missing name are refused, naming them
    bad = tmp_path / 'bad.csv'
    bad.write_text(path.read_text().replace('joint6', 'elbow', 1))
    with pytest.raises(SpecError, match=r"^joints.*\['elbow'\] are not joints.*\['joint6'\] "
                                        r"are missing"):
        spec.plan_spec({'profile': 'fourier', 'robot': 'puma560', 'data': str(bad),
                        'harmonics': 3, 'period': 2.0})


def test_duration_and_cycles_together_are_refused(tmp_path):
    from trajectory_planner import spec
    t = np.arange(0, 3 * T_TRUE, 0.01)
    q = _signal(t)
    path = tmp_path / 'motion.csv'
    path.write_text('t,joint1,joint2\n' + ''.join(f'{a:.6f},{b:.12f},{c:.12f}\n' for a, b, c
                                                   in zip(t, q[:, 0], q[:, 1])))
    with pytest.raises(SpecError, match='^duration: give cycles or duration, not both'):
        spec.plan_spec({'profile': 'fourier', 'data': str(path), 'harmonics': 3,
                        'cycles': 2, 'duration': 10})
