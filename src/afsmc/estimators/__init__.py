"""Layer 3 (beside the controllers): state estimators under one contract
(:mod:`afsmc.estimators.contract`).

Every estimator is a compiled step on arrays and a noun with explicit state
(``init() -> state``, ``step() -> (out, state, info)``); :func:`afsmc.sim.simulate` flies any
law on any :class:`Estimator` (``estimator=``), the navigation layer
(:mod:`afsmc.sim.navigation`) giving it the vehicle's samples.

====================  ========================================================  ==============
noun                  filter                                                    ``name``
====================  ========================================================  ==============
KalmanFilter          linear Kalman filter, depth plane + load offsets          kalman
ExtendedKalmanFilter  extended Kalman filter, nonlinear plant + load offsets    ekf
ComplementaryFilter   depth-rate complementary filter, no model (baseline)      complementary
====================  ========================================================  ==============
"""
from .complementary import ComplementaryFilter
from .contract import (EST_INFO_NAMES, OUT_NAMES, Estimator, estimator_step,
                       register_estimator)
from .ekf import ExtendedKalmanFilter
from .kalman import KalmanFilter

__all__ = ["ComplementaryFilter", "EST_INFO_NAMES", "Estimator", "ExtendedKalmanFilter",
           "KalmanFilter", "OUT_NAMES", "estimator_step", "register_estimator"]
