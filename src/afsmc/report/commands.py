"""``afsmc report DIR``."""
from __future__ import annotations

import argparse
import textwrap

from .folder import KINDS


def cmd_report(args) -> int:
    from .build import load_requirements_file, write_report
    reqs = load_requirements_file(args.requirements) if args.requirements else None
    path = write_report(args.folder, reqs, resimulate=not args.no_resimulate)
    print(f"wrote: {path}")
    return 0


def add_parser(sub, epilog: str) -> None:
    p = sub.add_parser(
        "report", help="an evidence report (report.html) of an output folder",
        description=textwrap.fill(
            "Write DIR/report.html, one self-contained HTML page (figures inlined, nothing "
            "loaded from the network, printable) from the files of an output folder of afsmc "
            + ", ".join(KINDS) + ": provenance (versions, command line, hashes, seeds), the "
            "design and its checks (sliding poles, Riccati residual, the reaching condition "
            "along the runs, trim and fin authority), the results with confidence intervals "
            "and figures, a campaign's worst and median cases flown again, a tuning's "
            "convergence and held-out check, and the file's [requirements] with pass/fail "
            "(docs/report.md).", 92),
        epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=cmd_report)
    p.add_argument("folder", help="an output folder of afsmc " + ", ".join(KINDS))
    p.add_argument("--requirements", default=None, metavar="FILE",
                   help="check the [requirements] table of this TOML file instead of the "
                        "folder's own")
    p.add_argument("--no-resimulate", action="store_true",
                   help="campaign: do not fly the worst and median cases again")
