"""Layer 2: pure design functions. Each returns its diagnostics (poles, residuals)."""
from .adrc import ADRCDesign, adrc_design
from .integral import augment_with_integral
from .kalman import (KalmanDesign, KalmanNoise, kalman_design, sequential_update,
                     steady_gain_by_iteration)
from .lqr import LQRDesign, lqr_design
from .pid import PIDDesign, pid_design
from .regular_form import RegularForm, paper_transform, qr_transform, regular_form
from .smc import SMCDesign, smc_design, solve_riccati
from .super_twisting import SuperTwistingGains, super_twisting_gains
from .surface import SlidingSurface, sliding_surface
from .trim import NoTrimError, Trim, linearize, trim
from .surge_trim import SurgeTrim, steady_speed, surge_trim

__all__ = ["ADRCDesign", "adrc_design", "augment_with_integral", "KalmanDesign",
           "KalmanNoise", "kalman_design", "sequential_update", "steady_gain_by_iteration",
           "LQRDesign", "lqr_design",
           "PIDDesign", "pid_design", "RegularForm", "paper_transform", "qr_transform",
           "regular_form", "SlidingSurface", "sliding_surface", "SMCDesign", "smc_design",
           "solve_riccati", "SuperTwistingGains", "super_twisting_gains", "NoTrimError", "Trim",
           "linearize", "trim", "SurgeTrim", "steady_speed", "surge_trim"]
