"""Layer 7b: gain tuning on campaigns (Optuna), an equal budget for every controller, checked
on held-out cases (docs/tuning.md). Above :mod:`afsmc.campaign`, below the CLI."""
from .._lazy import lazy_exports

__all__ = ["DEFAULT_SPACES", "Param", "Score", "TuningSetup", "TuningSpec", "load_setup",
           "parse_tuning", "risk", "run_tuning", "score", "search_space"]
__getattr__, __dir__ = lazy_exports(__name__, {
    "Score": "objective",
    "risk": "objective",
    "score": "objective",
    "TuningSetup": "runner",
    "load_setup": "runner",
    "run_tuning": "runner",
    "DEFAULT_SPACES": "space",
    "Param": "space",
    "search_space": "space",
    "TuningSpec": "spec",
    "parse_tuning": "spec",
})
