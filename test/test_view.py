"""`trajectory-planner view`: a Foxglove WebSocket client (websockets; the protocol's client side
written out here) connects, subscribes /joint_states, /tf and the latched robot_description, and
receives CDR it can deserialize, at sim_arm's rate.

The protocol is Foxglove's ws-protocol v1 (JSON serverInfo / advertise / subscribe, binary
message data: opcode 1, u32 subscription id, u64 log time, payload). foxglove-sdk's server
negotiates it under the subprotocol name foxglove.sdk.v1 (0.30; the older servers' name is
foxglove.websocket.v1): the client offers both."""
import asyncio
import json
import os
import queue
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('tf2_msgs')
pytest.importorskip('foxglove')
websockets = pytest.importorskip('websockets')

from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

from trajectory_planner.bag_format import message_definition  # noqa: E402
from trajectory_planner.ros.graph import Graph, private_env  # noqa: E402

STARTUP = 60.0
RATE = 100.0            # sim_arm publish_rate in config/params.yaml
WANT = 60               # messages per topic
SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']


def _read_url(proc, timeout):
    """The ws:// URL the view prints, read from its stdout within ``timeout`` s."""
    lines = queue.Queue()

    def pump():
        for line in proc.stdout:
            lines.put(line)
    threading.Thread(target=pump, daemon=True).start()
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.5)
        except queue.Empty:
            if proc.poll() is not None:
                break
            continue
        seen.append(line)
        if line.startswith('view: ws://'):
            return line.split(' ', 1)[1].strip()
    raise AssertionError(f'no URL from the view within {timeout:g} s (exit {proc.poll()}): '
                         f'{"".join(seen)[-2000:]}')


async def _session(url, topics, want, timeout):
    """Connect, subscribe ``topics`` once advertised, collect ``want`` messages of each topic
    (robot_description: 1). Returns ({topic: channel}, {topic: [payload]})."""
    got = {t: [] for t in topics}
    channels, subs = {}, {}
    deadline = time.monotonic() + timeout
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None) as ws:
        assert ws.subprotocol in SUBPROTOCOLS

        def done():
            return all(len(got[t]) >= (1 if t == '/robot_description' else want)
                       for t in topics)
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f'within {timeout:g} s: advertised {sorted(channels)}, '
                                     f'received { {t: len(v) for t, v in got.items()} }')
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=left)
            except asyncio.TimeoutError:
                continue
            if isinstance(frame, str):
                msg = json.loads(frame)
                # foxglove-sdk refuses a subscription with a status (level 2: error)
                assert msg.get('op') != 'status' or msg.get('level', 0) < 2, msg
                if msg.get('op') == 'advertise':
                    new = []
                    for ch in msg['channels']:
                        if ch['topic'] in got and ch['topic'] not in channels:
                            channels[ch['topic']] = ch
                            sid = len(subs) + 1
                            subs[sid] = ch['topic']
                            new.append({'id': sid, 'channelId': ch['id']})
                    if new:
                        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': new}))
                continue
            opcode = frame[0]
            if opcode != 1:         # 1: message data; others (time, ...) are not ours
                continue
            sid, _log_time = struct.unpack_from('<IQ', frame, 1)
            got[subs[sid]].append(frame[13:])
    return channels, got


@pytest.fixture(scope='module')
def served(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('view')
    env = private_env(os.environ['ROS_DOMAIN_ID'])
    g = Graph(['sim_arm', 'kinematics'], env=env, log_dir=tmp / 'logs',
              params={'sim_arm': {'initial_positions': [0.4, -0.7, 1.1]}})
    view = None
    try:
        g.start()
        view = subprocess.Popen([sys.executable, '-m', 'trajectory_planner.cli', 'view',
                                 '--port', '0'], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True,
                                start_new_session=True)
        url = _read_url(view, STARTUP)
        assert url.startswith('ws://127.0.0.1:')
        yield asyncio.run(_session(url, ['/joint_states', '/tf', '/robot_description'], WANT,
                                   STARTUP))
    finally:
        if view is not None:
            if view.poll() is None:
                os.killpg(view.pid, 2)
            try:
                view.wait(10)
            except subprocess.TimeoutExpired:
                view.kill()
                view.wait(5)
        g.stop(timeout=5.0)
    assert view.returncode == 0, 'the view did not exit cleanly on SIGINT'


def test_channels_are_cdr_with_the_recorders_schemas(served):
    channels, _ = served
    for topic, type_name in (('/joint_states', 'sensor_msgs/msg/JointState'),
                             ('/tf', 'tf2_msgs/msg/TFMessage'),
                             ('/robot_description', 'std_msgs/msg/String')):
        ch = channels[topic]
        assert (ch['encoding'], ch['schemaName'], ch['schemaEncoding']) == \
            ('cdr', type_name, 'ros2msg')
        assert ch['schema'] == message_definition(type_name)


def test_joint_states_and_tf_arrive_decodable_at_the_published_rate(served):
    _, got = served
    js = [deserialize_message(p, JointState) for p in got['/joint_states']]
    tf = [deserialize_message(p, TFMessage) for p in got['/tf']]
    assert len(js) >= WANT and len(tf) >= WANT
    assert list(js[0].name) == ['joint1', 'joint2', 'joint3']
    np.testing.assert_allclose(js[-1].position, [0.4, -0.7, 1.1], atol=1e-9)
    assert [t.child_frame_id for t in tf[-1].transforms] == ['link1', 'link2', 'link3']
    # the stamps of what arrived are sim_arm's publish period apart: nothing was thinned out
    # on the way (message stamps, not the wall clock)
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in js])
    assert np.median(np.diff(t)) == pytest.approx(1.0 / RATE, rel=0.1)
    ts = np.array([m.transforms[0].header.stamp.sec + 1e-9 * m.transforms[0].header.stamp.nanosec
                   for m in tf])
    assert np.median(np.diff(ts)) == pytest.approx(1.0 / RATE, rel=0.1)


def test_latched_robot_description_reaches_a_late_subscriber(served):
    _, got = served
    urdf = deserialize_message(got['/robot_description'][0], String).data
    assert urdf.startswith('<?xml') and '<robot name="lab_3dof">' in urdf


def test_bad_or_busy_port_is_exit_2(capsys):
    import socket

    from trajectory_planner.cli import main
    assert main(['view', '--port', '70000']) == 2
    assert '--port: expected 0..65535, got 70000' in capsys.readouterr().err
    with socket.socket() as busy:
        busy.bind(('127.0.0.1', 0))
        busy.listen()
        port = busy.getsockname()[1]
        env = private_env(os.environ['ROS_DOMAIN_ID'])
        proc = subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'view', '--port',
                               str(port)], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert f'view: cannot start: cannot serve on 127.0.0.1:{port}' in proc.stderr
