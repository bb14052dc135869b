"""Reading scene and sweep files: bounded, strict YAML with one-line errors.

Scene and sweep files go through :func:`read_yaml_file` (one loader for both).
It reads YAML with PyYAML's safe constructors (no Python objects) and refuses,
with an error naming the file and where in it:

- a path that is not a regular file (missing, a folder) or larger than
  :data:`MAX_FILE_BYTES`;
- bytes that are not UTF-8 (the message gives the byte offset and line);
- a mapping that names a key twice (both lines are named; YAML's rule that the
  last one wins hides typos);
- aliases (``*name``) that expand to more than :data:`MAX_ALIAS_NODES` nodes in
  all (a "billion laughs" file is a few hundred bytes that expand to gigabytes),
  an alias inside its own anchor (a recursive structure), and nesting deeper
  than :data:`MAX_DEPTH`, counted after expanding aliases;
- anything else PyYAML cannot parse, as ``file: line L, column C: problem``.

:func:`reject_non_finite` refuses NaN and infinities anywhere in the data
(``.inf`` and ``.nan`` are YAML floats; ``1.0e400`` reads as infinity), naming
the dotted key.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import ComposerError
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode, Node, SequenceNode

from framework.errors import ConfigError

#: Largest scene or sweep file read [bytes] (the shipped ones are below 3 kB).
MAX_FILE_BYTES = 1 << 20
#: Most nodes that aliases may add to a document when expanded.
MAX_ALIAS_NODES = 10_000
#: Deepest nesting of mappings and lists (after expanding aliases).
MAX_DEPTH = 50
_MERGE_TAG = "tag:yaml.org,2002:merge"


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader that limits nesting while composing and refuses duplicate keys."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels", mark)
            node = super().compose_node(parent, index)
            assert node is not None
            return node
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: PyYAML names it below
                    continue
                line = key_node.start_mark.line + 1
                if first is not None:
                    raise ConstructorError(
                        None,
                        None,
                        f"duplicate key {key!r} (lines {first} and {line}); keep one of them",
                        key_node.start_mark,
                    )
                seen[key] = line
            return super().construct_mapping(node, deep=deep)
        raise ConstructorError(
            None, None, f"expected a mapping, found a {type(node).__name__}", node.start_mark
        )


def _check_expansion(root: Node) -> None:
    """Refuse aliases that expand beyond the bounds, recursive aliases and deep nesting.

    Sizes and depths are computed once per distinct node (an aliased node is one
    object in the composed graph), so the check costs the file's size, not its
    expansion.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    distinct = 0
    stack: list[tuple[Node, bool]] = [(root, False)]
    on_path: set[int] = set()
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            on_path.discard(key)
            children = _children(node)
            size[key] = 1 + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            continue
        if key in size:
            continue
        if key in on_path:
            raise ComposerError(
                None, None, "an alias refers to its own anchor (a recursive structure)",
                node.start_mark,
            )  # fmt: skip
        distinct += 1
        on_path.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in on_path:
                raise ComposerError(
                    None, None, "an alias refers to its own anchor (a recursive structure)",
                    child.start_mark,
                )  # fmt: skip
            if id(child) not in size:
                stack.append((child, False))
    extra = size[id(root)] - distinct
    if extra > MAX_ALIAS_NODES:
        raise ComposerError(
            None,
            None,
            f"aliases expand the document by {extra} nodes, more than the "
            f"{MAX_ALIAS_NODES} allowed; write the values out instead of aliasing them",
            root.start_mark,
        )
    if depth[id(root)] > MAX_DEPTH:
        raise ComposerError(
            None, None, f"aliases nest the document deeper than {MAX_DEPTH} levels",
            root.start_mark,
        )  # fmt: skip


def _children(node: Node) -> list[Node]:
    if isinstance(node, SequenceNode):
        return list(node.value)
    if isinstance(node, MappingNode):
        return [part for pair in node.value for part in pair]
    return []


#: PyYAML's words for the common slips (a substring of its problem) -> what is wrong
#: and the fix, in a user's words
_PLAIN_PROBLEMS = (
    (
        "'\\t'",
        "a tab character; YAML indents with spaces only: replace the tab with spaces",
    ),
    (
        "found a tab character",
        "a tab character; YAML indents with spaces only: replace the tab with spaces",
    ),
    (
        "mapping values are not allowed here",
        "a 'key: value' where no key can start: indent this line like the keys above it "
        "at its level (or quote a value that holds ': ')",
    ),
    (
        "expected <block end>",
        "the indentation does not match the lines above: indent this line like the other "
        "entries at its level (spaces only)",
    ),
)


def _plain_problem(problem: str) -> str | None:
    """PyYAML's problem for a tab or a misindented line in plain words with the fix, or None."""
    for words, plain in _PLAIN_PROBLEMS:
        if words in problem:
            return plain
    return None


def _one_line(error: yaml.YAMLError, source: str, text: str | None = None) -> str:
    """A YAML error as ``source: line L, column C: problem``; the line is quoted when known."""
    if isinstance(error, yaml.reader.ReaderError):
        return (
            f"{source}: character {error.position}: #x{error.character:04x} is not allowed in "
            "YAML text (a control character); remove it"
        )
    if isinstance(error, yaml.MarkedYAMLError):
        mark = error.problem_mark or error.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        context = f"{error.context}: " if error.context and error.problem else ""
        problem = error.problem or error.context or "not valid YAML"
        plain = _plain_problem(f"{context}{problem}")
        if plain is None:
            return f"{source}: {where}not valid YAML: {context}{problem}"
        lines = (text or "").splitlines()
        quoted = ""
        if mark is not None and mark.line < len(lines):
            line = lines[mark.line]
            shown = line.lstrip(" ")
            indent = len(line) - len(shown)
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            # the indentation in words: one-line error printing may squeeze spaces
            spaces = "space" if indent == 1 else "spaces"
            quoted = f" (the line reads {shown!r}, indented by {indent} {spaces})"
        return f"{source}: {where}not valid YAML: {plain}{quoted}"
    return f"{source}: not valid YAML: {' '.join(str(error).split())}"


def parse_yaml_text(text: str, source: str) -> Any:
    r"""Parse YAML text with the bounds of this module.

    Parameters
    ----------
    text : str
        The YAML document.
    source : str
        What to name in errors (a file path, ``--set key``).

    Returns
    -------
    Any
        The document (mappings, lists, strings, numbers, booleans, None).

    Raises
    ------
    ConfigError
        In one line naming ``source``, the line and column, and the problem.

    Examples
    --------
    >>> parse_yaml_text("a: [1, 2.5, x]", "example")
    {'a': [1, 2.5, 'x']}
    >>> parse_yaml_text("a: 1\nb: 2\na: 3", "example")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    framework.errors.ConfigError: example: line 3, ...: duplicate key 'a' (lines 1 and 3)...
    """
    try:
        loader = _BoundedLoader(text)
    except yaml.YAMLError as error:
        raise ConfigError(_one_line(error, source, text)) from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node)
        return loader.construct_document(node)
    except yaml.YAMLError as error:
        raise ConfigError(_one_line(error, source, text)) from None
    except RecursionError:  # pragma: no cover - MAX_DEPTH keeps the recursion shallow
        raise ConfigError(f"{source}: not valid YAML: nested too deeply") from None
    finally:
        loader.dispose()


def read_yaml_file(path: str | Path, what: str = "scene") -> Any:
    """Read a scene or sweep file with the bounds of this module.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for messages (``"scene"``, ``"sweep"``).

    Returns
    -------
    Any
        The document.

    Raises
    ------
    ConfigError
        One line naming the file: missing, a folder, too large, not UTF-8 (with
        the byte offset), not valid YAML (with line and column), a duplicate key,
        aliases beyond the bounds.
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{what} file {str(path)!r} does not exist")
    if path.is_dir():
        raise ConfigError(f"{what} file {str(path)!r} is a folder; give the YAML file in it")
    if not path.is_file():
        raise ConfigError(f"{what} file {str(path)!r} is not a regular file")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ConfigError(
            f"{path}: {size} bytes is more than a {what} file may hold ({MAX_FILE_BYTES}); "
            "is it the right file?"
        )
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise ConfigError(f"{what} file {str(path)!r} cannot be read: {error.strerror}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = raw[: error.start].count(b"\n") + 1
        raise ConfigError(
            f"{path}: not UTF-8 text: byte 0x{raw[error.start]:02x} at offset {error.start} "
            f"(line {line}) cannot be decoded; save the file as UTF-8"
        ) from None
    return parse_yaml_text(text, str(path))


def reject_non_finite(data: Any, source: str) -> None:
    """Refuse NaN and infinite numbers anywhere in ``data``, naming the dotted key.

    Parameters
    ----------
    data : Any
        Parsed YAML (nested mappings and lists).
    source : str
        The file or label named in the error.

    Raises
    ------
    ConfigError
        ``source: key.path: nan is not a finite number``.

    Examples
    --------
    >>> reject_non_finite({"control": {"stress": float("inf")}}, "s.yaml")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    framework.errors.ConfigError: s.yaml: control.stress: inf is not a finite number...
    """
    stack: list[tuple[Any, str]] = [(data, "")]
    while stack:
        value, where = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(
                f"{source}: {where or '(top level)'}: {value} is not a finite number; "
                "give a finite value"
            )
        if isinstance(value, dict):
            for key, item in value.items():
                name = f"{where}.{key}" if where else str(key)
                if isinstance(key, float) and not math.isfinite(key):
                    raise ConfigError(f"{source}: {name}: a key must be a finite number")
                stack.append((item, name))
        elif isinstance(value, list):
            stack.extend(
                (item, f"{where}.{k}" if where else str(k)) for k, item in enumerate(value)
            )
