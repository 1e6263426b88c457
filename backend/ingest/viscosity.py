"""Oil / n-heptane mixture viscosity by the Refutas or Arrhenius blending rule.

Refutas blends the viscosity blending number ``VBN = 14.534 ln ln(nu + 0.8) + 10.975`` (nu in
cSt) on mass fractions, so dynamic viscosities are turned into kinematic ones with the
densities, and the blend back with the ideal-mixing density ``1/rho = w_o/rho_o + w_h/rho_h``.
It needs every kinematic viscosity above 0.2 cSt (``ln ln`` must exist).
Arrhenius is ``ln mu = x_o ln mu_o + x_h ln mu_h`` on the fraction as given (volume or mass,
whichever the metadata says).
"""

from __future__ import annotations

import math

from backend.ingest.errors import IngestError

REFUTAS = "refutas"
ARRHENIUS = "arrhenius"
MEASURED = "measured"

#: Defaults when no density is given: n-heptane at 20 C, and a 20 API crude at 15.6 C.
HEPTANE_DENSITY_KG_M3 = 684.0
OIL_DENSITY_KG_M3 = 934.0


def vbn(nu_cst: float) -> float:
    """Refutas viscosity blending number of a kinematic viscosity in cSt."""
    return 14.534 * math.log(math.log(nu_cst + 0.8)) + 10.975


def nu_from_vbn(v: float) -> float:
    """Kinematic viscosity in cSt from a Refutas blending number."""
    return math.exp(math.exp((v - 10.975) / 14.534)) - 0.8


def mass_fraction(volume_fraction: float, rho_heptane: float, rho_oil: float) -> float:
    """Heptane mass fraction from its volume fraction (ideal mixing)."""
    m_h = volume_fraction * rho_heptane
    return m_h / (m_h + (1.0 - volume_fraction) * rho_oil)


def volume_fraction(mass_frac: float, rho_heptane: float, rho_oil: float) -> float:
    """Heptane volume fraction from its mass fraction (ideal mixing)."""
    v_h = mass_frac / rho_heptane
    return v_h / (v_h + (1.0 - mass_frac) / rho_oil)


def refutas(
    mu_oil_pa_s: float,
    mu_heptane_pa_s: float,
    heptane_mass_fraction: float,
    rho_oil: float = OIL_DENSITY_KG_M3,
    rho_heptane: float = HEPTANE_DENSITY_KG_M3,
) -> float:
    """Mixture dynamic viscosity (Pa s) by Refutas, blended on the heptane mass fraction."""
    nu_oil = mu_oil_pa_s / rho_oil * 1e6
    nu_hep = mu_heptane_pa_s / rho_heptane * 1e6
    for name, nu in (("oil_viscosity_pa_s", nu_oil), ("heptane_viscosity_pa_s", nu_hep)):
        if nu <= 0.2:
            raise IngestError(
                f"kinematic viscosity {nu:.3g} cSt is outside the Refutas rule's range",
                field=name,
                expected="a kinematic viscosity above 0.2 cSt, or viscosity_rule 'arrhenius'",
            )
    w = heptane_mass_fraction
    blend = w * vbn(nu_hep) + (1.0 - w) * vbn(nu_oil)
    rho_mix = 1.0 / (w / rho_heptane + (1.0 - w) / rho_oil)
    return nu_from_vbn(blend) * 1e-6 * rho_mix


def arrhenius(mu_oil_pa_s: float, mu_heptane_pa_s: float, heptane_fraction: float) -> float:
    """Mixture viscosity (Pa s) by Arrhenius: ln mu = x ln mu_h + (1 - x) ln mu_o."""
    x = heptane_fraction
    return math.exp(x * math.log(mu_heptane_pa_s) + (1.0 - x) * math.log(mu_oil_pa_s))


def blend(
    mu_oil_pa_s: float,
    mu_heptane_pa_s: float,
    heptane_fraction: float,
    *,
    basis: str = "volume",
    rule: str = REFUTAS,
    rho_oil: float = OIL_DENSITY_KG_M3,
    rho_heptane: float = HEPTANE_DENSITY_KG_M3,
) -> tuple[float, str]:
    """(mixture viscosity in Pa s, rule name) for a heptane fraction on a ``volume`` or ``mass`` basis."""
    if rule == REFUTAS:
        w = heptane_fraction if basis == "mass" else mass_fraction(heptane_fraction, rho_heptane, rho_oil)
        return refutas(mu_oil_pa_s, mu_heptane_pa_s, w, rho_oil, rho_heptane), REFUTAS
    if rule == ARRHENIUS:
        return arrhenius(mu_oil_pa_s, mu_heptane_pa_s, heptane_fraction), ARRHENIUS
    raise IngestError(f"unknown viscosity rule {rule!r}", field="viscosity_rule",
                      expected="'refutas' or 'arrhenius'")
