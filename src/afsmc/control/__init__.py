"""Layer 3: controllers with explicit state (``init() -> state``, ``step() -> (u, state)``).

The laws are compiled numba functions on arrays (:mod:`afsmc.control.laws`); the classes here
are thin nouns around them for users who lift a controller into their own loop.
"""
from .controllers import AFSMC, SMC, ControllerKind, StepInfo
from .laws import AfsmcGains

__all__ = ["AFSMC", "SMC", "ControllerKind", "StepInfo", "AfsmcGains"]
