"""Bounds on what enters the package from files and text, and the one YAML/JSON reader.

Every spec and robot file is read through :func:`read_text` and :func:`load_document`, which
refuse, before any expensive work and with one short line:

- files over ``MAX_FILE_BYTES`` and bytes that are not UTF-8;
- nesting deeper than ``MAX_DEPTH`` (mappings and lists, also through aliases);
- documents that grow past ``MAX_NODES`` values once YAML aliases are expanded (the
  "billion laughs" document is a few hundred bytes that expand to 10^9 values);
- integer literals of more than ``MAX_INT_DIGITS`` digits;
- a key given twice in one mapping (the later one would silently win).

:func:`shorten` bounds what an error message echoes of a value.
"""

import json
from pathlib import Path

import yaml
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from .errors import SpecError

__all__ = ['MAX_FILE_BYTES', 'MAX_DEPTH', 'MAX_NODES', 'MAX_INT_DIGITS', 'MAX_ECHO',
           'read_text', 'load_document', 'shorten', 'shorten_items', 'key_text']

MAX_FILE_BYTES = 16 * 1024 * 1024   #: largest spec or robot file read (bytes)
MAX_DEPTH = 32                      #: deepest nesting of mappings/lists
MAX_NODES = 2_000_000               #: values in a document, aliases expanded
MAX_INT_DIGITS = 30                 #: digits of an integer literal
MAX_ECHO = 80                       #: characters of a value an error message repeats


def shorten(value, limit=MAX_ECHO):
    """``repr(value)``, cut to ``limit`` characters with the full length noted."""
    text = value if isinstance(value, str) else None
    if text is not None and len(text) > limit:
        return f'{text[:limit]!r}... ({len(text)} characters)'
    out = repr(value) if text is None else repr(text)
    if len(out) > limit + 2:
        return f'{out[:limit]}... ({len(out)} characters)'
    return out


def shorten_items(items, most=5):
    """The first ``most`` items, each :func:`shorten`-ed, and how many more there are."""
    items = list(items)
    text = ', '.join(shorten(x) for x in items[:most])
    more = len(items) - most
    return f'[{text}]' if more <= 0 else f'[{text}, ... and {more:,} more]'


def read_text(path, field='spec'):
    """The UTF-8 text of the file at ``path``; SpecError naming ``field`` when it is missing,
    a directory, unreadable, larger than MAX_FILE_BYTES or not UTF-8."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if path.is_dir():
            raise SpecError(field, f'is a directory, not a file: {path}')
        if size > MAX_FILE_BYTES:
            raise SpecError(field, f'{path} is {size / 1e6:.3g} MB; files of at most '
                                   f'{MAX_FILE_BYTES / 1e6:.3g} MB are read')
        with open(path, 'rb') as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise SpecError(field, f'file not found: {path}') from None
    except OSError as exc:
        raise SpecError(field, f'cannot read {path}: {exc.strerror or exc}') from None
    if len(data) > MAX_FILE_BYTES:
        raise SpecError(field, f'{path}: more than {MAX_FILE_BYTES / 1e6:.3g} MB')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise SpecError(field, f'{path} is not UTF-8 text (byte {exc.start}: '
                               f'0x{data[exc.start]:02x})') from None


def key_text(key):
    """A mapping key as it appears in a field path (quoted when it is not a plain word)."""
    if isinstance(key, str) and key and key.isprintable() and key.strip() == key:
        return key if len(key) <= MAX_ECHO else shorten(key)
    return shorten(key)


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader with the bounds of this module and duplicate keys refused."""

    def __init__(self, stream, field):
        super().__init__(stream)
        self.field = field
        self.depth = 0

    def compose_node(self, parent, index):
        """Compose one node, refusing nesting deeper than MAX_DEPTH."""
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise SpecError(self.field, f'nested deeper than {MAX_DEPTH} levels (line '
                                            f'{mark.line + 1})')
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def construct_yaml_int(self, node):
        """An integer literal of at most MAX_INT_DIGITS digits."""
        digits = sum(ch.isalnum() for ch in node.value)
        if digits > MAX_INT_DIGITS:
            raise SpecError(self.field, f'an integer of {digits} digits at line '
                                        f'{node.start_mark.line + 1} (at most {MAX_INT_DIGITS})')
        return super().construct_yaml_int(node)

    def construct_mapping(self, node, deep=False):
        """Build a mapping, rejecting duplicate keys with their line numbers."""
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue                # let SafeLoader report unhashable keys
            if key in seen:
                a, b = seen[key] + 1, key_node.start_mark.line + 1
                where = f'line {a}' if a == b else f'lines {a} and {b}'
                raise SpecError(key_text(key), f'given twice in the same mapping ({where})')
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


_BoundedLoader.add_constructor('tag:yaml.org,2002:int', _BoundedLoader.construct_yaml_int)


def _check_expanded(root, field):
    """Refuse a node graph that, aliases expanded, holds more than MAX_NODES values or nests
    deeper than MAX_DEPTH (an iterative walk; shared nodes are measured once)."""
    size, depth = {}, {}
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in size and not done:
            continue
        if isinstance(node, ScalarNode):
            size[key], depth[key] = 1, 0
            continue
        children = ([c for pair in node.value for c in pair] if isinstance(node, MappingNode)
                    else list(node.value) if isinstance(node, SequenceNode) else [])
        if not done:
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in size)
            continue
        size[key] = 1 + sum(size[id(c)] for c in children)
        depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
        if size[key] > MAX_NODES:
            raise SpecError(field, f'expands to more than {MAX_NODES:,} values (YAML aliases '
                                   f'at line {node.start_mark.line + 1})')
        if depth[key] > MAX_DEPTH:
            raise SpecError(field, f'nested deeper than {MAX_DEPTH} levels through aliases '
                                   f'(line {node.start_mark.line + 1})')


def _json_int(text):
    if len(text.lstrip('-')) > MAX_INT_DIGITS:
        raise ValueError(f'an integer of {len(text.lstrip("-"))} digits (at most '
                         f'{MAX_INT_DIGITS})')
    return int(text)


def _unique_pairs(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise SpecError(key_text(key), 'given twice in the same mapping')
        out[key] = value
    return out


def _json_depth(value):
    deepest, stack = 0, [(value, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (dict, list)):
            deepest = max(deepest, d)
            if deepest > MAX_DEPTH:
                return deepest
            stack.extend((c, d + 1) for c in (v.values() if isinstance(v, dict) else v))
    return deepest


def load_document(text, where='spec', field='spec'):
    """Parse YAML or JSON text (JSON is tried first when it starts with ``{``) within the bounds.

    Returns the document (any YAML value). Malformed text and every bound raise SpecError
    naming ``field``; ``where`` names the source in messages (a path, ``stdin``).
    """
    if len(text) > MAX_FILE_BYTES:
        raise SpecError(field, f'{where or "the text"}: more than '
                               f'{MAX_FILE_BYTES / 1e6:.3g} MB of text')
    if text.lstrip().startswith('{'):
        try:
            data = json.loads(text, object_pairs_hook=_unique_pairs, parse_int=_json_int)
        except RecursionError:
            raise SpecError(field, f'nested deeper than {MAX_DEPTH} levels') from None
        except ValueError as exc:
            if 'digits' in str(exc):
                raise SpecError(field, str(exc)) from None
            data = None                 # YAML flow mappings also start with '{'
        if data is not None:
            if _json_depth(data) > MAX_DEPTH:
                raise SpecError(field, f'nested deeper than {MAX_DEPTH} levels')
            return data
    loader = _BoundedLoader(text, field)
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        _check_expanded(root, field)
        return loader.construct_document(root)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        at = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        src = f' in {where}' if where else ''
        raise SpecError(field, f'malformed YAML/JSON{src}{at}: {problem}') from None
    finally:
        loader.dispose()
