"""Command-line options generated from a pydantic model's fields, so the flags of a command
(``lazytamp solve``: LAZY's configuration, Algorithm 1) are defined once, by the model.

A field ``beam_width: int = 1`` becomes ``--beam-width N`` (type and default from the field,
help from its description); a ``Literal`` field gives the choices; ``X | None`` a flag that
may be left out; a ``bool`` field a switch, ``--name`` when it defaults to off and
``--no-name`` when it defaults to on.  A flag that is not given leaves its field out of the
parsed namespace (``argparse.SUPPRESS``; the help still shows the model's default), so the model
fills it in: from its default, or from a named configuration the command line chose
(``lazytamp solve --config beam1 --beam-width 3``).  The values are checked by the model
itself, and an error names the flag.
"""

from __future__ import annotations

import argparse
import types
import typing
from collections.abc import Iterable
from typing import Any, Literal, TypeVar

import pydantic
from pydantic import BaseModel

M = TypeVar("M", bound=BaseModel)


def _flag(name: str, field: Any) -> str:
    dashed = name.replace("_", "-")
    if field.annotation is bool and field.default is True:
        return f"--no-{dashed}"
    return f"--{dashed}"


def _inner(annotation: Any) -> Any:
    """``X`` for ``X | None`` (and ``Optional[X]``); the annotation itself otherwise."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return annotation


def add_model_arguments(
    parser: argparse.ArgumentParser, model: type[BaseModel], names: Iterable[str]
) -> None:
    """One option per field in ``names`` of ``model`` (destination: the field's name; left out
    of the namespace when not given)."""
    for name in names:
        field = model.model_fields[name]
        flag = _flag(name, field)
        description = (field.description or name.replace("_", " ")).replace("%", "%%")
        if field.annotation is bool:
            action = "store_false" if field.default is True else "store_true"
            help_text = f"off (default on): {description}" if field.default is True else description
            parser.add_argument(
                flag, dest=name, action=action, default=argparse.SUPPRESS, help=help_text
            )
            continue
        kind = _inner(field.annotation)
        options: dict[str, Any] = {"dest": name, "default": argparse.SUPPRESS}
        if typing.get_origin(kind) is Literal:
            choices = typing.get_args(kind)
            options["choices"] = list(choices)
            options["type"] = type(choices[0])
        else:
            options["type"] = kind
            options["metavar"] = name.upper().replace("_", "-")
        default = str(field.default).replace("%", "%%")
        parser.add_argument(flag, help=f"{description} (default: {default})", **options)


def model_from_arguments(model: type[M], args: argparse.Namespace, names: Iterable[str]) -> M:
    """The model of the options given (the others from the model); ``ValueError`` naming the
    flag of a bad value."""
    names = list(names)
    try:
        return model.model_validate({name: getattr(args, name) for name in names if name in args})
    except pydantic.ValidationError as exc:
        errors = []
        for err in exc.errors():
            name = str(err["loc"][0]) if err["loc"] else ""
            where = _flag(name, model.model_fields[name]) if name in names else name
            errors.append(f"{where}: {err['msg']} (got {err['input']!r})")
        raise ValueError("; ".join(errors)) from None
