"""Metadata ranges, header conversion, and the user-wins merge."""

import math
from datetime import date

import pytest

from backend.ingest.errors import IngestError
from backend.ingest.metadata import ExperimentMetadata, build_metadata, metadata_from_header

BASE = {"name": "Run 7", "viscosity_pa_s": 1e-3}


def test_defaults_and_computed_pore_volume():
    meta = build_metadata({}, BASE)
    assert meta.tube_length_m == 18.3 and meta.tube_inner_diameter_m == 6.2e-3 and meta.porosity == 0.27
    # 0.27 * pi/4 * (6.2e-3)^2 * 18.3 = 1.49172e-4 m3 (149 cm3, the paper's ~150 cm3)
    assert meta.pore_volume_m3 == pytest.approx(1.49172e-4, rel=1e-5)
    assert meta.pore_volume_source == "computed"
    assert meta.area_m2 == pytest.approx(3.019e-5, rel=1e-3)
    assert build_metadata({}, {**BASE, "pore_volume_m3": 1.5e-4}).pore_volume_source == "given"


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("porosity", 1.2),
        ("porosity", 0),
        ("tube_length_m", 0.001),
        ("tube_inner_diameter_m", 2.0),
        ("temperature_c", 500),
        ("viscosity_pa_s", -1),
        ("heptane_fraction", 1.5),
        ("rate_m3_s", 0),
    ],
)
def test_range_errors_name_the_field(field, value):
    with pytest.raises(IngestError) as info:
        build_metadata({}, {**BASE, field: value})
    err = info.value
    assert err.field == field and err.status_code == 422
    assert err.message.startswith(field)
    assert err.expected and err.expected.startswith("a value")


def test_name_required_and_bounded():
    with pytest.raises(IngestError) as info:
        build_metadata({}, {"viscosity_pa_s": 1e-3})
    assert info.value.field == "name"
    with pytest.raises(IngestError) as info:
        build_metadata({}, {**BASE, "name": "x" * 201})
    assert info.value.field == "name"


def test_all_errors_listed():
    with pytest.raises(IngestError) as info:
        build_metadata({}, {**BASE, "porosity": 2, "temperature_c": 999})
    detail = info.value.to_detail()
    assert {e["field"] for e in detail["errors"]} == {"porosity", "temperature_c"}


def test_unknown_field_rejected():
    with pytest.raises(IngestError) as info:
        build_metadata({}, {**BASE, "porosty": 0.3})
    assert info.value.field == "porosty" and "unknown" in info.value.message


def test_viscosity_needed():
    with pytest.raises(IngestError) as info:
        build_metadata({}, {"name": "x", "oil_viscosity_pa_s": 1e-2})
    assert info.value.field == "viscosity_pa_s"
    assert "heptane_fraction" in info.value.message


def test_baseline_order():
    with pytest.raises(IngestError) as info:
        build_metadata({}, {**BASE, "baseline_start_s": 100, "baseline_end_s": 50})
    assert info.value.field == "baseline_end_s"


def test_blended_viscosity():
    meta = ExperimentMetadata(
        name="x", oil_viscosity_pa_s=10e-3, heptane_viscosity_pa_s=0.4e-3, heptane_fraction=0.3,
        viscosity_rule="arrhenius",
    )
    mu, rule = meta.mixture_viscosity()
    assert rule == "arrhenius" and mu == pytest.approx(
        math.exp(0.3 * math.log(0.4e-3) + 0.7 * math.log(10e-3)))
    assert build_metadata({}, BASE).mixture_viscosity() == (1e-3, "measured")


def test_metadata_from_header_converts_lab_units():
    fields = metadata_from_header(
        {
            "Sample": "Run 7",
            "Date": "05.03.2024",
            "Rate": "60 cm3/h",
            "Viscosity": "12 cP",
            "Temperature": "363.15 K",
            "Tube length": "18.3 m",
            "Tube ID": "6,2 mm",
            "Porosity": "27 %",
            "Heptane fraction": "40 wt%",
            "K0": "5 D",
            "Back pressure": "500 psi",
            "Tube length (ft)": "60",
            "Operator": "someone",
        }
    )
    assert fields["name"] == "Run 7"
    assert fields["test_date"] == date(2024, 3, 5)
    assert fields["rate_m3_s"] == pytest.approx(1.6667e-8, rel=1e-4)
    assert fields["viscosity_pa_s"] == pytest.approx(12e-3)
    assert fields["temperature_c"] == pytest.approx(90)
    assert fields["tube_inner_diameter_m"] == pytest.approx(6.2e-3)
    assert fields["porosity"] == pytest.approx(0.27)
    assert fields["heptane_fraction"] == pytest.approx(0.4) and fields["heptane_fraction_basis"] == "mass"
    assert fields["k0_m2"] == pytest.approx(5 * 9.8692e-13)
    assert fields["back_pressure_pa"] == pytest.approx(500 * 6894.757293168)
    assert fields["tube_length_m"] == pytest.approx(60 * 0.3048)  # the unit in the key
    assert "Operator" not in fields


def test_header_value_without_unit_is_rejected_with_line():
    with pytest.raises(IngestError) as info:
        metadata_from_header({"Viscosity": "12"}, {"Viscosity": 3})
    assert info.value.field == "viscosity_pa_s" and info.value.line == 3 and "cP" in info.value.expected


def test_user_wins_over_header():
    header = metadata_from_header({"Sample": "file name", "Rate": "60 cm3/h", "Viscosity": "2 cP"})
    meta = build_metadata(header, {"name": "user name", "viscosity_pa_s": 5e-3, "rate_m3_s": None})
    assert meta.name == "user name"
    assert meta.viscosity_pa_s == 5e-3
    assert meta.rate_m3_s == pytest.approx(60e-6 / 3600)  # null in the user's JSON does not erase


def test_header_error_points_at_its_line():
    header = metadata_from_header({"Sample": "x", "Porosity": "1.5", "Viscosity": "1 cP"})
    with pytest.raises(IngestError) as info:
        build_metadata(header, {}, field_lines={"porosity": 4})
    assert info.value.field == "porosity" and info.value.line == 4
