"""The metric columns of a campaign's table: names, units, and which are the kernel's online
metrics under another name. Their own module, without pyarrow or scipy, so that a report of a
run or of the paper can name them without importing the campaign machinery."""
from __future__ import annotations

#: Metric columns, in order, with their unit (docs/campaigns.md).
METRICS = (("IAE", "m s"), ("ISE", "m^2 s"), ("rms_depth_error", "m"),
           ("steady_state_error", "m"), ("settling_time", "s"), ("overshoot_pct", "%"),
           ("peak_fin", "rad"), ("fin_total_variation", "rad"), ("rms_fin", "rad"),
           ("rms_fin_rate", "rad/s"), ("fin_limit_pct", "%"), ("fin_reversal_rate", "1/s"),
           ("E_z", "m^2"), ("E_u", "rad^2"), ("E_s", "(s)^2"), ("ISE_w", "m^2/s"),
           ("ISE_q", "rad^2/s"), ("ISE_theta", "rad^2 s"), ("ISU", "rad^2 s"),
           ("min_depth", "m"), ("max_depth", "m"), ("surface_time", "s"),
           ("surface_clearance", "m"), ("min_clearance", "m"), ("peak_depth_error", "m"), ("pitch_rms", "rad"))
METRIC_NAMES = tuple(m for m, _ in METRICS)
#: Campaign columns that are an online metric of the kernel (afsmc.sim.online_metrics) under
#: another name (as in ``metrics.json`` of ``afsmc simulate``).
ONLINE_NAMES = {"peak_fin": "max_abs_u", "fin_total_variation": "total_variation_u",
                "rms_fin": "rms_u", "rms_fin_rate": "rms_u_rate",
                "fin_reversal_rate": "reversals_per_s"}
