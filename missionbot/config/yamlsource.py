"""YAML loading that remembers where every key and item came from, and binding into dataclasses.

Errors name ``file:line: field: message`` so a user can find the bad value at once.
"""
from __future__ import annotations

import dataclasses
import difflib
import enum
import types
import typing
from pathlib import Path
from typing import Any

import yaml


class ConfigError(Exception):
    """Bad input: carries the file, line and dotted field it is about."""

    def __init__(self, file: str | Path, line: int, field: str, message: str):
        self.file = str(file)
        self.line = line
        self.field = field
        self.message = message
        super().__init__(f"{self.file}:{line}: {field}: {message}")


class LocatedDict(dict):
    """A mapping that knows the line of itself and of each key (1-based)."""

    line: int = 0
    key_lines: dict

    def line_of(self, key: str) -> int:
        return self.key_lines.get(key, self.line)


class LocatedList(list):
    line: int = 0
    item_lines: list

    def line_of(self, index: int) -> int:
        return self.item_lines[index] if index < len(self.item_lines) else self.line


class _LocatingLoader(yaml.SafeLoader):
    pass


def _construct_mapping(loader: _LocatingLoader, node: yaml.MappingNode) -> LocatedDict:
    result = LocatedDict()
    result.line = node.start_mark.line + 1
    result.key_lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in result:
            raise ConfigError(loader.name, key_node.start_mark.line + 1, str(key), "duplicate key")
        result[key] = loader.construct_object(value_node, deep=True)
        result.key_lines[key] = key_node.start_mark.line + 1
    return result


def _construct_sequence(loader: _LocatingLoader, node: yaml.SequenceNode) -> LocatedList:
    result = LocatedList(loader.construct_object(child, deep=True) for child in node.value)
    result.line = node.start_mark.line + 1
    result.item_lines = [child.start_mark.line + 1 for child in node.value]
    return result


_LocatingLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LocatingLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def load_yaml(path: str | Path) -> Any:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(path, 0, "file", f"cannot read: {exc.strerror or exc}") from None
    loader = _LocatingLoader(text)
    loader.name = str(path)
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else 0
        raise ConfigError(path, line, "yaml", str(exc.problem or exc)) from None
    finally:
        loader.dispose()


def _type_name(tp: Any) -> str:
    if isinstance(tp, type):
        return {"float": "number", "int": "integer", "str": "string", "bool": "true/false"}.get(
            tp.__name__, tp.__name__
        )
    return str(tp).replace("typing.", "")


def _kind(data: Any) -> str:
    """What a YAML value is, in the words of its file."""
    if data is None:
        return "empty"
    for kind, name in ((bool, "true/false"), (dict, "a mapping"), (list, "a list"), (str, "a string"),
                       ((int, float), "a number")):
        if isinstance(data, kind):
            return name
    return type(data).__name__


def _wrong_kind(file: str | Path, data: Any, line: int, where: str, wanted: str) -> ConfigError:
    """``where`` is not the kind of value it must be; at the value's own line where it has one."""
    return ConfigError(file, getattr(data, "line", line) or 1, where, f"must be {wanted}, not {_kind(data)}")


def bind(cls: type, data: Any, file: str | Path, field: str = "", line: int = 0) -> Any:
    """Build ``cls`` (a dataclass, a scalar, an enum, a list or dict of them) from YAML data."""
    origin = typing.get_origin(cls)
    args = typing.get_args(cls)
    where = field or "(top)"
    if origin in (typing.Union, types.UnionType):
        if data is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        for candidate in inner[:-1]:  # the first that binds (e.g. float | Literal["auto"])
            try:
                return bind(candidate, data, file, field, line)
            except ConfigError:
                pass
        return bind(inner[-1], data, file, field, line)
    if origin is typing.Literal:
        if data not in args:
            raise ConfigError(file, line, where, f"must be one of {', '.join(map(str, args))}, not {data!r}")
        return data
    if origin is list:
        if not isinstance(data, list):
            raise _wrong_kind(file, data, line, where, "a list")
        return [
            bind(args[0], item, file, f"{field}[{i}]", data.line_of(i) if isinstance(data, LocatedList) else line)
            for i, item in enumerate(data)
        ]
    if origin is dict:
        if not isinstance(data, dict):
            raise _wrong_kind(file, data, line, where, "a mapping")
        return {
            k: bind(args[1], v, file, f"{field}.{k}" if field else k,
                    data.line_of(k) if isinstance(data, LocatedDict) else line)
            for k, v in data.items()
        }
    if dataclasses.is_dataclass(cls):
        return _bind_dataclass(cls, data, file, field, line)
    if isinstance(cls, type) and issubclass(cls, enum.Enum):
        try:
            return cls(data)
        except ValueError:
            choices = ", ".join(str(m.value) for m in cls)
            raise ConfigError(file, line, where, f"must be one of {choices}, not {data!r}") from None
    if cls is float:
        if isinstance(data, bool) or not isinstance(data, (int, float)):
            raise ConfigError(file, line, where, f"must be a number, not {data!r}")
        return float(data)
    if cls is int:
        if isinstance(data, bool) or not isinstance(data, int):
            raise ConfigError(file, line, where, f"must be an integer, not {data!r}")
        return data
    if cls is bool:
        if not isinstance(data, bool):
            raise ConfigError(file, line, where, f"must be true or false, not {data!r}")
        return data
    if cls is str:
        if not isinstance(data, str):
            raise ConfigError(file, line, where, f"must be a string, not {data!r}")
        return data
    if cls is Any:
        return data
    raise TypeError(f"cannot bind {cls!r}")


def _bind_dataclass(cls: type, data: Any, file: str | Path, field: str, line: int) -> Any:
    where = field or "(top)"
    if not isinstance(data, dict):
        raise _wrong_kind(file, data, line, where, "a mapping")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    line_of = data.line_of if isinstance(data, LocatedDict) else (lambda _k: line)
    for key in data:
        if key not in fields:
            known = ", ".join(fields)
            near = difflib.get_close_matches(str(key), list(fields), n=1, cutoff=0.6)
            hint = f"did you mean {near[0]!r}? " if near else ""
            raise ConfigError(file, line_of(key), f"{field}.{key}" if field else str(key),
                              f"unknown key ({hint}known: {known})")
    values = {}
    for name, f in fields.items():
        sub = f"{field}.{name}" if field else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(file, line or getattr(data, "line", 1), sub, "missing key")
            continue
        values[name] = bind(hints[name], data[name], file, sub, line_of(name))
    try:
        obj = cls(**values)
    except ValueError as exc:
        raise ConfigError(file, getattr(data, "line", line), where, str(exc)) from None
    check = getattr(obj, "validate", None)
    if check is not None:
        problem = check()
        if problem:
            key, message = problem
            raise ConfigError(file, line_of(key), f"{field}.{key}" if field else key, message)
    return obj
