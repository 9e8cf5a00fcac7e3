"""Config models made from the algorithms' parameter dataclasses.

An algorithm takes a small frozen dataclass of its parameters, defined next to it, with its
valid ranges in each field's metadata (``field(default=0.3, metadata={"gt": 0})``) and any
check across fields in its ``__post_init__`` (raising `ValueError`).  `config_model` turns
such a dataclass into a `FrozenConfig` with the same keys, types and defaults (so a config
file may set any of them, and an unknown key is an error that names the allowed ones); the
model's ``params()`` gives the dataclass the algorithm takes.  A field whose type is another
parameter dataclass (or a tuple of them) becomes a nested table (or an array of tables).
"""
from __future__ import annotations

import dataclasses
import types
import typing
from functools import cache
from typing import Any, ClassVar

from pydantic import Field, create_model, model_validator

from agents.config.loading import FrozenConfig


class ParamsConfig(FrozenConfig):
    """Base of the models `config_model` makes; ``params()`` is the algorithm's dataclass."""

    params_type: ClassVar[type]

    def params(self) -> Any:
        return self.params_type(**{name: _to_params(getattr(self, name)) for name in type(self).model_fields})

    @model_validator(mode="after")
    def _params_are_valid(self) -> "ParamsConfig":
        self.params()   # the dataclass's own checks: a ValueError becomes a config error naming the table
        return self


@cache
def config_model(params: type) -> type[ParamsConfig]:
    """The config model of parameter dataclass ``params`` (``DwaParams`` -> ``DwaConfig``)."""
    hints = typing.get_type_hints(params)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(params):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        fields[f.name] = (_config_type(hints[f.name]), Field(default=_to_config(default), **dict(f.metadata)))
    model = create_model(params.__name__.removesuffix("Params") + "Config", __base__=ParamsConfig,
                         __doc__=params.__doc__, **fields)
    model.params_type = params
    return model


def _config_type(tp: Any) -> Any:
    if dataclasses.is_dataclass(tp):
        return config_model(tp)
    args = typing.get_args(tp)
    if not args:
        return tp
    mapped = tuple(_config_type(a) for a in args)
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return typing.Union[mapped]
    return origin[mapped]


def _to_config(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return config_model(type(value))(**{f.name: _to_config(getattr(value, f.name))
                                            for f in dataclasses.fields(value)})
    if isinstance(value, tuple):
        return tuple(_to_config(v) for v in value)
    return value


def _to_params(value: Any) -> Any:
    if isinstance(value, ParamsConfig):
        return value.params()
    if isinstance(value, (tuple, list)):
        return tuple(_to_params(v) for v in value)
    return value
