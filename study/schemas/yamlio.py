"""Reading YAML safely, with the line of every key kept for error messages."""

from __future__ import annotations

import difflib
import stat
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import yaml

__all__ = [
    "load_yaml",
    "parse_yaml",
    "ConfigError",
    "KeyPath",
    "MAX_LISTED",
    "combine",
    "did_you_mean",
]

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
        Further problems found in the same check (each with its own file, key and line).
    more : int
        Problems found beyond ``also`` (counted, not described).
    source : str, optional
        The file the user named (a study that ``extends`` another names its problems in
        both): its problems come first and the heading names it. Default: ``file``.

    Notes
    -----
    The problems are put in reading order (the source file's first, then by line), and up to
    :data:`MAX_LISTED` are described: this error's own ``file``, ``path``, ``message`` and
    ``line`` are the first of them, ``also`` the others, ``more`` counts the rest. ``str()``
    is one line for one problem (``file:line: key: message``), otherwise a heading naming
    the source file and the number of problems, then one such line per problem.
    """

    def __init__(
        self,
        file: str,
        path: KeyPath,
        message: str,
        line: int | None = None,
        also: Sequence[ConfigError] = (),
        more: int = 0,
        *,
        source: str | None = None,
    ):
        self.source = file if source is None else source
        first = _Problem(file, tuple(path), message, line)
        problems = sorted(
            [first, *(_Problem(e.file, e.path, e.message, e.line) for e in also)],
            key=_ReadingOrder(self.source),
        )
        top = problems[0]
        self.file, self.path, self.message, self.line = top.file, top.path, top.message, top.line
        self.also = tuple(ConfigError(*p) for p in problems[1:MAX_LISTED])
        # Kept (not shown) so that moving the problems to where they were written can
        # re-order all of them.
        self._hidden = tuple(problems[MAX_LISTED:])
        self.more = len(self._hidden) + int(more)
        self._beyond = int(more)
        super().__init__(str(self))

    @property
    def key(self) -> str:
        return format_path(self.path)

    @property
    def count(self) -> int:
        """How many problems were found (described or not)."""
        return 1 + len(self.also) + self.more

    def one(self) -> str:
        """This problem alone: ``file:line: key: message`` (no line or key where unknown)."""
        where = f"{self.file}:{self.line}" if self.line else self.file
        return f"{where}: {self.key}: {self.message}" if self.key else f"{where}: {self.message}"

    def __str__(self) -> str:
        if not self.also and not self.more:
            return self.one()
        shown = _grouped((self, *self.also))
        # (problems one YAML line gives to several keys are one line, counted once)
        lines = [f"{self.source}: {len(shown) + self.more} problems"]
        lines += [f"  {text}" for text in shown]
        if self.more:
            lines.append(f"  ... and {self.more} more (fix these and run again to see them)")
        return "\n".join(lines)

    def relocated(
        self, move: Callable[[ConfigError], ConfigError], source: str | None = None
    ) -> ConfigError:
        """This error and its further problems, each passed through ``move`` (which maps one
        problem to where the user wrote it: file, key path and line), in reading order again.
        ``source``: the file the user named (default: this error's)."""
        every = [(self.file, self.path, self.message, self.line)]
        every += [(e.file, e.path, e.message, e.line) for e in self.also]
        every += list(self._hidden)
        moved = [move(ConfigError(*p)) for p in every]
        return ConfigError(
            moved[0].file,
            moved[0].path,
            moved[0].message,
            moved[0].line,
            moved[1:],
            self._beyond,
            source=self.source if source is None else source,
        )

    def problems(self) -> list[ConfigError]:
        """Every problem found, described or not (each alone), in reading order."""
        hidden = [ConfigError(*p) for p in self._hidden]
        return [ConfigError(self.file, self.path, self.message, self.line), *self.also, *hidden]


def _grouped(problems: Sequence[ConfigError]) -> list[str]:
    """One line per problem, those of one line of a file with one message as one: a YAML
    anchor or merge key gives its values (and their mistakes) to several keys."""
    groups: dict[tuple, list[ConfigError]] = {}
    for p in problems:
        key = (p.file, p.line, p.message) if p.line else (id(p),)
        groups.setdefault(key, []).append(p)
    out = []
    for first, *rest in groups.values():
        text = first.one()
        if rest:
            others = ", ".join(_differs(first.path, p.path) for p in rest)
            text += f" (also {others}, from this line)"
        out.append(text)
    return out


def _differs(a: KeyPath, b: KeyPath) -> str:
    """``b`` up to its first part that differs from ``a``: ``controllers[3]``."""
    k = next((i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), len(b) - 1)
    return format_path(b[: k + 1])


def combine(errors: Sequence[ConfigError], source: str | None = None) -> ConfigError:
    """The problems of several errors as one (one problem per file and key path: the first).

    ``source``: the file the user named (default: the first error's).
    """
    seen: dict[tuple, ConfigError] = {}
    for err in errors:
        for p in err.problems():
            seen.setdefault((p.file, p.path), p)
    every = list(seen.values())
    first = every[0]
    beyond = sum(e._beyond for e in errors)
    src = errors[0].source if source is None else source
    return ConfigError(
        first.file, first.path, first.message, first.line, every[1:], beyond, source=src
    )


class _Problem(NamedTuple):
    file: str
    path: KeyPath
    message: str
    line: int | None


class _ReadingOrder:
    """Sort key of problems: the source file's first, other files by name, ``--set`` last;
    by line within a file (a problem without a line first); else in the order found."""

    def __init__(self, source: str):
        self.source, self.seen = source, 0

    def __call__(self, p: _Problem) -> tuple:
        self.seen += 1
        rank = (0, "") if p.file == self.source else (2, "") if p.file == "--set" else (1, p.file)
        return (*rank, p.line or 0, self.seen)


def did_you_mean(word: object, choices: Iterable[object]) -> str:
    """``"did you mean 'x'?"`` for the choice closest to ``word`` (``difflib``), ``'x' or 'y'``
    when a second one is about as close, or ``""`` when none is close (a list of every choice
    says more then)."""
    word, names = str(word), [str(c) for c in choices]
    scored = sorted(
        ((difflib.SequenceMatcher(None, word, n).ratio(), n) for n in names), reverse=True
    )
    match = [n for r, n in scored[:2] if r >= max(CLOSE, scored[0][0] - ABOUT_AS_CLOSE)]
    if not match:
        # Case is not a spelling mistake a reader sees: 'PD' for 'pd'.
        match = [n for n in names if n.lower() == word.lower()][:1]
    return f"did you mean {' or '.join(repr(m) for m in match)}?" if match else ""


#: ``difflib`` similarity from which a name is taken for a misspelling (its own default).
CLOSE = 0.6
#: A second name is offered when it is at most this much less similar than the closest:
#: ``pdi`` -> ``pd`` (0.80) or ``pid`` (0.67); ``durration`` -> ``duration`` (0.94) only.
ABOUT_AS_CLOSE = 0.15


#: Most problems one :class:`ConfigError` describes; beyond them it says "and N more".
MAX_LISTED = 10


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
