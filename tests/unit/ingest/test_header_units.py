"""Column headers as lab software writes them -> role, SI factor and pressure reference.

Every row goes through :func:`backend.ingest.columns.read_header`, the one place a header
becomes a quantity and a unit. Expected factors are computed here from the definitions
(1 lbf = 0.45359237 kg x 9.80665 m/s2, 1 in = 0.0254 m, 1 kgf = 9.80665 N, conventional
water and mercury columns), not read back from the code.
"""

import pytest

from backend.ingest.columns import Role, read_header
from backend.ingest.errors import IngestError
from backend.ingest.parser import parse_log

from .helpers import csv_bytes

G0 = 9.80665
PSI = 0.45359237 * G0 / 0.0254**2
BAR, KPA, MPA, ATM = 1e5, 1e3, 1e6, 101325.0
KGF_CM2 = G0 / 1e-4
IN_H2O = 1000.0 * G0 * 0.0254  # conventional: 1000 kg/m3 water, standard gravity
MM_HG = 13595.1 * G0 * 1e-3
CM3_H = 1e-6 / 3600
P_IN, P_OUT, DP, RATE, TIME = Role.P_IN, Role.P_OUT, Role.DP, Role.RATE, Role.TIME
GAUGE, ABS, DIFF = "gauge", "absolute", "differential"

HEADERS = [
    # header as written, role, SI factor, reference
    ("Inlet Pressure (psi)", P_IN, PSI, None),
    ("Inlet Pressure (psig)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (PSIG)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (Psig)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (psia)", P_IN, PSI, ABS),
    ("Inlet Pressure (PSIA)", P_IN, PSI, ABS),
    ("Inlet Pressure (psi g)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (PSI G)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (psi a)", P_IN, PSI, ABS),
    ("Inlet Pressure (psi gauge)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (psi gage)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (psi abs)", P_IN, PSI, ABS),
    ("Inlet Pressure (psi abs.)", P_IN, PSI, ABS),
    ("Inlet Pressure (psi absolute)", P_IN, PSI, ABS),
    ("Inlet Pressure (psi(g))", P_IN, PSI, GAUGE),
    ("Inlet Pressure (psi(a))", P_IN, PSI, ABS),
    ("Inlet Pressure [psi(g)]", P_IN, PSI, GAUGE),
    ("Inlet Pressure (psi) (g)", P_IN, PSI, GAUGE),
    ("Inlet Pressure [psi] (a)", P_IN, PSI, ABS),
    ("Inlet Pressure (psi) gauge", P_IN, PSI, GAUGE),
    ("Inlet Pressure [psi] abs", P_IN, PSI, ABS),
    ("Inlet Pressure (psi-g)", P_IN, PSI, GAUGE),
    ("Inlet Pressure (psi_a)", P_IN, PSI, ABS),
    ("Inlet Pressure (psi, gauge)", P_IN, PSI, GAUGE),
    ("Inlet pressure gauge (psi)", P_IN, PSI, GAUGE),
    ("Absolute inlet pressure (kPa)", P_IN, KPA, ABS),
    ("P_in psig", P_IN, PSI, GAUGE),
    ("P_in psi g", P_IN, PSI, GAUGE),
    ("Inlet Pressure psi", P_IN, PSI, None),
    ("P in (bar)", P_IN, BAR, None),
    ("P_in [barg]", P_IN, BAR, GAUGE),
    ("P_in [BARG]", P_IN, BAR, GAUGE),
    ("P_in [BarG]", P_IN, BAR, GAUGE),
    ("P_in [bara]", P_IN, BAR, ABS),
    ("P_in [bar g]", P_IN, BAR, GAUGE),
    ("P_in [bar(g)]", P_IN, BAR, GAUGE),
    ("P_in [bar (a)]", P_IN, BAR, ABS),
    ("P_in (bar abs)", P_IN, BAR, ABS),
    ("P_in (mbar)", P_IN, 100.0, None),
    ("P_in (mbarg)", P_IN, 100.0, GAUGE),
    ("Pressure In (kPa)", P_IN, KPA, None),
    ("Pressure In (KPA)", P_IN, KPA, None),
    ("Pressure In (kpa)", P_IN, KPA, None),
    ("Pressure In (kPag)", P_IN, KPA, GAUGE),
    ("Pressure In (kPaa)", P_IN, KPA, ABS),
    ("Pressure In (kPa a)", P_IN, KPA, ABS),
    ("Pressure In (kPa(abs))", P_IN, KPA, ABS),
    ("Pressure In (MPa)", P_IN, MPA, None),
    ("Pressure In (MPA)", P_IN, MPA, None),
    ("Pressure In (mpa)", P_IN, MPA, None),
    ("Pressure In (MPag)", P_IN, MPA, GAUGE),
    ("Pressure In (hPa)", P_IN, 100.0, None),
    ("Pressure In (Pa)", P_IN, 1.0, None),
    ("Pressure In (atm)", P_IN, ATM, None),
    ("Pump pressure (kg/cm2)", P_IN, KGF_CM2, None),
    ("Pump pressure (kg/cm²)", P_IN, KGF_CM2, None),
    ("Pump pressure (kgf/cm2)", P_IN, KGF_CM2, None),
    ("Pump pressure (kg/cm2g)", P_IN, KGF_CM2, GAUGE),
    ("Pump pressure (kg/cm2 g)", P_IN, KGF_CM2, GAUGE),
    ("Pump pressure (ksc)", P_IN, KGF_CM2, None),
    ("Outlet Pressure (psi)", P_OUT, PSI, None),
    ("Back pressure (psig)", P_OUT, PSI, GAUGE),
    ("P_out [bara]", P_OUT, BAR, ABS),
    ("Outlet pressure, psia", P_OUT, PSI, ABS),
    ("dP (psi)", DP, PSI, None),
    ("dP (psid)", DP, PSI, DIFF),
    ("dP (PSID)", DP, PSI, DIFF),
    ("dP (inH2O)", DP, IN_H2O, None),
    ("dP (in H2O)", DP, IN_H2O, None),
    ("dP (inWC)", DP, IN_H2O, None),
    ("dP (mmHg)", DP, MM_HG, None),
    ("dP (mm Hg)", DP, MM_HG, None),
    ("Differential pressure [mbar]", DP, 100.0, None),
    ("Delta P (kPa)", DP, KPA, None),
    ("ΔP (bar)", DP, BAR, None),
    ("Pressure drop (MPa)", DP, MPA, None),
    ("Rate (cm3/h)", RATE, CM3_H, None),
    ("Rate (cm³/h)", RATE, CM3_H, None),
    ("Rate (cm^3/hr)", RATE, CM3_H, None),
    ("Rate (CM3/H)", RATE, CM3_H, None),
    ("Rate (cc/h)", RATE, CM3_H, None),
    ("Rate (cc/hr)", RATE, CM3_H, None),
    ("Flow rate (cc/min)", RATE, 1e-6 / 60, None),
    ("Flow rate (CC/MIN)", RATE, 1e-6 / 60, None),
    ("Flow rate (ml/hr)", RATE, CM3_H, None),
    ("Flow rate (mL/h)", RATE, CM3_H, None),
    ("Flow rate (ML/HR)", RATE, CM3_H, None),
    ("Flow rate (mL/min)", RATE, 1e-6 / 60, None),
    ("Flow rate (L/h)", RATE, 1e-3 / 3600, None),
    ("Flow rate (l/min)", RATE, 1e-3 / 60, None),
    ("Q [m3/s]", RATE, 1.0, None),
    ("Pump rate ml/min", RATE, 1e-6 / 60, None),
    ("Injection rate, cc/h", RATE, CM3_H, None),
    ("Time (s)", TIME, 1.0, None),
    ("Time (sec)", TIME, 1.0, None),
    ("Time (min)", TIME, 60.0, None),
    ("Time (MIN)", TIME, 60.0, None),
    ("Time (mins)", TIME, 60.0, None),
    ("Time (h)", TIME, 3600.0, None),
    ("Time (hr)", TIME, 3600.0, None),
    ("Time (Hrs)", TIME, 3600.0, None),
    ("Time (hours)", TIME, 3600.0, None),
    ("Elapsed time [d]", TIME, 86400.0, None),
    ("Time min", TIME, 60.0, None),
]


def test_the_table_is_large_enough():
    assert len(HEADERS) >= 60
    assert len({h for h, *_ in HEADERS}) == len(HEADERS)


@pytest.mark.parametrize(("text", "role", "factor", "reference"), HEADERS, ids=[h for h, *_ in HEADERS])
def test_header_spelling(text, role, factor, reference):
    header = read_header(text)
    assert header.role == role
    assert header.unit is not None
    assert header.si_factor() == pytest.approx(factor, rel=1e-9)
    assert header.reference == reference


@pytest.mark.parametrize("text", ["P in", "Inlet Pressure", "Time", "dP"])
def test_headers_without_a_unit_keep_their_name(text):
    header = read_header(text)
    assert header.unit is None and header.name == text and header.role != Role.OTHER


@pytest.mark.parametrize(("text", "unit"), [
    ("Inlet Pressure (furlong)", "furlong"),
    ("Inlet Pressure (cm3/h)", "cm3/h"),  # a unit, but not of pressure
    ("Inlet Pressure (psix)", "psix"),
    ("Rate (psi)", "psi"),
])
def test_unknown_unit_names_the_column_and_lists_the_accepted(text, unit):
    with pytest.raises(IngestError) as info:
        read_header(text).si_factor(line=4)
    err = info.value
    assert err.column == text and err.line == 4 and err.status_code == 422
    assert repr(unit) in err.message
    assert "one of:" in err.expected


def test_unknown_unit_in_an_upload_is_a_422_naming_column_and_line():
    raw = csv_bytes("Sample: x", "Time (min),Inlet Pressure (furlong),Outlet Pressure (psi)",
                    "0,1,0", "1,1,0", "2,1,0")
    with pytest.raises(IngestError) as info:
        parse_log(raw)
    err = info.value
    assert err.column == "Inlet Pressure (furlong)" and err.line == 2
    assert "psig" in err.expected and "kg/cm2" in err.expected


def test_gauge_written_as_a_separate_word_is_read_and_mixed_references_corrected():
    # The first failure: pressure columns marked gauge with a separate word.
    raw = csv_bytes(
        "Time (min),Inlet Pressure (psi g),Outlet Pressure (psi a)",
        "0,100,114.7", "2,101,114.7", "4,102,114.7",
    )
    log = parse_log(raw)
    assert [c.reference for c in log.columns] == [None, GAUGE, ABS]
    # Inlet raised by one atmosphere: dP = (100 psi g + 1 atm) - 114.7 psi a.
    assert log.p_in_pa[0] - log.p_out_pa[0] == pytest.approx(100 * PSI + ATM - 114.7 * PSI)
    assert any("gauge side raised by 1 atm" in w for w in log.warnings)
