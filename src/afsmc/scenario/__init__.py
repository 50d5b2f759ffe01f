"""Layer 4b: scenario files (TOML, one schema) -> validated specs -> runs and their files."""
from .build import FeasibilityWarning, Scenario
from .load import load_scenario, shipped_scenarios

__all__ = ["FeasibilityWarning", "Scenario", "load_scenario", "shipped_scenarios"]
