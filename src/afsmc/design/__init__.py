"""Layer 2: pure design functions. Each returns its diagnostics (poles, residuals)."""
from .integral import augment_with_integral
from .regular_form import RegularForm, paper_transform, qr_transform, regular_form
from .smc import SMCDesign, smc_design, solve_riccati
from .surface import SlidingSurface, sliding_surface

__all__ = ["augment_with_integral", "RegularForm", "paper_transform", "qr_transform", "regular_form", "SlidingSurface",
           "sliding_surface", "SMCDesign", "smc_design", "solve_riccati"]
