"""An ensemble of campaign cases, prepared once and flown under one candidate per trial.

Everything of a case that the gains cannot change (its scenario, plant parameters,
disturbance, sensors, initial state, seed and feasibility trims) is built once; a trial
only designs its controller (once per kernel group: the design reads the nominal model, not
the case's coefficient changes) and flies the batch kernel. Every trial sees the same cases
and seeds (common random numbers).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import pyarrow as pa

from ..campaign.chunk import PreparedChunk, fly_chunk, prepare_cases, with_controllers
from ..campaign.plan import CampaignPlan, set_key
from ..errors import InputError
from ..scenario import Scenario


class InvalidCandidate(Exception):
    """The candidate's design is refused (the reason is the scenario's message)."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)


@dataclass(frozen=True)
class Ensemble:
    """``cases`` of ``plan``, prepared (``prepared``); ``label`` names it in messages."""

    plan: CampaignPlan
    prepared: PreparedChunk
    label: str

    @property
    def cases(self) -> list[int]:
        return list(self.prepared.cases)

    @property
    def durations(self) -> np.ndarray:
        return np.array([sc.spec.duration for sc in self.prepared.scenarios])


def prepare_ensemble(plan: CampaignPlan, cases: Sequence[int], label: str) -> Ensemble:
    """Build the case scenarios, inputs and feasibility of ``cases`` once."""
    return Ensemble(plan, prepare_cases(plan, cases, label, controllers={}), label)


def build_candidate(plan: CampaignPlan, case: int, name: str, table: dict):
    """The controller ``name`` with the controller table ``table`` for case ``case``'s
    scenario; :class:`InvalidCandidate` (with the scenario's message) when it is refused."""
    doc = plan.case_document(case)
    tables = doc.get("controllers")
    if not isinstance(tables, dict):
        tables = doc["controllers"] = {}
    tables[name] = copy.deepcopy(table)
    own = doc.get("controller")
    own_type = own.get("type") if isinstance(own, dict) else None
    overrides = plan.overrides(case)
    for factor, sub in controller_factors(plan.spec.factor_names, name, own_type):
        set_key(doc, f"controllers.{name}.{sub}", overrides[factor], plan.source,
                f"factors.{factor}")               # the case's own value, as in the campaign
    try:
        scenario = Scenario.from_dict(doc, Path(plan.base_source).parent,
                                      f"candidate for {name}")
        return scenario.controller_named(name)[0]
    except InputError as exc:
        raise InvalidCandidate(f"{exc.key}: expected {exc.expected}; found {exc.found}"
                               ) from None


def controller_factors(factors, name: str, own_type: str | None) -> list[tuple[str, str]]:
    """(factor, key inside the controller table) of the factors that vary controller
    ``name``'s table: ``controllers.NAME.KEY``, or ``controller.KEY`` when the scenario's
    ``[controller]`` is of type ``name`` (the candidate replaces that table, so the factor
    is carried over onto it)."""
    out = []
    for f in factors:
        parts = f.split(".")
        if parts[0] == "controllers" and len(parts) > 2 and parts[1] == name:
            out.append((f, ".".join(parts[2:])))
        elif parts[0] == "controller" and len(parts) > 1 and own_type == name:
            out.append((f, ".".join(parts[1:])))
    return out


def evaluate(ensemble: Ensemble, name: str, table: dict, workers: int = 1,
             stop: np.ndarray | None = None) -> pa.Table:
    """Fly every case of ``ensemble`` under controller ``name`` with ``table``: the campaign
    table of those runs (one row per case, docs/campaigns.md)."""
    plan = ensemble.plan
    one = replace(plan, spec=plan.spec.model_copy(update={"controllers": [name]}))
    cases = ensemble.prepared.cases
    prepared = with_controllers(ensemble.prepared,
                                lambda k: {name: build_candidate(plan, cases[k], name, table)})
    return fly_chunk(one, prepared, workers, stop)
