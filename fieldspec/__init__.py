"""Typed, validated config dataclasses whose rules also export as JSON Schema.

The environment, the learners and the pipeline each keep their settings in a frozen
dataclass. Every field declares its bounds once, through :func:`spec`; the same
declaration validates Python construction (``ValueError`` naming the field) and
generates the JSON Schema that Snakemake validates the pipeline config against, so the
two can never drift.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

__all__ = ["Config", "spec", "validate", "from_mapping", "json_schema", "to_dict"]

T = TypeVar("T")

_RULE_KEYS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "enum", "minItems")


def spec(
    default: Any,
    doc: str,
    *,
    source: str = "paper",
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: float | None = None,
    exclusive_maximum: float | None = None,
    enum: tuple[Any, ...] | None = None,
    min_items: int | None = None,
) -> Any:
    """A dataclass field with its documentation, provenance and bounds."""
    rules = {
        "minimum": minimum,
        "maximum": maximum,
        "exclusiveMinimum": exclusive_minimum,
        "exclusiveMaximum": exclusive_maximum,
        "enum": list(enum) if enum is not None else None,
        "minItems": min_items,
    }
    metadata = {"doc": doc, "source": source, "rules": {k: v for k, v in rules.items() if v is not None}}
    if isinstance(default, (list, dict, set)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _base_type(annotation: Any) -> tuple[type, bool]:
    """The runtime type of an annotation and whether ``None`` is allowed."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _base_type(args[0])[0], True
    if origin is not None:
        return origin, False
    return annotation, False


def _check_value(cls_name: str, name: str, value: Any, annotation: Any, rules: Mapping[str, Any]) -> Any:
    base, optional = _base_type(annotation)
    where = f"{cls_name}.{name}"
    if value is None:
        if optional:
            return None
        raise ValueError(f"{where}: a value is required")
    if base is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{where}: must be finite, got {value!r}")
    elif base is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ValueError(f"{where}: expected an integer, got {value!r}")
    elif base is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where}: expected true or false, got {value!r}")
    elif base is str:
        if not isinstance(value, str):
            raise ValueError(f"{where}: expected a string, got {value!r}")
    elif base is dict:
        if not isinstance(value, dict):
            raise ValueError(f"{where}: expected a mapping, got {value!r}")
    elif base in (tuple, list):
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ValueError(f"{where}: expected a list, got {value!r}")
        item_type = (typing.get_args(annotation) or (Any,))[0]
        item_rules = {k: v for k, v in rules.items() if k != "minItems"}
        value = tuple(
            _check_value(cls_name, f"{name}[{i}]", v, item_type, item_rules) if item_type is not Any else v
            for i, v in enumerate(value)
        )
        if len(value) < rules.get("minItems", 0):
            raise ValueError(f"{where}: needs at least {rules['minItems']} item(s), got {len(value)}")
        return value if base is tuple else list(value)
    if "enum" in rules and value not in rules["enum"]:
        raise ValueError(f"{where}: must be one of {rules['enum']}, got {value!r}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in rules and value < rules["minimum"]:
            raise ValueError(f"{where}: must be >= {rules['minimum']}, got {value!r}")
        if "maximum" in rules and value > rules["maximum"]:
            raise ValueError(f"{where}: must be <= {rules['maximum']}, got {value!r}")
        if "exclusiveMinimum" in rules and value <= rules["exclusiveMinimum"]:
            raise ValueError(f"{where}: must be > {rules['exclusiveMinimum']}, got {value!r}")
        if "exclusiveMaximum" in rules and value >= rules["exclusiveMaximum"]:
            raise ValueError(f"{where}: must be < {rules['exclusiveMaximum']}, got {value!r}")
    return value


def validate(obj: Any) -> None:
    """Check and normalise every field of a (frozen) dataclass instance in place.

    Called from ``__post_init__``; raises ``ValueError`` naming the first bad field.
    """
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        rules = f.metadata.get("rules", {})
        value = _check_value(type(obj).__name__, f.name, getattr(obj, f.name), hints[f.name], rules)
        object.__setattr__(obj, f.name, value)


def from_mapping(cls: type[T], values: Mapping[str, Any] | None = None, **overrides: Any) -> T:
    """Build ``cls`` from a mapping, refusing unknown keys by name (not a ``TypeError``)."""
    merged = {**(values or {}), **overrides}
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(merged) - known)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown parameter(s) {unknown}; known: {sorted(known)}")
    return cls(**merged)


def to_dict(obj: Any) -> dict[str, Any]:
    """A plain, YAML/JSON-ready dict of a config (tuples become lists)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


_JSON_TYPES = {float: "number", int: "integer", bool: "boolean", str: "string", tuple: "array", list: "array",
               dict: "object"}


def json_schema(cls: type, *, require_all: bool = False) -> dict[str, Any]:
    """The JSON Schema of a config dataclass: same bounds, defaults and docs."""
    hints = typing.get_type_hints(cls)
    props: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        base, optional = _base_type(hints[f.name])
        rules = dict(f.metadata.get("rules", {}))
        prop: dict[str, Any] = {"description": f.metadata.get("doc", "")}
        jtype = _JSON_TYPES[base]
        if jtype == "array":
            item_base, _ = _base_type((typing.get_args(hints[f.name]) or (Any,))[0])
            items = {"type": _JSON_TYPES.get(item_base, "string")}
            for key in _RULE_KEYS:
                if key != "minItems" and key in rules:
                    items[key] = rules.pop(key)
            prop["items"] = items
        prop["type"] = [jtype, "null"] if optional else jtype
        prop.update(rules)
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        prop["default"] = list(default) if isinstance(default, tuple) else default
        props[f.name] = prop
    schema: dict[str, Any] = {"type": "object", "additionalProperties": False, "properties": props}
    if require_all:
        schema["required"] = sorted(props)
    return schema


class Config:
    """Base of the frozen config dataclasses: the field rules run on construction, then
    :meth:`check` for rules across fields; :meth:`from_mapping` refuses unknown keys."""

    def __post_init__(self) -> None:
        validate(self)
        self.check()

    def check(self) -> None:
        """Rules that involve several fields; raise ``ValueError`` naming the field."""

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None = None, **overrides: Any):
        return from_mapping(cls, values, **overrides)


def describe(cls: type, indent: str = "  ") -> str:
    """One line per field: ``key = default: doc [(ours)]`` (for command-line help)."""
    lines = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        mark = " (ours)" if f.metadata.get("source") == "ours" else ""
        lines.append(f"{indent}{f.name} = {default!r}: {f.metadata.get('doc', '')}{mark}")
    return "\n".join(lines)
