"""The :class:`FuzzySystem` noun: two inputs, one output, a rule table as data.

Behaviour at the edges (docs/fuzzy.md): inputs are clipped into each input's universe; where
no rule fires, or an input is not finite, the output is ``fallback`` (default 0.0). The output
never is NaN and evaluation never raises inside a control loop.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from . import engine
from .membership import TermSet


class AndMethod(enum.IntEnum):
    """How the two antecedents of a rule combine."""

    PRODUCT = engine.AND_PRODUCT   # phi_j = mu_1 mu_2, the paper's eq. (27)
    MIN = engine.AND_MIN


class Defuzzifier(enum.IntEnum):
    """How rule strengths become a crisp output."""

    WEIGHTED_CENTRE = engine.DEFUZZ_WEIGHTED_CENTRE  # eqs. (27)-(28)
    CENTROID = engine.DEFUZZ_CENTROID                # Mamdani centroid (min implication, max)


@dataclass(frozen=True)
class FiredRule:
    """One rule that fired: its antecedent terms, consequent and strength.

    Attributes
    ----------
    input1, input2 : str
        The antecedent terms (of the first and the second input).
    output : str
        The consequent term.
    strength : float
        The rule's firing strength, in (0, 1].
    """

    input1: str
    input2: str
    output: str
    strength: float


@dataclass(frozen=True)
class FuzzySystem:
    """A two-input, one-output fuzzy system.

    Parameters
    ----------
    input1, input2, output : TermSet
    rules : sequence of sequences of str
        ``rules[i][j]`` is the output term for input1 term i and input2 term j (a Table 1 row
        per input1 term); ``None`` or ``""`` for no rule.
    and_method : AndMethod
    defuzzifier : Defuzzifier
    fallback : float
        Output where no rule fires (and for non-finite inputs).
    centroid_points : int
        Samples of the output universe for the centroid.
    """

    input1: TermSet
    input2: TermSet
    output: TermSet
    rules: tuple[tuple[str | None, ...], ...]
    and_method: AndMethod = AndMethod.PRODUCT
    defuzzifier: Defuzzifier = Defuzzifier.WEIGHTED_CENTRE
    fallback: float = 0.0
    centroid_points: int = 1001

    def __post_init__(self):
        rules = tuple(tuple(r) for r in self.rules)
        n1, n2 = len(self.input1.names), len(self.input2.names)
        if len(rules) != n1 or any(len(r) != n2 for r in rules):
            raise InputError("<argument>", "rules", f"a {n1} x {n2} table (input1 x input2)",
                             f"{len(rules)} rows of lengths {[len(r) for r in rules]}")
        for row in rules:
            for term in row:
                if term not in (None, "") and term not in self.output.names:
                    raise InputError("<argument>", "rules", f"output terms {self.output.names}",
                                     repr(term))
        object.__setattr__(self, "rules", rules)
        object.__setattr__(self, "and_method", AndMethod(self.and_method))
        object.__setattr__(self, "defuzzifier", Defuzzifier(self.defuzzifier))
        if not np.isfinite(self.fallback):
            raise InputError("<argument>", "fallback", "a finite number", repr(self.fallback))
        object.__setattr__(self, "_arrays", self._build_arrays())

    def _build_arrays(self) -> engine.FisArrays:
        index = {name: k for k, name in enumerate(self.output.names)}
        table = np.array([[index.get(t, -1) if t else -1 for t in row] for row in self.rules],
                         dtype=np.int64)
        grid = np.linspace(*self.output.universe, self.centroid_points)
        return engine.FisArrays(
            self.input1.mf, self.input2.mf, *self.input1.universe, *self.input2.universe,
            table, self.output.mf, self.output.centres, int(self.and_method),
            int(self.defuzzifier), grid, float(self.fallback),
            engine.is_partition(self.input1.mf, *self.input1.universe),
            engine.is_partition(self.input2.mf, *self.input2.universe),
            engine.partition_table(self.input1.mf, self.input2.mf, table,
                                   self.output.centres))

    @property
    def arrays(self) -> engine.FisArrays:
        """The array form passed to compiled code."""
        return self._arrays  # type: ignore[attr-defined]

    def __call__(self, x1, x2):
        """Evaluate at scalars or at arrays of equal shape (compiled, batched).

        Parameters
        ----------
        x1, x2 : float or array_like
            The two inputs (arrays are broadcast together); clipped into the universes.

        Returns
        -------
        float or ndarray
            The crisp output: a float for scalar inputs, else an array of the broadcast
            shape; ``fallback`` where no rule fires or an input is not finite.
        """
        if np.ndim(x1) == 0 and np.ndim(x2) == 0:
            return engine.evaluate(self.arrays, float(x1), float(x2),
                                   np.empty(engine.scratch_size(self.arrays)))
        a, b = np.broadcast_arrays(np.asarray(x1, dtype=float), np.asarray(x2, dtype=float))
        out = np.empty(a.size)
        engine.evaluate_batch(self.arrays, np.ascontiguousarray(a).ravel(),
                              np.ascontiguousarray(b).ravel(), out,
                              np.empty(engine.scratch_size(self.arrays)))
        return out.reshape(a.shape)

    def strengths(self, x1: float, x2: float) -> np.ndarray:
        """Firing strength of every rule, shape (n1, n2).

        Parameters
        ----------
        x1, x2 : float
            The two inputs.

        Returns
        -------
        ndarray (n1, n2)
            The strength of the rule of input1 term i and input2 term j at ``[i, j]``.
        """
        w = np.empty((len(self.input1.names), len(self.input2.names)))
        engine.firing_strengths(self.arrays, float(x1), float(x2), w)
        return w

    def explain(self, x1: float, x2: float) -> list[FiredRule]:
        """The rules that fire at (x1, x2), strongest first (for debugging a rule base).

        Parameters
        ----------
        x1, x2 : float
            The two inputs.

        Returns
        -------
        list of FiredRule
            The rules with a positive strength, strongest first.
        """
        w = self.strengths(x1, x2)
        fired = [FiredRule(self.input1.names[i], self.input2.names[j], self.rules[i][j],
                           float(w[i, j]))
                 for i, j in zip(*np.nonzero(w > 0))]
        return sorted(fired, key=lambda r: -r.strength)
