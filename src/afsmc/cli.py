"""The ``afsmc`` command. User mistakes end with a one-paragraph message and status 2."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import DesignError, InputError


def _cmd_paper(args) -> int:
    from .analysis.paper_report import format_table, run_paper
    rows, paths = run_paper(Path(args.out))
    print("Table 3 (E_z m^2, E_u, E_s; window t in [15, 50] s, see docs/paper-reading.md)")
    print(format_table(rows))
    print("\nwrote:")
    for p in paths:
        print(f"  {p}")
    return 0


def _cmd_design(args) -> int:
    import json

    from .analysis.paper_report import design_record
    from .scenario import Scenario
    print(json.dumps(design_record(Scenario.load(args.scenario)), indent=2))
    return 0


def _cmd_simulate(args) -> int:
    from .analysis.run_report import write_run
    from .scenario import Scenario
    scenario = Scenario.load(args.scenario)
    result = scenario.run()
    paths = write_run(scenario, result, Path(args.out))
    m = result.scenario_metrics(0)
    print(f"{scenario.spec.name}: {result.message(0)}")
    print("  " + "  ".join(f"{k} = {m[k]:.4g}" for k in ("E_z", "IAE", "settling_time",
                                                          "overshoot_pct", "max_abs_u")))
    print("wrote:")
    for p in paths:
        print(f"  {p}")
    return 0


def _cmd_scenarios(args) -> int:
    from .scenario import shipped_scenarios
    print("\n".join(shipped_scenarios()))
    return 0


def _cmd_bench(args) -> int:
    import json

    from .bench.run import run_all
    r = run_all(args.scenarios)
    if args.json:
        print(json.dumps(r))
        return 0
    fmt = lambda v: "n/a (scikit-fuzzy not installed)" if v is None else (  # noqa: E731
        f"{v:,.4g}" if isinstance(v, float) else str(v))
    for key, value in r.items():
        print(f"{key:<36}{fmt(value)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    parser = argparse.ArgumentParser(prog="afsmc", description=__doc__)
    parser.add_argument("--version", action="version", version=f"afsmc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("paper", help="reproduce the paper: figures 3-6 and Table 3")
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.set_defaults(func=_cmd_paper)
    d = sub.add_parser("design", help="print a scenario's design (M, blocks, C1, K, L, P, poles)")
    d.add_argument("scenario", nargs="?", default="paper_case2_afsmc_uncertain",
                   help="scenario file or shipped scenario name")
    d.set_defaults(func=_cmd_design)
    r = sub.add_parser("simulate", help="run a scenario file: timeseries.csv, metrics.json, figure")
    r.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    r.add_argument("--out", default="run", help="output folder (default: run)")
    r.set_defaults(func=_cmd_simulate)
    b = sub.add_parser("bench", help="measure speed (BENCHMARKS.md)")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--scenarios", type=int, default=10_000,
                   help="batch size of measurement (d) (default 10,000)")
    b.set_defaults(func=_cmd_bench)
    ls = sub.add_parser("scenarios", help="list the shipped example scenarios")
    ls.set_defaults(func=_cmd_scenarios)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (InputError, DesignError) as exc:
        print(f"afsmc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
