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
    from .analysis.paper_setup import PaperSetup
    record = design_record(PaperSetup(params=args.params, U=args.speed))
    print(json.dumps(record, indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="afsmc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("paper", help="reproduce the paper: figures 3-6 and Table 3")
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.set_defaults(func=_cmd_paper)
    d = sub.add_parser("design", help="print the paper's design (M, blocks, C1, K, L, P, poles)")
    d.add_argument("--params", default="chen2019", help="parameter set name or TOML file")
    d.add_argument("--speed", type=float, default=1.5, help="forward speed U, m/s")
    d.set_defaults(func=_cmd_design)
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
