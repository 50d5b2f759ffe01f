"""The ``[requirements]`` table of a scenario or campaign file, and its pass/fail verdicts.

A requirement bounds a metric from above (a metric where less is better: every one but
min_depth, min_clearance and surface_clearance, which a requirement refuses)::

    [requirements]
    failure_pct = 1.0                               # runs that did not finish ok, %
    overshoot_pct = 10.0                            # a campaign: its p95 (the default statistic)
    IAE = { max = 5.0, statistic = "median" }       # median | p95 | worst (campaigns)

A single run (``simulate``) or each controller of a comparison (``compare``) passes when its
value is at most the bound (a metric with several depth steps: its worst step; a run that
diverged has no value and fails). A campaign passes on the statistic of its summary
(``summary.csv``); the verdict is also given *at 95 % confidence*: the upper end of the
statistic's 95 % interval (Wilson for the failure rate, bootstrap for a median or p95) within
the bound. The worst value has no interval, so its verdict is the point value's.

The table is validated at the edge (:func:`parse_requirements`, called by the CLI before any
run) into frozen :class:`Requirement` objects; verdicts are computed here and only here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..analysis.metrics import METRIC_NAMES as RUN_METRICS
from ..campaign.columns import METRIC_NAMES as CAMPAIGN_METRICS
from ..errors import InputError
from ..sim.online_metrics import HIGHER_IS_BETTER

FAILURE = "failure_pct"
STATISTICS = ("median", "p95", "worst")
DEFAULT_STATISTIC = "p95"
METRICS = tuple(m for m in dict.fromkeys((*RUN_METRICS, *CAMPAIGN_METRICS))
                if m not in HIGHER_IS_BETTER)
DOCS = "docs/report.md"
#: The value of a metric the folder's command does not compute (e.g. fin_limit_pct of a run
#: without a fin limit): the requirement gets no verdict.
NOT_MEASURED = object()


@dataclass(frozen=True)
class Requirement:
    """``metric`` <= ``max``; ``statistic``: the campaign statistic it bounds (None: the
    failure rate, which has no statistic)."""

    metric: str
    max: float
    statistic: str | None

    def text(self, campaign: bool) -> str:
        """ "p95 of overshoot_pct <= 10" (campaign) or "overshoot_pct <= 10" (a run)."""
        if self.metric == FAILURE:
            return f"failure rate <= {self.max:g} %"
        head = f"{self.statistic} of {self.metric}" if campaign else self.metric
        return f"{head} <= {self.max:g}"


@dataclass(frozen=True)
class Verdict:
    """One requirement on one controller: the value compared, its 95 % upper bound (campaigns;
    None where there is none) and the verdicts."""

    requirement: Requirement
    controller: str
    value: float | None
    upper: float | None
    passed: bool | None             # None: not measured by this command
    passed_confident: bool | None
    ref: str | None = None          # where the value was read (file:key), for the page


def parse_requirements(raw, source: str) -> tuple[Requirement, ...]:
    """The file's ``[requirements]`` table (None or absent: no requirement) as frozen
    requirements, in the file's order; an InputError names the file, the key, what was
    expected and what was found."""
    if raw is None:
        return ()
    if not isinstance(raw, dict):
        raise InputError(source, "requirements", "a table of metric = bound entries "
                         f"({DOCS})", type(raw).__name__)
    return tuple(_requirement(name, value, source) for name, value in raw.items())


def _requirement(name: str, value, source: str) -> Requirement:
    key = f"requirements.{name}"
    if name in HIGHER_IS_BETTER:
        raise InputError(source, key, f"{FAILURE} or a metric where less is better: a "
                         f"requirement is an upper bound, and more {name} is better (a run "
                         "whose hull leaves the water or strikes the seabed already fails: "
                         f"bound {FAILURE})", name)
    if name != FAILURE and name not in METRICS:
        raise InputError(source, key, f"{FAILURE} or a metric ({', '.join(METRICS)})",
                         "an unknown key")
    statistic = None if name == FAILURE else DEFAULT_STATISTIC
    if isinstance(value, dict):
        unknown = sorted(set(value) - {"max", "statistic"})
        if unknown:
            raise InputError(source, f"{key}.{unknown[0]}", "max or statistic",
                             "an unknown key")
        if "max" not in value:
            raise InputError(source, f"{key}.max", "a value (required key)",
                             "nothing (missing)")
        if "statistic" in value:
            if name == FAILURE:
                raise InputError(source, f"{key}.statistic", "no statistic (the failure rate "
                                 "is one number)", repr(value["statistic"]))
            statistic = value["statistic"]
            if statistic not in STATISTICS:
                raise InputError(source, f"{key}.statistic", f"one of {', '.join(STATISTICS)}",
                                 repr(statistic))
        bound, key = value["max"], f"{key}.max"
    else:
        bound = value
    if isinstance(bound, bool) or not isinstance(bound, (int, float)) or \
            not math.isfinite(bound):
        raise InputError(source, key, "a finite number (the largest value allowed)",
                         repr(bound))
    if name == FAILURE and not 0 <= bound <= 100:
        raise InputError(source, key, "a percentage in [0, 100]", repr(bound))
    return Requirement(name, float(bound), statistic)


def judge_run(req: Requirement, controller: str, ok: bool, value: float | None,
              ref: str | None = None) -> Verdict:
    """One run: ``ok`` whether it finished without diverging or losing tracking; ``value``
    the metric (None: not defined, e.g. a diverged run; it fails; ``NOT_MEASURED``: the
    command does not compute this metric, no verdict)."""
    if req.metric == FAILURE:
        pct = 0.0 if ok else 100.0
        return Verdict(req, controller, pct, None, pct <= req.max, None)
    if value is NOT_MEASURED:
        return Verdict(req, controller, None, None, None, None)
    defined = value is not None and math.isfinite(value)
    return Verdict(req, controller, value if defined else None, None,
                   defined and value <= req.max, None, ref)


def judge_statistic(req: Requirement, controller: str, value: float | None,
                    ci_high: float | None, ref: str | None = None) -> Verdict:
    """A campaign: the statistic's ``value`` and the upper end ``ci_high`` of its 95 %
    interval (None: no interval, e.g. the worst value)."""
    defined = value is not None and math.isfinite(value)
    passed = defined and value <= req.max
    if ci_high is None or not math.isfinite(ci_high):
        confident = passed if req.statistic == "worst" else None
    else:
        confident = ci_high <= req.max
    return Verdict(req, controller, value if defined else None, ci_high, passed, confident,
                   ref)
