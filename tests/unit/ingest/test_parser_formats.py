"""Each export style parses to the right SI numbers."""

from datetime import datetime

import numpy as np
import pytest

from backend.ingest.parser import parse_log
from backend.ingest.units import PSI_PA

from .helpers import csv_bytes


def test_plain_csv_minutes_psi_with_metadata_block():
    raw = csv_bytes(
        "Sample: Run 7",
        "Rate: 60 cm3/h",
        "",
        "Time (min),Inlet Pressure (psi),Outlet Pressure (psi)",
        "0,100,50",
        "2,101.5,50",
        "# operator note",
        "4,102,50.5",
    )
    log = parse_log(raw)
    np.testing.assert_allclose(log.time_s, [0, 120, 240])
    np.testing.assert_allclose(log.p_in_pa, [689475.7293168, 101.5 * PSI_PA, 102 * PSI_PA])
    np.testing.assert_allclose(log.p_out_pa, [344737.8646584, 344737.8646584, 50.5 * PSI_PA])
    assert log.dp_pa is None and log.rate_m3_s is None
    assert log.source_line.tolist() == [5, 6, 8]
    assert log.header == {"Sample": "Run 7", "Rate": "60 cm3/h"}
    assert log.header_lines == {"Sample": 1, "Rate": 2}
    assert log.header_line == 4
    assert (log.delimiter, log.decimal_separator, log.encoding) == (",", ".", "utf-8")
    assert [c.role for c in log.columns] == ["time", "p_in", "p_out"]
    assert log.columns[1].unit == "psi" and log.columns[1].si_factor == pytest.approx(PSI_PA, rel=1e-15)
    assert log.n_rows == 3 and log.start_time is None


def test_semicolon_decimal_comma_bar_timestamps_dp():
    raw = csv_bytes(
        "Probe;Lauf 2",
        "Date Time;dP (bar);P_in [bar]",
        "05.03.2024 23:58:00;1,5;10,25",
        "06.03.2024 00:00:00;1,6;10,3",
        "06.03.2024 00:02:30;1,75;10,4",
        encoding="cp1252",
        newline="\r\n",
    )
    log = parse_log(raw)
    assert (log.delimiter, log.decimal_separator) == (";", ",")
    np.testing.assert_allclose(log.time_s, [0, 120, 270])
    np.testing.assert_allclose(log.dp_pa, [1.5e5, 1.6e5, 1.75e5])
    np.testing.assert_allclose(log.p_in_pa, [10.25e5, 10.3e5, 10.4e5])
    assert log.p_out_pa is None
    assert log.start_time == datetime(2024, 3, 5, 23, 58)
    assert log.time_kind == "datetime" and log.date_order == "DMY"


def test_tab_hours_kpa_rate_ml_min():
    raw = csv_bytes(
        "Elapsed (h)\tP_in (kPa)\tP_out (kPa)\tRate (mL/min)",
        "0\t2500\t1000\t1.0",
        "0.5\t2510.5\t1000\t1.0",
        "1.0\t2520\t1001\t1.5",
    )
    log = parse_log(raw)
    assert log.delimiter == "\t"
    np.testing.assert_allclose(log.time_s, [0, 1800, 3600])
    np.testing.assert_allclose(log.p_in_pa, [2.5e6, 2.5105e6, 2.52e6])
    np.testing.assert_allclose(log.rate_m3_s, [1e-6 / 60, 1e-6 / 60, 1.5e-6 / 60])


def test_mpa_brackets_iso_t_timestamps_bom_trailing_columns():
    raw = csv_bytes(
        "Timestamp,P_in [MPa],P_out [MPa],Q [cm3/h],Oven T [C],",
        "2024-06-01T08:30,7.5,5.0,60,90,",
        "2024-06-01T08:32,7.6,5.0,60,90,",
        "2024-06-01T08:34,7.7,5.1,60,,",
        encoding="utf-8-sig",
    )
    log = parse_log(raw)
    assert log.encoding == "utf-8-sig"
    np.testing.assert_allclose(log.time_s, [0, 120, 240])
    np.testing.assert_allclose(log.p_in_pa, [7.5e6, 7.6e6, 7.7e6])
    np.testing.assert_allclose(log.rate_m3_s, np.full(3, 60e-6 / 3600))
    assert log.start_time == datetime(2024, 6, 1, 8, 30)
    assert [c.role for c in log.columns] == ["time", "p_in", "p_out", "rate", "other"]


def test_utf16_with_bom():
    raw = csv_bytes("Time (s),dP (psi)", "0,1", "60,2", "120,3", encoding="utf-16")
    log = parse_log(raw)
    assert log.encoding == "utf-16"
    np.testing.assert_allclose(log.dp_pa, np.array([1, 2, 3]) * PSI_PA)


def test_cp1252_fallback_keeps_degree_sign():
    raw = "Temperature: 90 °C\nTime (s),dP (kPa)\n0,1\n1,2\n2,3\n".encode("cp1252")
    log = parse_log(raw)
    assert log.encoding == "cp1252"
    assert log.header["Temperature"] == "90 °C"


def test_time_of_day_crossing_midnight():
    raw = csv_bytes("Time,dP (kPa)", "23:58:00,1", "23:59:30,1", "00:01:00,1")
    log = parse_log(raw)
    np.testing.assert_allclose(log.time_s, [0, 90, 180])
    assert log.time_kind == "time_of_day" and log.start_time is None


def test_month_first_detected_when_a_day_exceeds_12():
    raw = csv_bytes("Date Time,dP (kPa)", "03/13/2024 10:00,1", "03/13/2024 10:02,1", "03/14/2024 10:02,1")
    log = parse_log(raw)
    assert log.date_order == "MDY"
    assert log.start_time == datetime(2024, 3, 13, 10, 0)
    np.testing.assert_allclose(log.time_s, [0, 120, 86520])


def test_day_first_from_forward_time_when_ambiguous():
    # read month-first, 05/04 -> 06/04 would be May 4 -> June 4 then back: only DMY moves forward
    raw = csv_bytes("Date Time,dP (kPa)", "30/03/2024 10:00,1", "05/04/2024 10:00,1", "06/04/2024 10:00,1")
    assert parse_log(raw).date_order == "DMY"


def test_date_order_hint():
    raw = csv_bytes("Date Time,dP (kPa)", "01/02/2024 10:00,1", "01/02/2024 10:02,1", "01/02/2024 10:04,1")
    log = parse_log(raw, units={"date_order": "MDY"})
    assert log.start_time == datetime(2024, 1, 2, 10, 0)


def test_separate_date_and_time_columns():
    raw = csv_bytes("Date;Time;dP (bar)", "05.03.2024;23:59;1", "06.03.2024;00:01;1", "06.03.2024;00:03;1")
    log = parse_log(raw)
    np.testing.assert_allclose(log.time_s, [0, 120, 240])
    assert log.start_time == datetime(2024, 3, 5, 23, 59)


def test_units_from_user_hints_and_file_metadata():
    raw = csv_bytes("Pressure unit: bar", "Time unit: h", "Time,P_in,P_out", "0,10,1", "1,11,1", "2,12,1")
    log = parse_log(raw)
    np.testing.assert_allclose(log.time_s, [0, 3600, 7200])
    np.testing.assert_allclose(log.p_in_pa, [10e5, 11e5, 12e5])
    assert log.columns[1].unit_source == "file"
    # the user's hint wins over the file's block; the column's own unit wins over both
    log = parse_log(raw, units={"pressure_unit": "psi"})
    np.testing.assert_allclose(log.p_in_pa, np.array([10, 11, 12]) * PSI_PA)
    assert log.columns[1].unit_source == "user"


def test_quoted_cells_and_decimal_comma_in_comma_file():
    raw = csv_bytes('"Time (s)","dP (kPa)"', '"0","1.5"', '"60","2.5"', '"120","3.5"')
    log = parse_log(raw)
    np.testing.assert_allclose(log.dp_pa, [1.5e3, 2.5e3, 3.5e3])


def test_gauge_and_absolute_ends_are_reconciled():
    raw = csv_bytes("Time (s),P_in (psig),P_out (psia)", "0,100,14.7", "1,100,14.7", "2,100,14.7")
    log = parse_log(raw)
    np.testing.assert_allclose(log.p_in_pa, 100 * PSI_PA + 101325.0)
    assert log.warnings


def test_rows_omitting_trailing_unused_cells_are_accepted():
    raw = csv_bytes("Time (s),dP (kPa),Comment", "0,1,start", "60,2", "120,3,")
    assert parse_log(raw).n_rows == 3


@pytest.mark.parametrize(
    "header",
    ["P_in [bar],P_out [bar]", "Pin (bar),Pout (bar)", "Upstream pressure (bar),Downstream pressure (bar)",
     "Injection Pressure (bar),Back Pressure (bar)"],
)
def test_inlet_outlet_header_spellings(header):
    raw = csv_bytes(f"t (s),{header}", "0,2,1", "1,2,1", "2,2,1")
    log = parse_log(raw)
    assert log.p_in_pa is not None and log.p_out_pa is not None


def test_temperature_column_named_t_is_not_time():
    raw = csv_bytes("T (C),Time (s),dP (kPa)", "90,0,1", "90,1,1", "90,2,1")
    log = parse_log(raw)
    assert log.columns[0].role == "other"
    np.testing.assert_allclose(log.time_s, [0, 1, 2])


@pytest.mark.parametrize("codec", ["utf-16-le", "utf-16-be"])
def test_utf16_without_bom(codec):
    log = parse_log(csv_bytes("Time (s),dP (psi)", "0,1", "60,2", "120,3", encoding=codec))
    assert log.encoding == codec
    np.testing.assert_allclose(log.dp_pa, np.array([1, 2, 3]) * PSI_PA)
