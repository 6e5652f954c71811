"""Reading bags: rosbag2-compatible MCAP (ours, ``ros2 bag``'s, truncated ones) and rosbag2
sqlite3 (``.db3``) bags, as one stream of serialized messages.

ROS-free: ``mcap``, ``yaml`` and the standard library's ``sqlite3``. Every reader here takes a
bag file or a rosbag2 directory (its ``metadata.yaml`` names the file). MCAP is streamed front
to back and a truncated tail ends the stream quietly (``complete`` is then False); a sqlite3
bag is read with its ``topics`` and ``messages`` tables in timestamp order.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections import namedtuple
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader

from .bag_format import qos_from_yaml
from .errors import BagError

__all__ = ['BagMessage', 'TopicInfo', 'RECORDER_METADATA', 'resolve_bag', 'read_messages',
           'read_topics', 'read_metadata', 'bag_info', 'format_info']

#: Name of the metadata record in which the recorder stores its received/written/lost counts.
RECORDER_METADATA = 'trajectory_planner.recorder'

BagMessage = namedtuple('BagMessage', 'topic type_name data log_time')
BagMessage.__doc__ = 'One recorded message: topic, type name, CDR bytes, log time [ns].'

TopicInfo = namedtuple('TopicInfo', 'name type_name qos_profiles type_hash definition encoding')
TopicInfo.__doc__ = ('A recorded topic: name, type (pkg/msg/Type), offered QoS profiles '
                     '(list of dicts), RIHS01 type hash, schema text, message encoding.')

_SQLITE_MAGIC = b'SQLite format 3\x00'


def rosbag2_metadata(directory):
    """The ``rosbag2_bagfile_information`` dict of a rosbag2 directory's ``metadata.yaml``, or
    None when it has none or it does not parse (our recorder rewrites it at every flush)."""
    meta = Path(directory) / 'metadata.yaml'
    try:
        return yaml.safe_load(meta.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def resolve_bag(path):
    """The bag file (``.mcap`` or sqlite3 ``.db3``) of a bag given as a file or a rosbag2
    directory."""
    path = Path(path)
    if path.is_file():
        return path
    if path.is_dir():
        info = rosbag2_metadata(path)
        try:
            candidate = path / Path(info['relative_file_paths'][0]).name
            if candidate.is_file():
                return candidate
        except (KeyError, IndexError, TypeError):
            pass
        found = sorted(path.glob('*.mcap')) or sorted(path.glob('*.db3'))
        if len(found) == 1:
            return found[0]
        if not found:
            raise BagError(f'{path}: no .mcap or .db3 file in this directory')
        raise BagError(f'{path}: several bag files ({[f.name for f in found]}); give one')
    raise BagError(f'{path}: no such bag (file or directory)')


class _Scan:
    """One streaming pass over an MCAP file that tolerates a truncated tail."""

    def __init__(self, path):
        self.path = resolve_bag(path)
        self.schemas = {}
        self.channels = {}
        self.metadata = []          # (name, dict) in file order
        self.statistics = None
        self.complete = False
        self.truncated = False
        self.error = None
        self.profile = None

    def records(self):
        with open(self.path, 'rb') as stream:
            reader = StreamReader(stream, skip_magic=False)
            try:
                for record in reader.records:
                    if isinstance(record, Schema):
                        self.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        self.channels[record.id] = record
                    elif isinstance(record, Metadata):
                        self.metadata.append((record.name, dict(record.metadata)))
                    elif isinstance(record, Statistics):
                        self.statistics = record
                    elif isinstance(record, Footer):
                        self.complete = True
                    elif type(record).__name__ == 'Header':
                        self.profile = record.profile
                    yield record
            except (McapError, EOFError, ValueError, KeyError, OSError) as exc:
                # A killed writer leaves a partial record at the end: everything before it is
                # good. (zstd/lz4 errors on a half-written chunk land here too.)
                self.truncated = True
                self.error = f'{type(exc).__name__}: {exc}'
            except Exception as exc:  # noqa: BLE001 - decompressors raise their own types
                self.truncated = True
                self.error = f'{type(exc).__name__}: {exc}'
        if self.profile is None:
            # no MCAP header record: random bytes, an empty file, another format (info, plot
            # and replay refuse it here alike; replay played such a file as 0 messages)
            why = self.error.split(':')[0] if self.error else 'no records'
            raise BagError(f'{self.path}: not an MCAP file ({why})')

    def messages(self, topics=None):
        wanted = None if topics is None else set(topics)
        for record in self.records():
            if isinstance(record, Message):
                channel = self.channels.get(record.channel_id)
                if channel is None:
                    continue
                if wanted is not None and channel.topic not in wanted:
                    continue
                schema = self.schemas.get(channel.schema_id)
                yield BagMessage(channel.topic, schema.name if schema else '', record.data,
                                 record.log_time)

    def topic_info(self):
        out = {}
        for channel in sorted(self.channels.values(), key=lambda c: c.id):
            schema = self.schemas.get(channel.schema_id)
            out[channel.topic] = TopicInfo(
                channel.topic, schema.name if schema else '',
                qos_from_yaml(channel.metadata.get('offered_qos_profiles')),
                channel.metadata.get('topic_type_hash', ''),
                schema.data.decode('utf-8', 'replace') if schema else '',
                channel.message_encoding)
        return out


class _SqliteScan:
    """A rosbag2 sqlite3 bag read like :class:`_Scan`: messages in timestamp order, topics with
    their offered QoS. Complete by construction (sqlite commits whole transactions)."""

    def __init__(self, path):
        self.path = path
        self.metadata = []
        self.complete = True
        self.truncated = False
        self.error = None
        self.profile = 'rosbag2 sqlite3'
        try:
            self._db = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
            cols = {r[1] for r in self._db.execute('PRAGMA table_info(topics)')}
            if not {'id', 'name', 'type'} <= cols:
                raise BagError(f'{path}: a sqlite3 file without rosbag2\'s topics table')
            qos = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
            th = 'type_description_hash' if 'type_description_hash' in cols else "''"
            fmt = 'serialization_format' if 'serialization_format' in cols else "'cdr'"
            self._topics = {row[0]: row[1:] for row in self._db.execute(
                f'SELECT id, name, type, {fmt}, {qos}, {th} FROM topics ORDER BY id')}
        except sqlite3.Error as exc:
            raise BagError(f'{path}: cannot read the sqlite3 bag ({exc})') from None

    def records(self):
        """The messages (the sqlite3 layout has no other records)."""
        return self.messages()

    def messages(self, topics=None):
        wanted = None if topics is None else set(topics)
        ids = [i for i, t in self._topics.items() if wanted is None or t[0] in wanted]
        if not ids:
            return
        marks = ','.join('?' * len(ids))
        try:
            rows = self._db.execute(f'SELECT topic_id, timestamp, data FROM messages WHERE '
                                    f'topic_id IN ({marks}) ORDER BY timestamp, id', ids)
            for topic_id, stamp, data in rows:
                name, type_name = self._topics[topic_id][:2]
                yield BagMessage(name, type_name, bytes(data), int(stamp))
        except sqlite3.Error as exc:
            self.truncated = True
            self.error = f'sqlite3: {exc}'

    def topic_info(self):
        return {name: TopicInfo(name, type_name, qos_from_yaml(qos or None), th or '', '', fmt)
                for name, type_name, fmt, qos, th in self._topics.values()}


def _scan(path):
    """The reader for the bag at ``path``: MCAP or sqlite3, by the file's first bytes."""
    file = resolve_bag(path)
    try:
        with open(file, 'rb') as fh:
            magic = fh.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise BagError(f'{file}: cannot read ({exc.strerror})') from None
    if magic == _SQLITE_MAGIC:
        return _SqliteScan(file)
    return _Scan(file)


def read_messages(path, topics=None):
    """Iterate a bag's messages in file order as ``BagMessage(topic, type_name, data, log_time)``.

    ``topics``: optional collection of topic names to keep. Works on truncated files.
    """
    yield from _scan(path).messages(topics)


def read_topics(path):
    """``{topic: TopicInfo}`` of a bag (from its channel records; works on truncated files)."""
    scan = _scan(path)
    for _ in scan.records():
        pass
    return scan.topic_info()


def read_metadata(path):
    """``{name: dict}`` of the bag's metadata records (the last one of each name wins)."""
    scan = _scan(path)
    for _ in scan.records():
        pass
    return dict(scan.metadata)


def bag_info(path):
    """Summary of a bag as a JSON-ready dict.

    Keys: ``path``, ``profile``, ``complete`` (summary and footer present), ``truncated``,
    ``message_count``, ``start_ns``, ``end_ns``, ``duration_s``, ``topics`` (list of dicts with
    ``name``, ``type``, ``count``, ``rate_hz`` = (count - 1) / (last - first), ``first_ns``,
    ``last_ns``, ``max_gap_s``, ``qos``), ``rosbag2`` (the serialized metadata, or None) and
    ``recorder`` (received/written/lost per topic and in total, from the recorder's metadata
    record, or None when the bag was not written by our recorder).
    """
    scan = _scan(path)
    stats = {}
    for msg in scan.messages():
        s = stats.get(msg.topic)
        t = msg.log_time
        if s is None:
            stats[msg.topic] = [1, t, t, t, 0]
        else:
            s[0] += 1
            gap = t - s[3]
            if gap > s[4]:
                s[4] = gap
            s[1] = min(s[1], t)
            s[2] = max(s[2], t)
            s[3] = t
    topics = []
    for topic, tinfo in scan.topic_info().items():
        count, first, last, _, gap = stats.get(topic, [0, None, None, None, 0])
        span = (last - first) / 1e9 if count > 1 else 0.0
        topics.append({
            'name': topic, 'type': tinfo.type_name, 'count': count,
            'rate_hz': (count - 1) / span if span > 0 else 0.0,
            'first_ns': first, 'last_ns': last, 'max_gap_s': gap / 1e9,
            'qos': tinfo.qos_profiles, 'type_hash': tinfo.type_hash,
            'encoding': tinfo.encoding})
    firsts = [t['first_ns'] for t in topics if t['count']]
    lasts = [t['last_ns'] for t in topics if t['count']]
    meta = dict(scan.metadata)
    rosbag2 = None
    if 'rosbag2' in meta and 'serialized_metadata' in meta['rosbag2']:
        try:
            rosbag2 = yaml.safe_load(meta['rosbag2']['serialized_metadata'])
        except yaml.YAMLError:
            rosbag2 = None
    recorder = None
    if RECORDER_METADATA in meta:
        try:
            recorder = json.loads(meta[RECORDER_METADATA].get('stats', 'null'))
        except json.JSONDecodeError:
            recorder = None
    start = min(firsts) if firsts else None
    end = max(lasts) if lasts else None
    return {
        'path': str(scan.path), 'profile': scan.profile, 'complete': scan.complete,
        'truncated': scan.truncated, 'error': scan.error,
        'message_count': sum(t['count'] for t in topics),
        'start_ns': start, 'end_ns': end,
        'duration_s': (end - start) / 1e9 if start is not None else 0.0,
        'topics': topics, 'rosbag2': rosbag2, 'recorder': recorder,
    }


def _qos_summary(profiles):
    if not profiles:
        return '-'
    p = profiles[0]
    text = f"{p['reliability']}/{p['durability']}"
    if len(profiles) > 1:
        text += f' (+{len(profiles) - 1})'
    return text


def format_info(info):
    """Human-readable text of :func:`bag_info` (like ``ros2 bag info``)."""
    lines = [f"Bag:        {info['path']}"]
    state = 'complete' if info['complete'] else (
        'TRUNCATED (writer did not finish; every chunk before the cut was read)')
    lines.append(f'State:      {state}')
    lines.append(f"Duration:   {info['duration_s']:.3f} s")
    if info['start_ns'] is not None:
        start = time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(info['start_ns'] / 1e9))
        lines.append(f'Start:      {start} UTC ({info["start_ns"]} ns)')
    lines.append(f"Messages:   {info['message_count']}")
    rec = info.get('recorder')
    if rec:
        lines.append(f"Recorder:   received {rec.get('received', 0)}, written "
                     f"{rec.get('written', 0)}, lost {rec.get('lost', 0)}"
                     + ('' if rec.get('final', True) else ' (last periodic report)'))
    lines.append('Topics:')
    width = max([len(t['name']) for t in info['topics']] + [5])
    twidth = max([len(t['type']) for t in info['topics']] + [4])
    lines.append(f"  {'topic':<{width}}  {'type':<{twidth}}  {'count':>8}  {'rate Hz':>9}  "
                 f"{'lost':>5}  qos")
    per_topic = (rec or {}).get('topics', {})
    for t in info['topics']:
        lost = per_topic.get(t['name'], {}).get('lost', '-') if rec else '-'
        lines.append(f"  {t['name']:<{width}}  {t['type']:<{twidth}}  {t['count']:>8}  "
                     f"{t['rate_hz']:>9.2f}  {lost!s:>5}  {_qos_summary(t['qos'])}")
    return '\n'.join(lines)
