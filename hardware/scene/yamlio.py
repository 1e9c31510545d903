"""Read YAML files safely: one helper for every DexMove loader (scenes, layouts, configs, calibration files).

:func:`read_yaml_file` / :func:`parse_yaml_text` give a :class:`YamlDocument`: the composed node tree
(for line numbers) and the plain data, built from that one tree (the text is parsed once). Before
anything walks the tree it is bounded, so a hostile file cannot hang a loader:

* the file (or text) is at most :data:`MAX_YAML_BYTES` (256 KiB);
* the tree, with every alias expanded, has at most :data:`MAX_YAML_NODES` nodes and nests at most
  :data:`MAX_YAML_DEPTH` levels; a recursive alias (an anchor used inside itself) is refused. The
  count follows each shared node once (memo), so a "billion laughs" alias bomb is measured in
  microseconds and refused;
* an integer has at most :data:`MAX_INT_DIGITS` digits (Python refuses to convert longer ones);
* keys given twice in one mapping are listed in :attr:`YamlDocument.duplicates` (PyYAML would keep
  the last one silently); :meth:`YamlDocument.refuse_duplicates` raises them.

Failures (missing file, a directory, a symbolic-link loop, unreadable, not UTF-8, too large, YAML
syntax, the bounds above) raise the loader's error class ``error(source, [problem lines])``, each line
``<file>:<line>: <what is wrong>``; every such class is a :class:`~hardware.errors.ConfigError`.
"""

from __future__ import annotations

import errno
import os
import re
import stat
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import ConfigError

__all__ = [
    "MAX_INT_DIGITS",
    "MAX_YAML_BYTES",
    "MAX_YAML_DEPTH",
    "MAX_YAML_NODES",
    "Duplicate",
    "YamlDocument",
    "YamlFileError",
    "duplicate_keys",
    "parse_yaml_text",
    "path_is",
    "read_text_file",
    "read_yaml_file",
    "safe_resolve",
]

MAX_YAML_BYTES = 256 << 10
"""Largest YAML file (bytes) any loader reads: 256 KiB, sixteen times the largest shipped file (the parse
benchmark's command set). Parsing is pure Python (PyYAML's safe loader, for its exact line marks): a
file this size takes a second or two on a busy 2-core machine, a 1 MiB one half a minute."""
MAX_YAML_NODES = 100_000
"""Most nodes (scalars, lists, mappings) a document may hold once aliases are expanded."""
MAX_YAML_DEPTH = 64
"""Deepest nesting of lists and mappings (the shipped files nest at most 6 levels)."""
MAX_INT_DIGITS = 100
"""Longest integer literal (digits); no DexMove field needs more than a handful."""

ErrorFactory = Callable[[str, list[str]], ConfigError]


class YamlFileError(ConfigError):
    """A YAML file (of no more specific kind) could not be read; ``problems`` has one line per problem."""

    def __init__(self, path: str, problems: list[str]):
        self.path, self.problems = path, list(problems)
        super().__init__("\n  - ".join([f"invalid YAML file {path}: {len(self.problems)} problem(s)", *self.problems]))


@dataclass(frozen=True)
class Duplicate:
    """A mapping key given twice: its path, the line of the repeat and of the first one (1-based)."""

    loc: tuple[str | int, ...]
    key: str
    line: int
    first_line: int


@dataclass(frozen=True)
class YamlDocument:
    """One parsed YAML document: ``node`` (None for an empty document), ``data`` and the duplicate keys."""

    source: str
    node: yaml.Node | None
    data: Any
    duplicates: list[Duplicate] = field(default_factory=list)

    def duplicate_problems(self, label: Callable[[tuple[str | int, ...]], str] | None = None) -> list[str]:
        """One line per repeated key; ``label(loc)`` names the field (default: dotted path)."""
        name = label or _dotted
        return [f"{self.source}:{d.line}: {name(d.loc)}: duplicate key {d.key!r} (first given on line "
                f"{d.first_line}); give each key once" for d in self.duplicates]

    def refuse_duplicates(self, error: ErrorFactory) -> None:
        """Raise ``error(source, problems)`` when a key is given twice."""
        if self.duplicates:
            raise error(self.source, self.duplicate_problems())


def _dotted(loc: tuple[str | int, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<top level>"


# ---------------------------------------------------------------------- files
def path_is(path: str | Path, kind: str = "file") -> bool:
    """Whether ``path`` is an existing ``kind`` ("file", "dir" or "any": anything, a dangling link included);
    False for any path the system refuses (too long, an embedded NUL, a link loop) instead of raising."""
    try:
        p = Path(path).expanduser()
        if kind == "file":
            return p.is_file()
        if kind == "dir":
            return p.is_dir()
        return p.exists() or p.is_symlink()
    except (OSError, ValueError, RuntimeError):
        return False


def safe_resolve(path: Path) -> Path:
    """``path`` made absolute with symbolic links resolved where possible; never raises (a link loop
    or an unreadable folder leaves the rest of the path as written)."""
    try:
        return path.expanduser().resolve()
    except (OSError, RuntimeError, ValueError):  # RuntimeError: a symlink loop (Python < 3.13)
        try:
            return Path(os.path.abspath(path.expanduser()))
        except (OSError, ValueError):
            return path


def read_text_file(path: str | Path, error: ErrorFactory, what: str = "file", max_bytes: int = MAX_YAML_BYTES) -> str:
    """The UTF-8 text of the regular file at ``path``; ``error(path, [line])`` saying what is wrong otherwise
    (not found, a directory, a symbolic-link loop, not a regular file, larger than ``max_bytes``, unreadable,
    not UTF-8)."""
    path = Path(path).expanduser()
    source = str(path)

    def fail(message: str) -> ConfigError:
        return error(source, [f"{path}: {message}"])

    try:
        st = os.stat(path)
    except ValueError:  # an embedded NUL character
        raise fail(f"is not a valid {what} path") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise fail(f"symbolic link loop: the {what} path never reaches a file") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise fail(f"{what} not found (looked for {safe_resolve(path)})") from None
        raise fail(f"cannot read the {what}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise fail(f"is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise fail(f"is not a regular file (a device, pipe or socket), not a {what}")
    if st.st_size > max_bytes:
        raise fail(f"the {what} is {st.st_size} bytes; at most {max_bytes} bytes ({max_bytes >> 10} KiB) are read")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise fail(f"cannot read the {what}: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:  # grew since the stat
        raise fail(f"the {what} is larger than {max_bytes} bytes ({max_bytes >> 10} KiB), the most that is read")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f"not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})") from None


# ---------------------------------------------------------------------- parsing
class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing integers with more than :data:`MAX_INT_DIGITS` digits, and reading
    ``1e-3`` as a number as YAML 1.2 does (YAML 1.1 wants ``1.0e-3`` and reads ``1e-3`` as text)."""

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        digits = sum(ch.isdigit() for ch in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer with {digits} digits; at most {MAX_INT_DIGITS} are allowed", node.start_mark)
        return super().construct_yaml_int(node)


_BoundedLoader.add_constructor("tag:yaml.org,2002:int", _BoundedLoader.construct_yaml_int)
_BoundedLoader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
                                     list("-+0123456789"))


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _bound_problem(root: yaml.Node) -> tuple[yaml.Node, str] | None:
    """The first bound the tree breaks (recursive alias, too deep, too many nodes), or None.

    Iterative post-order walk: each distinct node is expanded once and its expanded size memoised, so
    the cost is linear in the number of *distinct* nodes however often aliases repeat them."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            kids = _children(node)
            size[key] = 1 + sum(size[id(k)] for k in kids)
            depth[key] = 1 + max((depth[id(k)] for k in kids), default=0)
            if size[key] > MAX_YAML_NODES:
                if len(size) * 2 < size[key]:  # far fewer distinct nodes than expanded ones: aliases did it
                    return node, (f"the document expands to more than {MAX_YAML_NODES} values (aliases repeat "
                                  "what they name: an alias bomb?); write the values out or split the file")
                return node, f"the document has more than {MAX_YAML_NODES} values; split it into smaller files"
            if depth[key] > MAX_YAML_DEPTH:
                return node, f"lists and mappings nest more than {MAX_YAML_DEPTH} levels deep"
            continue
        if key in size:
            continue
        if key in on_path:
            return node, "a recursive alias (an anchor used inside itself) never ends; remove it"
        on_path.add(key)
        stack.append((node, True))
        stack.extend((k, False) for k in reversed(_children(node)) if id(k) not in size)
        if len(on_path) > MAX_YAML_DEPTH + 1:
            return node, f"lists and mappings nest more than {MAX_YAML_DEPTH} levels deep"
    return None


def duplicate_keys(root: yaml.Node | None) -> list[Duplicate]:
    """Keys given twice in one mapping, each shared (aliased) node visited once."""
    out: list[Duplicate] = []
    seen_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, tuple[str | int, ...]]] = [(root, ())] if root is not None else []
    while stack:
        node, loc = stack.pop()
        if id(node) in seen_nodes:
            continue
        seen_nodes.add(id(node))
        children: list[tuple[yaml.Node, tuple[str | int, ...]]] = []
        if isinstance(node, yaml.MappingNode):
            first: dict[str, int] = {}
            for k, v in node.value:
                name, line = str(k.value), k.start_mark.line + 1
                if name in first:
                    out.append(Duplicate((*loc, name), name, line, first[name]))
                first.setdefault(name, line)
                children.append((v, (*loc, name)))
        elif isinstance(node, yaml.SequenceNode):
            children = [(item, (*loc, i)) for i, item in enumerate(node.value)]
        stack.extend(reversed(children))  # document order: a shared node is named where it first appears
    return sorted(out, key=lambda d: d.line)


def _syntax_problem(exc: yaml.YAMLError, source: str) -> str:
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        detail = " ".join(str(p) for p in (exc.context, exc.problem) if p)
        if exc.context_mark is not None and mark is not None and exc.context_mark.line != mark.line:
            detail += f" (the construct started on line {exc.context_mark.line + 1})"
        if isinstance(exc, yaml.constructor.ConstructorError):
            return f"{where}: YAML value not allowed: {detail}"
        return f"{where}: YAML syntax error: {detail}"
    return f"{source}: YAML error: {exc}"


_QUOTED_OR_COMMENT = re.compile(r'"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\n]|\'\')*\'|(?:^|(?<=\s))#[^\n]*', re.MULTILINE)


def _bracket_depth(text: str) -> tuple[int, int]:
    """Deepest nesting of ``[`` / ``{`` outside quotes and comments, and the 1-based line where it is reached.

    PyYAML's scanner slows down with the square of the flow nesting depth (5000 ``[`` take seconds), so
    this cheap count runs before the parser; brackets inside plain text only make it overestimate."""
    bare = _QUOTED_OR_COMMENT.sub(lambda m: " " * len(m.group(0)), text)  # the pattern never spans lines
    codes = np.frombuffer(bare.encode("utf-32-le"), dtype=np.uint32)
    steps = np.zeros(codes.shape, dtype=np.int64)
    steps[(codes == ord("[")) | (codes == ord("{"))] = 1
    steps[(codes == ord("]")) | (codes == ord("}"))] = -1
    if not steps.any():
        return 0, 1
    depth = np.cumsum(steps)
    at = int(np.argmax(depth))
    return int(depth[at]), bare.count("\n", 0, at) + 1


def parse_yaml_text(text: str, source: str, error: ErrorFactory = YamlFileError) -> YamlDocument:
    """Parse YAML ``text`` once, within the bounds of the module docstring; ``error(source, [line])`` otherwise."""
    size = len(text.encode("utf-8", errors="surrogatepass"))
    if size > MAX_YAML_BYTES:
        raise error(source, [f"{source}: the text is {size} bytes; at most {MAX_YAML_BYTES} bytes "
                             f"({MAX_YAML_BYTES >> 10} KiB) are read"])
    depth, line = _bracket_depth(text)
    if depth > MAX_YAML_DEPTH:
        raise error(source, [f"{source}:{line}: lists and mappings nest more than {MAX_YAML_DEPTH} levels deep"])
    try:
        loader = _BoundedLoader(text)  # the reader already refuses control characters
    except yaml.YAMLError as exc:
        raise error(source, [_syntax_problem(exc, source)]) from None
    try:
        node = loader.get_single_node()
        if node is None:
            return YamlDocument(source, None, None)
        bad = _bound_problem(node)
        if bad is not None:
            raise error(source, [f"{source}:{bad[0].start_mark.line + 1}: {bad[1]}"])
        duplicates = duplicate_keys(node)
        data = loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise error(source, [_syntax_problem(exc, source)]) from None
    except RecursionError:
        raise error(source, [f"{source}: lists and mappings nest too deeply (more than {MAX_YAML_DEPTH} "
                             "levels are refused)"]) from None
    finally:
        loader.dispose()
    return YamlDocument(source, node, data, duplicates)


def read_yaml_file(path: str | Path, error: ErrorFactory = YamlFileError, what: str = "file") -> YamlDocument:
    """:func:`read_text_file` then :func:`parse_yaml_text`; ``source`` is the path as given."""
    path = Path(path).expanduser()
    return parse_yaml_text(read_text_file(path, error, what), str(path), error)
