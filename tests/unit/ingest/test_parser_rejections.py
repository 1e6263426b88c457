"""Each rejection names where (line / column / field), what was expected, and the status code."""

import pytest

from backend.ingest.parser import parse_log

from .helpers import csv_bytes, raises_ingest


def test_empty_file():
    for raw in (b"", b"   \n\n", "\ufeff".encode("utf-8")):
        err = raises_ingest(parse_log, raw)
        assert err.status_code == 422 and err.field == "file" and "empty" in err.message


def test_garbage_binary_is_415():
    raw = bytes(range(256)) * 4
    err = raises_ingest(parse_log, raw)
    assert err.status_code == 415 and "unreadable encoding" in err.message
    assert err.to_detail()["field"] == "file"


def test_png_header_is_415():
    err = raises_ingest(parse_log, b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + b"\x00" * 50)
    assert err.status_code == 415


def test_no_time_column():
    err = raises_ingest(parse_log, csv_bytes("# c", "Inlet (psi),Outlet (psi)", "1,2", "1,2", "1,2"))
    assert err.field == "time" and err.line == 2 and err.status_code == 422
    assert "Time (min)" in err.expected and "'Inlet (psi)'" in err.expected


def test_no_pressure_column():
    err = raises_ingest(parse_log, csv_bytes("Time (s),Temperature (C)", "0,90", "1,90", "2,90"))
    assert err.field == "pressure" and err.line == 1
    assert "dP (kPa)" in err.expected


def test_outlet_alone_is_not_enough():
    err = raises_ingest(parse_log, csv_bytes("Time (s),P_out (bar)", "0,1", "1,1", "2,1"))
    assert err.field == "pressure"


def test_non_numeric_cell_names_line_and_column():
    raw = csv_bytes("Sample: x", "Time (s),P_in (bar),P_out (bar)",
                    "0,10,1", "60,10,1", "120,ten,1", "180,10,1")
    err = raises_ingest(parse_log, raw)
    assert (err.line, err.column) == (5, "P_in (bar)")
    assert "ten" in err.message and err.expected.startswith("a number")
    assert err.to_detail() == {
        "message": err.message,
        "line": 5,
        "column": "P_in (bar)",
        "expected": err.expected,
    }


@pytest.mark.parametrize("token", ["7O1", "1.2.3", "abc", "#VALUE!", "1e", "--1"])
def test_a_token_that_is_neither_number_nor_missing_marker(token):
    err = raises_ingest(parse_log, csv_bytes("Time (s);dP (bar)", "0;1", f"60;{token}", "120;1"))
    assert (err.line, err.column) == (3, "dP (bar)") and repr(token) in err.message
    assert "n/a" in err.expected and "a number" in err.expected


@pytest.mark.parametrize("token", ["inf", "-inf", "Infinity"])
def test_non_finite_value(token):
    err = raises_ingest(parse_log, csv_bytes("Time (s),dP (bar)", "0,1", f"60,{token}", "120,1"))
    assert (err.line, err.column) == (3, "dP (bar)")


def test_time_going_backwards():
    raw = csv_bytes("Time (min),dP (kPa)", "0,1", "2,1", "", "1,1", "3,1")
    err = raises_ingest(parse_log, raw)
    assert (err.line, err.column) == (5, "Time (min)") and "backwards" in err.message


def test_timestamps_going_backwards():
    raw = csv_bytes("Timestamp,dP (kPa)", "2024-03-05 10:00,1", "2024-03-05 10:02,1", "2024-03-05 10:01,1")
    err = raises_ingest(parse_log, raw)
    assert err.line == 4


def test_bad_timestamp_cell():
    raw = csv_bytes("Timestamp,dP (kPa)", "2024-03-05 10:00,1", "2024-03-05 10:02,1", "soon,1")
    err = raises_ingest(parse_log, raw)
    assert (err.line, err.column) == (4, "Timestamp") and "timestamp" in err.expected


def test_invalid_date():
    raw = csv_bytes("Date Time,dP (kPa)", "31.02.2024 10:00,1", "31.02.2024 10:02,1", "31.02.2024 10:04,1")
    err = raises_ingest(parse_log, raw)
    assert err.line == 2 and "invalid date" in err.message


def test_fewer_than_three_rows():
    err = raises_ingest(parse_log, csv_bytes("Time (s),dP (kPa)", "0,1", "1,1"))
    assert err.field == "rows" and err.line == 1 and "at least 3" in err.expected


@pytest.mark.parametrize(
    ("row", "line"),
    [("60,1,2,3,4", 3), ("60", 3)],
)
def test_ragged_rows(row, line):
    raw = csv_bytes("Time (s),P_in (bar),P_out (bar)", "0,1,0", row, "120,1,0")
    err = raises_ingest(parse_log, raw)
    assert err.line == line and err.field == "row" and err.expected == "3 cells per row"


def test_missing_unit_names_the_hint_field():
    err = raises_ingest(parse_log, csv_bytes("Time,dP (kPa)", "0,1", "1,1", "2,1"))
    assert err.field == "time_unit" and err.column == "Time" and err.line == 1


@pytest.mark.parametrize("header", ["Time (blinks)", "Time (furlongs)", "Time (psi)"])
def test_unknown_unit_in_header(header):
    # 'furlongs' and 'psi' are units, but not of time: the dimension is checked too.
    err = raises_ingest(parse_log, csv_bytes(f"{header},dP (kPa)", "0,1", "1,1", "2,1"))
    assert err.column == header and err.line == 1 and "min" in err.expected


def test_unknown_unit_hint_names_the_field():
    err = raises_ingest(parse_log, csv_bytes("Time (s),dP", "0,1", "1,1", "2,1"),
                        units={"pressure_unit": "xx"})
    assert err.field == "pressure_unit"


def test_no_header_before_data():
    err = raises_ingest(parse_log, csv_bytes("0,1", "1,1", "2,1"))
    assert err.field == "header" and err.line == 1


def test_no_table():
    err = raises_ingest(parse_log, csv_bytes("just some words", "and more words"))
    assert err.status_code == 422 and err.field == "file"
