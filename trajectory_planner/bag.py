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
and ``metadata.yaml`` (written on close). Every reader here accepts both forms. Reading
streams the file front to back and stops quietly at a truncated tail, so a file whose writer
was killed still yields every chunk flushed before the kill (``complete`` is then False).
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from collections import namedtuple
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .errors import BagError

__all__ = [
    'BagError', 'BagMessage', 'BagWriter', 'TopicInfo', 'RECORDER_METADATA',
    'default_qos', 'qos_to_yaml', 'qos_from_yaml', 'message_definition', 'resolve_bag',
    'read_messages', 'read_topics', 'read_metadata', 'bag_info', 'format_info', 'recover',
]

#: Name of the metadata record in which the recorder stores its received/written/lost counts.
RECORDER_METADATA = 'trajectory_planner.recorder'

_DELIMITER = '=' * 80 + '\n'
_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring'})
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}     # RMW_DURATION_INFINITE (INT64_MAX ns)
_QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
             'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
# rmw enum values (metadata version <= 8 stores ints) -> rosbag2 version 9 strings.
_POLICY_NAMES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available'),
    'durability': ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available'),
    'liveliness': ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
                   'best_available'),
}
_COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}


BagMessage = namedtuple('BagMessage', 'topic type_name data log_time')
BagMessage.__doc__ = 'One recorded message: topic, type name, CDR bytes, log time [ns].'

TopicInfo = namedtuple('TopicInfo', 'name type_name qos_profiles type_hash definition encoding')
TopicInfo.__doc__ = ('A recorded topic: name, type (pkg/msg/Type), offered QoS profiles '
                     '(list of dicts), RIHS01 type hash, schema text, message encoding.')


# --------------------------------------------------------------------------------------------
# QoS profiles as rosbag2 serializes them
# --------------------------------------------------------------------------------------------

def default_qos(**overrides):
    """A QoS profile dict with rosbag2's keys and the ROS defaults (keep_last 10, reliable).

    Durations are ``{'sec', 'nsec'}`` dicts, infinite = RMW_DURATION_INFINITE. Keyword
    arguments override fields, e.g. ``default_qos(durability='transient_local', depth=1)``.
    """
    qos = {'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
           'durability': 'volatile', 'deadline': dict(_INFINITE), 'lifespan': dict(_INFINITE),
           'liveliness': 'automatic', 'liveliness_lease_duration': dict(_INFINITE),
           'avoid_ros_namespace_conventions': False}
    unknown = set(overrides) - set(_QOS_KEYS)
    if unknown:
        raise BagError(f'qos: unknown field(s) {sorted(unknown)}; expected {list(_QOS_KEYS)}')
    qos.update(overrides)
    return _normalize_qos(qos, 'qos')


def _normalize_qos(raw, where):
    if not isinstance(raw, dict):
        raise BagError(f'{where}: expected a mapping, got {type(raw).__name__}')
    out = {}
    for key in _QOS_KEYS:
        if key not in raw:
            if key == 'avoid_ros_namespace_conventions':
                out[key] = False
                continue
            raise BagError(f'{where}.{key}: missing')
        value = raw[key]
        if key in _POLICY_NAMES:
            names = _POLICY_NAMES[key]
            if isinstance(value, bool) or not isinstance(value, (int, str)):
                raise BagError(f'{where}.{key}: expected a policy name, got {value!r}')
            if isinstance(value, int):
                if not 0 <= value < len(names):
                    raise BagError(f'{where}.{key}: unknown policy value {value}')
                value = names[value]
            elif value not in names:
                raise BagError(f'{where}.{key}: unknown policy {value!r}; expected one of '
                               f'{list(names)}')
        elif key == 'depth':
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise BagError(f'{where}.depth: expected a non-negative integer, got {value!r}')
        elif key == 'avoid_ros_namespace_conventions':
            if not isinstance(value, bool):
                raise BagError(f'{where}.{key}: expected true/false, got {value!r}')
        else:
            if (not isinstance(value, dict) or set(value) != {'sec', 'nsec'}
                    or not all(isinstance(value[k], int) and value[k] >= 0 for k in value)):
                raise BagError(f'{where}.{key}: expected {{sec, nsec}} non-negative integers, '
                               f'got {value!r}')
            value = {'sec': value['sec'], 'nsec': value['nsec']}
        out[key] = value
    return out


def qos_to_yaml(profiles):
    """The ``offered_qos_profiles`` channel metadata string, as rosbag2 Jazzy writes it.

    ``profiles`` is a list of QoS dicts (see :func:`default_qos`); an empty list gives ``[]``.
    """
    profiles = [_normalize_qos(p, f'offered_qos_profiles[{i}]') for i, p in enumerate(profiles)]
    if not profiles:
        return '[]'
    return _dump_yaml(profiles)


def qos_from_yaml(text):
    """Parse ``offered_qos_profiles`` (metadata v9 strings or v8 integers) into QoS dicts."""
    if text is None or not str(text).strip():
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f'offered_qos_profiles: not valid YAML ({exc})') from None
    if data is None:
        return []
    if not isinstance(data, list):
        raise BagError('offered_qos_profiles: expected a list of profiles')
    return [_normalize_qos(p, f'offered_qos_profiles[{i}]') for i, p in enumerate(data)]


# --------------------------------------------------------------------------------------------
# A small YAML emitter in yaml-cpp's block style (what rosbag2 produces)
# --------------------------------------------------------------------------------------------

_PLAIN_RE = re.compile(r'^[A-Za-z_/][A-Za-z0-9_/.\-]*$')
_RESERVED = {'true', 'false', 'yes', 'no', 'on', 'off', 'null', 'y', 'n', '~'}


def _scalar(value):
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if _PLAIN_RE.match(text) and text.lower() not in _RESERVED:
        return text
    return json.dumps(text)


def _dump_lines(value, indent):
    pad = ' ' * indent
    lines = []
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict) and item:
                lines.append(f'{pad}{key}:')
                lines.extend(_dump_lines(item, indent + 2))
            elif isinstance(item, list) and item:
                lines.append(f'{pad}{key}:')
                lines.extend(_dump_lines(item, indent + 2))
            elif isinstance(item, (dict, list)):
                lines.append(f'{pad}{key}: {"{}" if isinstance(item, dict) else "[]"}')
            else:
                lines.append(f'{pad}{key}: {_scalar(item)}')
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, (dict, list)) and item:
                sub = _dump_lines(item, indent + 2)
                sub[0] = f'{pad}- ' + sub[0][indent + 2:]
                lines.extend(sub)
            elif isinstance(item, (dict, list)):
                lines.append(f'{pad}- ' + ('{}' if isinstance(item, dict) else '[]'))
            else:
                lines.append(f'{pad}- {_scalar(item)}')
    else:
        lines.append(pad + _scalar(value))
    return lines


def _dump_yaml(value):
    return '\n'.join(_dump_lines(value, 0))


# --------------------------------------------------------------------------------------------
# Message definitions
# --------------------------------------------------------------------------------------------

def _share_dirs(search_paths=None):
    if search_paths is not None:
        prefixes = [Path(p) for p in search_paths]
    else:
        prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
                    if p]
        prefixes.append(Path(sys.prefix))
    return [p / 'share' for p in prefixes]


def _split_type(type_name):
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return tuple(parts)
    raise BagError(f'message type {type_name!r}: expected pkg/Type or pkg/msg/Type')


def message_definition(type_name, search_paths=None):
    """Full concatenated ``ros2msg`` definition of ``type_name`` (``pkg/msg/Type``).

    The type's ``.msg`` text comes first; each dependency (recursively, each once, sorted per
    level) follows after ``'=' * 80 + '\\nMSG: pkg/Type\\n'``, exactly as rosbag2 writes it.
    ``.msg`` files are looked up under ``<prefix>/share/<pkg>/msg/`` for the prefixes in
    ``search_paths`` or else ``AMENT_PREFIX_PATH`` then ``sys.prefix``.
    """
    shares = _share_dirs(search_paths)
    cache = {}

    def load(ident):
        if ident not in cache:
            pkg, ns, name = _split_type(ident)
            for share in shares:
                path = share / pkg / ns / f'{name}.msg'
                if path.is_file():
                    cache[ident] = (pkg, path.read_text(encoding='utf-8'))
                    break
            else:
                raise BagError(f'message type {ident!r}: no {pkg}/{ns}/{name}.msg under '
                               f'{[str(s) for s in shares]}')
        return cache[ident]

    seen = set()

    def expand(ident, depth):
        if depth <= 0:
            raise BagError(f'message type {type_name!r}: definition nested too deeply')
        pkg, text = load(ident)
        deps = set()
        for match in _FIELD_TYPE_RE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVES:
                continue
            deps.add(field_type if '/' in field_type else f'{pkg}/{field_type}')
        out = text
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                out += '\n' + _DELIMITER + 'MSG: ' + dep + '\n' + expand(dep, depth - 1)
        return out

    return expand(type_name, 50)


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------

class BagWriter:
    """Write serialized messages to a rosbag2-compatible MCAP bag.

    ``path``: a ``.mcap`` file, or a directory (created; must not exist) that receives
    ``<dir name>_0.mcap`` and, on close, ``metadata.yaml``. ``compression``: ``zstd`` (default),
    ``lz4`` or ``none``, per chunk. Chunks are written when they exceed ``chunk_size`` bytes or
    when ``flush_interval`` seconds have passed since the last write-out (checked on each
    ``write``; call :meth:`flush` from a timer when messages may stop), so a killed writer
    loses at most the chunk in progress.
    """

    def __init__(self, path, compression='zstd', chunk_size=256 * 1024, flush_interval=1.0,
                 ros_distro=None):
        if compression not in _COMPRESSION:
            raise BagError(f'compression: {compression!r} is not one of zstd, lz4, none')
        if chunk_size <= 0:
            raise BagError(f'chunk_size: must be positive, got {chunk_size}')
        if flush_interval is not None and flush_interval <= 0:
            raise BagError(f'flush_interval: must be positive or None, got {flush_interval}')
        path = Path(path)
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
        qos_profiles = [_normalize_qos(p, f'{topic}.offered_qos_profiles[{i}]')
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
        self._writer.add_message(
            entry['channel_id'], log_time=log_time_ns, data=bytes(data),
            publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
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
        """Write out the chunk in progress and flush the file to the OS."""
        if self.closed:
            return
        self._writer.flush()
        self._last_flush = time.monotonic()

    def add_metadata(self, name, data):
        """Write a metadata record ``name`` with string keys and values (flushes first)."""
        self._check_open()
        self._writer.flush()
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
        self._stream.flush()

    def set_custom_data(self, key, value):
        """Set a ``custom_data`` entry of the rosbag2 metadata (strings)."""
        self.custom_data[str(key)] = str(value)

    @property
    def message_count(self):
        """Messages written so far."""
        return self._count

    def topic_counts(self):
        """``{topic: messages written}``."""
        return {t: e['count'] for t, e in self._topics.items()}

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
        """Finish the file: rosbag2 metadata record, summary, footer; then ``metadata.yaml``."""
        if self.closed:
            return
        meta = self.metadata()
        self._writer.flush()
        self._writer.add_metadata('rosbag2', {'serialized_metadata': _dump_yaml(meta)})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self.closed = True
        if self.directory is not None:
            tmp = self.directory / 'metadata.yaml.tmp'
            tmp.write_text(_dump_yaml({'rosbag2_bagfile_information': meta}) + '\n',
                           encoding='utf-8')
            tmp.replace(self.directory / 'metadata.yaml')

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
