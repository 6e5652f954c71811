"""rosbag2-compatible MCAP bags: writing serialized (CDR) messages and reading them back.

ROS-free: imports ``mcap`` and ``yaml`` only. The files follow what rosbag2's MCAP storage
plugin (Jazzy, metadata version 9) writes, so that ``ros2 bag info/play``, Foxglove and the
``rosbags`` library read them:

- header profile ``ros2``; one schema per message type, encoding ``ros2msg``, holding the full
  concatenated definition (the type's ``.msg`` text, then every dependency after an 80 ``=``
  delimiter line and ``MSG: pkg/Type``, depth first, dependencies in sorted order);
- one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (YAML list
  of the publishers' QoS, policies as strings) and ``topic_type_hash`` (RIHS01, may be empty);
- message log time = receive time, publish time = source time (ns since the Unix epoch);
- on close, a metadata record ``rosbag2`` with key ``serialized_metadata`` (the bag metadata
  YAML), then the summary (schemas, channels, statistics, chunk/metadata indexes).

A bag is either a bare ``.mcap`` file or a rosbag2 directory ``NAME/`` holding ``NAME_0.mcap``
and ``metadata.yaml`` (written at the start, rewritten at every flush and on close, so that a
killed writer leaves one that counts what was flushed). Every reader here accepts both forms.
Reading streams the file front to back and stops quietly at a truncated tail, so a file whose writer
was killed still yields every chunk flushed before the kill (``complete`` is then False).
The QoS, YAML and message-definition formats are in :mod:`trajectory_planner.bag_format`
(its public names are importable from here too).
"""

from __future__ import annotations

import json
import os
import time
from collections import namedtuple
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .bag_format import (
    default_qos,
    dump_yaml,
    message_definition,
    normalize_qos,
    qos_from_yaml,
    qos_to_yaml,
)
from .errors import BagError, BagWriteError

__all__ = [
    'BagError', 'BagWriteError', 'BagMessage', 'BagWriter', 'TopicInfo', 'RECORDER_METADATA',
    'default_qos', 'qos_to_yaml', 'qos_from_yaml', 'message_definition', 'resolve_bag',
    'read_messages', 'read_topics', 'read_metadata', 'bag_info', 'format_info', 'recover',
]

#: Name of the metadata record in which the recorder stores its received/written/lost counts.
RECORDER_METADATA = 'trajectory_planner.recorder'

_COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}


BagMessage = namedtuple('BagMessage', 'topic type_name data log_time')
BagMessage.__doc__ = 'One recorded message: topic, type name, CDR bytes, log time [ns].'

TopicInfo = namedtuple('TopicInfo', 'name type_name qos_profiles type_hash definition encoding')
TopicInfo.__doc__ = ('A recorded topic: name, type (pkg/msg/Type), offered QoS profiles '
                     '(list of dicts), RIHS01 type hash, schema text, message encoding.')


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------

def _check_free_space(path, min_free_bytes):
    """Refuse (BagError) to start a bag at ``path`` on a file system with too little room."""
    probe = Path(path).resolve()
    while not probe.exists():
        probe = probe.parent
    st = os.statvfs(probe)
    free = st.f_bavail * st.f_frsize
    if free < min_free_bytes:
        raise BagError(f'{path}: only {free / 1e6:.3g} MB free on {probe}, need at least '
                       f'{min_free_bytes / 1e6:.3g} MB to record')


class BagWriter:
    """Write serialized messages to a rosbag2-compatible MCAP bag.

    ``path``: a ``.mcap`` file, or a directory (created; must not exist) that receives
    ``<dir name>_0.mcap`` and ``metadata.yaml``. ``compression``: ``zstd`` (default),
    ``lz4`` or ``none``, per chunk. Chunks are written when they exceed ``chunk_size`` bytes or
    when ``flush_interval`` seconds have passed since the last write-out (checked on each
    ``write``; call :meth:`flush` from a timer when messages may stop), so a killed writer
    loses at most the chunk in progress.

    ``min_free_bytes``: refuse to start (BagError) when the file system has less space free.
    A write the file system refuses (disk full, I/O error) raises :class:`BagWriteError`; from
    then on the writer writes nothing (``failed`` holds the reason), and :meth:`close` leaves
    the file as it is: every chunk written before the error still reads.
    """

    def __init__(self, path, compression='zstd', chunk_size=256 * 1024, flush_interval=1.0,
                 ros_distro=None, min_free_bytes=0):
        if compression not in _COMPRESSION:
            raise BagError(f'compression: {compression!r} is not one of zstd, lz4, none')
        if chunk_size <= 0:
            raise BagError(f'chunk_size: must be positive, got {chunk_size}')
        if flush_interval is not None and flush_interval <= 0:
            raise BagError(f'flush_interval: must be positive or None, got {flush_interval}')
        path = Path(path)
        if min_free_bytes > 0:
            _check_free_space(path, min_free_bytes)
        if path.suffix == '.mcap':
            if path.exists():
                raise BagError(f'{path}: exists already, not overwriting')
            path.parent.mkdir(parents=True, exist_ok=True)
            self.directory = None
            self.mcap_path = path
        else:
            if path.exists():
                raise BagError(f'{path}: exists already, not overwriting')
            path.mkdir(parents=True)
            self.directory = path
            self.mcap_path = path / f'{path.name}_0.mcap'
        self.path = path
        self.compression = 'none' if compression == '' else compression
        self.flush_interval = flush_interval
        self.ros_distro = ros_distro or os.environ.get('ROS_DISTRO', 'jazzy')
        self.custom_data = {}
        self._stream = open(self.mcap_path, 'xb')   # noqa: SIM115 (closed in close())
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=_COMPRESSION[compression])
        self._writer.start(profile='ros2', library='trajectory_planner')
        self._schemas = {}      # type name -> schema id
        self._topics = {}       # topic -> dict(channel_id, type_name, qos, type_hash, count)
        self._start = None
        self._end = None
        self._count = 0
        self._last_flush = time.monotonic()
        self.closed = False
        self.failed = None      # the reason, once the file system refused a write
        self._guard(self._write_metadata_yaml)

    def _guard(self, fn, *args, **kwargs):
        """Run a file operation; an OSError marks the writer failed (BagWriteError)."""
        if self.failed is not None:
            raise BagWriteError(self.failed)
        try:
            return fn(*args, **kwargs)
        except OSError as exc:
            self.failed = (f'{self.mcap_path}: write failed ({exc.strerror or exc}); the bag '
                           f'keeps what was written before')
            raise BagWriteError(self.failed) from exc

    def _write_metadata_yaml(self):
        if self.directory is None:
            return
        tmp = self.directory / 'metadata.yaml.tmp'
        tmp.write_text(dump_yaml({'rosbag2_bagfile_information': self.metadata()}) + '\n',
                       encoding='utf-8')
        tmp.replace(self.directory / 'metadata.yaml')

    # -- topics and messages -------------------------------------------------------------
    def add_topic(self, topic, type_name, qos_profiles=(), type_hash='', definition=None):
        """Register ``topic`` of ``type_name`` (``pkg/msg/Type``) with its offered QoS list.

        ``qos_profiles``: QoS dicts (:func:`default_qos`); ``definition``: the ros2msg text
        (looked up with :func:`message_definition` when omitted). Returns the channel id.
        """
        self._check_open()
        if topic in self._topics:
            raise BagError(f'topic {topic!r}: already added')
        if type_name.count('/') == 1:
            pkg, name = type_name.split('/')
            type_name = f'{pkg}/msg/{name}'
        qos_profiles = [normalize_qos(p, f'{topic}.offered_qos_profiles[{i}]')
                        for i, p in enumerate(qos_profiles)]
        if type_name not in self._schemas:
            text = message_definition(type_name) if definition is None else definition
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg', data=text.encode('utf-8'))
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': qos_to_yaml(qos_profiles),
                      'topic_type_hash': type_hash or ''})
        self._topics[topic] = {'channel_id': channel_id, 'type_name': type_name,
                               'qos': qos_profiles, 'type_hash': type_hash or '', 'count': 0}
        return channel_id

    def has_topic(self, topic):
        """Whether ``topic`` has been added."""
        return topic in self._topics

    def write(self, topic, data, log_time_ns, publish_time_ns=None, sequence=0):
        """Append one serialized message; times in ns since the epoch (publish defaults to log)."""
        entry = self._topics.get(topic)
        if entry is None or self.closed:
            self._check_open()
            raise BagError(f'topic {topic!r}: not added (call add_topic first)')
        log_time_ns = int(log_time_ns)
        self._guard(self._writer.add_message,
                    entry['channel_id'], log_time=log_time_ns, data=bytes(data),
                    publish_time=log_time_ns if publish_time_ns is None else
                    int(publish_time_ns),
                    sequence=int(sequence) & 0xFFFFFFFF)
        entry['count'] += 1
        self._count += 1
        if self._start is None or log_time_ns < self._start:
            self._start = log_time_ns
        if self._end is None or log_time_ns > self._end:
            self._end = log_time_ns
        if self.flush_interval is not None:
            now = time.monotonic()
            if now - self._last_flush >= self.flush_interval:
                self.flush()

    def flush(self):
        """Write out the chunk in progress, flush the file to the OS, refresh metadata.yaml."""
        if self.closed:
            return
        self._guard(self._flush_all)
        self._last_flush = time.monotonic()

    def _flush_all(self):
        self._writer.flush()
        self._stream.flush()
        self._write_metadata_yaml()

    def add_metadata(self, name, data):
        """Write a metadata record ``name`` with string keys and values (flushes first)."""
        self._check_open()
        self._guard(self._writer.flush)
        self._guard(self._writer.add_metadata, name, {str(k): str(v) for k, v in data.items()})
        self._guard(self._flush_all)

    def set_custom_data(self, key, value):
        """Set a ``custom_data`` entry of the rosbag2 metadata (strings)."""
        self.custom_data[str(key)] = str(value)

    @property
    def message_count(self):
        """Messages written so far."""
        return self._count

    def topic_counts(self):
        """``{topic: messages written}`` (handed to the file; see :meth:`durable_counts`)."""
        return {t: e['count'] for t, e in self._topics.items()}

    def durable_counts(self):
        """``{topic: messages the file holds}``: after a failed write, what reads back (the
        messages of the chunk that failed are not there); otherwise :meth:`topic_counts`."""
        if self.failed is None:
            return self.topic_counts()
        counts = dict.fromkeys(self._topics, 0)
        for m in _Scan(self.mcap_path).messages():
            counts[m.topic] = counts.get(m.topic, 0) + 1
        return counts

    # -- closing -------------------------------------------------------------------------
    def metadata(self):
        """The rosbag2 bag metadata (version 9) as a dict, as it stands now."""
        start = self._start or 0
        duration = 0 if self._start is None else self._end - self._start
        name = self.mcap_path.name
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self._count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': topic, 'type': e['type_name'],
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': e['qos'],
                                    'type_description_hash': e['type_hash']},
                 'message_count': e['count']}
                for topic, e in self._topics.items()],
            # Chunk compression is internal to MCAP; rosbag2 reports no file/message compression.
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': self._count}],
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': self.ros_distro,
        }

    def close(self):
        """Finish the file: rosbag2 metadata record, summary, footer; then ``metadata.yaml``.

        After a failed write the file is only closed (nothing more is written to it; it reads
        as a truncated bag up to the last complete chunk) and BagWriteError is raised.
        """
        if self.closed:
            return
        self.closed = True
        if self.failed is None:
            try:
                self._finish()
                return
            except OSError as exc:
                self.failed = (f'{self.mcap_path}: write failed ({exc.strerror or exc}) while '
                               f'finishing; the bag keeps what was written before')
        try:
            self._stream.close()
        except OSError:
            pass        # the buffered tail could not be written either: it is lost already
        raise BagWriteError(self.failed)

    def _finish(self):
        meta = self.metadata()
        self._writer.flush()
        self._writer.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(meta)})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._write_metadata_yaml()

    def _check_open(self):
        if self.closed:
            raise BagError(f'{self.mcap_path}: bag is closed')

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------

def resolve_bag(path):
    """The ``.mcap`` file of a bag given as a file or a rosbag2 directory."""
    path = Path(path)
    if path.is_file():
        return path
    if path.is_dir():
        meta = path / 'metadata.yaml'
        if meta.is_file():
            try:
                info = yaml.safe_load(meta.read_text(encoding='utf-8'))
                files = info['rosbag2_bagfile_information']['relative_file_paths']
                candidate = path / Path(files[0]).name
                if candidate.is_file():
                    return candidate
            except (yaml.YAMLError, KeyError, IndexError, TypeError):
                pass
        found = sorted(path.glob('*.mcap'))
        if len(found) == 1:
            return found[0]
        if not found:
            raise BagError(f'{path}: no .mcap file in this directory')
        raise BagError(f'{path}: several .mcap files ({[f.name for f in found]}); give one')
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


def read_messages(path, topics=None):
    """Iterate a bag's messages in file order as ``BagMessage(topic, type_name, data, log_time)``.

    ``topics``: optional collection of topic names to keep. Works on truncated files.
    """
    yield from _Scan(path).messages(topics)


def read_topics(path):
    """``{topic: TopicInfo}`` of a bag (from its channel records; works on truncated files)."""
    scan = _Scan(path)
    for _ in scan.records():
        pass
    return scan.topic_info()


def read_metadata(path):
    """``{name: dict}`` of the bag's metadata records (the last one of each name wins)."""
    scan = _Scan(path)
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
    scan = _Scan(path)
    stats = {}
    for record in scan.records():
        if isinstance(record, Message):
            s = stats.get(record.channel_id)
            t = record.log_time
            if s is None:
                stats[record.channel_id] = [1, t, t, t, 0]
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
        cid = next(c.id for c in scan.channels.values() if c.topic == topic)
        count, first, last, _, gap = stats.get(cid, [0, None, None, None, 0])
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


def recover(src, dst, compression='zstd'):
    """Rewrite a bag (typically one whose writer was killed) as a complete bag at ``dst``.

    Every message that can still be read is copied with its log/publish times and sequence,
    every channel with its QoS metadata, type hash and schema; metadata records other than
    ``rosbag2`` are carried over too. Returns :func:`bag_info` of the new bag.
    """
    scan = _Scan(src)
    writer = BagWriter(dst, compression=compression, flush_interval=None)
    try:
        added = {}
        for record in scan.records():
            if not isinstance(record, Message):
                continue
            channel = scan.channels.get(record.channel_id)
            if channel is None:
                continue
            if channel.topic not in added:
                schema = scan.schemas.get(channel.schema_id)
                if schema is None:
                    continue
                writer.add_topic(channel.topic, schema.name,
                                 qos_from_yaml(channel.metadata.get('offered_qos_profiles')),
                                 channel.metadata.get('topic_type_hash', ''),
                                 definition=schema.data.decode('utf-8'))
                added[channel.topic] = True
            writer.write(channel.topic, record.data, record.log_time, record.publish_time,
                         record.sequence)
        for name, data in scan.metadata:
            if name != 'rosbag2':
                writer.add_metadata(name, data)
        writer.set_custom_data('recovered_from', str(scan.path))
    finally:
        writer.close()
    return bag_info(dst)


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
