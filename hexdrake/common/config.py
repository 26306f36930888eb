"""Typed configuration: dataclasses loaded from (and written to) YAML.

Every configurable part of hexdrake is a dataclass whose `__post_init__`
validates it; configs are passed as objects (to workers too) and YAML is
only read or written at the edges (config files, run directories).
`load_dataclass` turns a plain mapping (parsed YAML) into one, rejecting
unknown keys and values of the wrong type with an error that names the field
and what it accepts, so a typo in a config file never passes silently.
A union of dataclasses that each have a `Literal` field of the same name (a
tagged union, like the physics engines' configs) is resolved by that tag.
Changes to a loaded config go through `dataclasses.replace`, which runs the
validation again.

Drake's `yaml_load_typed` was weighed against this loader: for a misspelt
field it says only "The fields ['terrian'] were unknown to the schema" and for
a wrong type "could not convert string to float: 'fast'", without the path to
the field or the accepted names, so the project keeps its own.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from hexdrake.common.files import read_bounded
from hexdrake.common.limits import MAX_WORKERS, MAX_YAML_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is malformed; the message names the field."""


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        tagged = _tagged_union(args)
        if tagged is not None:
            return _convert_tagged(value, tagged, args, where)
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(f"{where}: {value!r} matches none of {[_type_name(a) for a in args]}")
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{where}: {value!r} is not one of {list(args)}")
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping for {tp.__name__}, got {value!r}")
        return load_dataclass(tp, value, where)
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
            return tuple(_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
        item_type = args[0] if args else Any
        items = [_convert(v, item_type, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        return dict(value)
    if tp is float:
        if isinstance(value, str) and _looks_like_exponent_number(value):
            raise ConfigError(
                f"{where}: {value!r} is read by YAML as text, not a number; write it with a decimal "
                f"point ({_with_decimal_point(value)})"
            )
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def _looks_like_exponent_number(text: str) -> bool:
    """Whether `text` is a number in exponent notation without a decimal point (`1e-3`), which YAML 1.1 reads as
    a string."""
    try:
        float(text)
    except ValueError:
        return False
    return "e" in text.lower() and "." not in text


def _with_decimal_point(text: str) -> str:
    mantissa, _, exponent = text.lower().partition("e")
    return f"{mantissa}.0e{exponent}"


def _tagged_union(args: tuple) -> str | None:
    """The tag field shared by every arm of a union of dataclasses, if there is one."""
    arms = [a for a in args if a is not type(None)]
    if len(arms) < 2 or not all(dataclasses.is_dataclass(a) for a in arms):
        return None
    common = None
    for arm in arms:
        hints = typing.get_type_hints(arm)
        literal = {
            n for n, t in hints.items() if typing.get_origin(t) is typing.Literal and len(typing.get_args(t)) == 1
        }
        common = literal if common is None else common & literal
    return sorted(common)[0] if common else None


def _convert_tagged(value: Any, tag: str, args: tuple, where: str) -> Any:
    arms = {typing.get_args(typing.get_type_hints(a)[tag])[0]: a for a in args if a is not type(None)}
    if any(isinstance(value, arm) for arm in arms.values()):
        return value
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: expected a mapping, got {value!r}")
    chosen = value.get(tag, next(iter(arms)))
    if chosen not in arms:
        raise ConfigError(f"{where}.{tag}: {chosen!r} is not one of {list(arms)}")
    return load_dataclass(arms[chosen], value, where)


def load_dataclass(cls: type[T], data: dict[str, Any], where: str = "") -> T:
    """Builds `cls` from a mapping, checking keys and types field by field."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where or cls.__name__}: unknown field(s) {unknown}; accepted fields are {sorted(fields)}")
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _convert(value, hints[name], f"{where + '.' if where else ''}{name}")
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{where or cls.__name__}: {exc}") from exc


def to_plain(obj: Any) -> Any:
    """Converts dataclasses/tuples/numpy scalars into YAML-safe plain data."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    if hasattr(obj, "item") and callable(obj.item):
        return obj.item()
    return obj


def _expanded_size(node: yaml.Node, memo: dict[int, int]) -> int:
    """Nodes in the document once every alias is expanded (memoised: linear in the nodes written)."""
    key = id(node)
    if key not in memo:
        memo[key] = 1  # a recursive structure counts once; yaml's constructor handles it
        if isinstance(node, yaml.SequenceNode):
            memo[key] += sum(_expanded_size(child, memo) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            memo[key] += sum(_expanded_size(k, memo) + _expanded_size(v, memo) for k, v in node.value)
    return memo[key]


class _CheckingLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping with the same key twice (YAML would keep the last silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)  # type: ignore[arg-type]
            if key in seen:
                raise ConfigError(
                    f"line {key_node.start_mark.line + 1}: the key {key!r} is given twice (first on "
                    f"line {seen[key]}); give each setting once"
                )
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def _depth(node: yaml.Node) -> int:
    """How deeply collections nest in the document (iterative: any depth is measured without recursion)."""
    deepest, stack, seen = 0, [(node, 1)], set()
    while stack:
        current, depth = stack.pop()
        if id(current) in seen:
            continue
        seen.add(id(current))
        deepest = max(deepest, depth)
        if isinstance(current, yaml.SequenceNode):
            stack.extend((child, depth + 1) for child in current.value)
        elif isinstance(current, yaml.MappingNode):
            stack.extend((child, depth + 1) for pair in current.value for child in pair)
    return deepest


def yaml_error_message(exc: yaml.YAMLError) -> str:
    """One line: where in the document (line, column) and what is wrong."""
    if isinstance(exc, yaml.MarkedYAMLError) and exc.problem_mark is not None:
        mark = exc.problem_mark
        context = f" ({exc.context})" if exc.context else ""
        return f"line {mark.line + 1}, column {mark.column + 1}: {exc.problem}{context}"
    return str(exc).splitlines()[0]


def parse_yaml(text: str) -> Any:
    """Safe YAML parsing that refuses documents nesting deeper than MAX_YAML_DEPTH, whose aliases expand
    beyond MAX_YAML_NODES nodes, or with a key given twice in one mapping; malformed YAML is a ConfigError
    naming its line and column (every caller's input error, never a traceback)."""
    try:
        return _parse_checked(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"malformed YAML at {yaml_error_message(exc)}") from exc


def _parse_checked(text: str) -> Any:
    loader = _CheckingLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError as exc:
            raise ConfigError(f"the document nests collections deeper than {MAX_YAML_DEPTH} levels") from exc
        if node is None:
            return None
        depth = _depth(node)
        if depth > MAX_YAML_DEPTH:
            raise ConfigError(f"the document nests collections {depth} levels deep; at most {MAX_YAML_DEPTH}")
        size = _expanded_size(node, {})
        if size > MAX_YAML_NODES:
            raise ConfigError(
                f"the document expands to {size:.3g} values through its aliases (*name); "
                f"at most {MAX_YAML_NODES} are read"
            )
        return loader.construct_document(node)
    finally:
        loader.dispose()


def load_yaml(cls: type[T], path: str | Path) -> T:
    """Loads a dataclass from a YAML file (missing fields take their defaults).

    Only a regular file of at most MAX_YAML_BYTES is read (a device, FIFO or directory is refused before any
    read); every error names the file, and a parse error its line and column.
    """
    path = Path(path)
    try:
        raw = read_bounded(path, "config file", MAX_YAML_BYTES)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"config file {path}: not UTF-8 text") from exc
    try:
        data = parse_yaml(text)
    except ConfigError as exc:
        raise ConfigError(f"config file {path}: {exc}") from exc
    if data is None:
        data = {}
    return load_dataclass(cls, data, where=path.name)


def stored_run_config(cls: type[T], out: Path, workers: int | None = None) -> T:
    """The config (of dataclass `cls`, with a `workers` field) a run directory's config.yaml holds, with `workers`
    instead of its own worker count if given (a run made on a bigger machine resumes on a smaller one);
    ConfigError if it holds no run or asks for more workers than this machine allows."""
    path = out / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"--resume: {out} holds no run (no config.yaml)")
    try:
        data = parse_yaml(read_bounded(path, "config file", MAX_YAML_BYTES).decode("utf-8", errors="replace"))
    except (ConfigError, ValueError) as exc:
        raise ConfigError(f"config file {path}: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path}: expected a mapping of {cls.__name__}'s fields")
    if workers is not None:
        data["workers"] = workers
    elif isinstance(data.get("workers"), int) and data["workers"] > MAX_WORKERS:
        raise ConfigError(
            f"--resume: {path} asks for {data['workers']} workers; this machine allows at most "
            f"{MAX_WORKERS}: pass --workers"
        )
    return load_dataclass(cls, data, path.name)


def dump_yaml(obj: Any) -> str:
    return yaml.safe_dump(to_plain(obj), sort_keys=False)
