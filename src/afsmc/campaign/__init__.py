"""Layer 7: Monte Carlo campaigns (docs/campaigns.md).

The planner (:mod:`.plan`: cases, seeds, factor values), the sampler (:mod:`.chunk`: one chunk
through the compiled batch kernel), the data handler (:mod:`.store`: manifest, one Parquet
file per chunk, resume, :func:`load`), executors (:mod:`.executors`: local threads or Dask),
and the summary (:mod:`.summary`: failure rates with Wilson intervals, bootstrap intervals of
the metrics, figures).
"""
from .executors import DaskExecutor, LocalExecutor
from .plan import CampaignPlan, case_seed, load_plan, make_plan
from .runner import CampaignOutcome, run_campaign
from .spec import CampaignSpec, load_campaign, parse_campaign
from .store import load, open_existing
from .summary import wilson_interval

__all__ = ["CampaignOutcome", "CampaignPlan", "CampaignSpec", "DaskExecutor", "LocalExecutor",
           "case_seed", "load", "load_campaign", "load_plan", "make_plan", "open_existing",
           "parse_campaign", "run_campaign", "wilson_interval"]
