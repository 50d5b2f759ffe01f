"""Layer 4b: scenario files (TOML, one schema) -> validated specs -> runs and their files."""
from .._lazy import lazy_exports

__all__ = ["FeasibilityWarning", "Gains", "Scenario", "apply_gains", "load_gains",
           "load_scenario", "shipped_scenarios"]
__getattr__, __dir__ = lazy_exports(__name__, {
    "FeasibilityWarning": "build",
    "Scenario": "build",
    "Gains": "gains",
    "apply_gains": "gains",
    "load_gains": "gains",
    "load_scenario": "load",
    "shipped_scenarios": "shipped",
})
