"""Layer 1: vehicle models built from parameter sets (linear eqs. (3)-(4), uncertain eq. (5)),
the nonlinear vertical-plane REMUS (with a surge state: :mod:`.surge`) and the coupled 6-DOF REMUS 100 of Fossen (:mod:`.sixdof`)."""
from .linear import DEFAULT_SPEED, ORIGIN, LinearModel, OperatingPoint, linear_model
from .environment import Disturbance, WaveField
from .nonlinear import NonlinearModel
from .surge import SurgeModel
from .sixdof import SixDofModel, SixDofTrim, sixdof_coefficients, sixdof_trim
from .uncertainty import Uncertainty, no_uncertainty, paper_uncertainty

__all__ = ["DEFAULT_SPEED", "Disturbance", "WaveField", "NonlinearModel", "LinearModel",
           "OperatingPoint", "ORIGIN", "linear_model", "Uncertainty", "no_uncertainty",
           "paper_uncertainty", "SixDofModel", "SixDofTrim", "sixdof_coefficients",
           "sixdof_trim", "SurgeModel"]
