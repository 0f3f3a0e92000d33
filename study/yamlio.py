"""Reading YAML safely, with the line of every key kept for error messages."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = ["load_yaml", "ConfigError", "KeyPath"]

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
    """

    def __init__(self, file: str, path: KeyPath, message: str, line: int | None = None):
        self.file, self.path, self.message, self.line = file, tuple(path), message, line
        super().__init__(str(self))

    @property
    def key(self) -> str:
        return format_path(self.path)

    def __str__(self) -> str:
        where = f" (line {self.line})" if self.line else ""
        key = self.key or "<top level>"
        return f"{self.file}: {key}{where}: {self.message}"


def format_path(path: KeyPath) -> str:
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


class _DuplicateKey(Exception):
    def __init__(self, path: KeyPath, line: int, first: int):
        self.path, self.line, self.first = path, line, first


def _lines(node: yaml.Node, path: KeyPath, out: dict[KeyPath, int]) -> None:
    out.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value
            line = key_node.start_mark.line + 1
            # safe_load keeps the last of two equal keys without a word: a silently lost value.
            if isinstance(key_node, yaml.ScalarNode) and key != "<<":
                if key in seen:
                    raise _DuplicateKey((*path, key), line, seen[key])
                seen[key] = line
            out[(*path, key)] = line
            _lines(value_node, (*path, key), out)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _lines(item, (*path, i), out)


def load_yaml(path: str | Path) -> tuple[Any, dict[KeyPath, int]]:
    """Load a YAML file with ``safe_load`` semantics.

    Returns
    -------
    data : object
        The document (``yaml.SafeLoader``: no Python objects are ever constructed).
    lines : dict
        1-based line of each key path, for error messages.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(path), (), f"cannot read the file: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(str(path), (), "the file is not UTF-8 text") from None
    try:
        data = yaml.safe_load(text)
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.constructor.ConstructorError as exc:
        # e.g. !!python/object: safe_load refuses every tag that would build a Python object.
        mark = exc.problem_mark
        line = mark.line + 1 if mark is not None else None
        raise ConfigError(
            str(path), (), f"YAML tag not allowed (plain YAML only): {exc.problem}", line
        ) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        line = mark.line + 1 if mark is not None else None
        raise ConfigError(str(path), (), f"YAML syntax error: {exc.problem}", line) from None
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), (), f"YAML error: {exc}") from None
    lines: dict[KeyPath, int] = {}
    if node is not None:
        try:
            _lines(node, (), lines)
        except _DuplicateKey as dup:
            raise ConfigError(
                str(path),
                dup.path,
                f"duplicate key (first given on line {dup.first}); give each key once",
                dup.line,
            ) from None
    return data, lines
