"""Load a TOML file into a frozen pydantic model, with errors that name file, key and what is allowed.

Every process parses its config once at start with `load_config`; the models are frozen
and reject unknown keys, so a typo is an error at start, not a silent default.
"""
from __future__ import annotations

import json

import tomllib
import typing
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

T = TypeVar("T", bound=BaseModel)


class FrozenConfig(BaseModel):
    """Base of every config model: frozen, unknown keys rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class ConfigError(ValueError):
    """A config file that cannot be used; the message names the file, the key and what is allowed."""


def load_config(path: str | Path, model: type[T], overrides: dict[str, Any] | None = None) -> T:
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    if overrides:
        raw = {**raw, **overrides}
    return parse_config(raw, model, source=str(path))


def set_dotted(raw: dict[str, Any], overrides: dict[str, Any], source: str = "<config>") -> dict[str, Any]:
    """``raw`` with dotted keys set (``{"mapping.tie.enabled": False}``), tables made as needed."""
    for key, value in overrides.items():
        *path, last = key.split(".")
        node = raw
        for part in path:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{source}: {key}: {part} is not a table")
        node[last] = value
    return raw


def parse_assignments(items: list[str], option: str) -> dict[str, Any]:
    """Command-line ``KEY=VALUE`` items as dotted overrides: the value JSON, or a bare word as a
    string; raises `ConfigError` naming ``option`` and the item that is not ``KEY=VALUE``."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"{option} {item!r}: expected KEY=VALUE")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def parse_config(raw: dict[str, Any], model: type[T], source: str = "<config>") -> T:
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(_describe(exc, model, source)) from None


def _describe(exc: ValidationError, model: type[BaseModel], source: str) -> str:
    lines = []
    for err in exc.errors():
        loc = [str(p) for p in err["loc"]]
        key = ".".join(loc) or "(top level)"
        if err["type"] == "extra_forbidden":
            allowed = _allowed_keys(model, err["loc"][:-1])
            lines.append(f"{source}: key '{key}' is not known; allowed here: {', '.join(allowed)}")
        else:
            lines.append(f"{source}: key '{key}': {err['msg']}")
    return "\n".join(lines)


def _allowed_keys(model: type[BaseModel], loc: tuple) -> list[str]:
    current: Any = model
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)) or part not in current.model_fields:
            return ["(see the documentation)"]
        current = _inner_model(current.model_fields[part].annotation)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return sorted(f.alias or name for name, f in current.model_fields.items())
    return ["(see the documentation)"]


def _inner_model(annotation: Any) -> Any:
    """The BaseModel inside ``Model``, ``list[Model]``, ``Model | None``, ``tuple[Model, ...]``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _inner_model(arg)
        if found is not None:
            return found
    return None
