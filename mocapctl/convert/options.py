"""What ``mocapctl convert`` can be asked to do (:class:`Options`), and the error it raises
when the inputs cannot give it (:class:`ConvertError`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from formats.errors import FormatError


class ConvertError(FormatError):
    """The inputs do not hold what the conversion needs (one line, names the file; exit 2)."""


@dataclass
class Options:
    """What ``mocapctl convert`` can be asked to do besides changing the format."""

    hierarchy: str | None = None  # any file or stream with a skeleton: the one the markers belong to
    marker_map: str | None = None  # a file of "marker joint" lines
    markers: str = "all"  # "all" (joints and End Sites) | "joints", for motion → markers
    rotation_order: str | None = None  # re-express every rotation in this order
    scale: float | None = None  # multiply lengths (offsets, positions) by this
    units: str | None = None  # the output's unit of length
    from_units: str | None = None  # the input's unit, when it does not say
    fps: float | None = None  # resample to this frame rate (mocapctl.filters.resample)
    precision: int | None = None  # decimals, for formats whose writer takes them
    position_channels: str = "replace"
    force: bool = False
    partial: bool = False  # a truncated input stream: convert the frames that arrived (else an error)
    notes: list[str] = field(default_factory=list)  # filled in: one line each, for stderr
