"""The main fuzzy unit (Table 1) built with scikit-fuzzy's control API: the baseline of
``afsmc bench`` (c). Optional: needs ``pip install scikit-fuzzy``."""
from __future__ import annotations

import numpy as np

from ..fuzzy import FuzzySystem


def build_simulation(fis: FuzzySystem, points: int = 401):
    """A ControlSystemSimulation with the same term sets and rules (Mamdani, centroid: what
    scikit-fuzzy offers)."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    def variable(cls, name, terms):
        var = cls(np.linspace(*terms.universe, points), name)
        for term, (a, b, c, d) in zip(terms.names, terms.mf):
            var[term] = fuzz.trapmf(var.universe, [a, b, c, d])
        return var

    x1 = variable(ctrl.Antecedent, "x1", fis.input1)
    x2 = variable(ctrl.Antecedent, "x2", fis.input2)
    y = variable(ctrl.Consequent, "y", fis.output)
    rules = [ctrl.Rule(x1[a] & x2[b], y[fis.rules[i][j]])
             for i, a in enumerate(fis.input1.names) for j, b in enumerate(fis.input2.names)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
