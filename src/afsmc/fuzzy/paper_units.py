"""The paper's two fuzzy units: Table 1 (main) and Table 2 completed (auxiliary).

Breakpoints from "Simulation results"; readings R9-R11 in docs/paper-reading.md.
"""
from __future__ import annotations

from .membership import TermSet
from .system import AndMethod, Defuzzifier, FuzzySystem

SEVEN = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")

#: Table 1. Rows: k1 s (NB..PB); columns: k2 s_dot (NB..PB); entries: u_cr'/k3.
TABLE1 = (
    ("PB", "PB", "PB", "PB", "PM", "PS", "ZE"),
    ("PB", "PB", "PB", "PM", "PS", "ZE", "NS"),
    ("PB", "PB", "PM", "PS", "ZE", "NS", "NM"),
    ("PB", "PM", "PS", "ZE", "NS", "NM", "NB"),
    ("PM", "PS", "ZE", "NS", "NM", "NB", "NB"),
    ("PS", "ZE", "NS", "NM", "NB", "NB", "NB"),
    ("ZE", "NS", "NM", "NB", "NB", "NB", "NB"),
)

#: Table 2. Rows: a1 s (NB..PB); columns: a2 s_dot (NE, ZE, PE); entries: a3. The paper prints
#: rows NB, NM, NS; rows ZE..PB are completed by the symmetry (s, s_dot) -> (-s, -s_dot)
#: and a small gain on the surface (reading R10).
TABLE2 = (
    ("PB", "PB", "PB"),
    ("PB", "PB", "PB"),
    ("PB", "PB", "PM"),
    ("PM", "PS", "PM"),
    ("PM", "PB", "PB"),
    ("PB", "PB", "PB"),
    ("PB", "PB", "PB"),
)
TABLE2_PRINTED_ROWS = 3

MAIN_INPUT_BREAKPOINTS = (-2, -0.5, -0.33, -0.08, 0, 0.08, 0.33, 0.5, 2)
MAIN_OUTPUT_TRIANGLES = ((-2.4, -2, -1.67), (-2, -1.67, -1.33), (-1.67, -1.33, -0.01),
                         (-0.01, 0, 0.01), (0.01, 1.33, 1.67), (1.33, 1.67, 2), (1.67, 2, 2.4))
AUX_S_PEAKS = (-5, -1, -0.5, 0, 0.5, 1, 5)
AUX_SDOT_BREAKPOINTS = (-5, -1, 0, 1, 5)
AUX_OUTPUT_TRIANGLES = ((0.0, 1 / 3, 2 / 3), (1 / 3, 2 / 3, 1.0), (2 / 3, 1.0, 4 / 3))


def main_unit(and_method=AndMethod.PRODUCT,
              defuzzifier=Defuzzifier.WEIGHTED_CENTRE) -> FuzzySystem:
    """Main unit: inputs k1 s and k2 s_dot, output u_cr'/k3 (Table 1, Figure 3)."""
    inputs = TermSet.from_breakpoints(SEVEN, MAIN_INPUT_BREAKPOINTS)
    output = TermSet.from_triangles(SEVEN, MAIN_OUTPUT_TRIANGLES)
    return FuzzySystem(inputs, inputs, output, TABLE1, and_method, defuzzifier)


def aux_unit(and_method=AndMethod.PRODUCT,
             defuzzifier=Defuzzifier.WEIGHTED_CENTRE) -> FuzzySystem:
    """Auxiliary unit: inputs a1 s and a2 s_dot, output the scale fraction a3 (Table 2,
    Figure 4)."""
    p = AUX_S_PEAKS
    s_terms = TermSet.from_breakpoints(SEVEN, (p[0], *p, p[-1]))
    sdot_terms = TermSet.from_breakpoints(("NE", "ZE", "PE"), AUX_SDOT_BREAKPOINTS)
    output = TermSet.from_triangles(("PS", "PM", "PB"), AUX_OUTPUT_TRIANGLES)
    return FuzzySystem(s_terms, sdot_terms, output, TABLE2, and_method, defuzzifier)
