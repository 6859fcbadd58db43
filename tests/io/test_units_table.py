"""One unit table for the C3D and text readers (io/_units.py)."""

import math

import pytest

from myoforce.io._units import si_factor, si_scale


@pytest.mark.parametrize("unit, si, factor", [
    ("mm", "m", 1e-3), ("N.mm", "N*m", 1e-3), ("N mm", "N*m", 1e-3), ("kN", "N", 1e3), ("mV", "V", 1e-3),
    ("\u00b5V", "V", 1e-6), ("deg/s", "rad/s", math.pi / 180), ("mm/s^2", "m/s^2", 1e-3), ("DEG", "rad", math.pi / 180),
])
def test_text_and_c3d_lookups_agree(unit, si, factor):
    # factors by definition of the prefixes (milli 1e-3, micro 1e-6, kilo 1e3) and of the degree
    assert si_scale(unit) == (si, pytest.approx(factor, rel=1e-15))
    f, s, _kind = si_factor(unit)
    assert (s, f) == (si, pytest.approx(factor, rel=1e-15))


def test_unknown_unit_is_none():
    assert si_scale("furlong") is None and si_factor("") is None
