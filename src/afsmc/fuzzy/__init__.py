"""Layer 2: a small compiled fuzzy inference engine (eqs. (26)-(28)) usable on its own."""
from .membership import TermSet, trapezoid
from .system import AndMethod, Defuzzifier, FiredRule, FuzzySystem

__all__ = ["TermSet", "trapezoid", "AndMethod", "Defuzzifier", "FiredRule", "FuzzySystem"]
