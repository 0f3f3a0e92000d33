"""Reading YAML safely, with the line of every key kept for error messages."""

from __future__ import annotations

import stat
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml

__all__ = ["load_yaml", "parse_yaml", "ConfigError", "KeyPath", "MAX_LISTED"]

KeyPath = tuple[str | int, ...]


class ConfigError(ValueError):
    """A study/scenario file that cannot be used: names the file, the key path and the line.

    Parameters
    ----------
    file : str
        The file (or ``"<dict>"`` for an in-memory config).
    path : tuple
        Key path into the document, e.g. ``("limits", "box", "upper", 1)``.
    message : str
        What was expected and what was found.
    line : int, optional
        1-based line of the key, where the YAML loader knows it.
    also : sequence of ConfigError, optional
        Further problems found in the same check (each with its own file, key and line),
        printed after this one: up to :data:`MAX_LISTED` in all, then "and N more".
    more : int
        Problems found beyond ``also`` (counted, not described).
    """

    def __init__(
        self,
        file: str,
        path: KeyPath,
        message: str,
        line: int | None = None,
        also: Sequence[ConfigError] = (),
        more: int = 0,
    ):
        self.file, self.path, self.message, self.line = file, tuple(path), message, line
        self.also, self.more = tuple(also), int(more)
        super().__init__(str(self))

    @property
    def key(self) -> str:
        return format_path(self.path)

    def one(self) -> str:
        """This problem alone: ``file: key (line N): message``."""
        where = f" (line {self.line})" if self.line else ""
        key = self.key or "<top level>"
        return f"{self.file}: {key}{where}: {self.message}"

    def __str__(self) -> str:
        # One line (the CLI prints one): every listed problem, named in full.
        parts = [self.one(), *(e.one() for e in self.also)]
        text = parts[0] + "".join(f"; also {p}" for p in parts[1:])
        return text + (f"; and {self.more} more" if self.more else "")

    def relocated(self, move: Callable[[ConfigError], ConfigError]) -> ConfigError:
        """This error and its further problems, each passed through ``move`` (which maps one
        problem to where the user wrote it: file, key path and line)."""
        first = move(ConfigError(self.file, self.path, self.message, self.line))
        return ConfigError(
            first.file,
            first.path,
            first.message,
            first.line,
            [move(ConfigError(e.file, e.path, e.message, e.line)) for e in self.also],
            self.more,
        )


#: Most problems one :class:`ConfigError` describes; beyond them it says "and N more".
MAX_LISTED = 5


def format_path(path: KeyPath) -> str:
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


#: Largest study/scenario file read, bytes (a study file is a few kB).
MAX_FILE_BYTES = 1 << 20
#: Most nodes a document may expand to, counting every alias use: a few nested aliases
#: ("billion laughs") would otherwise expand to gigabytes in whatever walks the data.
MAX_NODES = 100_000
#: Deepest nesting of mappings and lists.
MAX_DEPTH = 50
#: Longest integer literal, digits: larger ones are typos (and 4300 digits is a traceback).
MAX_INT_DIGITS = 19
_INT_TAG = "tag:yaml.org,2002:int"


class _NodeError(Exception):
    def __init__(self, path: KeyPath, line: int, message: str):
        self.path, self.line, self.message = path, line, message


class _Walk:
    """Key lines, duplicate keys and the size limits, in one walk over the composed nodes."""

    def __init__(self, out: dict[KeyPath, int]):
        self.out, self.visits = out, 0

    def __call__(self, node: yaml.Node, path: KeyPath, depth: int = 0) -> None:
        line = node.start_mark.line + 1
        self.visits += 1
        if self.visits > MAX_NODES:
            raise _NodeError(
                path[:1],
                line,
                f"the document expands to more than {MAX_NODES:,} values (nested YAML "
                "aliases?); write it out plainly",
            )
        if depth > MAX_DEPTH:
            raise _NodeError(path[:2], line, f"nested more than {MAX_DEPTH} levels deep")
        self.out.setdefault(path, line)
        if isinstance(node, yaml.ScalarNode):
            if node.tag == _INT_TAG:
                digits = sum(c.isdigit() for c in node.value)
                if digits > MAX_INT_DIGITS:
                    raise _NodeError(
                        path,
                        line,
                        f"an integer of {digits} digits; at most {MAX_INT_DIGITS} "
                        "(for a huge number, write it as a float: 1e30)",
                    )
        elif isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            for key_node, value_node in node.value:
                kline = key_node.start_mark.line + 1
                if not isinstance(key_node, yaml.ScalarNode):
                    kind = "a list" if isinstance(key_node, yaml.SequenceNode) else "a mapping"
                    raise _NodeError(
                        path, kline, f"a key must be a plain name or number, got {kind}"
                    )
                key = key_node.value
                if key_node.tag == "tag:yaml.org,2002:merge":
                    self(value_node, path, depth + 1)
                    continue
                # safe_load keeps the last of two equal keys without a word: a lost value.
                if key in seen:
                    raise _DuplicateKey((*path, key), kline, seen[key])
                seen[key] = kline
                self.out[(*path, key)] = kline
                self(value_node, (*path, key), depth + 1)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                self(item, (*path, i), depth + 1)


class _DuplicateKey(Exception):
    def __init__(self, path: KeyPath, line: int, first: int):
        self.path, self.line, self.first = path, line, first


def _read_text(path: Path) -> str:
    try:
        st = path.stat()
    except OSError as exc:
        raise ConfigError(str(path), (), f"cannot read the file: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a FIFO, device?)"
        raise ConfigError(str(path), (), f"expected a YAML file, this is {kind}")
    if st.st_size > MAX_FILE_BYTES:
        raise ConfigError(
            str(path), (), f"the file is {st.st_size:,} bytes; at most {MAX_FILE_BYTES:,}"
        )
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(str(path), (), f"cannot read the file: {exc.strerror}") from None
    if len(raw) > MAX_FILE_BYTES:  # grew since the stat
        raise ConfigError(str(path), (), f"the file is larger than {MAX_FILE_BYTES:,} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(str(path), (), "the file is not UTF-8 text") from None


def _mark_line(exc: yaml.MarkedYAMLError) -> int | None:
    mark = exc.problem_mark or exc.context_mark
    return mark.line + 1 if mark is not None else None


def parse_yaml(text: str, file: str) -> tuple[Any, dict[KeyPath, int]]:
    """Parse YAML text (``safe_load`` semantics) within the limits above.

    ``file`` names the source in errors (a path, or ``"--set"``). Returns the document and
    the 1-based line of each key path. Every problem is a one-line :class:`ConfigError`.
    """
    lines: dict[KeyPath, int] = {}
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        if node is not None:
            _Walk(lines)(node, ())
        data = yaml.safe_load(text)
    except _DuplicateKey as dup:
        raise ConfigError(
            file,
            dup.path,
            f"duplicate key (first given on line {dup.first}); give each key once",
            dup.line,
        ) from None
    except _NodeError as err:
        raise ConfigError(file, err.path, err.message, err.line) from None
    except RecursionError:
        raise ConfigError(file, (), f"nested too deeply (at most {MAX_DEPTH} levels)") from None
    except yaml.constructor.ConstructorError as exc:
        problem = " ".join(str(exc.problem or "").split())
        context = " ".join(str(exc.context or "").split())
        if "merging" in context or "merging" in problem:
            msg = f"merge key '<<' needs a mapping (or a list of mappings): {problem}"
        elif "unhashable" in problem:
            msg = "a key must be a plain name or number (found a list or mapping as key)"
        elif "constructor for the tag" in problem:
            # e.g. !!python/object: safe_load refuses every tag that would build an object.
            msg = f"YAML tag not allowed (plain YAML only): {problem}"
        else:
            msg = f"cannot read this value: {problem}"
        raise ConfigError(file, (), msg, _mark_line(exc)) from None
    except yaml.MarkedYAMLError as exc:
        problem = " ".join(str(exc.problem or "").split())
        raise ConfigError(file, (), f"YAML syntax error: {problem}", _mark_line(exc)) from None
    except yaml.YAMLError as exc:
        raise ConfigError(file, (), f"YAML error: {' '.join(str(exc).split())}") from None
    except (ValueError, OverflowError) as exc:  # a number the constructor cannot build
        raise ConfigError(file, (), f"cannot read a value: {' '.join(str(exc).split())}") from None
    return data, lines


def load_yaml(path: str | Path) -> tuple[Any, dict[KeyPath, int]]:
    """Load a YAML file with ``safe_load`` semantics, within limits.

    The file must be a regular file of at most :data:`MAX_FILE_BYTES`, UTF-8; the document
    at most :data:`MAX_NODES` values (aliases counted at each use) and :data:`MAX_DEPTH`
    levels deep; integers at most :data:`MAX_INT_DIGITS` digits; keys unique and plain.

    Returns
    -------
    data : object
        The document (``yaml.SafeLoader``: no Python objects are ever constructed).
    lines : dict
        1-based line of each key path, for error messages.
    """
    path = Path(path)
    return parse_yaml(_read_text(path), str(path))
