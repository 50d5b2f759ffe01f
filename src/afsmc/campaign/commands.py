"""``afsmc campaign run | status | summary | case | list`` (wired into :mod:`afsmc.cli`)."""
from __future__ import annotations

import argparse
import errno
import sys
import textwrap
import time
from pathlib import Path

from ..errors import InputError
from ..options import add_gains_option

EXIT_OK, EXIT_IO, EXIT_INTERRUPTED = 0, 2, 130


def _plan(args):
    from .plan import make_plan
    from .spec import load_campaign
    from ..scenario.gains import gains_option
    spec, folder = load_campaign(args.campaign)
    if getattr(args, "chunk_size", None) is not None:
        if not 1 <= args.chunk_size <= 100_000:
            raise InputError("--chunk-size", "", "an integer in [1, 100000]",
                             str(args.chunk_size))
        spec = spec.model_copy(update={"chunk_size": args.chunk_size})
    return make_plan(spec, folder, str(args.campaign), gains_option(getattr(args, "gains",
                                                                             None)))


def _executor(args):
    from .executors import DaskExecutor, LocalExecutor
    if args.scheduler is not None or args.local_cluster is not None:
        if args.workers is not None:
            raise InputError("--workers", "", "no --workers with a Dask cluster (its worker "
                             "processes are the parallelism)", str(args.workers))
        if args.scheduler is not None and args.local_cluster is not None:
            raise InputError("--scheduler / --local-cluster", "", "one of the two", "both")
        return DaskExecutor(args.scheduler, args.local_cluster)
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", "", "an integer >= 1", str(args.workers))
    return LocalExecutor(args.workers)


def cmd_run(args) -> int:
    from .runner import run_campaign, status_line
    from .store import open_existing
    plan = _plan(args)
    executor = _executor(args)
    if not args.quiet:
        print(f"{plan.spec.name}: {plan.n_cases:,} cases x {len(plan.spec.controllers)} "
              f"controllers in {plan.n_chunks} chunks of {plan.chunk_size}; "
              f"{executor.describe()}", file=sys.stderr)
    began = time.time() - 1.0                    # the summary files' mtime granularity
    try:
        outcome = run_campaign(plan, args.out, executor=executor, overwrite=args.overwrite,
                               progress=not args.quiet)
    except KeyboardInterrupt:
        try:
            line = status_line(open_existing(Path(args.out)))
        except InputError:
            line = "nothing was written"
        print(f"afsmc: interrupted: {line}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        where = f" {exc.filename}:" if exc.filename else ""
        print(f"afsmc: error:{where} {exc.strerror or exc}; "
              f"{_on_disk(Path(args.out), began, _full(exc))}",
              file=sys.stderr)
        return EXIT_IO
    if outcome.resumed:
        print(f"resumed: {outcome.resumed} chunk(s) were done, {outcome.computed} computed now")
    print(_failure_table(outcome.folder))
    out = Path(args.out)
    print("wrote:")
    print(f"  {out / 'chunks'} ({outcome.total} Parquet files)")
    for p in outcome.summary_files:
        print(f"  {out / p.name}")
    return EXIT_OK


def _ranges(numbers) -> str:
    """0, 1, 2, 5, 7, 8 -> "0-2, 5, 7-8"."""
    out, run = [], []
    for n in sorted(numbers):
        if run and n != run[-1] + 1:
            out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else str(run[0]))
            run = []
        run.append(n)
    if run:
        out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else str(run[0]))
    return ", ".join(out)


#: The files of a campaign's summary (written at the end, each atomically).
SUMMARY_FILES = ("summary.csv", "summary.md", "ecdf.png", "failure_map.png")


def _on_disk(folder: Path, since: float | None = None, full: bool = False) -> str:
    """What a campaign folder holds after an I/O error, truthfully: its chunks on disk (or
    nothing), the summary files written since ``since`` (a time.time()), and how to go on
    (``full``: the disk is full)."""
    from .store import open_existing
    try:
        store = open_existing(folder)
    except InputError:
        return "nothing was written" if not folder.exists() else \
            f"{folder} holds no campaign manifest: nothing of this run was kept"
    total = store.manifest["n_chunks"]
    done = store.survey().done
    if not done:
        text = f"none of the {total} chunks is on disk"
    elif len(done) == total:
        text = f"all {total} chunks are on disk"
    else:
        text = f"chunk{'s' if len(done) > 1 else ''} {_ranges(done)} of {total} " \
               f"{'are' if len(done) > 1 else 'is'} on disk"
    if since is not None:
        fresh = [n for n in SUMMARY_FILES if (folder / n).is_file()
                 and (folder / n).stat().st_mtime >= since]
        stale = [n for n in SUMMARY_FILES if n not in fresh]
        text += (f"; the summary was written in part ({', '.join(fresh)}; not "
                 f"{', '.join(stale)})" if fresh and stale else
                 "; the summary was written" if not stale else "; the summary was not written")
    elif len(done) == total:
        text += "; the summary was not (all) written"
    then = "; free some space, then" if full else "; then"
    return text + (f"{then} the same command resumes" if len(done) < total else
                   f"{then} the same command (or 'afsmc campaign summary {folder}') writes "
                   "the summary")


def _full(exc: OSError) -> bool:
    return exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


def _failure_table(folder: Path) -> str:
    import csv
    lines = [f"  {'controller':<12}{'runs':>7}{'failed':>8}{'rate':>9}   95 % interval"
             f"{'median IAE':>14}{'p95 IAE':>12}"]
    with open(folder / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        if r["statistic"] != "failure_rate":
            continue
        iae = {x["statistic"]: x["value"] for x in rows
               if x["controller"] == r["controller"] and x["metric"] == "IAE"}
        rate, lo, hi, n = float(r["value"]), float(r["ci_low"]), float(r["ci_high"]), int(r["n"])
        fmt = lambda v: f"{float(v):.4g}" if v else "n/a"  # noqa: E731
        lines.append(f"  {r['controller']:<12}{n:>7}{round(rate * n):>8}{rate:>9.2%}   "
                     f"[{lo:.2%}, {hi:.2%}]{fmt(iae.get('median')):>14}"
                     f"{fmt(iae.get('p95')):>12}")
    return "\n".join(lines)


def cmd_status(args) -> int:
    from .runner import status_line
    from .store import open_existing
    print(status_line(open_existing(Path(args.folder))))
    return EXIT_OK


def cmd_summary(args) -> int:
    from .store import open_existing
    from .summary import write_summary
    store = open_existing(Path(args.folder))
    began = time.time() - 1.0                    # mtime granularity
    try:
        paths = write_summary(store, progress=True)
    except OSError as exc:
        where = f" {exc.filename}:" if exc.filename else ""
        print(f"afsmc: error:{where} {exc.strerror or exc}; "
              f"{_on_disk(Path(args.folder), began, _full(exc))}", file=sys.stderr)
        return EXIT_IO
    print(_failure_table(Path(args.folder)))
    print("wrote:")
    for p in paths:
        print(f"  {Path(args.folder) / p.name}")
    return EXIT_OK


def cmd_case(args) -> int:
    from .toml_out import toml_text
    plan = _plan(args)
    if not 0 <= args.case < plan.n_cases:
        raise InputError("--case", "", f"a case number in [0, {plan.n_cases - 1}]",
                         str(args.case))
    print(f"case {args.case} of {plan.spec.name}: seed {plan.seed(args.case)}")
    for k, v in plan.overrides(args.case).items():
        print(f"  {k} = {v!r}")
    if args.write:
        doc = plan.case_document(args.case)
        plan.case_scenario(args.case)                   # it validates before it is written
        path = Path(args.write)
        if path.exists() and not args.overwrite:
            raise InputError(f"--write {path}", "", "a new file (or --overwrite)",
                             "an existing file")
        text = toml_text(doc, f"Case {args.case} of campaign {plan.spec.name} "
                              f"({plan.source}): run it alone with afsmc simulate")
        try:
            path.write_text(text)
        except OSError as exc:
            raise InputError(f"--write {path}", "", "a writable file path",
                             exc.strerror or type(exc).__name__) from None
        print(f"wrote: {path} (afsmc simulate {path} --out DIR runs it alone)")
    return EXIT_OK


def cmd_list(args) -> int:
    from .shipped import shipped_campaigns
    print("\n".join(shipped_campaigns()))
    return EXIT_OK


def add_parser(sub, epilog: str) -> None:
    """The ``campaign`` command and its sub-commands."""
    def add(parent, name, help_, description, func=None):
        p = parent.add_parser(name, help=help_, description=textwrap.fill(description, 92),
                              epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
        if func is not None:
            p.set_defaults(func=func)
        return p

    c = add(sub, "campaign", "Monte Carlo campaigns: run, status, summary, case, list",
            "Monte Carlo campaigns (docs/campaigns.md): many seeded cases of one scenario "
            "with factors drawn from distributions, every case under every controller, "
            "stored as Parquet, resumable, summarised per controller.")
    cs = c.add_subparsers(dest="campaign_command", required=True, metavar="SUBCOMMAND")
    r = add(cs, "run", "run (or resume) a campaign file into --out",
            "Run every case x controller of a campaign file (or a shipped campaign) into "
            "--out: one Parquet file per chunk, manifest.json, and at the end summary.csv, "
            "summary.md (with paired comparisons, where each controller wins, what matters), "
            "paired.csv, conditional.parquet, sensitivity.csv, ecdf.png, failure_map.png, "
            "conditional.png and winner_map.png. Killed (Ctrl-C, SIGKILL), the same "
            "command resumes: only the missing chunks are computed, and the table equals an "
            "uninterrupted run's. Local by default (all cores); --scheduler or "
            "--local-cluster runs the chunks on Dask (pip install 'afsmc[dask]').", cmd_run)
    r.add_argument("campaign", help="campaign TOML file or shipped campaign name")
    r.add_argument("--out", required=True, help="output folder (created, or resumed if it "
                                                "holds this campaign)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace --out even if it holds another campaign or another afsmc "
                        "output (never a folder afsmc did not write)")
    r.add_argument("--chunk-size", type=int, default=None,
                   help="cases per chunk (default: the file's chunk_size, else 64)")
    r.add_argument("--workers", type=int, default=None,
                   help="threads of the local run (default: all cores)")
    r.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the chunks on this Dask scheduler (e.g. tcp://host:8786)")
    r.add_argument("--local-cluster", type=int, default=None, metavar="N",
                   help="start a local Dask cluster of N worker processes for the run")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    add_gains_option(r)
    s = add(cs, "status", "cases done of a campaign folder (runs nothing)",
            "Show how many cases and chunks of a campaign folder are done.", cmd_status)
    s.add_argument("folder", help="a campaign output folder")
    m = add(cs, "summary", "(re)write summary.csv/.md and the figures of a finished campaign",
            "Failure rate with its 95 % Wilson interval and the median, 95th percentile "
            "(95 % bootstrap intervals) and worst of each metric per controller: summary.csv, "
            "summary.md, paired.csv, conditional.parquet, sensitivity.csv and the figures.",
            cmd_summary)
    m.add_argument("folder", help="a finished campaign output folder")
    k = add(cs, "case", "one case's seed and factor values; --write its scenario file",
            "Print the seed and factor values of one case; --write FILE writes the case as a "
            "scenario file that afsmc simulate runs alone with the same numbers.", cmd_case)
    k.add_argument("campaign", help="campaign TOML file or shipped campaign name")
    k.add_argument("--case", type=int, required=True, help="the case number (from 0)")
    k.add_argument("--write", default=None, metavar="FILE", help="write its scenario TOML")
    k.add_argument("--overwrite", action="store_true", help="replace FILE if it exists")
    add_gains_option(k)
    add(cs, "list", "list the shipped campaigns", "List the shipped campaign files.",
        cmd_list)
