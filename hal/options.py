"""Driver options: what a device accepts in its URI query (``synth:walk?frames=60``).

An :class:`Option` declares one option (name, type, default, help, bounds);
``Option.parse`` turns a value into that type, whether it came from a URI
(always a string: ``"60"``, ``"true"``) or from a keyword of ``hal.open``
(``frames=60``), and refuses anything else with a :class:`DeviceError` that
says what was expected. :data:`COMMON_OPTIONS` are the options every device
takes; :func:`parse_options` checks a driver's options all at once, as
``Device.__init__`` does. ``hal.registry.parse_uri`` splits the URI; this
module only reads the values.

Drivers usually import :class:`Option` from ``hal.device`` with ``Device`` and
``Header`` (the driver API, ``docs/hal.md``); this module is where it lives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from hal.errors import DeviceError

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}
_TYPE_WORDS = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}


@dataclass(frozen=True)
class Option:
    """One option a driver accepts (in the URI query or as a keyword of ``hal.open``)."""

    name: str
    type: type  # int, float, bool or str
    default: Any
    help: str
    minimum: float | None = None  # inclusive lower bound for numbers
    choices: tuple[str, ...] | None = None
    maximum: float | None = None  # inclusive upper bound for numbers

    @property
    def type_name(self) -> str:
        return self.type.__name__

    def parse(self, value, scheme: str = "device"):
        """``value`` (a URI string or a Python value) converted and checked, else DeviceError."""
        bad = DeviceError(f"{scheme}: option {self.name!r} expects {_TYPE_WORDS[self.type]}"
                          + _bounds(self.minimum, self.maximum)
                          + (f" (one of {', '.join(self.choices)})" if self.choices else "")
                          + f", got {value!r}")
        if value is None:
            return None
        if self.type is bool:
            if isinstance(value, bool):
                out = value
            elif isinstance(value, str) and value.lower() in _TRUE | _FALSE:
                out = value.lower() in _TRUE
            else:
                raise bad
        elif self.type is int:
            if isinstance(value, bool):
                raise bad
            try:
                out = int(value) if isinstance(value, (int, str)) else None
            except ValueError:
                raise bad from None
            if out is None:
                raise bad
        elif self.type is float:
            if isinstance(value, bool):
                raise bad
            try:
                out = float(value)
            except (TypeError, ValueError):
                raise bad from None
            if out != out or out in (float("inf"), float("-inf")):
                raise bad
        else:
            out = str(value)
        if self.minimum is not None and out < self.minimum:
            raise bad
        if self.maximum is not None and out > self.maximum:
            raise bad
        if self.choices is not None and out not in self.choices:
            raise bad
        return out


def _bounds(low: float | None, high: float | None) -> str:
    if low is not None and high is not None:
        return f" from {low:g} to {high:g}"
    return f" >= {low:g}" if low is not None else f" <= {high:g}" if high is not None else ""


#: Options every device takes, handled by ``hal.device.Device`` itself.
COMMON_OPTIONS = (
    Option("realtime", bool, False,
           "pace frames at the device rate by the wall clock (default: as fast as read)"),
    Option("loop", bool, False, "repeat the take endlessly (frame_count becomes unknown)"),
    Option("limit", int, None, "stop after this many frames (end reason 'stopped')", minimum=0),
)


def parse_options(specs: Iterable[Option], given: Mapping[str, Any], scheme: str = "device") -> dict:
    """Every option of ``specs`` by name: the parsed value from ``given``, else its default.

    An option in ``given`` that ``specs`` does not declare is a DeviceError
    listing the valid ones; so is a value its option refuses.
    """
    specs = {o.name: o for o in specs}
    unknown = sorted(set(given) - set(specs))
    if unknown:
        raise DeviceError(f"{scheme}: unknown option {unknown[0]!r} (valid: {', '.join(sorted(specs))})")
    return {name: spec.parse(given[name], scheme) if name in given else spec.default
            for name, spec in specs.items()}
