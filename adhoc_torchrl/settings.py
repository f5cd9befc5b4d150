"""Settings as dataclasses whose fields are declared with ``integer``, ``number``, ``flag``,
``choice``, ``integers``, ``text``, ``integer_or`` or ``listed``: each setting's default, type,
allowed values and meaning written once. The annotations type the node Hydra composes; building
one checks every field (a one-line ``ValueError`` naming the field, the value and what is
allowed); the docs' configuration page is written from the same declarations."""
from __future__ import annotations

import math
from dataclasses import Field, field, fields
from typing import Any, Callable, Sequence


def _setting(default: Any, accepts: Callable[[Any], bool], allowed: str, doc: str) -> Any:
    metadata = {"accepts": accepts, "allowed": allowed, "doc": doc}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _range(low: float, high: float | None, low_open: bool = False, high_open: bool = False) -> tuple[Callable, str]:
    """Whether a number lies in the range (every range has a lower bound), and the range in
    words (" >= 1", " in (0, 1]")."""
    def inside(value: float) -> bool:
        above = value > low or (value == low and not low_open)
        return above and (high is None or value < high or (value == high and not high_open))

    def show(bound: float) -> str:
        return str(int(bound)) if float(bound).is_integer() else str(bound)

    if high is None:
        return inside, f" {'>' if low_open else '>='} {show(low)}"
    return inside, f" in {'(' if low_open else '['}{show(low)}, {show(high)}{')' if high_open else ']'}"


def integer(default: int, minimum: int, maximum: int | None = None, doc: str = "") -> Any:
    inside, words = _range(minimum, maximum)
    return _setting(default, lambda v: _is_int(v) and inside(v), f"an integer{words}", doc)


def integer_or(default: int | str, words: Sequence[str], minimum: int, doc: str = "") -> Any:
    """An integer, or one of ``words`` (e.g. ``"auto"``)."""
    inside, bounds = _range(minimum, None)
    return _setting(default, lambda v: v in words or (_is_int(v) and inside(v)),
                    f"an integer{bounds}" + "".join(f" or {word}" for word in words), doc)


def number(default: float, low: float, high: float | None = None, *, low_open: bool = False,
           high_open: bool = False, doc: str = "") -> Any:
    """A finite number (nan and inf are refused) within the bounds given."""
    inside, words = _range(low, high, low_open, high_open)
    return _setting(default, lambda v: _is_finite(v) and inside(v), f"a finite number{words}", doc)


def flag(default: bool, doc: str = "") -> Any:
    return _setting(default, lambda v: isinstance(v, bool), "true or false", doc)


def choice(default: str, options: Sequence[str], doc: str = "") -> Any:
    return _setting(default, lambda v: v in options, f"one of {', '.join(options)}", doc)


def integers(default: list[int], minimum: int, doc: str = "") -> Any:
    """A non-empty list of integers in strictly increasing order (a schedule of checkpoints)."""
    inside, words = _range(minimum, None)

    def accepts(value: Any) -> bool:
        items = list(value) if isinstance(value, (list, tuple)) else []
        return bool(items) and all(_is_int(i) and inside(i) for i in items) and all(a < b for a, b in zip(items, items[1:]))

    return _setting(default, accepts, f"a non-empty, strictly increasing list of integers{words}", doc)


def text(default: str, doc: str = "") -> Any:
    return _setting(default, lambda v: isinstance(v, str), "a string", doc)


def listed(default: list, allowed: str, doc: str = "") -> Any:
    """A list that the class's ``__post_init__`` checks; ``allowed`` says what it takes."""
    return _setting(default, lambda v: True, allowed, doc)


def declared(cls: type) -> list[Field]:
    """The fields of a settings class that are settings (declared with the helpers above)."""
    return [f for f in fields(cls) if "accepts" in f.metadata]


def default_of(setting: Field):
    """A setting's default value (a fresh copy where it is a list)."""
    return setting.default_factory() if callable(setting.default_factory) else setting.default


def requirement(setting: Field) -> str:
    """What a setting takes, as its refusal says it: "must be an integer >= 1", "choose one of a, b"."""
    allowed = setting.metadata["allowed"]
    return f"choose {allowed}" if allowed.startswith("one of") else f"must be {allowed}"


class Settings:
    """Base of the settings dataclasses: every declared field is checked on construction.

    A subclass with checks across fields extends ``__post_init__``.
    """

    def __post_init__(self) -> None:
        for f in declared(self):
            value = getattr(self, f.name)
            if not f.metadata["accepts"](value):
                raise ValueError(f"{f.name}={value!r} is invalid: {requirement(f)}")

    @classmethod
    def from_section(cls, section: Any, prefix: str) -> "Settings":
        """Build from a config section (a mapping); errors name the key as ``prefix.key``."""
        known = {f.name for f in fields(cls)}
        try:
            return cls(**{k: v for k, v in dict(section).items() if k in known})
        except ValueError as error:
            raise ValueError(f"{prefix}.{error}") from None
