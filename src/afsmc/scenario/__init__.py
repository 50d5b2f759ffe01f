"""Layer 4b: scenario files (TOML, one schema) -> validated specs -> runs and their files."""
from .build import Scenario
from .load import load_scenario, shipped_scenarios

__all__ = ["Scenario", "load_scenario", "shipped_scenarios"]
