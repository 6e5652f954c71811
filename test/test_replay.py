"""replay node and the info/replay commands over real DDS.

The round trip records with a recorder process, summarises with ``trajectory-planner info`` and
plays back with ``trajectory-planner replay``; what a raw subscriber receives must be the bag's
bytes exactly. The other tests play bags written with BagWriter in this process.
"""
import json
import re
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from helpers import wait_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from trajectory_planner import bag
from trajectory_planner.bag import BagError, BagWriter

STARTUP = 25.0
CLI = [sys.executable, '-m', 'trajectory_planner.cli']
T0 = 1_800_000_000_000_000_000


def wait_for(cond, timeout, what, spin=None):
    wait_until(cond, timeout, spin=spin, what=what)


def written_count(out):
    """Messages the recorder process reports written (its stats record in the bag, refreshed at
    every flush); -1 before the first flush or while a record is half written."""
    try:
        stats = bag.bag_info(out)['recorder']
    except Exception:           # noqa: BLE001 - not there yet
        return -1
    return -1 if stats is None else stats['written']


class Ros:
    """A node in its own context with an executor, shut down by close()."""

    def __init__(self, name):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros():
    r = Ros('replay_test')
    try:
        yield r
    finally:
        r.close()


def latched():
    return QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      reliability=ReliabilityPolicy.RELIABLE)


def best_effort():
    # /a was recorded from a best-effort publisher and is replayed best effort: a reliable
    # subscription would not match.
    return QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)


def joint_state(k):
    m = JointState(name=['joint1', 'joint2'], position=[0.01 * k, -0.02 * k])
    m.header.stamp.sec = k
    return m


def raw_collector(node, topic, cls, qos=50):
    got = []
    # (bytes, publish time in s from the DDS source timestamp: the replay's own timing,
    # independent of when this process gets to run its callbacks)
    node.create_subscription(cls, topic, lambda data, info: got.append(
        (bytes(data), info['source_timestamp'] / 1e9)), qos, raw=True)
    return got


def test_record_info_replay_round_trip(ros, procs, tmp_path):
    node = ros.node
    out = tmp_path / 'rt'
    plan_pub = node.create_publisher(JointTrajectory, 'planned_trajectory', latched())
    plan_pub.publish(JointTrajectory(joint_names=['joint1', 'joint2']))
    rec = subprocess.Popen(
        [sys.executable, '-m', 'trajectory_planner.ros.recorder', '--ros-args',
         '-p', f'output:={out}', '-p', 'topics:=[joint_states,planned_trajectory]',
         '-p', 'discovery_period:=0.1'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs.append(rec)
    js_pub = node.create_publisher(JointState, 'joint_states', 1000)
    wait_for(lambda: js_pub.get_subscription_count() > 0 and
             plan_pub.get_subscription_count() > 0, STARTUP, 'recorder subscriptions')
    period = 0.01
    t0 = time.perf_counter()
    for k in range(60):
        time.sleep(max(0.0, t0 + k * period - time.perf_counter()))
        js_pub.publish(joint_state(k))
    wait_for(lambda: written_count(out) >= 61, 20, 'the recorder to write 60 states + the plan')
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=15) == 0
    # The publishers go away so that only the replay publishes on these topics.
    node.destroy_publisher(js_pub)
    node.destroy_publisher(plan_pub)

    info = subprocess.run(CLI + ['info', str(out), '--format', 'json'], capture_output=True,
                          text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    summary = json.loads(info.stdout)
    counts = {t['name']: t['count'] for t in summary['topics']}
    assert counts == {'/joint_states': 60, '/planned_trajectory': 1}
    assert summary['recorder']['lost'] == 0
    recorded = {t: [m.data for m in bag.read_messages(out, [t])] for t in counts}
    js_times = [m.log_time for m in bag.read_messages(out, ['/joint_states'])]

    # a history for every message: the replay's 60 arrive faster than a loaded machine may
    # spin this process
    got_js = raw_collector(node, 'joint_states', JointState, qos=1000)
    got_plan = raw_collector(node, 'planned_trajectory', JointTrajectory, latched())
    rate = 2.0
    play = subprocess.Popen(CLI + ['replay', str(out), '--rate', str(rate),
                                   '--wait-for-subscribers', '1', '--wait-timeout', '20'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    procs.append(play)
    deadline = time.monotonic() + 40
    while play.poll() is None and time.monotonic() < deadline:
        ros.executor.spin_once(timeout_sec=0.01)
    assert play.poll() == 0, 'replay did not finish in time'
    wait_for(lambda: len(got_js) >= 60 and got_plan, 5, 'the last replayed messages', ros.executor)
    assert [d for d, _ in got_js] == recorded['/joint_states']       # byte-identical, in order
    assert [d for d, _ in got_plan] == recorded['/planned_trajectory']
    assert deserialize_message(got_js[-1][0], JointState).position[0] == pytest.approx(0.59)
    # recorded timing at twice the speed. The replay publishes each message at or after its due
    # time, start + (log time - first) / rate, so r = publish time - log time / rate is a
    # constant plus the message's lateness (>= 0): its minimum over the first and over the last
    # ten messages agree when the rate is right (one message on time at each end suffices; a
    # loaded machine only makes messages late). A rate of 1 or 4 would move the end by
    # recorded_span / 2 = 0.3 s or -0.15 s
    recorded_span = (js_times[-1] - js_times[0]) / 1e9
    r = [t_pub - t_log / 1e9 / rate for (_, t_pub), t_log in zip(got_js, js_times)]
    assert recorded_span > 0.5
    assert abs(min(r[-10:]) - min(r[:10])) < 0.1
    err = play.stderr.read()
    assert '100.0%' in err and '61/61 msgs' in err


def make_bag(path, n=50, period_ns=10_000_000):
    """/a JointStates (best effort offers), /b JointStates, /plan latched; returns /a data."""
    data_a = []
    with BagWriter(path) as w:
        w.add_topic('/a', 'sensor_msgs/msg/JointState',
                    [bag.default_qos(reliability='best_effort', history='unknown', depth=0)])
        w.add_topic('/b', 'sensor_msgs/msg/JointState', [bag.default_qos()])
        w.add_topic('/plan', 'trajectory_msgs/msg/JointTrajectory',
                    [bag.default_qos(durability='transient_local', depth=1)])
        w.write('/plan', serialize_message(JointTrajectory(joint_names=['x'])), T0)
        for k in range(n):
            d = serialize_message(joint_state(k))
            w.write('/a', d, T0 + k * period_ns)
            w.write('/b', d, T0 + k * period_ns + 1)
            data_a.append((d, T0 + k * period_ns))
    return data_a


def start_replay(path, **params):
    player = Ros.__new__(Ros)
    player.context = rclpy.Context()
    rclpy.init(context=player.context, signal_handler_options=SignalHandlerOptions.NO)
    from trajectory_planner.ros.replay import Replay
    overrides = [Parameter('bag', value=str(path))] + [
        Parameter(k, value=v) for k, v in params.items()]
    try:
        player.node = Replay(context=player.context, parameter_overrides=overrides)
    except BaseException:
        rclpy.try_shutdown(context=player.context)
        raise
    player.executor = SingleThreadedExecutor(context=player.context)
    player.executor.add_node(player.node)
    return player


def test_recorded_qos_is_offered_again(ros, tmp_path):
    path = tmp_path / 'qos'
    make_bag(path, n=5)
    player = start_replay(path, topics=['/plan', '/a'])
    try:
        result = player.node.play()
        assert result == {'/plan': 1, '/a': 5}
        # A subscriber joining after the replay published still gets the latched plan.
        got = raw_collector(ros.node, '/plan', JointTrajectory, latched())
        wait_for(lambda: got, 10, 'the latched plan', ros.executor)
        assert deserialize_message(got[0][0], JointTrajectory).joint_names == ['x']
        infos = ros.node.get_publishers_info_by_topic('/a')
        assert [i.qos_profile.reliability for i in infos] == [ReliabilityPolicy.BEST_EFFORT]
        plan_infos = ros.node.get_publishers_info_by_topic('/plan')
        assert plan_infos[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert ros.node.get_publishers_info_by_topic('/b') == []          # not selected
    finally:
        player.close()


def test_offset_remap_selection_and_clock(ros, tmp_path):
    path = tmp_path / 'sel'
    period = 10_000_000
    data_a = make_bag(path, n=50, period_ns=period)
    offset = 0.2
    expected = [d for d, t in data_a if t >= T0 + offset * 1e9]
    got = raw_collector(ros.node, '/a_out', JointState, best_effort())
    got_b = raw_collector(ros.node, '/b', JointState)
    clocks = []
    ros.node.create_subscription(Clock, '/clock', lambda m: clocks.append(
        m.clock.sec * 10 ** 9 + m.clock.nanosec), 100)
    player = start_replay(path, topics=['/a'], remap=['/a:=/a_out'], start_offset=offset,
                          clock=True, wait_for_subscribers=1, rate=2.0)
    try:
        thread = threading.Thread(target=player.node.play, daemon=True)
        thread.start()
        wait_for(lambda: not thread.is_alive(), 20, 'the replay to finish', ros.executor)
        wait_for(lambda: len(got) >= len(expected), 5, 'replayed messages', ros.executor)
        ros.spin_for(0.2)
        assert [d for d, _ in got] == expected
        assert got_b == []
        assert clocks, 'no /clock published'
        assert min(clocks) >= T0 + offset * 1e9 - 1
        assert max(clocks) <= data_a[-1][1] + 1
        assert clocks == sorted(clocks)
    finally:
        player.close()


def test_loop_repeats_until_shutdown(ros, tmp_path):
    path = tmp_path / 'loop'
    make_bag(path, n=10, period_ns=5_000_000)
    got = raw_collector(ros.node, '/a', JointState, best_effort())
    player = start_replay(path, topics=['/a'], loop=True, wait_for_subscribers=1, rate=4.0)
    try:
        result = {}
        thread = threading.Thread(target=lambda: result.update(player.node.play()),
                                  daemon=True)
        thread.start()
        wait_for(lambda: len(got) >= 35, 20, 'three and a half loops', ros.executor)
        rclpy.try_shutdown(context=player.context)          # what SIGINT does in main()
        thread.join(5)
        assert not thread.is_alive()
        assert result['/a'] >= 35
    finally:
        player.close()


def test_bad_arguments(tmp_path):
    path = tmp_path / 'bad'
    make_bag(path, n=2)
    with pytest.raises(BagError, match='not in bag'):
        start_replay(path, topics=['/nope'])
    odd = tmp_path / 'odd.mcap'
    with BagWriter(odd) as w:
        w.add_topic('/x', 'nope_msgs/msg/X', definition='int32 x\n')
        w.add_topic('/a', 'sensor_msgs/msg/JointState')
        w.write('/x', b'\x00\x01\x00\x00\x05\x00\x00\x00', T0)
        w.write('/a', serialize_message(joint_state(1)), T0 + 1)
    with pytest.raises(BagError, match='not available here'):
        start_replay(odd, topics=['/x'])
    player = start_replay(odd)                    # unknown types are skipped, the rest plays
    try:
        assert player.node.play() == {'/a': 1}
    finally:
        player.close()
    r = subprocess.run(CLI + ['replay', str(path), '--remap', 'nocolon'], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and 'FROM:=TO' in r.stderr
    r = subprocess.run(CLI + ['replay', str(tmp_path / 'missing')], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and 'no such bag' in r.stderr


@pytest.mark.parametrize('option, value, match', [
    ('--rate', 'nan', '--rate: nan is outside'), ('--rate', 'inf', '--rate: inf is outside'),
    ('--rate', '1e9', '--rate: 1e+09 is outside'),
    ('--start-offset', '-5', '--start-offset: -5 is outside'),
    ('--clock-rate', '0', '--clock-rate: 0 is outside'),
])
def test_bad_options_are_exit_2_with_one_line(tmp_path, option, value, match):
    path = tmp_path / 'bag'
    make_bag(path, n=2)
    r = subprocess.run(CLI + ['replay', str(path), option, value], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and match in r.stderr and 'Traceback' not in r.stderr
    assert r.stderr.strip().count('\n') == 0


def test_refuses_a_live_graph_unless_namespaced_or_forced(ros, tmp_path):
    path = tmp_path / 'live'
    data_a = make_bag(path, n=20, period_ns=2_000_000)
    ros.node.create_publisher(JointState, '/a', 10)              # a live node publishing /a
    with pytest.raises(BagError, match=r'live publishers already use .*/a by /replay_test'):
        player = start_replay(path, topics=['/a'], live_check=20.0)
        try:
            player.node.play()
        finally:
            player.close()
    # under a namespace nothing collides, and everything arrives there
    got = raw_collector(ros.node, '/replayed/a', JointState, best_effort())
    player = start_replay(path, topics=['/a'], namespace='replayed', wait_for_subscribers=1)
    try:
        assert player.node.output_names == {'/a': '/replayed/a'}
        assert player.node.play() == {'/a': 20}
        wait_for(lambda: len(got) == 20, 5, 'the namespaced messages', ros.executor)
        assert [d for d, _ in got] == [d for d, _ in data_a]
    finally:
        player.close()
    player = start_replay(path, topics=['/a'], force=True, live_check=20.0)
    try:
        assert player.node.play() == {'/a': 20}             # forced: plays (and warns)
    finally:
        player.close()


def test_sigterm_reports_an_interrupted_replay(ros, procs, tmp_path):
    path = tmp_path / 'long'
    make_bag(path, n=400, period_ns=10_000_000)                 # 4 s
    # (--topics with --remap of the same topic: the remap is this command's, not rcl's)
    got = raw_collector(ros.node, '/b_out', JointState)
    play = subprocess.Popen(CLI + ['replay', str(path), '--topics', '/b', '--remap', '/b:=/b_out',
                                   '--wait-for-subscribers', '1', '--no-progress'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    procs.append(play)
    wait_for(lambda: len(got) >= 20, STARTUP, 'the replay to start', ros.executor)
    play.send_signal(signal.SIGTERM)
    assert play.wait(timeout=15) == 128 + signal.SIGTERM
    err = play.stderr.read()
    assert re.search(r'interrupted by SIGTERM after \d+ of 400 messages', err), err
    assert 'finished' not in err
