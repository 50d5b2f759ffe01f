"""Golden results: what the shipped scenarios and a few lockstep batches give, as data.

``compute()`` flies every shipped scenario (its own controller, and every controller of the
family on it, as ``afsmc compare`` does) and four batches that take the lockstep kernel
(parametric spread, sensor noise, waves, rate-limited lagged fins, a step mission, divergence
and tracking limits), and returns their statuses, times and online metrics. The test
(``tests/test_golden.py``) compares them with ``tests/data/golden/results.json``, written by

    python tests/golden.py --write        # after a change that is meant to move the numbers

so that "the same numbers" is a test, not a claim in a commit message. The comparison is
exact, to the bit (JSON floats round-trip exactly): the kernel's numbers are deterministic
for one numba, LLVM and processor, which CI runs on. A logged run of each shipped scenario
is kept as a SHA-256 of its log's bytes (float64, little-endian) and column names. A change
that moves anything must regenerate the file and say why in its commit.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parent / "data" / "golden" / "results.json"
#: Relative tolerance of a float against its golden value: none (module docstring).
RTOL = 0.0
#: Absolute tolerance: none.
ATOL = 0.0


def _floats(values) -> list:
    """JSON-safe floats (inf and nan as strings; json's floats round-trip exactly)."""
    out = []
    for v in np.asarray(values, dtype=float).ravel().tolist():
        out.append(v if math.isfinite(v) else repr(v))
    return out


def _result(res) -> dict:
    return {"status": [s.value for s in res.status], "t_diverged": _floats(res.t_diverged),
            "metrics": {k: _floats(v) for k, v in sorted(res.metrics.items())}}


def _batches():
    """The lockstep batches: (name, scenario, simulate keyword arguments)."""
    from afsmc.scenario import Scenario
    from afsmc.sim import Fins, Sensor, Sensors
    from afsmc.sim.missions import Mission
    out = []
    for name, ctrl in (("paper_case2_afsmc_uncertain", None), ("paper_case1_smc_uncertain", None),
                       ("nonlinear_step_remedies", None),
                       ("nonlinear_step_remedies", "pid"), ("nonlinear_step_remedies", "stsmc")):
        sc = Scenario.load(name)
        n = 12
        base = sc.vehicle()
        params = [base.replace(M_uq=base.M_uq * (0.8 + 0.4 * j / (n - 1))) for j in range(n)]
        noisy = Sensors(z=Sensor(noise_std=0.01), theta=Sensor(noise_std=1e-3))
        opts = sc.run_options()
        opts.update(fins=Fins(max_deg=15.0, rate_deg_s=30.0, tau=0.05),
                    mission=Mission.steps([0.0, 10.0], [1.0, 3.0]),
                    max_pitch_deg=40.0, tracking_error=2.0, tracking_time=10.0,
                    t_end=min(sc.spec.duration, 20.0), window=(0.0, None))
        out.append((f"{name}/{ctrl or 'own'}", sc, ctrl, dict(params=params, sensors=noisy,
                                                               seeds=list(range(n)), **opts)))
    return out


def compute() -> dict:
    """Every golden result (module docstring)."""
    from afsmc.scenario import Scenario, shipped_scenarios
    from afsmc.scenario.controller_specs import CONTROLLER_TYPES
    from afsmc.sim import simulate
    import hashlib
    out: dict = {"scenarios": {}, "compare": {}, "lockstep": {}, "logs": {}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in shipped_scenarios():
            sc = Scenario.load(name)
            out["scenarios"][name] = _result(sc.run(log=False, warn=False))
            res = sc.run(log=True, warn=False)
            rows = np.ascontiguousarray(res.log[0, :res.n_logged[0]], dtype="<f8")
            digest = hashlib.sha256(rows.tobytes())
            digest.update("|".join(res.log_names).encode())
            out["logs"][name] = {"rows": int(res.n_logged[0]), "sha256": digest.hexdigest()}
        sc = Scenario.load("nonlinear_step_remedies")
        for ctrl in CONTROLLER_TYPES:
            c, _ = sc.controller_named(ctrl)
            out["compare"][ctrl] = _result(sc.run(log=False, controller=c, warn=False))
        for key, sc, ctrl, kw in _batches():
            c = sc.controller() if ctrl is None else sc.controller_named(ctrl)[0]
            n = len(kw["params"])
            x0 = np.tile(sc.initial_state(), (n, 1))
            res = simulate(sc.plant(), c, x0, 0.0, sc.uncertainty(), log=False,
                           disturbance=sc.disturbance(), **kw)
            out["lockstep"][key] = _result(res)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"write {GOLDEN}")
    args = ap.parse_args(argv)
    data = compute()
    text = json.dumps(data, indent=1, sort_keys=True) + "\n"
    if args.write:
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        GOLDEN.write_text(text)
        print(f"wrote {GOLDEN}")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
