"""Reading validated TOML parameter files and built-in presets.

Every parameter file (car, and later KERS layout and rules) is a TOML file
validated into a pydantic model that forbids unknown keys. Problems are raised
as one-line errors ``<file>: <field>: <value>: <problem>`` (see
:mod:`hybridlap.exceptions`).
"""

from __future__ import annotations

import tomllib
import types
import typing
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from .exceptions import HybridlapInputError, input_error
from .validation import MODEL_ALIASES, RANGES, number_problem

ModelT = TypeVar("ModelT", bound=BaseModel)


def _field_kind(annotation) -> tuple[str, bool]:
    """(kind, optional) of a field's annotation: ``number``, ``integer``, ``numbers`` (a
    list or tuple of numbers), ``integers`` (a tuple of whole numbers), ``table`` (a list of
    lists of numbers), ``bool``, ``text`` or ``other``."""
    optional = False
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        optional = len(args) < len(typing.get_args(annotation))
        if len(args) != 1:
            return "other", optional
        annotation, origin = args[0], typing.get_origin(args[0])
    if annotation is bool:
        return "bool", optional
    if annotation is int:
        return "integer", optional
    if annotation is float:
        return "number", optional
    if annotation is str or origin is typing.Literal:
        return "text", optional
    if origin is list:
        (inner,) = typing.get_args(annotation) or (None,)
        if inner is float:
            return "numbers", optional
        if typing.get_origin(inner) is list and typing.get_args(inner) == (float,):
            return "table", optional
    if origin is tuple:         # tuple[float, ...], tuple[int, int]: a list in the file
        items = [a for a in typing.get_args(annotation) if a is not Ellipsis]
        if items and all(a is float for a in items):
            return "numbers", optional
        if items and all(a is int for a in items):
            return "integers", optional
    return "other", optional


def _kinds(cls) -> dict[str, tuple[str, bool]]:
    kinds = cls.__dict__.get("_hybridlap_kinds")
    if kinds is None:
        kinds = {name: _field_kind(f.annotation) for name, f in cls.model_fields.items()}
        type.__setattr__(cls, "_hybridlap_kinds", kinds)
    return kinds


def field_ranges(cls) -> dict:
    """The ranges of ``cls``'s fields (:data:`hybridlap.validation.RANGES`)."""
    return RANGES.get(MODEL_ALIASES.get(cls.__name__, cls.__name__), {})


def _check_number(path: tuple, value, rng, whole: bool = False) -> None:
    """A :class:`FieldProblem` at ``path`` unless ``value`` is a finite number in ``rng``
    (and an ``int`` when ``whole``)."""
    problem = number_problem(value, rng)
    if problem is None and whole and not isinstance(value, int):
        problem = "must be a whole number"
    if problem:
        raise FieldProblem(path, value, problem)


def strict_fields(cls, data):
    """Check the raw values of ``data`` for model ``cls`` before pydantic converts them:
    strict types (no text, bool or list where a number belongs, no number where text or
    a bool belongs), finite numbers, and the physical ranges of
    :data:`hybridlap.validation.RANGES`. The first problem is a :class:`FieldProblem`
    naming the key (and the element of a list)."""
    if not isinstance(data, dict):
        return data
    kinds = _kinds(cls)
    ranges = field_ranges(cls)
    for name, value in data.items():
        if name not in kinds or (value is None and kinds[name][1]):
            continue
        kind, _ = kinds[name]
        rng = ranges.get(name)
        if kind in ("number", "integer"):
            _check_number((name,), value, rng, kind == "integer")
        elif kind in ("numbers", "integers", "table"):
            if not isinstance(value, (list, tuple)):
                raise FieldProblem((name,), value, "must be a list of numbers")
            for i, item in enumerate(value):
                if kind == "table":
                    if not isinstance(item, (list, tuple)):
                        raise FieldProblem((name, i), item, "must be a list of numbers (a row)")
                    for j, cell in enumerate(item):
                        _check_number((name, i, j), cell, rng)
                else:
                    _check_number((name, i), item, rng, kind == "integers")
        elif kind == "bool" and not isinstance(value, bool):
            raise FieldProblem((name,), value, "must be true or false")
        elif kind == "text" and not isinstance(value, str):
            raise FieldProblem((name,), value, "must be text (a quoted string)")
    return data


class StrictModel(BaseModel):
    """Base of every parameter model: unknown keys are errors, values are frozen.

    Before pydantic converts them, the raw values are checked by
    :func:`strict_fields`: strict types, finite numbers and the documented physical
    range of every numeric field (:data:`hybridlap.validation.RANGES`, by class name).

    Values derived from the fields and cached on the object
    (:class:`functools.cached_property`) are dropped from copies, so that a
    ``model_copy(update=...)`` never carries a cache of the original's values.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _strict_and_in_range(cls, data):
        return strict_fields(cls, data)

    def _drop_cached(self) -> None:
        for klass in type(self).__mro__:
            for name, member in vars(klass).items():
                if isinstance(member, cached_property):
                    self.__dict__.pop(name, None)

    def __copy__(self):
        new = super().__copy__()
        new._drop_cached()
        return new

    def __deepcopy__(self, memo=None):
        new = super().__deepcopy__(memo)
        new._drop_cached()
        return new


def read_toml(path: Path | Any, source: str, error_cls: type[HybridlapInputError]) -> dict:
    """Parse a TOML file (a path or an importlib resource) into a dict.

    Raises
    ------
    HybridlapInputError
        ``error_cls`` with a one-line message when the file is missing,
        unreadable or not valid TOML.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise input_error(error_cls, source, "file", str(path), f"cannot be read ({exc.__class__.__name__})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise input_error(error_cls, source, "syntax", str(exc), "is not valid TOML") from None


class FieldProblem(ValueError):
    """A validator's problem with one field (or one element of it) that it names itself.

    A model validator that checks several keys together raises this instead of a
    plain :class:`ValueError` so that :func:`validate` reports the offending entry,
    not the whole table: ``path`` is the key path below the validated model (keys
    and list indices), ``value`` the offending value and ``problem`` what is wrong.
    """

    def __init__(self, path: tuple, value: object, problem: str) -> None:
        super().__init__(problem)
        self.path = tuple(path)
        self.value = value
        self.problem = problem


def _without_union_tags(loc: tuple, data: object) -> list[str]:
    """``loc`` of a pydantic error as a key path into ``data``: a tagged union puts its
    tag (the table's ``kind``) into the location; it is not a key of the file, so drop it."""
    path, node = [], data
    for part in loc:
        if isinstance(node, dict) and part not in node and node.get("kind") == part:
            continue
        path.append(str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            node = node[part]
        else:
            node = None
    return path


def validate(model_cls: type[ModelT], data: dict, source: str,
             error_cls: type[HybridlapInputError]) -> ModelT:
    """Validate ``data`` into ``model_cls``, turning the first problem into a one-line error."""
    try:
        return model_cls.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = _without_union_tags(err["loc"], data)
        value = err.get("input", "")
        if err["type"] == "missing":
            value = "(missing)"
        problem = err["msg"]
        if problem.startswith("Value error, "):
            problem = problem[len("Value error, "):]
        if err["type"] == "extra_forbidden":
            problem = "unknown key"
        ctx = err.get("ctx") or {}
        if isinstance(ctx.get("error"), FieldProblem):
            detail = ctx["error"]
            field = ".".join(loc + [str(p) for p in detail.path]) or "(top level)"
            raise input_error(error_cls, source, field, detail.value, detail.problem) from None
        if err["type"] in ("union_tag_not_found", "union_tag_invalid"):
            key = str(ctx.get("discriminator", "kind")).strip("'")
            loc.append(key)
            if err["type"] == "union_tag_not_found":
                value, problem = "(missing)", "is required: it says what kind of table this is"
            else:
                value = ctx.get("tag", "")
                problem = f"must be one of {ctx.get('expected_tags', '')}"
        # a check across several keys of a table: name the first key its message mentions
        if isinstance(value, dict):
            for key in sorted(value, key=lambda k: problem.find(k) if k in problem else 10**9):
                if isinstance(key, str) and key in problem:
                    loc.append(key)
                    value = value[key]
                    break
        field = ".".join(loc) or "(top level)"
        raise input_error(error_cls, source, field, value, problem) from None


def preset_names(package: str, suffix: str = ".toml") -> list[str]:
    """Names of the built-in presets shipped in ``package`` (files ``<name><suffix>``)."""
    root = resources.files(package)
    return sorted(p.name[: -len(suffix)] for p in root.iterdir() if p.name.endswith(suffix))


def locate(name_or_path: str | Path, package: str, kind: str,
           error_cls: type[HybridlapInputError], suffix: str = ".toml") -> tuple[Any, str]:
    """Find a built-in preset by name, or a file by path.

    Returns
    -------
    (resource, source)
        Something with ``read_text`` and the label used in error messages.
    """
    text = str(name_or_path)
    names = preset_names(package, suffix)
    if text in names:
        return resources.files(package) / f"{text}{suffix}", f"builtin:{text}"
    path = Path(text)
    if path.suffix.lower() == suffix and path.is_file():
        return path, str(path)
    if path.suffix:
        problem = "no such file" if not path.exists() else f"is not a {suffix} file"
        raise input_error(error_cls, text, kind, text, problem)
    raise input_error(error_cls, f"option --{kind}", kind, text,
                      f"unknown {kind}; built-in: {', '.join(names)}")
