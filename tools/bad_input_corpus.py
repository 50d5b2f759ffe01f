#!/usr/bin/env python3
"""Run the bad-input corpus against an installed ``afsmc`` and write a report of how it reacts.

Usage
-----
    python3 tools/bad_input_corpus.py [--python /path/to/venv/bin/python] [--out REPORT.md]
                          [--only SUBSTRING ...] [--sample] [--list] [--keep] [--no-warmup]

The cases are data: ``tests/data/bad_inputs/*.toml`` (fields and file forms in the README
there). The runner and the classifier are ``tests/bad_input_helpers.py``, shared with
``tests/test_bad_input_corpus.py``, which runs a seeded sample of the cases in every test
run and all of them with ``pytest tests/test_bad_input_corpus.py --corpus=all``. This tool
runs any selection against any install and writes a Markdown report: each case's class
(REFUSED_CLEANLY, REFUSED_UNCLEAR, TRACEBACK, SILENT, HANG, OK, CONTROL_FAILED, UNTESTABLE,
RUNNER_ERROR; see the helpers' docstring), its command, note and the start of its stderr.

The whole corpus takes about 35 minutes on a 2-core machine (one case at a time). The
expected class of each case is the behaviour the package should have; a case it misses today
is marked ``xfail`` in the data with the issue that fixes it: read the report, not only the
counts.

Children run with NUMBA_CACHE_DIR (``--numba-cache``; default the caller's, else a folder in
the system's temporary folder), MPLBACKEND=Agg and an address-space limit (default 4 GiB)
so that a memory-hungry case fails with MemoryError instead of exhausting the machine.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import bad_input_helpers as corpus  # noqa: E402


def _clip(s: str, n: int) -> str:
    s = s.replace("```", "'''")
    return s if len(s) <= n else s[:n] + f"... [{len(s):,} chars]"


def write_report(path: Path, results: list[dict], meta: dict) -> dict:
    counts = {c: 0 for c in corpus.CLASS_ORDER}
    for r in results:
        counts[r["class"]] = counts.get(r["class"], 0) + 1
    L = ["# afsmc bad-input corpus: report", ""]
    for k, v in meta.items():
        L.append(f"- **{k}**: {v}")
    L += ["", "## Summary", "", "| class | cases |", "|---|---|"]
    L += [f"| {c} | {n} |" for c, n in counts.items() if n]
    L.append(f"| **total** | {len(results)} |")
    tested = [r for r in results if r["class"] != "UNTESTABLE"]
    unexpected = [r for r in tested if r["class"] != r["expect"]]
    known = [r for r in unexpected if r.get("xfail")]
    fixed = [r for r in tested if r.get("xfail") and r["class"] == r["expect"]]
    L += ["", f"{len(unexpected)} of {len(results)} cases differ from the expected behaviour "
          "(bad input: REFUSED_CLEANLY; valid input: OK); "
          f"{len(known)} of them are known failures (xfail in the data)."]
    if fixed:
        L += ["", f"{len(fixed)} known failure(s) now meet the expectation (remove their xfail): "
              + ", ".join(f"`{r['id']}`" for r in fixed) + "."]
    L += ["", "## Problems (TRACEBACK, SILENT, HANG, REFUSED_UNCLEAR, CONTROL_FAILED, "
          "RUNNER_ERROR)", "", "| id | class | exit | input | what happened | known |",
          "|---|---|---|---|---|---|"]
    for c in corpus.CLASS_ORDER[:6]:
        for r in results:
            if r["class"] == c:
                L.append(f"| `{r['id']}` | {c} | {r['rc']} | {r['desc'].replace('|', '/')} | "
                         f"{_clip(r['note'], 300).replace('|', '/').replace(chr(10), ' ')} | "
                         f"{_clip(r.get('xfail') or '', 120).replace('|', '/')} |")
    L += ["", "## Every case", ""]
    for r in results:
        L += [f"### `{r['id']}` — {r['class']}", "",
              f"- input: {r['desc']}",
              f"- kind: {r['kind']}; command: `{_clip(r['command'], 200)}`",
              f"- expected: {r['expect']}; got: **{r['class']}**; exit code: {r['rc']}; "
              f"{r['elapsed']:.1f} s"]
        if r.get("xfail"):
            L.append(f"- known failure: {r['xfail']}")
        if r["note"]:
            L.append(f"- note: {_clip(r['note'], 600)}")
        L += ["- stderr (first 300 chars):", "", "```",
              _clip(r["stderr"].strip(), 300) or "(empty)", "```", ""]
        if r["class"] in ("SILENT", "OK") and r["stdout"].strip():
            L += ["- stdout (first 200 chars):", "", "```",
                  _clip(re.sub(r"\n?@@RESULT .*", "", r["stdout"]).strip(), 200), "```", ""]
    path.write_text("\n".join(L) + "\n", encoding="utf-8")
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--python", default=str(ROOT / ".venv" / "bin" / "python"),
                    help="interpreter of the venv where afsmc is installed")
    ap.add_argument("--out", default="REPORT.md", help="report file (Markdown)")
    ap.add_argument("--only", action="append", default=None, metavar="SUBSTRING",
                    help="run only the cases whose id contains this (repeatable)")
    ap.add_argument("--sample", action="store_true",
                    help=f"run the test suite's default sample ({corpus.SAMPLE_SIZE} cases, "
                         f"seed {corpus.SAMPLE_SEED})")
    ap.add_argument("--list", action="store_true", help="list the case ids and exit")
    ap.add_argument("--data", default=str(corpus.DATA_DIR), help="folder of the corpus' data")
    ap.add_argument("--keep", action="store_true", help="keep the per-case directories")
    ap.add_argument("--no-warmup", action="store_true", help="skip the warm-up `afsmc paper`")
    ap.add_argument("--numba-cache", default=corpus.default_numba_cache())
    ap.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "afsmc_corpus_work"))
    ap.add_argument("--mem-limit-gb", type=float, default=corpus.DEFAULT_MEM_LIMIT / 2**30,
                    help="address-space limit per child (0: none)")
    ap.add_argument("--json", default=None, help="also write the raw results as JSON here")
    args = ap.parse_args(argv)

    try:
        cases = corpus.load_cases(args.data)
    except corpus.CorpusDataError as exc:
        print(f"bad_input_corpus: {exc}", file=sys.stderr)
        return 2
    if args.sample:
        cases = corpus.sample_cases(cases)
    if args.only:
        cases = [c for c in cases if any(s in c["id"] for s in args.only)]
    if args.list:
        print("\n".join(f"{c['id']:<50} {c['desc']}" + (" [xfail]" if c.get("xfail") else "")
                        for c in cases))
        return 0
    workroot = Path(args.workdir)
    workroot.mkdir(parents=True, exist_ok=True)
    env = corpus.child_env(args.numba_cache)
    mem = int(args.mem_limit_gb * 2**30) if args.mem_limit_gb > 0 else 0

    probe = corpus.run_process([args.python, "-c", "import afsmc, sys; print(afsmc.__file__); "
                                "print(getattr(afsmc, '__version__', '?')); "
                                "print(sys.version.split()[0])"], workroot, env, 120, mem)
    afsmc_info = probe["stdout"].split() if probe["rc"] == 0 else [
        "(afsmc not importable: " + probe["stderr"][-300:] + ")"]
    if not args.no_warmup:
        warm = workroot / "warm"
        print("warm-up: afsmc paper --out", warm, flush=True)
        w = corpus.run_process([args.python, "-m", "afsmc.cli", "paper", "--out", str(warm)],
                               workroot, env, 900, 0)
        print(f"  exit {w['rc']} in {w['elapsed']:.0f} s", flush=True)

    results = []
    t_start = time.monotonic()
    for i, case in enumerate(cases, 1):
        r = corpus.run_case(case, args.python, env, workroot, mem, args.keep)
        r["xfail"] = case.get("xfail", "")
        results.append(r)
        print(f"[{i}/{len(cases)}] {r['class']:<16} {r['elapsed']:5.1f}s  {case['id']}",
              flush=True)
    selection = ("the default sample" if args.sample else "") + (
        f" ids containing {' or '.join(args.only)}" if args.only else "")
    meta = {"date": datetime.datetime.now().isoformat(timespec="seconds"),
            "interpreter": args.python, "afsmc": " ".join(afsmc_info),
            "data": args.data, "NUMBA_CACHE_DIR": args.numba_cache,
            "running as root": os.geteuid() == 0,
            "per-child address-space limit": f"{args.mem_limit_gb} GiB" if mem else "none",
            "filter": selection.strip() or "(all)", "cases": len(results),
            "wall time": f"{time.monotonic() - t_start:.0f} s",
            "re-run": f"python3 {Path(__file__).resolve()} --python {args.python} "
                      f"--out {args.out}"}
    counts = write_report(Path(args.out), results, meta)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    print("\nsummary: " + ", ".join(f"{c} {n}" for c, n in counts.items() if n))
    print(f"report: {Path(args.out).resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
