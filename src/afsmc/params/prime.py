"""The prime system: non-dimensional manoeuvring coefficients to this package's SI coefficients.

Healey & Lienard (1993) (the NPS AUV II) and Healey (1992) (the DSRV) publish their
coefficients non-dimensionally, in the prime system of SNAME (1950) (Fossen 2021, Appendix
D.2, "Prime system I"): lengths by the vehicle length L, speeds by the forward speed U,
forces by 1/2 rho U^2 L^2 and moments by 1/2 rho U^2 L^3. A coefficient of this package is
the dimensional one divided by the powers of U it multiplies (``Z_uw`` multiplies U w), so the
speed drops out and each rule is a power of L:

=================================  ==========================  =====================
this package                       prime coefficient            SI = prime x
=================================  ==========================  =====================
mass m                             m'                           1/2 rho L^3
I_yy                               I_y'                         1/2 rho L^5
Z_wdot                             Z'_wdot                      1/2 rho L^3
Z_qdot, M_wdot                     Z'_qdot, M'_wdot             1/2 rho L^4
M_qdot                             M'_qdot                      1/2 rho L^5
Z_uw (multiplies U w)              Z'_w                         1/2 rho L^2
Z_uq (U q), M_uw (U w)             Z'_q, M'_w                   1/2 rho L^3
M_uq (U q)                         M'_q                         1/2 rho L^4
Z_uu_ds (U^2 ds)                   Z'_ds                        1/2 rho L^2
M_uu_ds (U^2 ds)                   M'_ds                        1/2 rho L^3
restoring moment M_theta (N m)     M'_theta U^2                 1/2 rho L^3
=================================  ==========================  =====================

e.g. the NPS AUV II's Z'_w = -0.30 at rho = 1025 kg/m^3, L = 5.3 m is Z_uw = -0.30 x 1/2 x
1025 x 5.3^2 = -4318.8 kg/m. The shipped ``npsauv2`` and ``dsrv`` sets hold the results as
plain numbers (each source string gives the prime value it came from); this module is the
rule they were computed by, and the test that checks them.
"""
from __future__ import annotations

from ..errors import InputError

#: The power of L in the factor 1/2 rho L^n of each coefficient (table above).
PRIME_POWER: dict[str, int] = {
    "mass": 3, "I_yy": 5, "Z_wdot": 3, "Z_qdot": 4, "M_wdot": 4, "M_qdot": 5,
    "Z_uw": 2, "Z_uq": 3, "M_uw": 3, "M_uq": 4, "Z_uu_ds": 2, "M_uu_ds": 3,
}


def prime_factor(name: str, rho: float, length: float) -> float:
    """The factor 1/2 rho L^n that turns the prime coefficient of ``name`` into SI units.

    Parameters
    ----------
    name : str
        A coefficient of :data:`PRIME_POWER` (this package's name, e.g. ``"Z_uw"``).
    rho : float
        Water density, kg/m^3.
    length : float
        Vehicle length L, m.

    Returns
    -------
    float
        1/2 rho L^n, n = PRIME_POWER[name].
    """
    if name not in PRIME_POWER:
        raise InputError("<argument>", "name", f"one of {', '.join(PRIME_POWER)}", repr(name))
    return 0.5 * rho * length ** PRIME_POWER[name]


def prime_to_si(name: str, value: float, rho: float, length: float) -> float:
    """The SI value of the prime coefficient ``value`` of ``name`` (module docstring).

    Parameters
    ----------
    name : str
        This package's coefficient name (a key of :data:`PRIME_POWER`).
    value : float
        The non-dimensional (prime) value, e.g. Z'_w = -0.30.
    rho : float
        Water density, kg/m^3.
    length : float
        Vehicle length L, m.

    Returns
    -------
    float
        value x 1/2 rho L^n, in the unit of the package's coefficient.
    """
    return value * prime_factor(name, rho, length)
