"""Unit tokens to SI, checked against hand-computed values."""

import pytest

from backend.ingest.errors import IngestError
from backend.ingest.units import pressure_reference, to_celsius, unit_factor


@pytest.mark.parametrize(
    ("token", "pa"),
    [
        ("psi", 6894.757293168),
        ("PSIA", 6894.757293168),
        ("psig", 6894.757293168),
        ("kPa", 1e3),
        ("bar", 1e5),
        ("MPa", 1e6),
        ("Pa", 1.0),
        ("atm", 101325.0),
    ],
)
def test_pressure(token, pa):
    assert unit_factor("pressure", token) == pytest.approx(pa, rel=1e-12)


def test_one_psi_is_6894_757_pa():
    assert unit_factor("pressure", "psi") == pytest.approx(6894.757, abs=1e-3)


@pytest.mark.parametrize(("token", "s"),
                         [("s", 1), ("sec", 1), ("min", 60), ("h", 3600), ("hr", 3600), (" Min ", 60)])
def test_time(token, s):
    assert unit_factor("time", token) == s


@pytest.mark.parametrize(
    ("token", "m3_s"),
    [
        ("cm3/h", 1e-6 / 3600),
        ("cc/h", 1e-6 / 3600),
        ("mL/h", 1e-6 / 3600),
        ("cm^3/hr", 1e-6 / 3600),
        ("cm³/h", 1e-6 / 3600),
        ("mL/min", 1e-6 / 60),
        ("cm3/min", 1e-6 / 60),
        ("m3/s", 1.0),
    ],
)
def test_rate(token, m3_s):
    assert unit_factor("rate", token) == pytest.approx(m3_s, rel=1e-12)


def test_sixty_cm3_per_hour():
    # 60 cm3/h = 60e-6 m3 / 3600 s = 1.6667e-8 m3/s
    assert 60 * unit_factor("rate", "cm3/h") == pytest.approx(1.6667e-8, rel=1e-4)


@pytest.mark.parametrize(("token", "pa_s"),
                         [("cP", 1e-3), ("mPa s", 1e-3), ("mPa.s", 1e-3), ("mPa·s", 1e-3), ("Pa s", 1.0)])
def test_viscosity(token, pa_s):
    assert unit_factor("viscosity", token) == pa_s


@pytest.mark.parametrize(("token", "m"),
                         [("m", 1), ("cm", 0.01), ("mm", 1e-3), ("in", 0.0254), ("ft", 0.3048)])
def test_length(token, m):
    assert unit_factor("length", token) == pytest.approx(m)


def test_permeability_darcy():
    assert unit_factor("permeability", "D") == 9.8692e-13
    assert unit_factor("permeability", "mD") == pytest.approx(9.8692e-16)


def test_temperature_to_celsius():
    assert to_celsius(90, "C") == 90
    assert to_celsius(363.15, "K") == pytest.approx(90)
    assert to_celsius(194, "F") == pytest.approx(90)
    assert to_celsius(90, "°C") == 90


def test_gauge_absolute():
    assert pressure_reference("psig") == "gauge"
    assert pressure_reference("psia") == "absolute"
    assert pressure_reference("psi") is None


def test_unknown_unit_names_column_and_lists_accepted():
    with pytest.raises(IngestError) as info:
        unit_factor("pressure", "furlong", column="P_in (furlong)")
    err = info.value
    assert err.column == "P_in (furlong)"
    assert "psi" in err.expected and "MPa" in err.expected
    assert err.status_code == 422
