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
from .contract import check_gain, register_law, register_split
from .sliding import SlidingModeController


class AfsmcParams(NamedTuple):
    sa: laws.SlidingArrays
    ap: laws.AfsmcArrays


@njit(forceinline=True)
def afsmc_command(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """The command of :func:`afsmc_step`: u = fin0 + u_cr(k) + u_eq (eq. (31); fin0 of the
    operating point) from the sliding variable and the filtered s_dot (which it keeps in
    ``state``: S_PREV, S_DOT) and the u_cr integrated up to this sample; with integral
    action the depth integral is advanced, held while |u| >= u_limit."""
    sa, ap = p.sa, p.ap
    s, u_eq, s_dot = laws.sliding_update(sa, y, z_ref, theta_ref, dt, ap.gains.tau_sdot, state)
    u_cr = state[laws.U_CR]
    u = sa.op.fin + u_cr + u_eq
    laws.integrate_depth_error(sa, u, ap.gains.u_limit, dt, y[3] - z_ref, state)
    laws.log_sliding(info, s, u_eq, u_cr, s_dot)
    return u


@njit(forceinline=True)
def afsmc_update(p, u, dt, state, scratch):
    """The update of :func:`afsmc_step`, after the command u: u_cr(k+1) = u_cr(k) + dt
    u_cr'(k) (forward Euler of the integral in eq. (29)), u_cr' from the fuzzy units at
    the sample's s and s_dot (as the command left them in ``state``), held while
    |u| >= u_limit and the rate pushes further out (conditional integration). u does not
    depend on it: u_cr'(k) enters the command from the next sample on."""
    sa, ap = p.sa, p.ap
    rate = laws.fuzzy_rate(ap, sa.B2, state[laws.S_PREV], state[laws.S_DOT], scratch)
    if abs(u) >= ap.gains.u_limit and rate * u > 0.0:
        rate = 0.0                                   # anti-windup: hold the integral
    state[laws.U_CR] += dt * rate


@register_law(AfsmcParams)
@njit(forceinline=True)
def afsmc_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """u = fin0 + u_cr(k) + u_eq (eq. (31)), then u_cr(k+1) = u_cr(k) + dt u_cr'(k)
    (eq. (29)): :func:`afsmc_command`, then :func:`afsmc_update` (registered as the law's
    split step, :func:`afsmc.control.contract.register_split`)."""
    u = afsmc_command(p, y, z_ref, theta_ref, dt, state, info, scratch)
    afsmc_update(p, u, dt, state, scratch)
    return u


register_split(AfsmcParams, afsmc_command, afsmc_update)


class AFSMC(SlidingModeController):
    """The adaptive fuzzy SMC of eqs. (29), (31): u = fin0 + u_cr + u_eq (fin0: the fin of the
    operating point), u_cr integrated from the
    main fuzzy unit scaled by the auxiliary one. ``gains``: k1, k2, k3, a1, a2, the s_dot
    filter and the anti-windup limit (:class:`AfsmcGains`).

    Parameters
    ----------
    design : SMCDesign
        The sliding design (:func:`afsmc.design.smc_design`): surface, K, L, P and B2.
    dt : float
        Controller period, s (> 0).
    gains : AfsmcGains, optional
        The fuzzy units' scalings, the s_dot filter and the anti-windup limit; default the
        paper's (:class:`AfsmcGains`).
    main, aux : FuzzySystem, optional
        The main and auxiliary fuzzy units; default Tables 1 and 2
        (:mod:`afsmc.fuzzy.paper_units`).
    operating_point : OperatingPoint
        The equilibrium the design model was taken about (ORIGIN for eq. (4)).
    """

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
        """The law's gains as plain numbers (for reports).

        Returns
        -------
        dict
            The sliding design's record (:meth:`SlidingModeController.gains_record`) with
            k1, k2, k3, a1, a2 and tau_sdot.
        """
        g = self.gains
        return {**super().gains_record(), **{k: getattr(g, k) for k in
                ("k1", "k2", "k3", "a1", "a2", "tau_sdot")}}

