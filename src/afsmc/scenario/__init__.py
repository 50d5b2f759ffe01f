"""Layer 4b: scenario files (TOML, one schema) -> validated specs -> runs and their files."""
from .build import FeasibilityWarning, Scenario
from .gains import Gains, apply_gains, load_gains
from .load import load_scenario, shipped_scenarios

__all__ = ["FeasibilityWarning", "Gains", "Scenario", "apply_gains", "load_gains",
           "load_scenario", "shipped_scenarios"]
