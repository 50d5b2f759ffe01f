"""Layer 3: depth controllers under one contract (:mod:`afsmc.control.contract`).

Every law is a compiled step on arrays and a noun with explicit state
(``init() -> state``, ``step() -> (u, state, info)``) for users who lift a controller into
their own loop; :func:`afsmc.sim.simulate` accepts any :class:`Controller`.

=================  =========================================================  ==========
noun               law                                                        ``name``
=================  =========================================================  ==========
SMC                Chen et al. (2019) eqs. (11)-(14), (30)                    smc
AFSMC              Chen et al. (2019) eqs. (29), (31)                         afsmc
BoundaryLayerSMC   SMC with sat(s / phi) (Slotine & Li 1991)                  bl_smc
SuperTwistingSMC   second-order sliding mode on the same surface (Levant)     stsmc
PID                successive-loop depth autopilot (Fossen 2021)              pid
LQR, LQI           Riccati state feedback, LQI with the depth integral        lqr, lqi
ADRC               linear ADRC cascade, depth -> pitch (Gao 2003)             adrc
=================  =========================================================  ==========

A separate axis, outside that contract: :class:`HeadingAutopilot` (Fossen 2021, Eq. (16.479),
integral sliding mode on a Nomoto model with a third-order reference model;
:mod:`afsmc.control.heading`), for the 6-DOF plant :mod:`afsmc.models.sixdof`.
"""
from .adrc import ADRC
from .afsmc import AFSMC
from .bl_smc import BoundaryLayerSMC
from .contract import Controller, StepInfo, law_step, register_law, register_split
from .heading import HeadingAutopilot, HeadingParams
from .laws import AfsmcGains
from .lqr import LQI, LQR
from .pid import PID
from .smc import SMC
from .stsmc import SuperTwistingSMC

__all__ = ["ADRC", "AFSMC", "BoundaryLayerSMC", "Controller", "LQI", "LQR", "PID", "SMC",
           "StepInfo", "SuperTwistingSMC", "AfsmcGains", "law_step", "register_law",
           "register_split", "HeadingAutopilot", "HeadingParams"]
