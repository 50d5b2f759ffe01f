"""Layer 7: Monte Carlo campaigns (docs/campaigns.md).

The planner (:mod:`.plan`: cases, seeds, factor values), the sampler (:mod:`.chunk`: one chunk
through the compiled batch kernel), the data handler (:mod:`.store`: manifest, one Parquet
file per chunk, resume, :func:`load`), executors (:mod:`.executors`: local threads or Dask),
the summary (:mod:`.summary`: failure rates with Wilson intervals, bootstrap intervals of
the metrics, figures), the paired comparisons of controllers on the same cases
(:mod:`.paired`: Wilcoxon and McNemar tests with Holm's correction),
:mod:`.conditional` (where each controller wins: the metrics per bin of the factors,
paired winners) and what matters (:mod:`.sensitivity`: Sobol' indices of the metrics).
"""
from .._lazy import lazy_exports

__all__ = ["CampaignOutcome", "CampaignPlan", "CampaignSpec", "DaskExecutor", "LocalExecutor",
           "best_by_metric", "case_seed", "conditional_2d", "conditional_table",
           "failure_ranking_note", "holm", "load", "load_campaign", "load_plan", "make_plan",
           "mcnemar_exact", "open_existing", "paired_markdown", "paired_rows",
           "parse_campaign", "run_campaign", "sensitivity_markdown", "sensitivity_rows",
           "wilson_interval", "write_conditional", "write_paired_csv",
           "write_sensitivity_csv"]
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
    "best_by_metric": "paired",
    "holm": "paired",
    "mcnemar_exact": "paired",
    "paired_markdown": "paired",
    "paired_rows": "paired",
    "write_paired_csv": "paired",
    "conditional_table": "conditional",
    "conditional_2d": "conditional",
    "write_conditional": "conditional",
})
