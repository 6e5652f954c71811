"""The formats inside a rosbag2 bag besides the messages: QoS profiles, YAML, definitions.

ROS-free. ``offered_qos_profiles`` (the channel metadata rosbag2 uses to replay a topic with
its publishers' QoS) to and from YAML, a small YAML emitter in the block style rosbag2
(yaml-cpp) writes for its metadata, and the full concatenated ``ros2msg`` definitions of
message types that go into the MCAP schemas. :mod:`trajectory_planner.bag` writes and reads
bags with them.
"""

import json
import os
import re
import sys
from pathlib import Path

import yaml

from .errors import BagError

__all__ = ['default_qos', 'normalize_qos', 'qos_to_yaml', 'qos_from_yaml', 'dump_yaml',
           'message_definition']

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
    return normalize_qos(qos, 'qos')


def normalize_qos(raw, where):
    """The QoS dict ``raw`` checked and normalized (policy names as strings, v8 integers
    mapped), with ``where`` naming it in the BagError."""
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
    profiles = [normalize_qos(p, f'offered_qos_profiles[{i}]') for i, p in enumerate(profiles)]
    if not profiles:
        return '[]'
    return dump_yaml(profiles)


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
    return [normalize_qos(p, f'offered_qos_profiles[{i}]') for i, p in enumerate(data)]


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


def dump_yaml(value):
    """``value`` (dicts, lists, scalars) as block-style YAML text."""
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
