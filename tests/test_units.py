"""formats.units: the factors between the length units files declare."""

import pytest

from formats.units import UNITS, normalise, scale


def test_scale_between_known_units():
    assert scale("m", "mm") == 1000.0
    assert scale("mm", "m") == 0.001
    assert scale("in", "mm") == 25.4
    assert scale("cm", "mm") == 10.0
    assert scale("in", "cm") == pytest.approx(2.54)


@pytest.mark.parametrize("a", UNITS)
@pytest.mark.parametrize("b", UNITS)
def test_scale_there_and_back_is_one(a, b):
    assert scale(a, b) * scale(b, a) == pytest.approx(1.0)


def test_files_spell_units_in_many_ways():
    assert normalise(" Millimeters ") == "mm"
    assert normalise("M") == "m"
    assert normalise("inch") == "in"


def test_unknown_units_are_an_error():
    with pytest.raises(ValueError, match="unknown length unit 'furlong'"):
        scale("furlong", "m")
    with pytest.raises(ValueError):
        scale("m", "")
