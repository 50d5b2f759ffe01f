"""The adaptive fuzzy sliding mode controller of Chen et al. (2019), eqs. (29), (31).

u = u_eq + u_cr with u_eq of eq. (12) and u_cr integrated from the main fuzzy unit scaled by
the auxiliary one: u_cr' = sign(B2) k3 a3 W1^T Phi1(k1 s, k2 s_dot) (eq. (29), reading R10).
"""
from __future__ import annotations

from typing import NamedTuple

from ..fuzzy import FuzzySystem
from ..fuzzy.paper_units import aux_unit, main_unit
from ..jit import njit
from ..models import ORIGIN, OperatingPoint
from . import laws
from ..errors import InputError
from .contract import check_gain, register_law
from .sliding import SlidingModeController


class AfsmcParams(NamedTuple):
    sa: laws.SlidingArrays
    ap: laws.AfsmcArrays


@register_law(AfsmcParams)
@njit(forceinline=True)
def afsmc_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """u = fin0 + u_cr(k) + u_eq (eq. (31); fin0 of the operating point), then
    u_cr(k+1) = u_cr(k) + dt u_cr'(k) (forward Euler of
    the integral in eq. (29)), held while |u| >= u_limit and the rate pushes further out
    (conditional integration); with integral action the depth integral is held likewise."""
    sa, ap = p.sa, p.ap
    s, u_eq, s_dot = laws.sliding_update(sa, y, z_ref, theta_ref, dt, ap.gains.tau_sdot, state)
    u_cr = state[laws.U_CR]
    rate = laws.fuzzy_rate(ap, sa.B2, s, s_dot, scratch)
    u = sa.op.fin + u_cr + u_eq
    if abs(u) >= ap.gains.u_limit and rate * u > 0.0:
        rate = 0.0                                   # anti-windup: hold the integral
    state[laws.U_CR] = u_cr + dt * rate
    laws.integrate_depth_error(sa, u, ap.gains.u_limit, dt, y[3] - z_ref, state)
    laws.log_sliding(info, s, u_eq, u_cr, s_dot)
    return u


class AFSMC(SlidingModeController):
    """The adaptive fuzzy SMC of eqs. (29), (31): u = fin0 + u_cr + u_eq (fin0: the fin of the
    operating point), u_cr integrated from the
    main fuzzy unit scaled by the auxiliary one. ``gains``: k1, k2, k3, a1, a2, the s_dot
    filter and the anti-windup limit (:class:`AfsmcGains`)."""

    name = "afsmc"

    def __init__(self, design, dt: float = 1e-3, gains: laws.AfsmcGains | None = None,
                 main: FuzzySystem | None = None, aux: FuzzySystem | None = None,
                 operating_point: OperatingPoint = ORIGIN):
        gains = laws.AfsmcGains() if gains is None else gains
        if not isinstance(gains, laws.AfsmcGains):
            raise InputError("<argument>", "gains", "an AfsmcGains (afsmc.control.AfsmcGains)",
                             type(gains).__name__)
        for key in ("k1", "k2", "k3", "a1", "a2", "tau_sdot", "u_limit"):
            check_gain(getattr(gains, key), f"gains.{key}", allow_inf=key == "u_limit")
        for key, unit in (("main", main), ("aux", aux)):
            if unit is not None and not isinstance(unit, FuzzySystem):
                raise InputError("<argument>", key, "a FuzzySystem", type(unit).__name__)
        self._init_sliding(design, dt, gains.u_limit, gains.tau_sdot, gains=gains,
                           main=main or main_unit(), aux=aux or aux_unit(),
                           operating_point=operating_point)
        object.__setattr__(self, "_params", AfsmcParams(
            self.sliding, laws.AfsmcArrays(self.main.arrays, self.aux.arrays, self.gains)))

    @property
    def params(self) -> AfsmcParams:
        return self._params

    @property
    def scratch_size(self) -> int:
        return laws.fuzzy_scratch_size(self.main.arrays, self.aux.arrays)

    def gains_record(self) -> dict:
        g = self.gains
        return {**super().gains_record(), **{k: getattr(g, k) for k in
                ("k1", "k2", "k3", "a1", "a2", "tau_sdot")}}

