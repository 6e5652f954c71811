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
killed writer leaves one that counts what was flushed). Reading (MCAP, truncated MCAP and
rosbag2 sqlite3 bags) is :mod:`trajectory_planner.bag_reader`; the QoS, YAML and
message-definition formats are :mod:`trajectory_planner.bag_format`. The public names of both
are importable from here too. :func:`recover` rewrites a killed writer's bag, or a sqlite3 bag,
as a complete MCAP bag.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from mcap.records import Message
from mcap.writer import CompressionType, Writer

from .bag_format import (
    default_qos,
    dump_yaml,
    message_definition,
    normalize_qos,
    qos_from_yaml,
    qos_to_yaml,
)
from .bag_reader import (
    RECORDER_METADATA,
    BagMessage,
    TopicInfo,
    _scan,
    _SqliteScan,
    bag_info,
    format_info,
    read_messages,
    read_metadata,
    read_topics,
    resolve_bag,
)
from .errors import BagError, BagWriteError

__all__ = [
    'BagError', 'BagWriteError', 'BagMessage', 'BagWriter', 'TopicInfo', 'RECORDER_METADATA',
    'default_qos', 'qos_to_yaml', 'qos_from_yaml', 'message_definition', 'resolve_bag',
    'read_messages', 'read_topics', 'read_metadata', 'bag_info', 'format_info', 'recover',
]

_COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}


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
        for m in _scan(self.mcap_path).messages():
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


def recover(src, dst, compression='zstd'):
    """Rewrite a bag (typically one whose writer was killed) as a complete bag at ``dst``.

    Every message that can still be read is copied with its log/publish times and sequence,
    every channel with its QoS metadata, type hash and schema; metadata records other than
    ``rosbag2`` are carried over too. Returns :func:`bag_info` of the new bag.
    """
    scan = _scan(src)
    if isinstance(scan, _SqliteScan):
        return _convert(scan, dst, compression)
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


def _convert(scan, dst, compression):
    """A rosbag2 sqlite3 bag rewritten as MCAP (definitions from the installed .msg files)."""
    writer = BagWriter(dst, compression=compression, flush_interval=None)
    try:
        for topic, info in scan.topic_info().items():
            writer.add_topic(topic, info.type_name, info.qos_profiles, info.type_hash)
        for m in scan.messages():
            writer.write(m.topic, m.data, m.log_time)
        writer.set_custom_data('converted_from', str(scan.path))
    finally:
        writer.close()
    return bag_info(dst)

