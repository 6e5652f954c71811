"""sim_arm node over real DDS (in-process): tracking, bad input, command timeout, reset, params.

The node and a client run in one executor thread; the tests wait (bounded) for the message they
assert on: a joint_states stamped after the event (states are stamped with the simulated time
of their step, on the ROS clock), a diagnostic, a counter.
"""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from helpers import InProcess, wait_until  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from trajectory_planner.ros.convert import command_to_msg, time_to_sec  # noqa: E402
from trajectory_planner.ros.sim_arm import SimArmNode  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
AMAX = 4.0   # lab_3dof limits: 2 rad/s, 4 rad/s^2, +-pi
Q0 = [0.1, 0.2, -0.1]


class Harness(InProcess):
    def __init__(self):
        super().__init__('sim_arm_test_client')
        self.arm = self.add(SimArmNode(context=self.ctx, parameter_overrides=[
            Parameter('publish_rate', value=200.0),
            Parameter('command_timeout', value=0.3),
            Parameter('stats_period', value=0.3),
            Parameter('initial_positions', value=Q0)]))
        self.arm.diag.min_interval = 0.05   # short throttle so that tests see repeated reports
        self.pub = self.cli.create_publisher(JointTrajectory, 'joint_command', 10)
        self.states, self.diags = [], []
        self.cli.create_subscription(JointState, 'joint_states', self._on_state, 50)
        self.cli.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.reset_client = self.cli.create_client(Trigger, 'sim_arm/reset')
        self.start()
        self.ready(lambda: self.pub.get_subscription_count() > 0 and len(self.states) > 5, 20.0,
                   'sim_arm to subscribe to joint_command and publish joint_states')

    def _on_state(self, msg):
        with self.lock:
            self.states.append((time_to_sec(msg.header.stamp), np.array(msg.position),
                                np.array(msg.velocity)))

    def _on_diag(self, msg):
        with self.lock:
            self.diags.extend(msg.status)

    def statuses(self, name, text=''):
        with self.lock:
            return [s for s in self.diags if s.name == f'sim_arm: {name}' and text in s.message]

    def last_state(self):
        with self.lock:
            return self.states[-1]

    def now(self):
        """ROS time (s): the clock joint_states are stamped on."""
        return self.cli.get_clock().now().nanoseconds * 1e-9

    def state_after(self, t, timeout=10.0):
        """The first joint_states stamped at or after t (s), waiting for it (bounded). Its step
        ran at or after t: it shows everything the node had done by then."""
        def first():
            with self.lock:
                later = [s for s in self.states[-200:] if s[0] >= t]
            return later[0] if later else None
        return wait_until(first, timeout, what=f'a joint_states stamped at or after {t:.3f}')

    def clear(self):
        with self.lock:
            self.states.clear()
            self.diags.clear()


@pytest.fixture(scope='module')
def h():
    harness = Harness()
    try:
        yield harness
    finally:
        harness.close()


def reset(h):
    """Call ~/reset; returns the response once a state stepped after the reset has arrived."""
    fut = h.reset_client.call_async(Trigger.Request())
    wait_until(fut.done, 10.0, what='the ~/reset response')
    h.state_after(h.now())
    return fut.result()


def test_starts_at_initial_positions_and_publishes(h):
    reset(h)
    t, q, qd = h.last_state()
    assert q == pytest.approx(Q0, abs=1e-9) and qd == pytest.approx([0, 0, 0], abs=1e-9)


def test_follows_streamed_commands(h):
    reset(h)
    # quintic rest-to-rest moves of different durations per joint: a curved path in joint space
    q0, qf, T = np.array(Q0), np.array([0.6, -0.3, 0.4]), np.array([2.0, 1.6, 1.2])
    d = qf - q0

    def ref(s):
        u = np.clip(np.asarray(s, dtype=float)[..., None] / T, 0.0, 1.0)
        return (q0 + d * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5),
                d * (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4) / T,
                d * (60 * u - 180 * u ** 2 + 120 * u ** 3) / T ** 2)

    h.clear()
    steps0, limited0 = h.arm.loop_stats()['steps'], h.arm.counts['limited_steps']
    commands0 = h.arm.counts['commands']
    start = time.monotonic()
    while time.monotonic() - start < T.max() + 0.2:
        h.pub.publish(command_to_msg(NAMES, *ref(time.monotonic() - start)))
        time.sleep(0.005)
    wait_until(lambda: np.max(np.abs(h.last_state()[1] - qf)) < 1e-4, 10.0,
               what='the arm to reach the end of the reference')
    with h.lock:
        states = np.array([q for _, q, _ in h.states])
    # each state's distance from the reference path (the curve q_ref(s), whatever s): how well
    # the arm follows the commands, independent of when they arrived. (The lag itself is the
    # command's delivery latency times the speed: scheduling, not the node; the loop's timing
    # is measured by benchmarks/graph.py.) Peak speeds 15/8 |d| / T = 0.47, 0.59, 0.78 rad/s
    # and accelerations 10/sqrt(3) |d| / T^2 = 0.72, 1.13, 2.0 rad/s^2: within the limits
    path = ref(np.linspace(0.0, T.max(), 4001))[0]
    errors = np.abs(states[:, None, :] - path[None, :, :]).max(axis=2).min(axis=1)
    assert len(states) > 20
    # bounds for a loaded machine: with two CPU burners beside it the loop ran behind real
    # time, commands came in bursts and the arm, catching up at its acceleration limits joint by
    # joint, left the path by 0.03 rad (median); unloaded it stays within 1e-3
    assert np.median(errors) < 0.05
    assert np.max(errors) < 0.2
    wait_until(lambda: h.arm.counts['commands'] - commands0 > 100, 10.0,
               what='more than 100 commands handled')
    # the limits should mostly not bite: the reference is within them, but sim_arm holds a
    # setpoint extrapolated for at most 50 ms, so a command that a loaded machine delivers late
    # makes the PD catch up at the limit for a while (30 % of the steps seen under load)
    steps = h.arm.loop_stats()['steps'] - steps0
    assert h.arm.counts['limited_steps'] - limited0 < 0.5 * steps


@pytest.mark.parametrize('msg_fn, reason', [
    (lambda: command_to_msg(NAMES, [0.0, float('nan'), 0.0]), 'joint2 is not finite'),
    (lambda: command_to_msg(['joint1', 'joint2', 'wrist'], [0.0, 0.0, 0.0]), 'unknown'),
    (lambda: command_to_msg(['joint1', 'joint1', 'joint3'], [0.0, 0.0, 0.0]), 'duplicate'),
    (lambda: command_to_msg(NAMES[:2], [0.0, 0.0]), 'missing'),
    (lambda: command_to_msg(NAMES, [0.0, 5.0, 0.0]), 'outside its position limits'),
    (lambda: JointTrajectory(joint_names=NAMES), 'exactly one point'),
])
def test_bad_commands_rejected_and_arm_holds(h, msg_fn, reason):
    hold = [0.3, -0.2, 0.25]
    h.pub.publish(command_to_msg(NAMES, hold))
    wait_until(lambda: np.max(np.abs(h.last_state()[1] - hold)) < 1e-4, 10.0,
               what='the arm to hold the setpoint')
    time.sleep(0.1)   # the throttle of identical diagnostics (0.05 s) expires: time must pass
    h.clear()
    rejected = h.arm.counts['rejected']
    for _ in range(5):
        h.pub.publish(msg_fn())
        time.sleep(0.02)
    wait_until(lambda: h.statuses('joint_command', reason), 10.0, what=f'a rejection: {reason}')
    st = h.statuses('joint_command', reason)[0]
    assert st.level == b'\x02' and st.message.startswith('rejected:')
    wait_until(lambda: h.arm.counts['rejected'] >= rejected + 5, 10.0,
               what='all 5 bad commands rejected')
    assert h.arm.counts['rejected'] >= rejected + 5
    # a state stepped 0.1 s after the last rejection
    assert h.state_after(h.now() + 0.1)[1] == pytest.approx(hold, abs=1e-4)  # still holding


def test_command_timeout_decelerates_within_limits(h):
    reset(h)
    h.clear()
    # a setpoint moving at 1 rad/s on joint1: the arm follows it, then the stream stops
    start = time.monotonic()
    while time.monotonic() - start < 0.4:
        s = time.monotonic() - start
        h.pub.publish(command_to_msg(NAMES, [Q0[0] + s, Q0[1], Q0[2]], [1.0, 0.0, 0.0]))
        time.sleep(0.005)
    t_end = h.now()
    h.state_after(t_end)                       # every state up to the stream's end has arrived
    with h.lock:
        at_end = [s for s in h.states if s[0] <= t_end][-1]
    # moving when the stream stopped (how fast depends on how closely the arm kept up with the
    # 0.4 s real-time stream: 0.34 rad/s seen on a loaded machine; braking is what is tested)
    assert abs(at_end[2][0]) > 0.1
    wait_until(lambda: h.statuses('joint_command', 'decelerating to rest'), 10.0,
               what='the command timeout warning')
    wait_until(lambda: h.statuses('joint_command', 'at rest after the command timeout'), 10.0,
               what='the at-rest report')
    assert h.statuses('joint_command', 'decelerating')[0].level == b'\x01'
    wait_until(lambda: not h.last_state()[2].any(), 10.0, what='qd exactly 0')   # at rest
    with h.lock:
        states = list(h.states)
    t = np.array([s[0] for s in states])
    qd = np.array([s[2][0] for s in states])
    # states are published every 5th 1 ms step: take the simulated interval, not stamp jitter
    period = 1 / 200.0
    dt = np.maximum(np.round(np.diff(t) / period), 1) * period
    acc = np.diff(qd) / dt
    assert np.min(acc) >= -AMAX * (1 + 1e-9)      # braked within the acceleration limit
    assert np.min(acc) <= -AMAX * (1 - 1e-9)      # ... and at it
    assert h.arm.mode == 'rest'


def test_reset_service(h):
    h.pub.publish(command_to_msg(NAMES, [0.5, 0.5, 0.5]))
    wait_until(lambda: np.max(np.abs(h.last_state()[1] - 0.5)) < 1e-3, 10.0,
               what='the arm at 0.5 rad')
    res = reset(h)                              # returns once a state after the reset arrived
    assert res.success and 'reset' in res.message
    assert h.last_state()[1] == pytest.approx(Q0, abs=1e-9)


def test_parameters_validated(h):
    res = h.arm.set_parameters([Parameter('kp', value=[1.0, 2.0])])
    assert not res[0].successful and 'kp: expected 1 or 3' in res[0].reason
    res = h.arm.set_parameters([Parameter('publish_rate', value=2000.0)])
    assert not res[0].successful and 'above control_rate' in res[0].reason
    res = h.arm.set_parameters([Parameter('initial_positions', value=[0.0, 9.0, 0.0])])
    assert not res[0].successful and 'outside' in res[0].reason
    res = h.arm.set_parameters([Parameter('control_rate', value=500.0)])
    assert not res[0].successful     # read-only
    # integers are accepted for float parameters (publish_rate:=200 on the command line)
    res = h.arm.set_parameters([Parameter('publish_rate', value=200)])
    assert res[0].successful and h.arm.publish_every == 5
    res = h.arm.set_parameters([Parameter('command_timeout', value='soon')])
    assert not res[0].successful and 'expected a number' in res[0].reason
    res = h.arm.set_parameters([Parameter('command_timeout', value=-1)])
    assert not res[0].successful and 'outside' in res[0].reason
    res = h.arm.set_parameters([Parameter('kp', value=[100, 200, 300])])
    assert res[0].successful and h.arm.arm.controller.kp.tolist() == [100.0, 200.0, 300.0]
    h.arm.set_parameters([Parameter('kp', value=[400.0])])


def test_loop_statistics_on_diagnostics(h):
    wait_until(lambda: h.statuses('loop'), 10.0, what='a loop report')
    st = h.statuses('loop')[-1]
    values = {kv.key: kv.value for kv in st.values}
    for key in ('rate_hz', 'period_std_us', 'period_p99_us', 'overruns', 'target_hz'):
        assert key in values
    assert float(values['rate_hz']) > 0 and float(values['target_hz']) == 1000.0
    assert h.arm.loop_stats()['steps'] > 100


def test_operational_space_control_mode(h):
    res = h.arm.set_parameters([Parameter('control_mode', value='cartesian')])
    assert not res[0].successful and 'control_mode' in res[0].reason
    target = [0.4, 0.9, -0.3]
    try:
        res = h.arm.set_parameters([Parameter('control_mode', value='operational')])
        assert res[0].successful, res[0].reason
        assert type(h.arm.arm.controller).__name__ == 'OperationalSpacePD'
        h.pub.publish(command_to_msg(NAMES, target))
        # the task-space law drives the tool pose to FK(target): for this non-redundant arm
        # away from singularities that is the joint target itself
        wait_until(lambda: np.max(np.abs(h.last_state()[1] - target)) < 1e-3, 30.0,
                   what='the operational-space controller to reach the target')
    finally:
        h.arm.set_parameters([Parameter('control_mode', value='joint')])
    assert type(h.arm.arm.controller).__name__ == 'JointPD'
    # a state stepped 0.1 s after the switch back
    assert h.state_after(h.now() + 0.1)[1] == pytest.approx(target, abs=1e-3)  # switching holds


def test_limit_bites_are_reported(h):
    reset(h)
    h.clear()
    # a 1 rad step: the PD term asks for 400 rad/s^2, the arm gives 4 and says so
    h.pub.publish(command_to_msg(NAMES, [Q0[0] + 1.0, Q0[1], Q0[2]]))
    wait_until(lambda: h.statuses('limits', 'joint1: acceleration'), 10.0,
               what='the acceleration-limit warning')
    assert h.statuses('limits')[0].level == b'\x01'
    wait_until(lambda: abs(h.last_state()[1][0] - (Q0[0] + 1.0)) < 1e-3, 10.0,
               what='joint1 at the step target')
    with h.lock:
        qd = np.array([s[2][0] for s in h.states])
    assert np.max(np.abs(qd)) <= 2.0 + 1e-12    # lab_3dof velocity limit


def test_controller_exception_does_not_stop_the_loop(h):
    from trajectory_planner.control import JointPD

    class Raising(JointPD):
        def command(self, state, setpoint):
            raise RuntimeError('boom')

    reset(h)
    h.clear()
    good = h.arm.arm.controller
    with h.arm._lock:
        h.arm.arm.controller = Raising()
    try:
        h.pub.publish(command_to_msg(NAMES, [0.3, 0.3, 0.3]))
        wait_until(lambda: h.statuses('controller', 'boom'), 10.0, what='the controller error')
        assert h.statuses('controller', 'boom')[0].level == b'\x02'
        n = len(h.states)
        wait_until(lambda: len(h.states) > n + 10, 10.0,
                   what='10 more joint_states')                  # still integrating, publishing
        assert h.last_state()[1] == pytest.approx(Q0, abs=1e-9)  # and holding where it was
    finally:
        with h.arm._lock:
            h.arm.arm.controller = good
