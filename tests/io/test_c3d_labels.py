"""C3D unit strings to SI and EMG recognition by label (pure functions, no files)."""

from __future__ import annotations

import math

import pytest

from myoforce.io._c3d_emg import looks_like_emg
from myoforce.io._units import si_factor


@pytest.mark.parametrize(
    "unit,factor,si",
    [
        ("mm", 1e-3, "m"), ("cm", 1e-2, "m"), ("m", 1.0, "m"),
        ("mV", 1e-3, "V"), ("uV", 1e-6, "V"), ("\u00b5V", 1e-6, "V"), ("V", 1.0, "V"), ("v", 1.0, "V"),
        ("N", 1.0, "N"), ("kN", 1e3, "N"),
        ("Nmm", 1e-3, "N*m"), ("N.mm", 1e-3, "N*m"), ("N*mm", 1e-3, "N*m"), ("N mm", 1e-3, "N*m"),
        ("N\u00b7mm", 1e-3, "N*m"), ("Nm", 1.0, "N*m"), ("N.m", 1.0, "N*m"), ("Ncm", 1e-2, "N*m"),
        ("deg", math.pi / 180, "rad"), ("rad", 1.0, "rad"), ("W", 1.0, "W"),
    ],
)
def test_units_to_si(unit, factor, si):
    got = si_factor(unit)
    assert got is not None and got[1] == si
    assert got[0] == pytest.approx(factor, rel=1e-15)


@pytest.mark.parametrize("unit", ["", "  ", "furlong", "g"])
def test_unknown_units(unit):
    assert si_factor(unit) is None


# the 16 GC5 and 10 equinus EMG labels (PROVENANCE.md), and a few other lab styles
EMG = [
    "gracilis", "semimem", "bifeml", "vasmed", "vaslat", "rf", "medgas", "latgas", "tfl", "tibant",
    "peronl", "soleus", "addmag", "gmax", "gmed", "sartorius",
    "R_Tibialis_Anterior", "R_Soleus", "R_Gastrocnemius_Medialis", "R_Gastrocnemius_Lateralis",
    "R_Vastus_Medialis", "R_Rectus_Femoris", "R_Semitendinosus", "R_Biceps_Femoris",
    "R_Gluteus_Medius", "R_Gluteus_Maximus",
    "EMG1", "Voltage.EMG_3", "RTibAnt", "LGM", "TA_R", "L SOL", "Left Vastus Lateralis",
]
NOT_EMG = [
    "Fx1", "Fy1", "Fz1", "Mx1", "My1", "Mz1", "load cell", "goniometer", "Voltage.1", "Trigger",
    "Sync", "IO", "Force.Fx1", "Accel X", "Moment.Mz2", "CoP x", "Pin 5", "Analog 12",
]


@pytest.mark.parametrize("label", EMG)
def test_emg_labels_recognised(label):
    assert looks_like_emg(label)


@pytest.mark.parametrize("label", NOT_EMG)
def test_other_labels_not_emg(label):
    assert not looks_like_emg(label)
