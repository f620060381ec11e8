"""A small strict loader from plain YAML data to typed dataclasses.

Unknown keys, wrong types, missing required fields and values that fail a field's check raise
:class:`~ptmocap.errors.ConfigError` naming the key path, e.g. ``cameras[2].head.pan.a_mm:
expected a number, got 'abc'``. Field checks are given as metadata::

    alpha: float = field(metadata=check(lambda v: v > 0, "must be > 0"))
    translation_mm: list[float] = field(metadata=length(3))

A field typed with a C++ options struct bound by ``BindOptions`` (``_core.ExtractOptions``, ...)
is loaded by the struct itself (``from_dict``: its fields, types and ``check()``), so its fields
are declared once, in C++, and never listed here.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Callable, Union

from .errors import ConfigError

__all__ = ["check", "length", "load_dataclass", "dump_dataclass", "is_bound_options"]


def is_bound_options(tp: Any) -> bool:
    """True for a C++ options struct bound with ``BindOptions`` (cpp/bindings/options.h)."""
    return isinstance(tp, type) and all(hasattr(tp, a) for a in ("from_dict", "todict", "fields"))


def _load_bound(tp: type, value: Any, path: str, source: Any, base: Any = None) -> Any:
    """The section over ``base`` (the field's default: a studio may change a struct's default)."""
    try:
        return tp.from_dict(value, path, base)
    except ValueError as e:  # "key.path: reason", the key path under `path`
        key, sep, reason = str(e).partition(": ")
        raise ConfigError(key if sep else path, reason if sep else str(e), source) from None


def check(fn: Callable[[Any], bool], message: str, n: int | None = None) -> dict:
    meta: dict = {"check": (fn, message)}
    if n is not None:
        meta["length"] = n
    return meta


def length(n: int) -> dict:
    return {"length": n}


def _key_path(path: str, key: Any) -> str:
    """``path.key``, or ``path['odd key']`` for a key that is not a plain name (empty, not a
    string, with spaces or dots), so that every error names a findable place."""
    if isinstance(key, str) and key and key.isprintable() and not any(c in key for c in " .[]"):
        return f"{path}.{key}" if path else key
    return f"{path}[{key!r}]" if path else f"[{key!r}]"


def _type_name(tp: Any) -> str:
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _convert(tp: Any, value: Any, path: str, meta: dict, source: Any) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is Union:
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(inner[0], value, path, meta, source)
    if dataclasses.is_dataclass(tp):
        return load_dataclass(tp, value, path, source)
    if is_bound_options(tp):
        return _load_bound(tp, value, path, source, meta.get("base"))
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(path, f"expected a list, got {value!r}", source)
        n = meta.get("length")
        if n is not None and len(value) != n:
            raise ConfigError(path, f"expected a list of {n} values, got {len(value)}", source)
        return [_convert(args[0], v, f"{path}[{i}]", {}, source) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(path, f"expected a mapping, got {value!r}", source)
        return {str(k): _convert(args[1], v, _key_path(path, k), {}, source)
                for k, v in value.items()}
    if tp is Any:
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(path, f"expected a number, got {value!r}", source)
        if not math.isfinite(value):
            raise ConfigError(path, f"expected a finite number, got {value!r}", source)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, f"expected an integer, got {value!r}", source)
        # Integers go to C++ `int` fields unless the field is marked wide (seeds: uint64).
        if not meta.get("wide_int") and not -2**31 <= value < 2**31:
            raise ConfigError(path, f"{value} is out of range (a 32-bit integer)", source)
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(path, f"expected true or false, got {value!r}", source)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(path, f"expected a string, got {value!r}", source)
        return value
    raise TypeError(f"schema type {tp} at {path} is not supported")


def load_dataclass(cls: type, data: Any, path: str = "", source: Any = None) -> Any:
    """Builds ``cls`` from a mapping, strictly."""
    where = path or "(top level)"
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(where, f"expected a mapping, got {data!r}", source)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)
              if f.init and not f.metadata.get("internal")}
    for key in data:
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(_key_path(path, key), f"unknown key (known keys: {known})", source)
    kwargs = {}
    for name, f in fields.items():
        sub = f"{path}.{name}" if path else name
        if name in data:
            meta = dict(f.metadata)
            if f.default_factory is not dataclasses.MISSING and is_bound_options(hints[name]):
                meta["base"] = f.default_factory()
            val = _convert(hints[name], data[name], sub, meta, source)
            chk = f.metadata.get("check")
            if chk is not None and val is not None and not chk[0](val):
                raise ConfigError(sub, f"{chk[1]} (got {data[name]!r})", source)
            kwargs[name] = val
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(sub, "missing required key", source)
    obj = cls(**kwargs)
    validate = getattr(obj, "_validate", None)
    if validate is not None:
        validate(path, source)
    return obj


def dump_dataclass(obj: Any) -> Any:
    """Plain data (dicts, lists, numbers) of a dataclass tree, for YAML."""
    if dataclasses.is_dataclass(obj):
        return {f.name: dump_dataclass(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if getattr(obj, f.name) is not None}
    if is_bound_options(type(obj)):
        return obj.todict()  # exact (repr) floats: converted units load back bit for bit
    if isinstance(obj, (list, tuple)):
        return [dump_dataclass(v) for v in obj]
    if isinstance(obj, dict):
        return {k: dump_dataclass(v) for k, v in obj.items()}
    if isinstance(obj, float):
        return float(f"{obj:.12g}")
    return obj
