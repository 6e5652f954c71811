"""bag.py: rosbag2-compatible MCAP writing and reading, without ROS.

Independent references: the rosbags library (its own message parser, RIHS01 hashing, CDR
serializer and MCAP/rosbag2 readers), the mcap library's seeking reader, and the Jazzy
installation's .msg files read directly.
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from trajectory_planner import bag
from trajectory_planner.bag import BagError, BagWriter

TS = get_typestore(Stores.ROS2_JAZZY)
JS = 'sensor_msgs/msg/JointState'
JT = 'trajectory_msgs/msg/JointTrajectory'
T0 = 1_700_000_000_000_000_000
SHARE = Path(sys.prefix) / 'share'


def joint_state_cdr(k, n=3):
    cls = TS.types[JS]
    hdr = TS.types['std_msgs/msg/Header'](
        stamp=TS.types['builtin_interfaces/msg/Time'](sec=k, nanosec=7 * k), frame_id='base')
    msg = cls(header=hdr, name=[f'joint{i + 1}' for i in range(n)],
              position=np.arange(n, dtype=float) + k, velocity=np.zeros(n),
              effort=np.zeros(0))
    return bytes(TS.serialize_cdr(msg, JS))


def write_bag(path, n=200, period_ns=10_000_000, **kw):
    """A bag with n JointStates and one latched JointTrajectory; returns the written list."""
    written = []
    with BagWriter(path, **kw) as w:
        w.add_topic('/joint_states', JS, [bag.default_qos(history='unknown', depth=0)],
                    TS.hash_rihs01(JS))
        w.add_topic('/planned_trajectory', JT,
                    [bag.default_qos(durability='transient_local', depth=1)], TS.hash_rihs01(JT))
        jt = bytes(TS.serialize_cdr(TS.types[JT](
            header=TS.types['std_msgs/msg/Header'](
                stamp=TS.types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id=''),
            joint_names=['a', 'b'], points=[]), JT))
        w.write('/planned_trajectory', jt, T0)
        written.append(('/planned_trajectory', jt, T0))
        for k in range(n):
            data = joint_state_cdr(k)
            t = T0 + 1 + k * period_ns
            w.write('/joint_states', data, t, publish_time_ns=t - 1000)
            written.append(('/joint_states', data, t))
    return written


# -- message definitions -------------------------------------------------------------------

@pytest.mark.parametrize('type_name', [JS, JT, 'visualization_msgs/msg/MarkerArray',
                                       'geometry_msgs/msg/PoseStamped',
                                       'diagnostic_msgs/msg/DiagnosticArray',
                                       'std_msgs/msg/Float64MultiArray'])
def test_definition_hash_matches_rosbags(type_name):
    text = bag.message_definition(type_name)
    # rosbags parses the concatenated text into types; the RIHS01 hash of the parsed type must
    # be the one of the Jazzy type store (built from the real interface definitions).
    ts = get_typestore(Stores.EMPTY)
    ts.register(get_types_from_msg(text, type_name))
    assert ts.hash_rihs01(type_name) == TS.hash_rihs01(type_name)


def test_definition_layout():
    text = bag.message_definition(JS)
    main = (SHARE / 'sensor_msgs/msg/JointState.msg').read_text()
    header = (SHARE / 'std_msgs/msg/Header.msg').read_text()
    stamp = (SHARE / 'builtin_interfaces/msg/Time.msg').read_text()
    delim = '=' * 80 + '\n'
    assert text == (main + '\n' + delim + 'MSG: std_msgs/Header\n' + header
                    + '\n' + delim + 'MSG: builtin_interfaces/Time\n' + stamp)


def test_definition_each_dependency_once():
    text = bag.message_definition('visualization_msgs/msg/MarkerArray')
    blocks = [line for line in text.split('\n') if line.startswith('MSG: ')]
    assert len(blocks) == len(set(blocks))
    assert 'MSG: std_msgs/Header' in blocks and 'MSG: geometry_msgs/Point' in blocks


def test_definition_search_paths_and_missing(tmp_path):
    (tmp_path / 'share/my_msgs/msg').mkdir(parents=True)
    (tmp_path / 'share/my_msgs/msg/A.msg').write_text('B b\nint32 x\n')
    (tmp_path / 'share/my_msgs/msg/B.msg').write_text('float64 y\n')
    text = bag.message_definition('my_msgs/msg/A', search_paths=[tmp_path])
    assert text == 'B b\nint32 x\n\n' + '=' * 80 + '\nMSG: my_msgs/B\nfloat64 y\n'
    with pytest.raises(BagError, match='my_msgs/msg/C.msg'):
        bag.message_definition('my_msgs/msg/C', search_paths=[tmp_path])
    with pytest.raises(BagError, match='expected pkg/Type'):
        bag.message_definition('nope')


# -- QoS -------------------------------------------------------------------------------------

def test_qos_yaml_is_rosbag2_format():
    text = bag.qos_to_yaml([bag.default_qos()])
    inf = '\n    sec: 9223372036\n    nsec: 854775807'
    assert text == ('- history: keep_last\n  depth: 10\n  reliability: reliable\n'
                    '  durability: volatile\n  deadline:' + inf + '\n  lifespan:' + inf
                    + '\n  liveliness: automatic\n  liveliness_lease_duration:' + inf
                    + '\n  avoid_ros_namespace_conventions: false')
    assert bag.qos_to_yaml([]) == '[]'


def test_qos_round_trip_and_v8_integers():
    profiles = [bag.default_qos(reliability='best_effort', depth=5),
                bag.default_qos(durability='transient_local', history='keep_all',
                                deadline={'sec': 1, 'nsec': 5})]
    assert bag.qos_from_yaml(bag.qos_to_yaml(profiles)) == profiles
    v8 = yaml.safe_dump([{'history': 1, 'depth': 5, 'reliability': 2, 'durability': 2,
                          'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
                          'liveliness': 1, 'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
                          'avoid_ros_namespace_conventions': False}])
    (p,) = bag.qos_from_yaml(v8)
    assert (p['history'], p['reliability'], p['durability'], p['liveliness']) == (
        'keep_last', 'best_effort', 'volatile', 'automatic')
    # rosbags' own parser agrees on what the policies mean
    from rosbags.rosbag2.metadata import parse_qos
    (rq,) = parse_qos(bag.qos_to_yaml(profiles[:1]))
    assert rq.reliability.name == 'BEST_EFFORT' and rq.depth == 5


@pytest.mark.parametrize('bad, match', [
    ({'reliability': 'sometimes'}, 'reliability'),
    ({'depth': -1}, 'depth'),
    ({'deadline': {'sec': 1}}, 'deadline'),
    ({'colour': 'red'}, 'unknown field'),
])
def test_qos_rejects_bad_fields(bad, match):
    with pytest.raises(BagError, match=match):
        bag.default_qos(**bad)


# -- writing and reading ---------------------------------------------------------------------

@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_round_trip_directory_bag(tmp_path, compression):
    path = tmp_path / 'run1'
    written = write_bag(path, compression=compression, chunk_size=4096)
    assert (path / 'metadata.yaml').is_file() and (path / 'run1_0.mcap').is_file()
    got = list(bag.read_messages(path))
    assert [(m.topic, m.data, m.log_time) for m in got] == written
    assert {m.type_name for m in got} == {JS, JT}
    only = list(bag.read_messages(path, topics=['/planned_trajectory']))
    assert len(only) == 1

    # mcap's seeking reader: profile, summary, schemas, channels, chunk compression
    with open(path / 'run1_0.mcap', 'rb') as f:
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(written)
        assert all(c.compression == ('' if compression == 'none' else compression)
                   for c in summary.chunk_indexes)
        assert len(summary.chunk_indexes) > 1
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas[JS].encoding == 'ros2msg'
        assert schemas[JS].data.decode() == bag.message_definition(JS)
        chans = {c.topic: c for c in summary.channels.values()}
        assert chans['/joint_states'].message_encoding == 'cdr'
        assert chans['/joint_states'].metadata['topic_type_hash'] == TS.hash_rihs01(JS)
        qos = bag.qos_from_yaml(chans['/planned_trajectory'].metadata['offered_qos_profiles'])
        assert qos[0]['durability'] == 'transient_local'
        metas = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
        assert len(metas) == 1
        meta = yaml.safe_load(metas[0].metadata['serialized_metadata'])
        assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
        assert meta['message_count'] == len(written)
        counts = {t['topic_metadata']['name']: t['message_count']
                  for t in meta['topics_with_message_count']}
        assert counts == {'/joint_states': len(written) - 1, '/planned_trajectory': 1}
        assert meta['duration']['nanoseconds'] == written[-1][2] - written[0][2]
        logged = [(ch.topic, m.data, m.log_time, m.publish_time)
                  for _, ch, m in reader.iter_messages(log_time_order=True)]
        assert [x[:3] for x in logged] == written
        assert logged[1][3] == written[1][2] - 1000


def test_rosbags_reads_and_deserializes(tmp_path):
    path = tmp_path / 'rb'
    written = write_bag(path, n=50)
    with AnyReader([path]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns['/joint_states'].msgtype == JS
        assert conns['/joint_states'].msgcount == 50
        qos = conns['/planned_trajectory'].ext.offered_qos_profiles[0]
        assert qos.durability.name == 'TRANSIENT_LOCAL'
        msgs = list(reader.messages(connections=[conns['/joint_states']]))
        assert [raw for _, _, raw in msgs] == [d for t, d, _ in written if t == '/joint_states']
        last = reader.deserialize(msgs[-1][2], JS)
        assert list(last.name) == ['joint1', 'joint2', 'joint3']
        assert list(last.position) == [49.0, 50.0, 51.0]
        assert last.header.stamp.nanosec == 7 * 49


def test_single_file_bag_and_info(tmp_path):
    path = tmp_path / 'one.mcap'
    period = 10_000_000
    write_bag(path, n=101, period_ns=period)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['one.mcap']
    info = bag.bag_info(path)
    assert info['complete'] and not info['truncated'] and info['profile'] == 'ros2'
    js = next(t for t in info['topics'] if t['name'] == '/joint_states')
    assert js['count'] == 101
    assert js['rate_hz'] == pytest.approx(1e9 / period)
    assert js['max_gap_s'] == pytest.approx(period / 1e9)
    assert info['duration_s'] == pytest.approx((1 + 100 * period) / 1e9)
    assert info['rosbag2']['message_count'] == 102
    assert info['recorder'] is None
    text = bag.format_info(info)
    assert '/joint_states' in text and '100.00' in text and 'complete' in text


def test_truncated_file_reads_every_flushed_chunk(tmp_path):
    path = tmp_path / 'full.mcap'
    w = BagWriter(path, chunk_size=1 << 30, flush_interval=None)
    w.add_topic('/joint_states', JS, [bag.default_qos()])
    payloads = [joint_state_cdr(k) for k in range(60)]
    sizes = []
    for k, data in enumerate(payloads):
        w.write('/joint_states', data, T0 + k)
        if k % 10 == 9:
            w.flush()                      # one chunk per 10 messages
            sizes.append(os.path.getsize(path))
    w.close()
    blob = path.read_bytes()
    previous = 0
    for cut in range(0, len(blob), 61):
        part = tmp_path / f'cut{cut}.mcap'
        part.write_bytes(blob[:cut])
        got = [m.data for m in bag.read_messages(part)] if cut >= 8 else []
        assert got == payloads[:len(got)]                     # always a prefix, in order
        assert len(got) >= previous                            # more bytes, never fewer msgs
        flushed = 10 * sum(1 for s in sizes if s <= cut)
        assert len(got) >= min(flushed, 60)                    # every complete chunk is read
        previous = len(got)
        if cut >= 8:
            info = bag.bag_info(part)
            assert not info['complete']
            assert info['message_count'] == len(got)
        part.unlink()


def test_recover_truncated_bag(tmp_path):
    full = tmp_path / 'full'
    written = write_bag(full, n=80, chunk_size=2048)
    blob = bag.resolve_bag(full).read_bytes()
    with open(bag.resolve_bag(full), 'rb') as f:
        last_chunk = make_reader(f).get_summary().chunk_indexes[-1].chunk_start_offset
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(blob[:last_chunk + 20])              # killed while writing the last chunk
    prefix = [(m.topic, m.data, m.log_time) for m in bag.read_messages(cut)]
    assert 0 < len(prefix) < len(written) and prefix == written[:len(prefix)]
    info = bag.recover(cut, tmp_path / 'fixed')
    assert info['complete'] and info['message_count'] == len(prefix)
    with AnyReader([tmp_path / 'fixed']) as reader:          # rosbags needs the footer
        got = [(c.topic, raw, t) for c, t, raw in reader.messages()]
        assert got == prefix
        conn = next(c for c in reader.connections if c.topic == '/planned_trajectory')
        assert conn.ext.offered_qos_profiles[0].durability.name == 'TRANSIENT_LOCAL'


def test_writer_errors(tmp_path):
    with pytest.raises(BagError, match='compression'):
        BagWriter(tmp_path / 'x.mcap', compression='gzip')
    w = BagWriter(tmp_path / 'a.mcap')
    w.add_topic('/a', 'std_msgs/String')          # pkg/Type is accepted and expanded
    with pytest.raises(BagError, match='already added'):
        w.add_topic('/a', 'std_msgs/msg/String')
    with pytest.raises(BagError, match='not added'):
        w.write('/b', b'\x00\x01\x00\x00', T0)
    with pytest.raises(BagError, match='no nope_msgs/msg/X.msg'):
        w.add_topic('/c', 'nope_msgs/msg/X')
    w.close()
    with pytest.raises(BagError, match='closed'):
        w.write('/a', b'', T0)
    with pytest.raises(BagError, match='exists already'):
        BagWriter(tmp_path / 'a.mcap')
    with pytest.raises(BagError, match='no such bag'):
        bag.bag_info(tmp_path / 'missing')
    (tmp_path / 'two').mkdir()
    shutil.copy(tmp_path / 'a.mcap', tmp_path / 'two' / 'a.mcap')
    shutil.copy(tmp_path / 'a.mcap', tmp_path / 'two' / 'b.mcap')
    with pytest.raises(BagError, match='several'):
        bag.resolve_bag(tmp_path / 'two')


def test_custom_data_and_metadata_records(tmp_path):
    with BagWriter(tmp_path / 'm') as w:
        w.add_topic('/a', 'std_msgs/msg/String')
        w.set_custom_data('recorder.lost', 0)
        w.add_metadata(bag.RECORDER_METADATA, {'stats': json.dumps({'lost': 3})})
        w.add_metadata(bag.RECORDER_METADATA, {'stats': json.dumps({'lost': 4})})
    meta = yaml.safe_load((tmp_path / 'm' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['custom_data'] == {'recorder.lost': '0'}
    assert bag.bag_info(tmp_path / 'm')['recorder'] == {'lost': 4}      # the last one wins


# -- info command ----------------------------------------------------------------------------

def test_info_command(tmp_path, capsys):
    from trajectory_planner.cli import main
    path = tmp_path / 'cli'
    write_bag(path, n=30)
    assert main(['info', str(path), '--format', 'json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert {t['name']: t['count'] for t in out['topics']} == {
        '/joint_states': 30, '/planned_trajectory': 1}
    assert main(['info', str(path)]) == 0
    text = capsys.readouterr().out
    assert 'sensor_msgs/msg/JointState' in text and 'transient_local' in text
    assert main(['info', str(tmp_path / 'nothing')]) == 2
    assert 'no such bag' in capsys.readouterr().err
    blob = bag.resolve_bag(path).read_bytes()
    (tmp_path / 'cut.mcap').write_bytes(blob[:len(blob) // 3])
    assert main(['info', str(tmp_path / 'cut.mcap'), '--recover', str(tmp_path / 'ok')]) == 0
    text = capsys.readouterr()
    assert 'TRUNCATED' in text.out and 'wrote' in text.err
    assert bag.bag_info(tmp_path / 'ok')['complete']
    (tmp_path / 'junk.mcap').write_bytes(b'not an mcap file at all')
    assert main(['info', str(tmp_path / 'junk.mcap')]) == 2


_FULL_DISK = r'''
import resource, signal, sys
from trajectory_planner.bag import BagWriter, BagWriteError
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)          # a write past the limit raises EFBIG
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), resource.RLIM_INFINITY))
w = BagWriter(sys.argv[1], compression='none', chunk_size=4096, flush_interval=None)
w.add_topic('/chatter', 'std_msgs/msg/String')
sent = 0
try:
    for i in range(100000):
        text = f'message {i:06d} '.encode() * 8 + b'\0'
        w.write('/chatter', bytes([0, 1, 0, 0]) + len(text).to_bytes(4, 'little') + text,
                10**18 + i * 10**6)
        sent += 1
except BagWriteError as exc:
    print('failed after', sent, exc, flush=True)
try:
    w.write('/chatter', b'\0\1\0\0\1\0\0\0\0', 1)
except BagWriteError:
    print('refuses further writes', flush=True)
try:
    w.close()
except BagWriteError:
    print('close says so', flush=True)
'''


def test_disk_full_keeps_every_complete_chunk(tmp_path):
    # a file-size limit stands in for a full disk: the write past it fails with an OSError
    out = tmp_path / 'full'
    res = subprocess.run([sys.executable, '-c', _FULL_DISK, str(out), '60000'],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith('failed after') and 'write failed' in lines[0]
    assert lines[1:] == ['refuses further writes', 'close says so']
    sent = int(lines[0].split()[2])
    got = list(bag.read_messages(out))
    info = bag.bag_info(out)
    assert not info['complete']
    # every message up to the last complete chunk reads back, in order, and nothing else
    assert 0 < len(got) <= sent
    assert [m.data[8:22] for m in got] == [f'message {i:06d}'.encode() for i in range(len(got))]
    assert (out / f'{out.name}_0.mcap').stat().st_size <= 60000
    assert sent - len(got) < 4096 // 100 + 2                  # at most the chunk in progress
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] <= sent


def test_too_little_free_space_refuses_to_start(tmp_path):
    free = shutil.disk_usage(tmp_path).free
    with pytest.raises(bag.BagError, match=r'MB free on .* need at least'):
        bag.BagWriter(tmp_path / 'b', min_free_bytes=free * 1000)
    assert not (tmp_path / 'b').exists()
    bag.BagWriter(tmp_path / 'c', min_free_bytes=1).close()


def _sqlite_bag(path, n=20):
    """A rosbag2 sqlite3 bag written by rosbags (an independent writer): /joint_states at 100 Hz
    and one latched /planned_trajectory."""
    from rosbags.rosbag2 import Writer as Rosbag2Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    JointState = store.types['sensor_msgs/msg/JointState']
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    t0 = 1_700_000_000_000_000_000
    sent = []
    with Rosbag2Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        js = w.add_connection('/joint_states', JointState.__msgtype__, typestore=store)
        for k in range(n):
            msg = JointState(header=Header(stamp=Time(sec=k, nanosec=0), frame_id=''),
                             name=['joint1'], position=np.array([0.1 * k]),
                             velocity=np.array([0.0]), effort=np.array([], dtype=float))
            data = store.serialize_cdr(msg, JointState.__msgtype__)
            w.write(js, t0 + k * 10_000_000, data)
            sent.append(bytes(data))
    return sent, t0


def test_sqlite3_bags_read_inspect_and_convert(tmp_path):
    path = tmp_path / 'sq'
    sent, t0 = _sqlite_bag(path)
    assert list(path.glob('*.db3'))
    got = list(bag.read_messages(path))
    assert [m.data for m in got] == sent
    assert [m.log_time for m in got] == [t0 + k * 10_000_000 for k in range(20)]
    assert {m.type_name for m in got} == {'sensor_msgs/msg/JointState'}
    info = bag.bag_info(path)
    assert info['profile'] == 'rosbag2 sqlite3' and info['complete']
    assert info['message_count'] == 20 and info['topics'][0]['rate_hz'] == pytest.approx(100.0)
    assert info['duration_s'] == pytest.approx(0.19)
    # converted to MCAP, every message survives and rosbags reads the result
    out = tmp_path / 'converted'
    new = bag.recover(path, out)
    assert new['complete'] and new['message_count'] == 20
    assert [m.data for m in bag.read_messages(out)] == sent
    with AnyReader([out]) as reader:
        assert sum(1 for _ in reader.messages()) == 20


def test_a_sqlite_file_that_is_not_a_bag_is_refused(tmp_path):
    import sqlite3
    f = tmp_path / 'other.db3'
    with sqlite3.connect(f) as db:
        db.execute('CREATE TABLE x (a)')
    with pytest.raises(BagError, match=r"a sqlite3 file without rosbag2's topics table"):
        bag.bag_info(f)
