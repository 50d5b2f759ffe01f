"""The bad-input corpus' machinery, shared by its pytest module and its report tool.

The corpus (``tests/data/bad_inputs/*.toml``, described in the README there) holds about 800
expectations of how ``afsmc`` reacts to bad input: refused cleanly, with a message that names
the file and the key -- never a traceback, never silent. This module reads those cases, writes
each one's files into a fresh folder, runs it in a child process (the CLI, a shell line or a
Python snippet) and classifies what happened. ``tests/test_bad_input_corpus.py`` runs a seeded
sample of the cases in every test run (all of them with ``--corpus=all``);
``tools/bad_input_corpus.py`` runs any selection and writes a Markdown report.
``tests/test_bad_inputs.py`` shares :func:`assert_names` with the classifier: the one rule of
what a refusal must name.

Classes
-------
    REFUSED_CLEANLY  non-zero exit, no traceback, message names the file (if any) and the key
    REFUSED_UNCLEAR  non-zero exit, no traceback, but the message misses the file or the key,
                     or is absurdly long (> 5000 chars)
    TRACEBACK        "Traceback" in stderr; for py cases an exception that is not an
                     InputError/DesignError nor a ValueError/TypeError naming the argument;
                     also a child killed by a signal
    SILENT           exit 0 / no exception although the input is wrong, or a result is
                     NaN / inconsistent / an output file is invalid
    HANG             timeout
    OK               a valid control case that passed its checks
    CONTROL_FAILED   a valid control case that exited non-zero without a traceback
    UNTESTABLE       the case cannot be tested here (e.g. chmod while running as root)
    RUNNER_ERROR     the runner itself failed on this case (a bug of this module)

Children run with NUMBA_CACHE_DIR (:func:`child_env`), MPLBACKEND=Agg and an address-space
limit (default 4 GiB) so that a memory-hungry case fails with MemoryError instead of
exhausting the machine; NUMBA_BOUNDSCHECK is removed unless a case sets it.
"""
from __future__ import annotations

import base64
import copy
import hashlib
import json
import math
import os
import re
import resource
import shlex
import shutil
import signal
import subprocess
import tempfile
import time
import tomllib
import traceback
from collections import defaultdict
from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent / "data" / "bad_inputs"
BASES_FILE = "bases.toml"

#: The default sample of the test suite: this many cases, drawn with this seed (fixed, so that
#: every run picks the same cases; a new case joins the sample only if the draw picks it).
SAMPLE_SIZE = 30
SAMPLE_SEED = 40          # the house issue (40) that moved the corpus into the suite

#: The expected class of a case: bad input must be refused cleanly, valid input must work.
EXPECTED_CLASSES = ("REFUSED_CLEANLY", "OK")
KINDS = ("cli", "shell", "py")

CLASS_ORDER = ["TRACEBACK", "SILENT", "HANG", "REFUSED_UNCLEAR", "CONTROL_FAILED",
               "RUNNER_ERROR", "UNTESTABLE", "REFUSED_CLEANLY", "OK"]

# ======================================================================================
# TOML writing (a tiny serializer, enough for the corpus' base documents)
# ======================================================================================


class Raw(str):
    """A TOML value written verbatim (for tokens a serializer would not produce)."""


DELETE = object()   # in a change set: remove the key (the data spell it `delete = [...]`)


def _tkey(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False)


def toml_value(v) -> str:
    if isinstance(v, Raw):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        r = repr(v)
        return r if ("e" in r or "." in r) else r + ".0"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_tkey(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v)} to TOML")


def toml_dumps(d: dict, prefix: str = "") -> str:
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict) and not isinstance(v, Raw):
            tables.append((k, v))
        else:
            lines.append(f"{_tkey(k)} = {toml_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = f"{prefix}.{_tkey(k)}" if prefix else _tkey(k)
        out += f"\n[{name}]\n" + toml_dumps(v, name)
    return out


def with_changes(base: dict, changes: dict) -> dict:
    d = copy.deepcopy(base)
    for path, value in changes.items():
        parts = path.split(".")
        cur = d
        for p in parts[:-1]:
            if not isinstance(cur.get(p), dict):
                cur[p] = {}
            cur = cur[p]
        if value is DELETE:
            cur.pop(parts[-1], None)
        else:
            cur[parts[-1]] = copy.deepcopy(value)
    return d


# ======================================================================================
# The cases, as data
# ======================================================================================

class CorpusDataError(ValueError):
    """A data file of the corpus is malformed (the message names the file and the case)."""


#: Fields of a case (``[[case]]`` in a data file); see tests/data/bad_inputs/README.md.
CASE_FIELDS = {
    "id": str, "kind": str, "desc": str, "expect": str, "file": str, "key": str,
    "args": list, "cmd": str, "code": str, "files": dict, "dirs": list, "chmod": dict,
    "check": str, "env": dict, "timeout": (int, float), "run_as_nobody": bool, "outdir": str,
    "slow": bool, "xfail": str,
}
CASE_DEFAULTS = {"expect": "REFUSED_CLEANLY", "timeout": 60, "files": {}, "file": "",
                 "key": ""}
_PROGRAM = {"cli": "args", "shell": "cmd", "py": "code"}


class Content:
    """A file of a case as its data spell it; :meth:`render` builds the bytes or text when
    the file is written (so that loading the corpus never builds a 20 MB value)."""

    __slots__ = ("spec", "library", "where")

    def __init__(self, spec, library: dict, where: str):
        self.spec, self.library, self.where = spec, library, where

    def render(self) -> str | bytes:
        return render_content(self.spec, self.library, self.where)

    def __repr__(self) -> str:
        return f"Content({self.spec!r:.200})"


def _times(spec: dict, where: str) -> int:
    n = spec.get("times", 1)
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise CorpusDataError(f"{where}: 'times' must be a non-negative integer, not {n!r}")
    return n


def _only(spec: dict, allowed: set, where: str):
    extra = set(spec) - allowed
    if extra:
        raise CorpusDataError(f"{where}: unknown key(s) {sorted(extra)} beside "
                              f"{sorted(set(spec) & allowed)}")


def render_content(spec, library: dict, where: str = "<content>") -> str | bytes:
    """The text (or bytes) of one file spec; see the data README for the forms."""
    if isinstance(spec, str):
        return spec
    if not isinstance(spec, dict):
        raise CorpusDataError(f"{where}: a file is a string or a table, not {spec!r:.80}")
    if "parts" in spec:
        _only(spec, {"parts", "times"}, where)
        pieces = [render_content(p, library, f"{where}.parts.{i}")
                  for i, p in enumerate(spec["parts"])]
        if any(isinstance(p, bytes) for p in pieces):
            pieces = [p if isinstance(p, bytes) else p.encode("utf-8") for p in pieces]
            return b"".join(pieces) * _times(spec, where)
        return "".join(pieces) * _times(spec, where)
    if "text" in spec:
        _only(spec, {"text", "times"}, where)
        return str(spec["text"]) * _times(spec, where)
    if "base64" in spec:
        _only(spec, {"base64", "times"}, where)
        return base64.b64decode(spec["base64"], validate=True) * _times(spec, where)
    if "base" in spec:
        _only(spec, {"base", "delete", "set"}, where)
        bases = library["base"]
        if spec["base"] not in bases:
            raise CorpusDataError(f"{where}: unknown base {spec['base']!r} (bases.toml has "
                                  f"{sorted(bases)})")
        doc = bases[spec["base"]]
        changes = {path: DELETE for path in spec.get("delete", [])}
        doc = with_changes(doc, changes)
        doc = with_changes(doc, {path: _value(v, library, f"{where}.set.{path}")
                                 for path, v in spec.get("set", {}).items()})
        return toml_dumps(doc)
    if "snippet" in spec:
        _only(spec, {"snippet", "replace", "append"}, where)
        snippets = library["snippet"]
        if spec["snippet"] not in snippets:
            raise CorpusDataError(f"{where}: unknown snippet {spec['snippet']!r} (bases.toml "
                                  f"has {sorted(snippets)})")
        text = snippets[spec["snippet"]]
        for old, new in spec.get("replace", []):
            if old not in text:     # the snippet moved on: say so instead of a no-op
                raise CorpusDataError(f"{where}: {old!r} is not in snippet {spec['snippet']!r}")
            text = text.replace(old, new, 1)
        return text + spec.get("append", "")
    raise CorpusDataError(f"{where}: a file table needs one of parts, text, base64, base, "
                          f"snippet; found {sorted(spec)}")


def _value(v, library: dict, where: str):
    """A value of a ``set`` table: tables of the exact forms { text, times }, { parts } and
    { raw } are built (a long string, a verbatim TOML token); others are taken as written."""
    if isinstance(v, dict):
        if ("text" in v and set(v) <= {"text", "times"}) or set(v) == {"parts"}:
            return render_content(v, library, where)
        if set(v) == {"raw"}:
            return Raw(render_content(v["raw"], library, where))
        return {k: _value(x, library, f"{where}.{k}") for k, x in v.items()}
    if isinstance(v, list):
        return [_value(x, library, f"{where}.{i}") for i, x in enumerate(v)]
    return v


def _read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise CorpusDataError(f"{path}: {exc}") from None


def _check_case(case: dict, where: str):
    for k, v in case.items():
        if k not in CASE_FIELDS:
            raise CorpusDataError(f"{where}: unknown field {k!r}")
        if not isinstance(v, CASE_FIELDS[k]) or (isinstance(v, bool) and
                                                 CASE_FIELDS[k] is not bool):
            raise CorpusDataError(f"{where}: field {k!r} is {v!r:.80}, expected "
                                  f"{CASE_FIELDS[k]}")
    for k in ("id", "kind", "desc"):
        if k not in case:
            raise CorpusDataError(f"{where}: field {k!r} missing")
    if case["kind"] not in KINDS:
        raise CorpusDataError(f"{where}: kind {case['kind']!r} is not one of {KINDS}")
    if _PROGRAM[case["kind"]] not in case:
        raise CorpusDataError(f"{where}: a {case['kind']} case needs "
                              f"{_PROGRAM[case['kind']]!r}")
    if case["expect"] not in EXPECTED_CLASSES:
        raise CorpusDataError(f"{where}: expect {case['expect']!r} is not one of "
                              f"{EXPECTED_CLASSES}")
    if case.get("check") and case["check"] not in CHECKS:
        raise CorpusDataError(f"{where}: check {case['check']!r} is not one of {sorted(CHECKS)}")
    if "xfail" in case and not case["xfail"].strip():
        raise CorpusDataError(f"{where}: an xfail needs its reason")


_LOADED: dict = {}


def load_cases(data_dir: Path | str = DATA_DIR) -> list[dict]:
    """Every case of the corpus, in file order (files sorted by name, bases.toml apart).

    A case is a dict of the data's fields with the defaults filled in (``[defaults]`` of its
    file, then :data:`CASE_DEFAULTS`), ``area`` (its file's stem) and its files as
    :class:`Content`. The same list is returned on later calls (treat it as read-only)."""
    data_dir = Path(data_dir).resolve()
    if data_dir in _LOADED:
        return _LOADED[data_dir]
    library = _read_toml(data_dir / BASES_FILE)
    _only(library, {"base", "snippet"}, str(data_dir / BASES_FILE))
    library.setdefault("base", {})
    library.setdefault("snippet", {})
    cases, seen = [], {}
    for path in sorted(data_dir.glob("*.toml")):
        if path.name == BASES_FILE:
            continue
        doc = _read_toml(path)
        _only(doc, {"defaults", "case"}, str(path))
        defaults = doc.get("defaults", {})
        for i, raw in enumerate(doc.get("case", [])):
            case = {**CASE_DEFAULTS, **copy.deepcopy(defaults), **raw}
            where = f"{path.name}: case {case.get('id', f'#{i}')}"
            _check_case(case, where)
            if case["id"] in seen:
                raise CorpusDataError(f"{where}: id also used in {seen[case['id']]}")
            seen[case["id"]] = path.name
            case["area"] = path.stem
            case["files"] = {rel: Content(spec, library, f"{where}: files.{rel}")
                             for rel, spec in case["files"].items()}
            cases.append(case)
    if not cases:
        raise CorpusDataError(f"{data_dir}: no cases")
    _LOADED[data_dir] = cases
    return cases


# ======================================================================================
# Choosing cases
# ======================================================================================

def stratum(case: dict) -> tuple[str, str]:
    """The sample's stratum of a case: its kind and its area (data file)."""
    return case["kind"], case["area"]


def _rank(case: dict, seed: int) -> str:
    return hashlib.sha256(f"{seed}:{case['id']}".encode()).hexdigest()


def sample_cases(cases: list[dict], size: int = SAMPLE_SIZE, seed: int = SAMPLE_SEED,
                 per_stratum: int = 2) -> list[dict]:
    """A stratified, seeded sample of the cases that are not ``slow``, in corpus order.

    Each stratum (:func:`stratum`: kind and area) gets ``per_stratum`` cases (or all it
    has), the rest of ``size`` is shared in proportion to the strata's sizes (largest
    remainder). Inside a stratum the cases with the lowest hash of (seed, id) are taken, so a
    new case changes the sample only where it ranks among them."""
    pool = [c for c in cases if not c.get("slow")]
    strata = defaultdict(list)
    for c in pool:
        strata[stratum(c)].append(c)
    for members in strata.values():
        members.sort(key=lambda c: _rank(c, seed))
    take = {s: min(per_stratum, len(m)) for s, m in strata.items()}
    left = size - sum(take.values())
    if left > 0:
        rest = {s: len(m) - take[s] for s, m in strata.items()}
        total = sum(rest.values())
        if total:
            quota = {s: left * n / total for s, n in rest.items()}
            extra = {s: min(rest[s], int(q)) for s, q in quota.items()}
            order = sorted(strata, key=lambda s: (-(quota[s] - int(quota[s])), s))
            spare = left - sum(extra.values())
            for s in order:
                if spare <= 0:
                    break
                if extra[s] < rest[s]:
                    extra[s] += 1
                    spare -= 1
            for s in strata:
                take[s] += extra[s]
    chosen = {c["id"] for s, m in strata.items() for c in m[:take[s]]}
    return [c for c in cases if c["id"] in chosen]


def select_cases(cases: list[dict], patterns=None) -> list[dict]:
    """The cases a ``--corpus`` selection names: none or ``sample``, the default sample;
    ``all``, every case; otherwise the cases whose id contains any of the patterns."""
    patterns = [p for p in (patterns or []) if p]
    if not patterns or patterns == ["sample"]:
        return sample_cases(cases)
    if "all" in patterns:
        return list(cases)
    return [c for c in cases if any(p in c["id"] for p in patterns)]


# ======================================================================================
# Running
# ======================================================================================

DEFAULT_MEM_LIMIT = 4 * 2**30


def default_numba_cache() -> str:
    """NUMBA_CACHE_DIR of the children: the caller's, else a folder of the corpus in the
    system's temporary folder (the compiled kernels are reused from one run to the next)."""
    return os.environ.get("NUMBA_CACHE_DIR") or str(Path(tempfile.gettempdir()) /
                                                   "afsmc_corpus_numba_cache")


def child_env(numba_cache: str | None = None) -> dict:
    """The environment the cases run in."""
    env = dict(os.environ)
    env.update({"NUMBA_CACHE_DIR": numba_cache or default_numba_cache(), "MPLBACKEND": "Agg",
                "PYTHONUNBUFFERED": "1"})
    env.pop("NUMBA_BOUNDSCHECK", None)      # a case that wants it sets it
    env.pop("AFSMC_TRACEBACK", None)        # the CLI would print tracebacks on purpose
    return env


PY_PRELUDE = r'''
import json as _json, sys as _sys, traceback as _tb, math, numpy as np
_R = {"verdict": None, "notes": []}
def good(n=""):
    _R["verdict"] = _R["verdict"] or "OK"; _R["notes"].append(str(n))
def bad(n):
    _R["verdict"] = "SILENT"; _R["notes"].append(str(n))
def note(n):
    _R["notes"].append(str(n))
_src = open(_sys.argv[1], encoding="utf-8").read()
try:
    exec(compile(_src, "<case>", "exec"), {"good": good, "bad": bad, "note": note,
                                           "np": np, "math": math, "__name__": "__case__"})
except BaseException as _e:
    print(f"EXCEPTION {type(_e).__module__}.{type(_e).__qualname__}: {str(_e)[:300]}",
          file=_sys.stderr)
    _tb.print_exc()
    _R["exc_type"] = type(_e).__module__ + "." + type(_e).__qualname__
    _R["exc_msg"] = str(_e)[:600]
    try:
        from afsmc.errors import InputError, DesignError
        _R["afsmc_error"] = isinstance(_e, (InputError, DesignError))
    except Exception:
        _R["afsmc_error"] = False
    _R["value_type_error"] = isinstance(_e, (ValueError, TypeError))
_sys.stdout.flush()
print("\n@@RESULT " + _json.dumps(_R), flush=True)
'''


def key_regex(key: str) -> re.Pattern:
    parts = [re.escape(p) for p in key.split(".")]
    return re.compile(r".*?".join(parts))


def unnamed(text: str, file: str | None = None, key: str | None = None) -> list[str]:
    """What a refusal's message fails to name: the file (a substring) and the key (its
    dotted components in order, so "controller.Q" is named by "controller.afsmc.Q" too)."""
    missing = []
    if file and file not in text:
        missing.append(f"file '{file}'")
    if key and not key_regex(key).search(text):
        missing.append(f"key '{key}'")
    return missing


def names_ok(text: str, case: dict) -> list[str]:
    """What the message fails to name of the case's file and key."""
    return unnamed(text, case.get("file"), case.get("key"))


def assert_names(message, *, file: str | None = None, key: str | None = None):
    """Assert that a refusal (an exception or its text) names ``file`` and ``key``, by the
    rule the corpus classifies with (:func:`unnamed`)."""
    text = str(message)
    missing = unnamed(text, file, key)
    assert not missing, f"the message misses {', '.join(missing)}: {text[:600]}"


def last_exception_line(stderr: str) -> str:
    if "Traceback" not in stderr:
        return ""
    tail = stderr[stderr.rfind("Traceback"):]
    lines = [ln for ln in tail.splitlines() if ln and not ln.startswith(" ")]
    for ln in reversed(lines):
        if re.match(r"^[A-Za-z_][\w.]*(Error|Exception|Exit|Interrupt|Warning)\b", ln) or \
                re.match(r"^[\w.]+: ", ln):
            return ln[:400]
    return lines[-1][:400] if lines else ""


# ---------------------------------------------------------------- output validity checks

def _strict_json(text: str):
    def refuse(tok):
        raise ValueError(f"non-standard JSON token {tok}")
    return json.loads(text, parse_constant=refuse)


def output_problems(folder: Path) -> list[str]:
    problems = []
    if not folder.is_dir():
        return [f"output folder {folder.name} missing"]
    for p in sorted(folder.rglob("*.json")):
        try:
            _strict_json(p.read_text(encoding="utf-8"))
        except Exception as exc:  # noqa: BLE001
            problems.append(f"{p.name}: not strict JSON ({exc})")
    for p in sorted(folder.rglob("*.csv")):
        try:
            text = p.read_text(encoding="utf-8")
        except Exception as exc:  # noqa: BLE001
            problems.append(f"{p.name}: unreadable ({exc})")
            continue
        lines = text.splitlines()
        header = lines[0].split(",") if lines else []
        bad_cols: dict[str, int] = {}
        first_row = None
        for i, ln in enumerate(lines[1:], start=2):
            for j, tok in enumerate(ln.split(",")):
                if re.fullmatch(r"\s*[-+]?(nan|inf|infinity)\s*", tok, re.I):
                    col = header[j] if j < len(header) else f"#{j}"
                    bad_cols[col] = bad_cols.get(col, 0) + 1
                    first_row = first_row or i
        if bad_cols:
            problems.append(f"{p.name}: nan/inf tokens in columns {bad_cols} "
                            f"(first at line {first_row} of {len(lines)})")
    return problems


def metrics_summary(folder: Path) -> str:
    p = folder / "metrics.json"
    try:
        m = json.loads(p.read_text())
        nulls = [k for k, v in m.get("metrics", {}).items() if v is None]
        return (f"metrics.json: status {m.get('status')}, t_diverged {m.get('t_diverged')}"
                + (f", null metrics {nulls}" if nulls else ""))
    except Exception:  # noqa: BLE001
        return ""


# ---------------------------------------------------------------- per-case checks
# Each returns (class, note) or None (fall back to the default classification).

def check_outputs(case, res, tmp):
    if res["rc"] != 0:
        return None
    out = tmp / case.get("outdir", "out")
    if not out.exists():
        return None if case["args"][0] != "simulate" and case["args"][0] != "paper" else \
            ("SILENT", "exit 0 but no output folder")
    probs = output_problems(out)
    summ = metrics_summary(out)
    if case["expect"] == "OK":
        if probs:
            return "SILENT", "; ".join(probs + [summ])
        m = re.search(r"status (\w+)", summ)
        if m and m.group(1) != "ok" and "diverg" not in case["desc"]:
            return "SILENT", f"valid run did not end ok: {summ}"
        return "OK", summ
    return None


def check_diverged(case, res, tmp):
    out = tmp / "out"
    files = [f for f in ("timeseries.csv", "metrics.json", "response.png")
             if (out / f).is_file()]
    probs = output_problems(out) if out.exists() else []
    info = f"files written: {files}; {metrics_summary(out)}" + (
        f"; output problems: {'; '.join(probs)}" if probs else "")
    diverged = "diverged" in res["stdout"] or "diverged" in metrics_summary(out)
    if res["rc"] == 0:
        return "SILENT", f"exit 0 although the run {'diverged' if diverged else 'ended'}; {info}"
    if len(files) < 3:
        return "SILENT", f"non-zero exit but outputs missing; {info}"
    return ("OK" if case["expect"] == "OK" else "REFUSED_CLEANLY"), f"exit {res['rc']}; {info}"


def check_help(case, res, tmp):
    if res["rc"] != 0:
        return None
    text = res["stdout"]
    body = text.split("\n\n", 1)[1] if "\n\n" in text else ""
    desc = body.split("options:")[0].split("positional arguments:")[0].strip()
    if not desc:
        return "SILENT", "--help shows usage and options but no description"
    return "OK", f"description: {desc.splitlines()[0][:120]!r}"


def check_plain_ok(case, res, tmp):
    return ("OK", "") if res["rc"] == 0 else None


def check_design_json(case, res, tmp):
    if res["rc"] != 0:
        return None
    try:
        _strict_json(res["stdout"])
    except Exception as exc:  # noqa: BLE001
        return "SILENT", f"stdout is not strict JSON: {exc}"
    return "OK", "strict JSON"


def check_brokenpipe(case, res, tmp):
    err = res["stderr"]
    if "Traceback" in err or "Exception ignored" in err:
        return "TRACEBACK", (last_exception_line(err) or err.strip().splitlines()[-1][:300]) + \
            f" ({res.get('pipestatus', '')})"
    return "OK", f"quiet ({res.get('pipestatus', '')})"


def check_unwritable(case, res, tmp):
    if os.geteuid() == 0:
        return "UNTESTABLE", (f"running as root: chmod 500 does not stop root (exit "
                              f"{res['rc']}); see cli.out_proc for a real mkdir failure")
    return None


def check_nonempty_out(case, res, tmp):
    survived = (tmp / "mydata" / "thesis.tex").is_file()
    own = (tmp / "mydata" / "timeseries.csv").read_text(errors="replace") \
        if (tmp / "mydata" / "timeseries.csv").is_file() else ""
    clobbered = "my own data" not in own
    if res["rc"] == 0:
        return "SILENT", (f"accepted without --overwrite; unrelated file kept: {survived}; "
                          f"the directory's own timeseries.csv overwritten: {clobbered}")
    return None


CHECKS = {"outputs": check_outputs, "diverged": check_diverged, "help": check_help,
          "plain_ok": check_plain_ok, "design_json": check_design_json,
          "brokenpipe": check_brokenpipe, "unwritable": check_unwritable,
          "nonempty_out": check_nonempty_out}


# ---------------------------------------------------------------- execution

def _limits(mem_bytes):
    def fn():
        os.setsid()
        if mem_bytes:
            try:
                resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))
            except Exception:  # noqa: BLE001
                pass
    return fn


def run_process(cmd, cwd, env, timeout, mem_bytes, shell=False):
    t0 = time.monotonic()
    with tempfile.TemporaryFile() as fo, tempfile.TemporaryFile() as fe:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=fo, stderr=fe,
                                stdin=subprocess.DEVNULL, preexec_fn=_limits(mem_bytes),
                                shell=shell, executable="/bin/bash" if shell else None)
        timed_out = False
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            try:
                os.killpg(proc.pid, signal.SIGKILL)   # the group this case started
            except ProcessLookupError:
                pass
            rc = proc.wait()
        elapsed = time.monotonic() - t0
        fo.seek(0)
        fe.seek(0)
        out = fo.read().decode("utf-8", errors="replace")
        err = fe.read().decode("utf-8", errors="replace")
    return {"rc": rc, "stdout": out, "stderr": err, "timed_out": timed_out, "elapsed": elapsed}


def write_files(tmp: Path, case: dict):
    for d in case.get("dirs", []):
        (tmp / d).mkdir(parents=True, exist_ok=True)
    for rel, content in case.get("files", {}).items():
        p = tmp / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, Content):
            content = content.render()
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content, encoding="utf-8")
    for rel, mode in case.get("chmod", {}).items():
        os.chmod(tmp / rel, mode)


def classify(case: dict, res: dict, tmp: Path) -> tuple[str, str]:
    if res["timed_out"]:
        return "HANG", f"no result after {case['timeout']} s (killed)"
    err = res["stderr"]
    if case["kind"] == "py":
        return classify_py(case, res)
    if "Traceback" in err and case.get("check") != "brokenpipe":
        return "TRACEBACK", last_exception_line(err)
    check = CHECKS.get(case.get("check") or "")
    if check is not None:
        verdict = check(case, res, tmp)
        if verdict is not None:
            return verdict
    if res["rc"] < 0:
        return "TRACEBACK", f"killed by signal {-res['rc']}"
    if "Traceback" in err:
        return "TRACEBACK", last_exception_line(err)
    if case["expect"] == "OK":
        if res["rc"] == 0:
            return "OK", ""
        return "CONTROL_FAILED", err.strip()[:300]
    if res["rc"] == 0:
        out = tmp / "out"
        extra = metrics_summary(out) if out.exists() else ""
        first = res["stdout"].strip().splitlines()[0][:160] if res["stdout"].strip() else ""
        probs = output_problems(out) if out.exists() else []
        return "SILENT", "exit 0: accepted" + (f"; stdout: {first!r}" if first else "") + (
            f"; {extra}" if extra else "") + (
            f"; output problems: {'; '.join(probs)}" if probs else "")
    missing = names_ok(err, case)
    if len(err) > 5000:
        return "REFUSED_UNCLEAR", f"message is {len(err):,} characters long" + (
            f"; misses {', '.join(missing)}" if missing else "")
    if missing:
        return "REFUSED_UNCLEAR", "message misses " + ", ".join(missing)
    return "REFUSED_CLEANLY", ""


def classify_py(case: dict, res: dict) -> tuple[str, str]:
    m = re.search(r"^@@RESULT (.*)$", res["stdout"], re.M)
    if not m:
        why = f"killed by signal {-res['rc']}" if res["rc"] < 0 else f"exit {res['rc']}"
        return "TRACEBACK", f"snippet died without a result ({why}): " + (
            last_exception_line(res["stderr"]) or res["stderr"].strip()[-300:])
    r = json.loads(m.group(1))
    notes = "; ".join(n for n in r.get("notes", []) if n)
    if "exc_type" in r:
        desc = f"{r['exc_type']}: {r['exc_msg']}"
        text = r["exc_msg"]
        missing = names_ok(text, case)
        if r.get("afsmc_error"):
            return ("REFUSED_UNCLEAR", f"{desc} (message misses {', '.join(missing)})") if \
                missing else ("REFUSED_CLEANLY", desc)
        if r.get("value_type_error") and not missing and case.get("key"):
            return "REFUSED_CLEANLY", desc
        return "TRACEBACK", desc + (f" [notes: {notes}]" if notes else "")
    if r.get("verdict") == "SILENT":
        return "SILENT", notes
    if r.get("verdict") == "OK" or case["expect"] == "OK":
        return ("OK" if case["expect"] == "OK" else "SILENT"), notes
    return "SILENT", "no exception: " + (notes or "accepted")


def run_case(case: dict, python: str, base_env: dict, workroot: Path, mem_bytes: int,
             keep: bool) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix=re.sub(r"[^\w.-]", "_", case["id"])[:60] + ".",
                                dir=workroot))
    try:
        write_files(tmp, case)
        env = dict(base_env)
        for k, v in case.get("env", {}).items():
            env[k] = v.replace("{tmp}", str(tmp))
        prefix = []
        if case.get("run_as_nobody") and os.geteuid() == 0 and shutil.which("setpriv"):
            prefix = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
            os.chmod(tmp, 0o777)
            env["HOME"] = str(tmp)
            env["MPLCONFIGDIR"] = str(tmp / ".mpl")
        if case["kind"] == "cli":
            cmd = [*prefix, python, "-m", "afsmc.cli", *case["args"]]
            res = run_process(cmd, tmp, env, case["timeout"], mem_bytes)
            shown = ("(as nobody) " if prefix else "") + "afsmc " + " ".join(
                shlex.quote(a) for a in case["args"])
        elif case["kind"] == "shell":
            script = case["cmd"].replace("{py}", shlex.quote(python))
            # the statuses of the script's last pipeline, then its own exit status (the
            # echo's would hide a failure)
            script += ('\n__rc=$? __ps=("${PIPESTATUS[@]}"); '
                       'echo "@@PIPESTATUS ${__ps[*]}" >&2; exit "$__rc"')
            res = run_process(script, tmp, env, case["timeout"], mem_bytes, shell=True)
            ps = re.search(r"@@PIPESTATUS (.*)", res["stderr"])
            res["pipestatus"] = f"PIPESTATUS {ps.group(1)}" if ps else ""
            res["stderr"] = re.sub(r"@@PIPESTATUS .*\n?", "", res["stderr"])
            shown = case["cmd"].replace("{py} -m afsmc.cli", "afsmc")
        else:
            (tmp / "_case.py").write_text(case["code"], encoding="utf-8")
            (tmp / "_prelude.py").write_text(PY_PRELUDE, encoding="utf-8")
            res = run_process([python, "_prelude.py", "_case.py"], tmp, env, case["timeout"],
                              mem_bytes)
            shown = "python snippet"
        cls, note = classify(case, res, tmp)
        return {"id": case["id"], "kind": case["kind"], "desc": case["desc"],
                "expect": case["expect"], "class": cls, "note": note, "rc": res["rc"],
                "elapsed": res["elapsed"], "stderr": res["stderr"], "stdout": res["stdout"],
                "command": shown}
    except Exception:  # noqa: BLE001 -- the runner must never crash
        return {"id": case["id"], "kind": case["kind"], "desc": case["desc"],
                "expect": case["expect"], "class": "RUNNER_ERROR",
                "note": traceback.format_exc()[-800:], "rc": None, "elapsed": 0.0,
                "stderr": "", "stdout": "", "command": ""}
    finally:
        if not keep:
            try:
                for p in [tmp, *tmp.rglob("*")]:
                    if p.is_dir() and not p.is_symlink():
                        os.chmod(p, 0o700)
                shutil.rmtree(tmp, ignore_errors=True)
            except Exception:  # noqa: BLE001
                pass
