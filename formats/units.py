"""Length units of positional data and the factors between them.

Readers that know the unit of their numbers (TRC ``Units``, C3D ``POINT:UNITS``,
ASF ``:units length``) put one of :data:`UNITS` into ``Motion.units`` /
``MarkerTake.units``; ``None`` means the file does not say. Values are
converted by multiplying with :func:`scale`.
"""

from __future__ import annotations

#: millimetres per unit (exact decimal factors, so ``scale("in", "mm") == 25.4``)
MILLIMETRES = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
UNITS = tuple(MILLIMETRES)

_ALIASES = {
    "mm": "mm", "millimeter": "mm", "millimeters": "mm", "millimetre": "mm", "millimetres": "mm",
    "cm": "cm", "centimeter": "cm", "centimeters": "cm", "centimetre": "cm", "centimetres": "cm",
    "m": "m", "meter": "m", "meters": "m", "metre": "m", "metres": "m",
    "in": "in", "inch": "in", "inches": "in",
}


def normalise(unit: str) -> str:
    """The canonical name (``"mm"``, ``"cm"``, ``"m"``, ``"in"``) of a unit as files spell it.

    Raises ValueError for anything else.
    """
    key = str(unit).strip().lower()
    try:
        return _ALIASES[key]
    except KeyError:
        raise ValueError(f"unknown length unit {unit!r} (known: {', '.join(UNITS)})") from None


def scale(from_unit: str, to_unit: str) -> float:
    """The factor that turns a length in ``from_unit`` into ``to_unit`` (``scale("m", "mm") == 1000``)."""
    a, b = normalise(from_unit), normalise(to_unit)
    if a == b:
        return 1.0
    return MILLIMETRES[a] / MILLIMETRES[b]
