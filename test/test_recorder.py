"""recorder node over real DDS: a recorder process, publishers in this process.

Checks what lands in the bag against what was published (serialized here with rclpy), the
recorded QoS against what the publishers offered, and the file state after SIGINT, SIGTERM,
~/stop and SIGKILL.
"""
import json
import re
import resource
import signal
import subprocess
import sys
import time

import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from helpers import wait_until
from mcap.reader import make_reader
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from trajectory_planner import bag

STARTUP = 25.0      # bounded wait for a recorder process to subscribe (discovery ~2 s)
RECORDED = 20.0     # bounded wait for the recorder to report messages written (flushes 0.2 s)


def wait_for(cond, timeout, what):
    wait_until(cond, timeout, what=what)


def recorder_count(out, key='written'):
    """The recorder's running count (``received``, ``written``) from the stats it writes into
    the bag at every flush, read while it records; -1 before the first flush or while the file
    is mid-write."""
    try:
        stats = bag.bag_info(out)['recorder']
    except Exception:           # noqa: BLE001 - not there yet, or a record half written
        return -1
    return -1 if stats is None else stats[key]


def wait_recorded(out, n, key='written'):
    """Wait until the recorder has counted at least n messages in the bag at ``out``."""
    wait_until(lambda: recorder_count(out, key) >= n, RECORDED,
               what=f'the recorder to report {n} messages {key} in {out}')


@pytest.fixture
def node():
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    n = rclpy.create_node('recorder_test', context=context)
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.try_shutdown(context=context)


def start_recorder(procs, tmp_path, output, *params):
    cmd = [sys.executable, '-m', 'trajectory_planner.ros.recorder', '--ros-args',
           '-p', f'output:={output}', '-p', 'flush_interval:=0.2',
           '-p', 'discovery_period:=0.1']
    for p in params:
        cmd += ['-p', p]
    log = open(tmp_path / f'recorder{len(procs)}.log', 'wb')  # noqa: SIM115
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    procs.append(proc)
    return proc


def latched_qos():
    return QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      reliability=ReliabilityPolicy.RELIABLE)


def joint_states(n, joints=3):
    msgs = []
    for k in range(n):
        m = JointState(name=[f'joint{i + 1}' for i in range(joints)],
                       position=[0.001 * k * (i + 1) for i in range(joints)],
                       velocity=[0.0] * joints)
        m.header.stamp.sec, m.header.stamp.nanosec = 100 + k // 1000, (k % 1000) * 1_000_000
        msgs.append(m)
    return msgs


def publish_all(pub, msgs, period):
    t0 = time.perf_counter()
    for k, m in enumerate(msgs):
        delay = t0 + k * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        pub.publish(m)
    return msgs


def decoded(datas, cls=JointState):
    # CDR padding bytes are not deterministic in rclpy's serializer: compare messages.
    return [deserialize_message(bytes(d), cls) for d in datas]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_finishes_complete_bag(node, procs, tmp_path, sig):
    # A latched plan published before the recorder exists, joint_states appearing later.
    plan_pub = node.create_publisher(JointTrajectory, 'planned_trajectory', latched_qos())
    plan = JointTrajectory(joint_names=['joint1', 'joint2', 'joint3'])
    plan_pub.publish(plan)
    out = tmp_path / 'bag'
    rec = start_recorder(procs, tmp_path, out,
                         'topics:=[joint_states,planned_trajectory,goal]')
    js_pub = node.create_publisher(JointState, 'joint_states', 1000)
    wait_for(lambda: js_pub.get_subscription_count() > 0 and
             plan_pub.get_subscription_count() > 0, STARTUP, 'recorder subscriptions')
    sent = publish_all(js_pub, joint_states(200), 0.002)
    wait_recorded(out, 201)                              # 200 joint_states and the plan
    rec.send_signal(sig)
    assert rec.wait(timeout=15) == 0

    info = bag.bag_info(out)
    assert info['complete'] and not info['truncated']
    got = decoded(m.data for m in bag.read_messages(out, ['/joint_states']))
    assert got == sent                                   # all of them, in order
    (latched,) = decoded((m.data for m in bag.read_messages(out, ['/planned_trajectory'])),
                         JointTrajectory)
    assert latched == plan
    topics = {t['name']: t for t in info['topics']}
    assert set(topics) == {'/joint_states', '/planned_trajectory'}   # /goal never appeared
    assert topics['/planned_trajectory']['qos'][0]['durability'] == 'transient_local'
    assert topics['/joint_states']['qos'][0]['durability'] == 'volatile'
    assert topics['/joint_states']['qos'][0]['reliability'] == 'reliable'
    rec_stats = info['recorder']
    assert rec_stats['final'] is True
    assert (rec_stats['received'], rec_stats['written'], rec_stats['lost']) == (201, 201, 0)
    assert rec_stats['never_seen'] == ['/goal']
    # the summary is there for seeking readers, and rosbags reads the directory bag
    with open(bag.resolve_bag(out), 'rb') as f:
        assert make_reader(f).get_summary().statistics.message_count == 201
    with AnyReader([out]) as reader:
        conn = next(c for c in reader.connections if c.topic == '/joint_states')
        raws = [raw for _, _, raw in reader.messages(connections=[conn])]
        assert raws == [m.data for m in bag.read_messages(out, ['/joint_states'])]
        assert decoded(raws) == sent
        assert list(reader.deserialize(raws[-1], conn.msgtype).name) == [
            'joint1', 'joint2', 'joint3']
        assert conn.digest.startswith('RIHS01_')


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGINT])
def test_signal_while_messages_stream_counts_every_message_once(node, procs, tmp_path, sig):
    # The signal lands while 1 kHz joint_states are being recorded: the final stats must agree
    # with the bag (a KeyboardInterrupt inside a message callback used to leave one message
    # counted received but not written: a false "lost 1").
    import threading
    out = tmp_path / 'bag'
    rec = start_recorder(procs, tmp_path, out, 'topics:=[joint_states]')
    pub = node.create_publisher(JointState, 'joint_states', 1000)
    wait_for(lambda: pub.get_subscription_count() > 0, STARTUP, 'recorder subscription')
    stop = threading.Event()

    def stream():
        k = 0
        t0 = time.perf_counter()
        while not stop.is_set():
            m = JointState(name=['joint1'], position=[0.001 * k])
            pub.publish(m)
            k += 1
            delay = t0 + k * 1e-3 - time.perf_counter()
            if delay > 0:
                time.sleep(delay)

    th = threading.Thread(target=stream)
    th.start()
    try:
        wait_recorded(out, 101, 'received')                 # the signal lands mid-stream
        rec.send_signal(sig)
        assert rec.wait(timeout=15) == 0
    finally:
        stop.set()
        th.join(5.0)
    info = bag.bag_info(out)
    assert info['complete']
    n_bag = sum(1 for _ in bag.read_messages(out, ['/joint_states']))
    st = info['recorder']
    assert n_bag > 100
    assert (st['received'], st['written'], st['lost']) == (n_bag, n_bag, 0)


def test_sigkill_leaves_readable_prefix(node, procs, tmp_path):
    out = tmp_path / 'killed'
    rec = start_recorder(procs, tmp_path, out, 'topics:=[joint_states]',
                         'chunk_size:=16777216')        # only the time-based flush writes chunks
    js_pub = node.create_publisher(JointState, 'joint_states', 1000)
    wait_for(lambda: js_pub.get_subscription_count() > 0, STARTUP, 'recorder subscription')
    sent = publish_all(js_pub, joint_states(300), 0.003)
    wait_recorded(out, 300)                              # flushed, with its stats record
    rec.kill()
    rec.wait(timeout=10)

    info = bag.bag_info(out)
    assert not info['complete']
    got = decoded(m.data for m in bag.read_messages(out))
    assert got == sent                                   # everything flushed before the kill
    rec_stats = info['recorder']                         # the last periodic report
    assert rec_stats['final'] is False
    assert rec_stats['received'] == rec_stats['written'] == 300
    # metadata.yaml, rewritten at every flush, counts what the bag holds (rosbag2 tools read it)
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == 300
    assert [t['message_count'] for t in meta['topics_with_message_count']] == [300]


def test_stop_service_finishes_and_exits(node, procs, tmp_path):
    out = tmp_path / 'stopped.mcap'
    rec = start_recorder(procs, tmp_path, out, 'topics:=[]', 'all_topics:=true')
    js_pub = node.create_publisher(JointState, 'joint_states', 1000)
    client = node.create_client(Trigger, '/recorder/stop')
    wait_for(lambda: js_pub.get_subscription_count() > 0, STARTUP, 'recorder subscription')
    sent = publish_all(js_pub, joint_states(20), 0.005)
    wait_recorded(out, 20)
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Trigger.Request())
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    executor.spin_until_future_complete(future, timeout_sec=10)
    executor.remove_node(node)
    assert future.done()
    response = future.result()
    assert response.success
    assert json.loads(response.message) == {'bag': str(out), 'written': 20, 'lost': 0}
    assert rec.wait(timeout=10) == 0
    info = bag.bag_info(out)
    assert info['complete'] and info['message_count'] == 20
    assert [t['name'] for t in info['topics']] == ['/joint_states']   # not /rosout etc.
    assert decoded(m.data for m in bag.read_messages(out)) == sent


def test_loss_accounting_from_sequence_numbers(tmp_path):
    """Gaps in the publisher's sequence numbers count as lost (single publisher)."""
    from trajectory_planner.ros.recorder import Recorder, _TopicState

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    rec = None
    try:
        rec = Recorder(context=context, parameter_overrides=[
            rclpy.parameter.Parameter('output', value=str(tmp_path / 'acc.mcap')),
            rclpy.parameter.Parameter('topics', value=['joint_states'])])
        rec.writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        rec.writer.add_topic('/diagnostics', 'sensor_msgs/msg/JointState')
        single = _TopicState('/joint_states', 'sensor_msgs/msg/JointState')
        single.publishers = single.max_publishers = 1
        multi = _TopicState('/diagnostics', 'sensor_msgs/msg/JointState')
        multi.publishers = multi.max_publishers = 2
        rec.topics.update({'/joint_states': single, '/diagnostics': multi})
        data = serialize_message(JointState())

        def feed(state, seqs):
            for seq in seqs:
                rec._on_message(state, data, {'publication_sequence_number': seq,
                                              'received_timestamp': 10 ** 18 + seq,
                                              'source_timestamp': 10 ** 18})

        feed(single, (4, 5, 8, 9, 13))             # 1-3 sent before the match; 6, 7, 10-12 lost
        feed(multi, (1, 7, 2, 8))                  # two interleaved publishers: no inference
        stats = rec.stats()
        assert stats['topics']['/joint_states'] == {
            'type': 'sensor_msgs/msg/JointState', 'received': 5, 'written': 5,
            'sequence_gaps': 5, 'gaps_checked': True, 'before_match': 3, 'lost': 5}
        assert stats['topics']['/diagnostics']['sequence_gaps'] == 0
        assert stats['topics']['/diagnostics']['gaps_checked'] is False
        assert (stats['received'], stats['written'], stats['lost']) == (9, 9, 5)
        report = rec.finish()
        assert report['final'] and report['written'] == 9
    finally:
        if rec is not None:
            rec.finish()
            rec.destroy_node()
        rclpy.try_shutdown(context=context)
    info = bag.bag_info(tmp_path / 'acc.mcap')
    assert info['complete'] and info['recorder']['lost'] == 5
    assert info['rosbag2']['custom_data']['recorder.lost'] == '5'


def test_bad_output_and_compression_exit_2(tmp_path):
    (tmp_path / 'exists').mkdir()
    for params in (['output:=' + str(tmp_path / 'exists')],
                   ['output:=' + str(tmp_path / 'x.mcap'), 'compression:=gzip']):
        cmd = [sys.executable, '-m', 'trajectory_planner.ros.recorder', '--ros-args']
        for p in params:
            cmd += ['-p', p]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert r.returncode == 2
        assert 'exists already' in r.stderr or "'gzip' is not one of" in r.stderr
    assert not (tmp_path / 'x.mcap').exists()


def _file_size_limit(limit):
    """preexec_fn: a per-file size limit (a write past it fails with EFBIG, like a full disk)."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)       # inherited through exec
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    return apply


def test_disk_full_reports_error_keeps_prefix_and_exits_3(node, procs, tmp_path):
    out = tmp_path / 'full'
    diags = []
    node.create_subscription(DiagnosticArray, '/diagnostics',
                             lambda m: diags.extend(s for s in m.status
                                                    if s.name == 'recorder: bag'), 10)
    cmd = [sys.executable, '-m', 'trajectory_planner.ros.recorder', '--ros-args',
           '-p', f'output:={out}', '-p', 'topics:=[joint_states]', '-p', 'compression:=none',
           '-p', 'chunk_size:=2048', '-p', 'discovery_period:=0.1']
    log_path = tmp_path / 'recorder.log'
    with open(log_path, 'wb') as log:
        rec = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                               preexec_fn=_file_size_limit(60_000))
    procs.append(rec)
    js_pub = node.create_publisher(JointState, 'joint_states', 1000)
    wait_for(lambda: js_pub.get_subscription_count() > 0, STARTUP, 'recorder subscription')
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        msgs = joint_states(3000)
        k = 0
        deadline = time.monotonic() + 60
        while rec.poll() is None and k < len(msgs) and time.monotonic() < deadline:
            js_pub.publish(msgs[k])
            k += 1
            executor.spin_once(timeout_sec=0.001)
        assert rec.wait(timeout=30) == 3
        wait_until(lambda: executor.spin_once(timeout_sec=0.05) or diags, 10,
                   what='the recorder ERROR on /diagnostics')
    finally:
        executor.remove_node(node)
    text = log_path.read_text()
    assert 'write failed' in text and 'Traceback' not in text
    assert diags[0].level == DiagnosticStatus.ERROR and 'write failed' in diags[0].message
    got = decoded(m.data for m in bag.read_messages(out))
    assert 0 < len(got) < k and got == msgs[:len(got)]          # a prefix, in order
    assert not bag.bag_info(out)['complete']
    # the counts it logs are those of the file: what the failed chunk held is lost, not written
    m = re.search(r': (\d+) messages on 1 topics, received (\d+), lost (\d+)', text)
    written, received, lost = map(int, m.groups())
    assert written == len(got) and lost == received - written > 0
