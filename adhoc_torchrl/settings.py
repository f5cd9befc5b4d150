"""Settings as dataclasses: each setting's default, kind and check written once.

A settings class is a dataclass whose fields are declared with ``integer``,
``number``, ``flag``, ``choice``, ``integers``, ``text`` or ``integer_or``; building one checks
every field and raises a one-line ``ValueError`` naming the field, the value
and what is allowed. The run's config (``experiment/config.py``) is assembled
from these classes and registered with Hydra, so the defaults Hydra shows are
these defaults.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Sequence


@dataclass(frozen=True)
class Check:
    """What one setting accepts."""

    kind: str  # integer | number | flag | choice | integers | text | integer_or (an integer or one of choices)
    low: float | None = None
    high: float | None = None
    low_open: bool = False  # the bound itself is refused
    high_open: bool = False
    choices: tuple = ()

    def problem(self, value: Any) -> str | None:
        """What is wrong with ``value``, as "must ..." / "choose ...", or None."""
        if self.kind == "flag":
            return None if isinstance(value, bool) else "must be true or false"
        if self.kind == "choice":
            return None if value in self.choices else f"choose one of {', '.join(map(str, self.choices))}"
        if self.kind == "text":
            return None if isinstance(value, str) else "must be a string"
        if self.kind == "integers":
            items = value if isinstance(value, (list, tuple)) else None
            bad = items is None or not items or any(not _is_int(v) or v < self.low for v in items)
            return f"must be a non-empty list of integers >= {_show(self.low)}" if bad else None
        if self.kind in ("integer", "integer_or"):
            inside = (_is_int(value) and self._inside(value)) or (self.kind == "integer_or" and value in self.choices)
            alternatives = "".join(f" or {word}" for word in self.choices)
            return None if inside else f"must be an integer{self._range(lie='')}{alternatives}"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return "must be a number"
        return None if self._inside(value) else f"must{self._range(lie=' lie', be=' be')}"

    def _inside(self, value: float) -> bool:
        above = self.low is None or value > self.low or (value == self.low and not self.low_open)
        below = self.high is None or value < self.high or (value == self.high and not self.high_open)
        return above and below

    def _range(self, lie: str, be: str = "") -> str:
        """The allowed range in words, after "must be an integer" or "must": " >= 1",
        " lie in [0, 1)", " lie strictly between 0 and 1"."""
        low, high = _show(self.low), _show(self.high)
        if self.low is not None and self.high is not None:
            if self.low_open and self.high_open:
                return f"{lie} strictly between {low} and {high}"
            return f"{lie} in {'(' if self.low_open else '['}{low}, {high}{')' if self.high_open else ']'}"
        if self.low is not None:
            return f"{be} {'>' if self.low_open else '>='} {low}"
        if self.high is not None:
            return f"{be} {'<' if self.high_open else '<='} {high}"
        return ""


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _show(bound: float | None) -> str:
    return str(int(bound)) if bound is not None and float(bound).is_integer() else str(bound)


def _setting(default: Any, check: Check) -> Any:
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata={"check": check})
    return field(default=default, metadata={"check": check})


def integer(default: int, minimum: int | None = None, maximum: int | None = None) -> Any:
    return _setting(default, Check("integer", low=minimum, high=maximum))


def integer_or(default: int | str, words: Sequence[str], minimum: int | None = None) -> Any:
    """An integer, or one of ``words`` (e.g. ``"auto"``)."""
    return _setting(default, Check("integer_or", low=minimum, choices=tuple(words)))


def number(default: float, low: float | None = None, high: float | None = None, *, low_open: bool = False,
           high_open: bool = False) -> Any:
    return _setting(default, Check("number", low=low, high=high, low_open=low_open, high_open=high_open))


def flag(default: bool) -> Any:
    return _setting(default, Check("flag"))


def choice(default: str, options: Sequence[str]) -> Any:
    return _setting(default, Check("choice", choices=tuple(options)))


def integers(default: list[int], minimum: int) -> Any:
    return _setting(default, Check("integers", low=minimum))


def text(default: str) -> Any:
    return _setting(default, Check("text"))


class Settings:
    """Base of the settings dataclasses: every declared field is checked on construction.

    A subclass with checks across fields extends ``__post_init__``.
    """

    def __post_init__(self) -> None:
        for f in fields(self):
            check = f.metadata.get("check")
            if check is None:
                continue
            value = getattr(self, f.name)
            problem = check.problem(value)
            if problem is not None:
                raise ValueError(f"{f.name}={value!r} is invalid: {problem}")

    @classmethod
    def from_section(cls, section: Any, prefix: str) -> "Settings":
        """Build from a config section (a mapping); errors name the key as ``prefix.key``."""
        known = {f.name for f in fields(cls)}
        try:
            return cls(**{k: v for k, v in dict(section).items() if k in known})
        except ValueError as error:
            raise ValueError(f"{prefix}.{error}") from None
