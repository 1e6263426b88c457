"""Refutas and Arrhenius blending against hand calculations."""

import math

import pytest

from backend.ingest.errors import IngestError
from backend.ingest.viscosity import arrhenius, blend, mass_fraction, refutas, volume_fraction


def test_arrhenius_exact():
    # ln mu = 0.3 ln(0.4e-3) + 0.7 ln(10e-3) -> mu = 0.4e-3^0.3 * 10e-3^0.7 = 3.80731e-3 Pa s
    assert arrhenius(10e-3, 0.4e-3, 0.3) == pytest.approx(0.4e-3**0.3 * 10e-3**0.7, rel=1e-12)
    assert arrhenius(10e-3, 0.4e-3, 0.3) == pytest.approx(3.80731e-3, rel=1e-5)


def test_refutas_hand_calculation():
    # oil 10 cP at 900 kg/m3 -> 11.1111 cSt; VBN = 14.534 ln ln(11.9111) + 10.975 = 24.1608
    # heptane 0.4 cP at 684 kg/m3 -> 0.58480 cSt; VBN = 14.534 ln ln(1.38480) + 10.975 = -5.3355
    # mass fraction 0.3: VBN = 0.3 (-5.3355) + 0.7 (24.1608) = 15.3119
    # nu = exp(exp((15.3119 - 10.975) / 14.534)) - 0.8 = 3.04855 cSt
    # rho = 1 / (0.3/684 + 0.7/900) = 822.115 kg/m3 -> mu = 3.04855e-6 * 822.115 = 2.50626e-3 Pa s
    mu = refutas(10e-3, 0.4e-3, 0.3, rho_oil=900.0, rho_heptane=684.0)
    assert mu == pytest.approx(2.50626e-3, rel=1e-5)


def test_refutas_pure_components_round_trip():
    assert refutas(10e-3, 0.4e-3, 0.0, 900, 684) == pytest.approx(10e-3, rel=1e-12)
    assert refutas(10e-3, 0.4e-3, 1.0, 900, 684) == pytest.approx(0.4e-3, rel=1e-12)


def test_fractions_round_trip():
    w = mass_fraction(0.4, 684, 934)
    assert w == pytest.approx(0.4 * 684 / (0.4 * 684 + 0.6 * 934))
    assert volume_fraction(w, 684, 934) == pytest.approx(0.4)


def test_blend_reports_rule_and_converts_volume_fraction():
    mu, rule = blend(10e-3, 0.4e-3, 0.4, basis="volume", rule="refutas", rho_oil=900, rho_heptane=684)
    assert rule == "refutas"
    assert mu == pytest.approx(refutas(10e-3, 0.4e-3, mass_fraction(0.4, 684, 900), 900, 684))
    mu, rule = blend(10e-3, 0.4e-3, 0.4, rule="arrhenius")
    assert rule == "arrhenius" and mu == pytest.approx(
        math.exp(0.4 * math.log(0.4e-3) + 0.6 * math.log(10e-3)))


def test_refutas_out_of_range():
    with pytest.raises(IngestError) as info:
        refutas(10e-3, 0.1e-3, 0.5)  # 0.1 cP / 684 kg/m3 = 0.146 cSt < 0.2 cSt
    assert info.value.field == "heptane_viscosity_pa_s"
