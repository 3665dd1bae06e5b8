"""Load a configuration YAML file within limits, every failure a one-line ``ValueError``.

YAML from a user (a scenario, a vehicle file) is input like any other: it must not exhaust the
memory or the patience of the process reading it. :func:`load_file` refuses, before building
anything:

- a file larger than ``max_bytes`` (:data:`MAX_BYTES`, 1 MB: the built-in files are under 2 kB);
- more than ``max_aliases`` aliases (:data:`MAX_ALIASES`) and a document that, with every alias
  expanded, would have more than ``max_nodes`` nodes (:data:`MAX_NODES`): a 563-byte "billion
  laughs" file shares its nodes and is small in memory, but anything that walks or prints it
  (an error message with the whole value, a ``yaml.safe_dump``) expands it to gigabytes;
- an alias that contains itself (a recursive structure), and nesting deeper than the parser
  can follow;
- an integer literal too long for Python to convert (``sys.get_int_max_str_digits``).

A YAML syntax error names the file, line and column (``vehicle.yaml:3:7: ...``). Values quoted
in error messages go through :func:`short`, which never builds more than a few dozen
characters, whatever the value. No rclpy: any package may use this.
"""

from __future__ import annotations

import pathlib
import reprlib
from typing import TYPE_CHECKING

import yaml

if TYPE_CHECKING:
    from yaml.composer import ComposerError
    from yaml.nodes import MappingNode, ScalarNode, SequenceNode

#: Largest configuration file read [bytes].
MAX_BYTES = 1_000_000
#: Most aliases (``*name``) in one document.
MAX_ALIASES = 100
#: Most nodes (scalars, sequences, mappings) in a document with every alias expanded.
MAX_NODES = 100_000
#: Longest quotation of a value in an error message [characters].
MAX_QUOTE = 60

_REPR = reprlib.Repr()
_REPR.maxlevel = 2
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4
_REPR.maxstring = _REPR.maxother = 40
_REPR.maxlong = 24


def short(value: object, limit: int = MAX_QUOTE) -> str:
    """A bounded ``repr`` of ``value`` for an error message (at most ``limit`` characters).

    Containers show their first few items and nesting stops at two levels (``reprlib``), so a
    shared or recursive structure is never expanded; long strings and numbers are cut with
    ``...``. A huge integer shows its digit count instead (converting it would hit Python's
    4300-digit limit).
    """
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 80:
        digits = int(value.bit_length() * 0.30103) + 1
        return f'{"-" if value < 0 else ""}<an integer of about {digits} digits>'
    text = _REPR.repr(value).replace('\n', ' ')
    return text if len(text) <= limit else text[:limit - 3] + '...'


class LimitedLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` counting aliases as it composes (see :func:`load_text`).

    Subclasses add resolvers or constructors as they would to ``SafeLoader``.
    """

    max_aliases = MAX_ALIASES

    def compose_document(self) -> MappingNode:
        """Compose one document; reset the alias count first."""
        self._aliases = 0
        return super().compose_document()

    def compose_node(self, parent: MappingNode | SequenceNode | None,
                     index: int | ScalarNode | None) -> MappingNode | ScalarNode | SequenceNode:
        """Compose a node; an alias beyond ``max_aliases`` is a ``ComposerError``."""
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > self.max_aliases:
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(
                    None, None, f'more than {self.max_aliases} aliases', mark)
        return super().compose_node(parent, index)

    def construct_yaml_int(self, node: ScalarNode) -> int:
        """An integer; one Python cannot convert (too many digits) is a ``ConstructorError``."""
        try:
            return super().construct_yaml_int(node)
        except ValueError as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f'integer {short(node.value)}: {exc}'.split('; use ')[0],
                node.start_mark) from None


LimitedLoader.add_constructor('tag:yaml.org,2002:int', LimitedLoader.construct_yaml_int)


def expanded_size(node: MappingNode, limit: int = MAX_NODES) -> int:
    """Nodes in the tree under ``node`` with every alias expanded; ``ValueError`` past ``limit``.

    Shared nodes are counted once per use (as a walk of the loaded value would visit them),
    in linear time over the distinct nodes. A node that contains itself is a ``ValueError``.
    """
    sizes = {}                           # id(node) -> expanded size, once finished
    active = set()                       # ids on the current path (a cycle if seen again)
    stack = [(node, False)]
    while stack:
        item, done = stack.pop()
        key = id(item)
        children = _children(item)
        if done:
            active.discard(key)
            sizes[key] = 1 + sum(sizes[id(c)] for c in children)
            if sizes[key] > limit:
                raise ValueError(_at(item, f'more than {limit} nodes with its aliases '
                                              'expanded'))
            continue
        if key in sizes:
            continue
        if key in active:
            raise ValueError(_at(item, 'an alias that contains itself'))
        active.add(key)
        stack.append((item, True))
        stack.extend((c, False) for c in children if id(c) not in sizes)
    return sizes[id(node)]


def _children(node: MappingNode | ScalarNode | SequenceNode) -> list:
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _at(node: SequenceNode, text: str) -> str:
    mark = node.start_mark
    return f'line {mark.line + 1}: {text}'


def load_text(text: str, name: str = '<string>', loader: type = LimitedLoader,
              max_nodes: int = MAX_NODES) -> dict:
    """Parse one YAML document from ``text`` (``name`` for messages) within the limits.

    ``loader``: :class:`LimitedLoader` or a subclass. Returns the value (None for an empty
    document). Every failure is a one-line ``ValueError`` starting ``name:``.
    """
    if not issubclass(loader, LimitedLoader):
        raise TypeError('loader must be a LimitedLoader subclass')
    ldr = loader(text)
    try:
        node = ldr.get_single_node()
        if node is not None:
            expanded_size(node, max_nodes)
        return ldr.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as exc:
        raise ValueError(f'{name}:{_where(exc)}') from None
    except yaml.YAMLError as exc:
        raise ValueError(f'{name}: {_one_line(exc)}') from None
    except RecursionError:
        raise ValueError(f'{name}: nested too deeply') from None
    except ValueError as exc:
        raise ValueError(f'{name}: {exc}') from None
    finally:
        ldr.dispose()


def _where(exc: ComposerError) -> str:
    """``line:column: problem (context)`` of a PyYAML error, on one line."""
    mark = exc.problem_mark or exc.context_mark
    where = f'{mark.line + 1}:{mark.column + 1}: ' if mark is not None else ' '
    text = exc.problem or 'invalid YAML'
    if isinstance(exc, (yaml.scanner.ScannerError, yaml.parser.ParserError)):
        text = f'not valid YAML: {text}'
    if exc.context:
        text += f' ({exc.context})'
    return where + _one_line(text)


def _one_line(text: str) -> str:
    return ' '.join(str(text).split())[:200]


def load_file(path: pathlib.Path, what: str = 'file', loader: type = LimitedLoader,
              max_bytes: int = MAX_BYTES, max_nodes: int = MAX_NODES) -> dict:
    """Read and parse the YAML file ``path`` within the limits (see the module docstring).

    ``what`` names the file's role in messages (``'scenario'``, ``'vehicle file'``). A
    missing or unreadable file, one larger than ``max_bytes`` or not UTF-8, and every YAML
    problem are a one-line ``ValueError`` starting ``what path`` (``scenario a.yaml:3:7: ...``).
    """
    path = pathlib.Path(path)
    try:
        with open(path, 'rb') as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ValueError(f'{what} {path}: cannot read it: {exc.strerror or exc}') from None
    if len(data) > max_bytes:
        raise ValueError(f'{what} {path}: larger than {max_bytes:,} bytes; not read')
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ValueError(f'{what} {path}: not UTF-8 text (byte {exc.start})') from None
    return load_text(text, f'{what} {path}', loader, max_nodes)
