"""``afsmc tune`` (wired into :mod:`afsmc.cli`)."""
from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from ..errors import InputError

EXIT_OK, EXIT_USER, EXIT_INTERRUPTED = 0, 2, 130
DESCRIPTION = (
    "Tune controller gains on a campaign's cases: an Optuna study per controller (TPE, or "
    "CMA-ES with --sampler cmaes), each trial flying the candidate on every case of the "
    "tuning ensemble with the same seeds, scored by the objective, risk measure and "
    "constraints of the campaign file's [tuning] table (docs/tuning.md). Every controller "
    "gets the same number of trials. The best gains are then flown on a held-out ensemble of "
    "fresh cases. Writes best.toml (a gains overlay for --gains), trials.csv, summary.md/.csv, "
    "paired.csv, evaluation.parquet, convergence.png, importance.png, tuning.json; the "
    "studies live in DIR/study.db, and running the same command again continues them up to --trials. "
    "Controllers: afsmc, smc, bl_smc, stsmc, pid, lqr, lqi, adrc.")


def cmd_tune(args) -> int:
    from ..scenario.gains import gains_option
    from .runner import check_folder, check_trials, load_setup, parse_names, run_tuning
    if (args.controller is None) == (args.controllers is None):
        raise InputError("--controller / --controllers", "", "exactly one of the two",
                         "both" if args.controller else "neither")
    option = "--controller" if args.controller is not None else "--controllers"
    names = parse_names(args.controller or args.controllers, option)
    if args.controller is not None and len(names) != 1:
        raise InputError("--controller", "", "one name (--controllers for several)",
                         args.controller)
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", "", "an integer >= 1", str(args.workers))
    check_trials(args.trials)
    check_folder(Path(args.out), args.overwrite, create=False)   # before planning anything
    setup = load_setup(args.campaign, names, args.sampler, args.seed, gains_option(args.gains))
    if not args.quiet:
        t = setup.tuning
        print(f"{setup.plan.spec.name}: tuning {', '.join(names)} with {args.trials} trials "
              f"each ({t.sampler}, seed {t.sampler_seed}) on {setup.n_tuning} cases; "
              f"held-out: {setup.n_holdout} cases", file=sys.stderr)
    try:
        outcome = run_tuning(setup, args.out, args.trials, args.workers, args.overwrite,
                             progress=not args.quiet)
    except KeyboardInterrupt:
        print("afsmc: interrupted; the finished trials are kept in "
              f"{Path(args.out) / 'study.db'}: run the same command again to continue",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:           # a full disk, a folder made read-only: say what is kept
        study = Path(args.out) / "study.db"
        where = f"{exc.filename}: " if exc.filename else ""
        kept = (f"the finished trials are kept in {study}: free some space (or fix the "
                "folder), then the same command continues" if study.is_file() else
                "nothing was written")
        print(f"afsmc: error: {where}{exc.strerror or exc} ({kept})", file=sys.stderr)
        return EXIT_USER
    print((Path(outcome.folder) / "summary.md").read_text().split("\n## ")[0].rstrip())
    print("wrote:")
    for p in outcome.files:
        print(f"  {Path(args.out) / p.name}")
    return EXIT_OK


def add_parser(sub, epilog: str) -> None:
    from .names import SAMPLERS
    p = sub.add_parser("tune", help="tune gains on a campaign's cases (Optuna), check them "
                       "on held-out cases", description=textwrap.fill(DESCRIPTION, 92),
                       epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=cmd_tune)
    p.add_argument("campaign", help="campaign TOML file or shipped campaign name (its cases "
                   "are the tuning ensemble; its [tuning] table the objective)")
    p.add_argument("--controller", default=None, help="the controller to tune")
    p.add_argument("--controllers", default=None, metavar="A,B,...",
                   help="several controllers, each with the same number of trials, compared "
                        "on the held-out ensemble")
    p.add_argument("--trials", type=int, required=True,
                   help="trials per controller (the study's total: a rerun continues to it)")
    p.add_argument("--out", required=True, help="output folder (created, or continued)")
    p.add_argument("--sampler", choices=SAMPLERS, default=None,
                   help="override the file's tuning.sampler (default tpe)")
    p.add_argument("--seed", type=int, default=None,
                   help="override the file's tuning.sampler_seed")
    p.add_argument("--workers", type=int, default=None,
                   help="threads per trial (default: every core)")
    p.add_argument("--gains", default=None, metavar="FILE",
                   help="a gains overlay laid over the base scenario first (the given gains)")
    p.add_argument("--overwrite", action="store_true",
                   help="start a study again when the file or space changed; replace another "
                        "afsmc command's output (never a folder afsmc did not write)")
    p.add_argument("--quiet", action="store_true", help="no progress")
