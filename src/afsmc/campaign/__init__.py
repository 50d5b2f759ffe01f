"""Layer 7: Monte Carlo campaigns (docs/campaigns.md).

The planner (:mod:`.plan`: cases, seeds, factor values), the sampler (:mod:`.chunk`: one chunk
through the compiled batch kernel), the data handler (:mod:`.store`: manifest, one Parquet
file per chunk, resume, :func:`load`), executors (:mod:`.executors`: local threads or Dask),
the summary (:mod:`.summary`: failure rates with Wilson intervals, bootstrap intervals of
the metrics, figures) and what matters (:mod:`.sensitivity`: Sobol' indices of the metrics).
"""
from .._lazy import lazy_exports

__all__ = ["CampaignOutcome", "CampaignPlan", "CampaignSpec", "DaskExecutor", "LocalExecutor",
           "case_seed", "load", "load_campaign", "load_plan", "make_plan", "open_existing",
           "failure_ranking_note", "parse_campaign", "run_campaign", "sensitivity_markdown",
           "sensitivity_rows", "wilson_interval", "write_sensitivity_csv"]
__getattr__, __dir__ = lazy_exports(__name__, {
    "DaskExecutor": "executors",
    "LocalExecutor": "executors",
    "CampaignPlan": "plan",
    "case_seed": "plan",
    "load_plan": "plan",
    "make_plan": "plan",
    "CampaignOutcome": "runner",
    "run_campaign": "runner",
    "failure_ranking_note": "sensitivity",
    "sensitivity_markdown": "sensitivity",
    "sensitivity_rows": "sensitivity",
    "write_sensitivity_csv": "sensitivity",
    "CampaignSpec": "spec",
    "load_campaign": "spec",
    "parse_campaign": "spec",
    "load": "store",
    "open_existing": "store",
    "wilson_interval": "summary",
})
