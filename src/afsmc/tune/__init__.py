"""Layer 7b: gain tuning on campaigns (Optuna), an equal budget for every controller, checked
on held-out cases (docs/tuning.md). Above :mod:`afsmc.campaign`, below the CLI."""
from .objective import Score, risk, score
from .runner import TuningSetup, load_setup, run_tuning
from .space import DEFAULT_SPACES, Param, search_space
from .spec import TuningSpec, parse_tuning

__all__ = ["DEFAULT_SPACES", "Param", "Score", "TuningSetup", "TuningSpec", "load_setup",
           "parse_tuning", "risk", "run_tuning", "score", "search_space"]
