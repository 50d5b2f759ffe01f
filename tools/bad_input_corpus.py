#!/usr/bin/env python3
"""Bad-input corpus for the ``afsmc`` package, and a runner that classifies how it reacts.

Usage
-----
    python3 tools/bad_input_corpus.py [--python /path/to/venv/bin/python] [--out REPORT.md]
                          [--only SUBSTRING] [--list] [--keep] [--no-warmup]

Every case is a small dict in ``CASES`` (built below from a few tables so that adding a case is
one line). Fields:

    id        unique id (``--only`` filters on a substring of it)
    kind      "cli"   : run ``PYTHON -m afsmc.cli *args`` in a fresh temporary directory
              "shell" : run ``bash -c CMD`` there ({py} in CMD is the interpreter, quoted)
              "py"    : run a Python snippet (``code``) with PYTHON (see PY_PRELUDE)
    args      list of arguments (cli)
    code      source of the snippet (py); it may call good(note), bad(note), note(text)
    files     {relative path: str | bytes}  written into the temporary directory first
    dirs      [relative paths] created first (empty directories)
    chmod     {relative path: mode}  applied after writing
    expect    the behaviour the package *should* have: "REFUSED_CLEANLY" (bad input) or "OK"
    file      substring that the refusal message must contain (the offending file), or None
    key       dotted key the message must name (components in order, e.g. "controller.Q"
              matches "controller.afsmc.Q" too), or None
    check     name of a function in CHECKS that inspects the outcome (see below), optional
    env       extra environment variables ("{tmp}" is replaced by the case directory)
    timeout   seconds (default 60)
    desc      one line: what the input is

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
    RUNNER_ERROR     the runner itself failed on this case (a bug of this script)

Not part of the test suite (about 35 minutes on a 2-core machine; one case at a time). The
expected class of each case is a judgement made when the corpus was written; a handful of
cases encode a choice the package made differently on purpose (e.g. ``inf`` accepted for the
reference generator's limits): read the report, not only the counts.

Children run with NUMBA_CACHE_DIR (default: a folder in the system's temporary folder),
MPLBACKEND=Agg and an
address-space limit (default 4 GiB) so that a memory-hungry case fails with MemoryError instead
of exhausting the machine. Cases run one at a time.
"""
from __future__ import annotations

import argparse
import copy
import datetime
import json
import math
import os
import re
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

# ======================================================================================
# TOML writing (a tiny serializer, enough for the corpus)
# ======================================================================================


class Raw(str):
    """A TOML value written verbatim (for tokens a serializer would not produce)."""


DELETE = object()   # in a change set: remove the key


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
# Base inputs
# ======================================================================================

PAPER_C1 = [1.02, -1.0, -1.46]

BASE = {   # linear plant, chen2019, SMC, 1 s: validates and runs in ~2 s
    "schema_version": 1, "name": "corpus", "description": "corpus case", "duration": 1.0,
    "dt": 0.001, "seed": 0,
    "plant": {"model": "linear", "parameters": "chen2019", "speed": 1.5,
              "initial": {"w": 0.02, "q": 0.04, "theta": 0.1, "z": 2.0}},
    "controller": {"type": "smc", "transform": "paper", "C1": PAPER_C1, "period": 0.001},
    "mission": {"type": "constant", "depth": 0.0},
}
BASE_AFSMC = with_changes(BASE, {"controller.type": "afsmc",
                                 "controller.afsmc": {"k1": 1.5, "k2": 1.0, "k3": 30.0,
                                                      "a1": 1.0, "a2": 2.0, "tau_sdot": 0.02}})
BASE_NL = {   # nonlinear REMUS with the remedied AFSMC (as the shipped scenarios), 2 s
    "schema_version": 1, "name": "corpus_nl", "duration": 2.0, "dt": 0.001, "seed": 1,
    "max_pitch_deg": 90.0,
    "plant": {"model": "nonlinear", "parameters": "prestero2001", "speed": 1.5,
              "initial": {"z": 5.0}},
    "controller": {"type": "afsmc", "transform": "qr", "integral_action": True,
                   "poles": [-0.5, -0.6, -0.7, -0.8], "period": 0.001, "anti_windup": True,
                   "afsmc": {"k3": 0.5}},
    "fins": {"max_deg": 15.0, "rate_deg_s": 30.0, "tau": 0.05},
    "mission": {"type": "constant", "depth": 5.0},
}
MISSIONS = {
    "steps": {"type": "steps", "times": [0.0, 0.5], "depths": [0.0, 1.0]},
    "ramp": {"type": "ramp", "z0": 0.0, "z1": 1.0, "t0": 0.2, "t1": 0.8},
    "yoyo": {"type": "yoyo", "top": 0.0, "bottom": 1.0, "vertical_speed": 0.3, "cycles": 2,
             "t_start": 0.1},
    "seabed": {"type": "seabed", "profile_csv": "profile.csv", "altitude": 3.0,
               "lookahead_s": 2.0, "max_rate": 0.4, "max_accel": 0.05},
}
GOOD_CSV = "x,depth\n0.0,20.0\n10.0,20.0\n20.0,18.0\n30.0,25.0\n1000.0,25.0\n"

CHEN2019 = {
    "schema_version": 1, "name": "myvehicle", "source": "corpus copy of chen2019",
    "rigid_body": {"mass": 30.48, "weight": 299.0, "buoyancy": 306.0, "I_yy": 3.45,
                   "x_G": 0.0, "z_G": 0.0, "x_B": 0.0, "z_B": 0.0},
    "added_mass": {"Z_wdot": -35.5, "Z_qdot": -1.93, "M_wdot": -1.93, "M_qdot": -4.88},
    "linear_damping": {"Z_uw": -28.6, "Z_uq": -5.22, "M_uw": 24.0, "M_uq": -2.0},
    "quadratic_damping": {"Z_ww": -131.0, "Z_qq": -0.632, "M_ww": 3.18, "M_qq": -188.0},
    "fins": {"Z_uu_ds": -6.15, "M_uu_ds": -6.15},
}
PRESTERO2001 = with_changes(CHEN2019, {"name": "myremus", "rigid_body.z_G": 0.0196,
                                       "fins.Z_uu_ds": -9.64})
_m, _zwd, _iyy, _mqd, _zqd = 30.48, -35.5, 3.45, -4.88, -1.93
X_G_SINGULAR = (math.sqrt((_m - _zwd) * (_iyy - _mqd)) - _zqd) / _m   # 0.83247...

NON_UTF8 = b"\xff\xfe\x00garbage \xc3\x28 \xa0\xa1\n"

CASES: list[dict] = []


def add(**case):
    case.setdefault("files", {})
    case.setdefault("expect", "REFUSED_CLEANLY")
    case.setdefault("timeout", 60)
    CASES.append(case)


def scen(id, changes=None, *, base=BASE, desc, key=None, expect="REFUSED_CLEANLY",
         cmd="simulate", files=None, raw=None, check=None, timeout=60, file="scenario.toml"):
    """A scenario-file case: BASE with ``changes`` (dotted path -> value or DELETE), written to
    scenario.toml and given to ``afsmc simulate`` (or ``design``)."""
    changes = changes or {}
    text = raw if raw is not None else toml_dumps(with_changes(base, changes))
    fs = {"scenario.toml": text}
    fs.update(files or {})
    if key is None and changes:
        key = next(iter(changes))
    args = [cmd, "scenario.toml"] + (["--out", "out"] if cmd == "simulate" else [])
    add(id=id, kind="cli", args=args, files=fs, expect=expect,
        file=file if expect != "OK" else None, key=key if expect != "OK" else None,
        desc=desc, check=check or ("outputs" if expect == "OK" else None), timeout=timeout)


def params_case(id, changes=None, *, base=CHEN2019, desc, key=None, raw=None,
                scenario_changes=None, scenario_base=BASE, expect="REFUSED_CLEANLY",
                file="vehicle.toml"):
    """A parameter-file case: vehicle.toml referenced from the scenario."""
    changes = changes or {}
    text = raw if raw is not None else toml_dumps(with_changes(base, changes))
    sc = with_changes(scenario_base, {"plant.parameters": "vehicle.toml",
                                      **(scenario_changes or {})})
    if key is None and changes:
        key = next(iter(changes))
    add(id=id, kind="cli", args=["simulate", "scenario.toml", "--out", "out"],
        files={"scenario.toml": toml_dumps(sc), "vehicle.toml": text}, expect=expect,
        file=file if expect != "OK" else None, key=key if expect != "OK" else None, desc=desc,
        check="outputs" if expect == "OK" else None)


def py(id, code, *, desc, key=None, expect="REFUSED_CLEANLY", files=None, env=None,
       timeout=60):
    add(id=id, kind="py", code=code, files=files or {}, expect=expect, key=key, file=None,
        desc=desc, env=env or {}, timeout=timeout)


# ======================================================================================
# 1. Scenario files: wrong types and ranges of every documented key
# ======================================================================================

# (dotted key, base, constraint). Constraints: pos (> 0), nonneg (>= 0), finite, neg (< 0),
# maxpitch (> 0, inf allowed), fin (> 0 or "inf")
NUMERIC_KEYS = [
    ("duration", BASE, "pos"), ("dt", BASE, "pos"), ("max_pitch_deg", BASE, "maxpitch"),
    ("plant.speed", BASE, "pos"), ("tracking.error", BASE, "maxpitch"),
    ("tracking.time", BASE, "pos"),
    ("plant.initial.w", BASE, "finite"), ("plant.initial.q", BASE, "finite"),
    ("plant.initial.theta", BASE, "finite"), ("plant.initial.z", BASE, "finite"),
    ("controller.K_star", BASE, "neg"), ("controller.Q", BASE, "pos"),
    ("controller.rho", BASE, "nonneg"), ("controller.sigma", BASE, "pos"),
    ("controller.r_D2", BASE, "pos"), ("controller.period", BASE, "pos"),
    ("controller.afsmc.k1", BASE_AFSMC, "pos"), ("controller.afsmc.k2", BASE_AFSMC, "pos"),
    ("controller.afsmc.k3", BASE_AFSMC, "pos"), ("controller.afsmc.a1", BASE_AFSMC, "pos"),
    ("controller.afsmc.a2", BASE_AFSMC, "pos"),
    ("controller.afsmc.tau_sdot", BASE_AFSMC, "pos"),
    ("fins.max_deg", BASE, "fin"), ("fins.rate_deg_s", BASE, "fin"), ("fins.tau", BASE, "nonneg"),
    ("sensors.z.noise_std", BASE, "nonneg"), ("sensors.z.bias", BASE, "finite"),
    ("sensors.z.rate_hz", BASE, "nonneg"),
    ("disturbance.heave_force", BASE, "finite"), ("disturbance.heave_force_amp", BASE, "finite"),
    ("disturbance.heave_force_omega", BASE, "nonneg"),
    ("disturbance.pitch_moment", BASE, "finite"),
    ("disturbance.pitch_moment_amp", BASE, "finite"),
    ("disturbance.pitch_moment_omega", BASE, "nonneg"),
    ("disturbance.vertical_current", BASE, "finite"),
    ("disturbance.hull_length", BASE, "pos"),
    ("disturbance.waves.Hs", BASE, "nonneg"), ("disturbance.waves.Tp", BASE, "pos"),
    ("mission.depth", BASE, "finite"), ("mission.max_rate", BASE, "pos"),
    ("mission.max_accel", BASE, "pos"),
]
TYPE_VARIANTS = [("str", "abc", "a non-numeric string"), ("numstr", "1.5", 'the string "1.5"'),
                 ("bool", True, "a bool (true)"), ("list", [1.0], "a list [1.0]"),
                 ("table", {"v": 1.0}, "a table { v = 1.0 }")]
RANGE_VARIANTS = {
    "pos": [("neg", -1.0), ("zero", 0.0), ("nan", math.nan), ("inf", math.inf),
            ("neginf", -math.inf), ("huge", 1e308)],
    "nonneg": [("neg", -1.0), ("nan", math.nan), ("inf", math.inf), ("huge", 1e308)],
    "finite": [("nan", math.nan), ("inf", math.inf), ("neginf", -math.inf), ("huge", 1e308)],
    "neg": [("zero", 0.0), ("pos", 1.0), ("nan", math.nan), ("neginf", -math.inf),
            ("huge", -1e308)],
    "maxpitch": [("neg", -1.0), ("zero", 0.0), ("nan", math.nan), ("neginf", -math.inf)],
    "fin": [("neg", -1.0), ("zero", 0.0), ("nan", math.nan), ("neginf", -math.inf),
            ("nanstr", "nan"), ("huge", 1e308)],
}
for key, base, cons in NUMERIC_KEYS:
    for tag, val, what in TYPE_VARIANTS:
        scen(f"type.{key}.{tag}", {key: val}, base=base, desc=f"{key} = {what}")
    for tag, val in RANGE_VARIANTS[cons]:
        scen(f"range.{key}.{tag}", {key: val}, base=base, desc=f"{key} = {toml_value(val)}")

# integers
for tag, val in [("neg", -1), ("float", 1.5), ("numstr", "3"), ("bool", True),
                 ("2pow70", 2**70), ("2pow64", 2**64), ("list", [1])]:
    scen(f"int.seed.{tag}", {"seed": val}, desc=f"seed = {toml_value(val)}")
for tag, val in [("zero", 0), ("neg", -1), ("501", 501), ("1e6", 10**6), ("float", 2.5),
                 ("numstr", "30")]:
    scen(f"int.waves.components.{tag}", {"disturbance.waves": {"Hs": 1.0, "components": val}},
         key="disturbance.waves.components", desc=f"disturbance.waves.components = {val!r}")
for tag, val in [("zero", 0), ("neg", -1), ("float", 1.5), ("numstr", "2"), ("bool", True)]:
    scen(f"int.yoyo.cycles.{tag}", {"mission": {**MISSIONS["yoyo"], "cycles": val}},
         key="mission.cycles", desc=f"yoyo cycles = {val!r}")

# booleans
# (integral action needs the qr transform and 4 poles: the nonlinear base has them)
for key, base in [("uncertainty.paper", BASE), ("controller.integral_action", BASE_NL),
                  ("controller.anti_windup", BASE)]:
    for tag, val in [("str_true", "true"), ("str_yes", "yes"), ("int1", 1), ("float", 1.5),
                     ("list", [True])]:
        scen(f"bool.{key}.{tag}", {key: val}, base=base, desc=f"{key} = {toml_value(val)}")

# strings / literals
for key, vals in [("schema_version", [2, 0, "1", 1.0, True]),
                  ("name", [5, True, [], ""]), ("description", [5]),
                  ("plant.model", ["quadratic", "Linear", 1, ""]),
                  ("plant.parameters", [5, "", "nope", "missing.toml", "/nonexistent/x.toml"]),
                  ("controller.type", ["pid", "SMC", 1]),
                  ("controller.transform", ["householder", 1]),
                  ("mission.type", ["spiral", 1])]:
    for i, val in enumerate(vals):
        # a parameter path that does not exist: the message must name that path
        missing_path = key == "plant.parameters" and isinstance(val, str) and val != ""
        scen(f"lit.{key}.{i}", {key: val}, desc=f"{key} = {toml_value(val)}",
             file=val.lstrip("/") if missing_path else "scenario.toml",
             key=None if missing_path else key)

# ======================================================================================
# 2. Scenario files: structure, cross-field rules, surfaces, missions
# ======================================================================================

for key in ["schema_version", "name", "duration", "controller", "controller.type"]:
    scen(f"missing.{key}", {key: DELETE}, desc=f"required key {key} missing")
scen("missing.C1_and_poles", {"controller.C1": DELETE}, key="controller",
     desc="neither controller.C1 nor controller.poles")
scen("both.C1_and_poles", {"controller.poles": [-1.0, -2.0, -3.0]}, key="controller",
     desc="both controller.C1 and controller.poles")
scen("missing.mission.type", {"mission": {"depth": 1.0}}, key="mission",
     desc="mission table without type")
scen("missing.mission.depth", {"mission": {"type": "constant"}}, key="mission.depth",
     desc="constant mission without depth")
for mtype, drop in [("steps", "times"), ("ramp", "z1"), ("yoyo", "cycles"),
                    ("seabed", "profile_csv"), ("seabed", "altitude")]:
    m = dict(MISSIONS[mtype])
    m.pop(drop)
    scen(f"missing.mission.{mtype}.{drop}", {"mission": m}, key=f"mission.{drop}",
         files={"profile.csv": GOOD_CSV}, desc=f"{mtype} mission without {drop}")

UNKNOWN_AT = [("top", "colour"), ("plant", "plant.colour"), ("plant.initial", "plant.initial.x"),
              ("uncertainty", "uncertainty.colour"), ("controller", "controller.kp"),
              ("controller.afsmc", "controller.afsmc.k4"), ("fins", "fins.colour"),
              ("sensors", "sensors.depth"), ("sensors.z", "sensors.z.noise"),
              ("disturbance", "disturbance.heave"),
              ("disturbance.waves", "disturbance.waves.Hz"), ("mission", "mission.colour")]
for where, key in UNKNOWN_AT:
    scen(f"unknown.{where}", {key: 1.0}, key=key, desc=f"unknown key {key}")
scen("unknown.mission.yoyo", {"mission": {**MISSIONS["yoyo"], "depth": 3.0}},
     key="mission.depth", desc="yoyo mission with the constant mission's key depth")
scen("typo.Controller", {"Controller": {"type": "smc"}}, key="Controller",
     desc="table [Controller] (capitalised) next to [controller]")

scen("cross.q_and_q_deg_s", {"plant.initial.q_deg_s": 2.0}, key="plant.initial",
     desc="plant.initial has both q and q_deg_s")
scen("cross.theta_and_theta_deg", {"plant.initial.theta_deg": 5.0}, key="plant.initial",
     desc="plant.initial has both theta and theta_deg")
scen("cross.paper_unc_nonlinear", {"plant.model": "nonlinear", "uncertainty.paper": True},
     key="uncertainty.paper", desc="uncertainty.paper = true with the nonlinear plant")
scen("cross.integral_paper_transform", {"controller.integral_action": True,
                                        "controller.C1": [1.0, 1.0, 1.0, 1.0]},
     key="controller.transform",
     desc='integral_action = true with transform = "paper"')
scen("cross.duration_lt_dt", {"duration": 0.0005}, key="duration",
     desc="duration (0.5 ms) shorter than dt (1 ms)")
scen("cross.duration_not_multiple", {"duration": 1.0005}, key="duration",
     desc="duration 1.0005 s not a multiple of dt 1 ms")
scen("cross.duration_huge_log", {"duration": 1e6}, key="duration",
     desc="duration = 1e6 s at dt 1 ms (1e9 logged rows)")
scen("cross.dt_tiny", {"dt": 1e-300, "controller.period": 1e-3}, key="dt",
     desc="dt = 1e-300 (period 1 ms is 1e297 steps)")
scen("cross.dt_gt_duration", {"dt": 2.0, "controller.period": 2.0}, key="dt",
     desc="dt = period = 2 s > duration 1 s")
for tag, w in [("beyond", [0.5, 2.0]), ("reversed", [0.8, 0.2]), ("equal", [0.5, 0.5]),
               ("neg", [-1.0, 0.5]), ("one", [0.5]), ("three", [0.1, 0.5, 0.9]),
               ("strings", ["a", "b"]), ("scalar", 0.5), ("nan", [math.nan, 0.5]),
               ("lt_dt", [0.0, 0.0001])]:
    scen(f"window.{tag}", {"window": w}, key="window", desc=f"window = {toml_value(w)}")
for tag, p in [("not_multiple", 0.0015), ("lt_dt", 0.0005), ("huge", 1e308)]:
    scen(f"period.{tag}", {"controller.period": p}, key="controller.period",
         desc=f"controller.period = {p} with dt 1 ms")

for tag, c1 in [("len2", [1.02, -1.0]), ("len5", [1.0, 1.0, 1.0, 1.0, 1.0]), ("empty", []),
                ("strings", ["a", "b", "c"]), ("nan", [math.nan, -1.0, -1.46]),
                ("inf", [math.inf, -1.0, -1.46]), ("scalar", 1.02), ("nested", [[1.02, -1.0, -1.46]]),
                ("unstable", [-1.02, 1.0, 1.46]), ("huge", [1e308, -1.0, -1.46])]:
    scen(f"C1.{tag}", {"controller.C1": c1}, key="controller.C1",
         desc=f"controller.C1 = {toml_value(c1)}")
for tag, poles in [("repeated", [-0.5, -0.5, -0.5]), ("positive", [0.5, -0.6, -0.7]),
                   ("zero", [0.0, -0.6, -0.7]), ("count2", [-0.5, -0.6]),
                   ("count4", [-0.5, -0.6, -0.7, -0.8]), ("empty", []),
                   ("nan", [math.nan, -0.6, -0.7]), ("huge", [-1e308, -0.6, -0.7]),
                   ("strings", ["a", "b", "c"])]:
    scen(f"poles.{tag}", {"controller.C1": DELETE, "controller.poles": poles},
         key="controller.poles", desc=f"controller.poles = {toml_value(poles)}")
scen("poles.integral_count3", {"controller.transform": "qr", "controller.integral_action": True,
                               "controller.C1": DELETE, "controller.poles": [-0.5, -0.6, -0.7]},
     key="controller.poles", desc="integral action needs 4 poles, 3 given")

for tag, pct, key in [("unknown", {"M_uw_typo": 10.0}, "M_uw_typo"),
                      ("name", {"name": 10.0}, "name"), ("source", {"source": 0.0}, "source"),
                      ("minus100", {"mass": -100.0}, "mass"), ("plus100", {"mass": 100.0}, "mass"),
                      ("nan", {"mass": math.nan}, "mass"), ("numstr", {"mass": "10"}, "mass"),
                      ("near_minus100", {"mass": -99.9999}, "mass"),
                      ("zero_coefficient", {"x_G": 50.0}, "x_G")]:
    scen(f"coefpct.{tag}", {"uncertainty.coefficient_pct": pct},
         key=f"uncertainty.coefficient_pct.{key}", desc=f"uncertainty.coefficient_pct = {pct}")

for tag, val, expect in [("inf", "inf", "OK"), ("none", "none", "OK"), ("INF", "INF", "OK"),
                         ("neg_inf_str", "-inf", "REFUSED_CLEANLY")]:
    scen(f"fins.max_deg.str_{tag}", {"fins.max_deg": val}, expect=expect, key="fins.max_deg",
         desc=f'fins.max_deg = "{val}" (documented: "inf" allowed)')
scen("fins.max_deg.toml_inf", {"fins.max_deg": math.inf}, expect="OK",
     desc="fins.max_deg = inf (TOML float; the default is inf and the docs say 'or \"inf\"')")
scen("fins.rate_deg_s.str_inf", {"fins.rate_deg_s": "inf"}, expect="OK",
     desc='fins.rate_deg_s = "inf" (documented: "inf" allowed)')
scen("ok.max_pitch_deg_inf", {"max_pitch_deg": math.inf}, expect="OK",
     desc="max_pitch_deg = inf (the default: no limit; control)")
scen("ok.period_multiple", {"controller.period": 0.005}, expect="OK",
     desc="controller.period = 5 ms with dt 1 ms (control)")
scen("ok.initial_degrees", {"plant.initial": {"q_deg_s": 2.0, "theta_deg": 5.0, "z": 1.0}},
     expect="OK", desc="plant.initial with q_deg_s and theta_deg (control)")
scen("ok.coefficient_pct", {"uncertainty.coefficient_pct": {"M_uw": 10.0, "Z_uw": -20.0}},
     expect="OK", desc="uncertainty.coefficient_pct = { M_uw = 10, Z_uw = -20 } (control)")
scen("fins.tau.str_inf", {"fins.tau": "inf"}, key="fins.tau",
     desc='fins.tau = "inf" (the docs table reads as if "inf" were allowed here too)')

scen("waves.Hs_huge", {"disturbance.waves": {"Hs": 1e300}}, key="disturbance.waves.Hs",
     desc="waves Hs = 1e300")
scen("waves.Tp_tiny", {"disturbance.waves": {"Hs": 1.0, "Tp": 1e-300}},
     key="disturbance.waves.Tp", desc="waves Tp = 1e-300")
scen("waves.ok_500", {"disturbance.waves": {"Hs": 1.0, "components": 500}}, expect="OK",
     desc="waves with 500 components (upper bound, valid)")
scen("sensors.rate_hz_huge", {"sensors.z.rate_hz": 1e12}, key="sensors.z.rate_hz",
     desc="sensors.z.rate_hz = 1e12 (above the 1 kHz integration rate)")
scen("sensors.rate_hz_tiny", {"sensors.z.rate_hz": 1e-300}, key="sensors.z.rate_hz",
     desc="sensors.z.rate_hz = 1e-300")
scen("sensors.noise_huge", {"sensors.z.noise_std": 1e300}, key="sensors.z.noise_std",
     desc="sensors.z.noise_std = 1e300")
scen("plant.speed_tiny", {"plant.speed": 1e-300}, key="plant.speed",
     desc="plant.speed = 1e-300 (no fin authority)")

# missions
for tag, m, key in [
        ("steps.unsorted", {"type": "steps", "times": [0.5, 0.0], "depths": [1.0, 0.0]}, "times"),
        ("steps.empty", {"type": "steps", "times": [], "depths": []}, "times"),
        ("steps.mismatch", {"type": "steps", "times": [0.0, 0.5], "depths": [1.0]}, "depths"),
        ("steps.neg_time", {"type": "steps", "times": [-1.0, 0.5], "depths": [0.0, 1.0]}, "times"),
        ("steps.nan_depth", {"type": "steps", "times": [0.0], "depths": [math.nan]}, "depths"),
        ("steps.beyond_duration", {"type": "steps", "times": [0.0, 50.0], "depths": [0.0, 1.0]},
         "times"),
        ("ramp.t1_before_t0", {**MISSIONS["ramp"], "t0": 0.8, "t1": 0.2}, "t1"),
        ("yoyo.top_eq_bottom", {**MISSIONS["yoyo"], "bottom": 0.0}, "bottom"),
        ("yoyo.speed_zero", {**MISSIONS["yoyo"], "vertical_speed": 0.0}, "vertical_speed"),
        ("yoyo.cycles_1e8", {**MISSIONS["yoyo"], "cycles": 10**8}, "cycles"),
        ("seabed.altitude_zero", {**MISSIONS["seabed"], "altitude": 0.0}, "altitude"),
        ("seabed.lookahead_neg", {**MISSIONS["seabed"], "lookahead_s": -1.0}, "lookahead_s")]:
    scen(f"mission.{tag}", {"mission": m}, key=f"mission.{key}",
         files={"profile.csv": GOOD_CSV}, desc=f"mission {toml_value(m)[:90]}")
for mtype in ("steps", "ramp", "yoyo", "seabed"):
    scen(f"mission.{mtype}.valid", {"mission": MISSIONS[mtype]}, expect="OK",
         files={"profile.csv": GOOD_CSV}, desc=f"valid {mtype} mission (control)")

CSV_CASES = [
    ("missing", None, "profile.csv", "profile_csv names a file that does not exist"),
    ("non_numeric", "x,depth\n0.0,20.0\nten,21.0\n", "line 3", "a row with a non-numeric x"),
    ("non_utf8", b"x,depth\n0.0,20.0\n\xff\xfe,21.0\n", "line 3", "a non-UTF-8 byte in a row"),
    ("non_utf8_header", b"\xffx,depth\n0.0,20.0\n10.0,21.0\n", "header",
     "a non-UTF-8 byte in the header"),
    ("one_row", "x,depth\n0.0,20.0\n", "x", "a single data row"),
    ("decreasing", "x,depth\n10.0,20.0\n0.0,21.0\n", "x", "decreasing x"),
    ("repeated_x", "x,depth\n0.0,20.0\n0.0,21.0\n5.0,22.0\n", "x", "a repeated x"),
    ("empty", "", "header", "an empty file"),
    ("header_only", "x,depth\n", "x", "a header and no rows"),
    ("wrong_header", "X,Depth\n0.0,20.0\n10.0,21.0\n", "header", "columns X, Depth"),
    ("nan_depth", "x,depth\n0.0,nan\n10.0,21.0\n", "depth", "a nan depth"),
    ("inf_x", "x,depth\n0.0,20.0\ninf,21.0\n", "x", "an inf abscissa"),
    ("short_row", "x,depth\n0.0,20.0\n10.0\n", "line 3", "a row with one field"),
    ("binary", bytes(range(256)) * 4, "header", "binary garbage"),
]
for tag, content, key, what in CSV_CASES:
    files = {} if content is None else {"profile.csv": content}
    scen(f"csv.{tag}", {"mission": MISSIONS["seabed"]}, key=key, files=files,
         file="profile.csv", desc=f"seabed profile CSV: {what}")
scen("csv.bom", {"mission": MISSIONS["seabed"]}, expect="OK",
     files={"profile.csv": "\ufeff" + GOOD_CSV},
     desc="seabed CSV saved with a UTF-8 BOM (as spreadsheet programs do); valid data")
scen("csv.is_directory", {"mission": {**MISSIONS["seabed"], "profile_csv": "adir"}},
     key="mission.profile_csv", file="adir", files={"adir/keep": "x"},
     desc="profile_csv names a directory")
add(id="csv.relative_to_scenario", kind="cli",
    args=["simulate", "sub/scenario.toml", "--out", "out"], expect="OK", check="outputs",
    files={"sub/scenario.toml": toml_dumps(with_changes(BASE, {"mission": MISSIONS["seabed"]})),
           "sub/profile.csv": GOOD_CSV},
    desc="scenario in sub/ with profile_csv next to it, run from the parent (control)")

# whole-file problems
scen("file.non_utf8", raw=NON_UTF8, key=None, desc="scenario file is not UTF-8")
scen("file.utf8_then_latin1", raw=(toml_dumps(BASE) + '\n# caf\xe9\n').encode("latin-1"),
     key=None, desc="valid TOML with one Latin-1 byte in a comment")
scen("file.empty", raw="", key="schema_version", desc="empty scenario file")
scen("file.binary", raw=bytes(range(256)) * 16, key=None, desc="binary garbage scenario file")
scen("file.toml_syntax", raw="schema_version = 1\nname = \n", key=None,
     desc="TOML syntax error (value missing)")
scen("file.duplicate_key", raw="duration = 2.0\n" + toml_dumps(BASE), key=None,
     desc="key duration defined twice")
scen("file.nested_arrays_5000", raw=toml_dumps(BASE).replace("seed = 0", "seed = " + "[" * 5000
                                                             + "]" * 5000), key="seed",
     desc="seed = 5000 levels of nested arrays [[[...]]]")
scen("file.nested_tables_5000", raw=toml_dumps(BASE) + "\n[fins]\nmax_deg = " + "{ a = " * 5000
     + "1" + " }" * 5000 + "\n", key="fins.max_deg",
     desc="fins.max_deg = 5000 levels of nested inline tables")
scen("file.20MB_number", {"duration": "9" * 20_000_000}, key="duration",
     desc="duration = a 20 MB string of digits", timeout=90)
scen("file.20MB_name_design", {"name": "n" * 20_000_000}, cmd="design", key="name",
     desc="name = a 20 MB string (afsmc design)", timeout=90)
scen("file.20MB_description_simulate", {"description": "d" * 20_000_000}, key="description",
     desc="description = a 20 MB string (afsmc simulate: it becomes the figure title; the "
          "4 GiB address-space limit of the runner turns the blow-up into a MemoryError)",
     timeout=150)
add(id="file.directory", kind="cli", args=["simulate", "adir", "--out", "out"],
    files={"adir/scenario.toml": toml_dumps(BASE)}, dirs=[], file="adir", key=None,
    desc="a directory passed as the scenario")
add(id="file.nonexistent", kind="cli", args=["simulate", "nope.toml", "--out", "out"],
    file="nope.toml", key=None, desc="scenario file does not exist")
add(id="file.dev_null", kind="cli", args=["simulate", "/dev/null", "--out", "out"],
    file="/dev/null", key=None, desc="/dev/null as the scenario")
add(id="file.shipped_name_typo", kind="cli",
    args=["simulate", "paper_case2_afsmc_uncertain.tom", "--out", "out"],
    file="paper_case2_afsmc_uncertain.tom", key=None, desc="shipped scenario name misspelt")

# ======================================================================================
# 3. Parameter files referenced by plant.parameters
# ======================================================================================

params_case("params.valid_copy", expect="OK", desc="vehicle.toml = a valid copy of chen2019 "
            "(control)")
for tag, ch, key in [
        ("mass_nan", {"rigid_body.mass": math.nan}, None),
        ("mass_inf", {"rigid_body.mass": math.inf}, None),
        ("mass_zero", {"rigid_body.mass": 0.0}, None),
        ("mass_neg", {"rigid_body.mass": -1.0}, None),
        ("mass_str", {"rigid_body.mass": "30.48"}, None),
        ("mass_bool", {"rigid_body.mass": True}, None),
        ("mass_huge", {"rigid_body.mass": 1e308}, None),
        ("mass_tiny", {"rigid_body.mass": 1e-300}, None),
        ("Iyy_zero", {"rigid_body.I_yy": 0.0}, None),
        ("weight_nan", {"rigid_body.weight": math.nan}, None),
        ("Z_wdot_positive", {"added_mass.Z_wdot": 35.5}, None),
        ("M_qq_inf", {"quadratic_damping.M_qq": -math.inf}, None),
        ("missing_table", {"fins": DELETE}, "fins"),
        ("missing_key", {"quadratic_damping.M_qq": DELETE}, "quadratic_damping.M_qq"),
        ("unknown_top", {"colour": "red"}, "colour"),
        ("unknown_in_table", {"rigid_body.volume": 0.03}, "rigid_body.volume"),
        ("schema_version_2", {"schema_version": 2}, None),
        ("schema_version_missing", {"schema_version": DELETE}, "schema_version"),
        ("schema_version_str", {"schema_version": "1"}, None),
        ("name_missing", {"name": DELETE}, "name"),
        ("name_int", {"name": 5}, None),
        ("table_is_scalar", {"rigid_body": DELETE, "x": DELETE}, "rigid_body"),
        ("R_singular", {"added_mass.Z_qdot": -math.sqrt(65.98 * 8.33),
                        "added_mass.M_wdot": -math.sqrt(65.98 * 8.33)}, "added_mass"),
        ("no_fin_authority", {"fins.Z_uu_ds": 0.0, "fins.M_uu_ds": 0.0}, "fins")]:
    params_case(f"params.{tag}", ch, key=key, desc=f"vehicle.toml: {tag} "
                f"({', '.join(k + ' = ' + ('<deleted>' if v is DELETE else toml_value(v)) for k, v in ch.items())})")
# coefficient_pct can never flip a sign (the range is (-100, 100)), but it can make R of
# eq. (3) singular: with Z_qdot = -200, M_wdot = -2 in the file, +37.40335 % on Z_qdot gives
# det(R) ~ 1e-13 (computed against the chen2019 numbers)
params_case("params.coefpct_makes_R_singular", base=with_changes(
                CHEN2019, {"added_mass.Z_qdot": -200.0, "added_mass.M_wdot": -2.0}),
            scenario_changes={"uncertainty.coefficient_pct": {"Z_qdot": 37.40335}},
            file="scenario.toml", key="uncertainty.coefficient_pct.Z_qdot",
            desc="valid vehicle.toml (Z_qdot = -200, M_wdot = -2) and coefficient_pct "
                 "{ Z_qdot = 37.40335 }: the changed set has a singular R")
params_case("params.R_indefinite", {"added_mass.Z_qdot": -300.0, "added_mass.M_wdot": -2.0},
            key="added_mass",
            desc="vehicle.toml with Z_qdot = -300, M_wdot = -2: det(R) < 0 (R indefinite, not "
                 "a physical inertia)")
params_case("params.table_is_number", raw=toml_dumps(with_changes(CHEN2019, {"fins": DELETE}))
            .replace('source = ', 'fins = 3\nsource = ', 1), key="fins",
            desc="vehicle.toml: fins = 3 (a number where a table is required)")
params_case("params.non_utf8", raw=NON_UTF8, key=None, desc="vehicle.toml is not UTF-8")
params_case("params.empty", raw="", key="schema_version", desc="vehicle.toml is empty")
params_case("params.toml_syntax", raw="schema_version = 1\n[rigid_body\n", key=None,
            desc="vehicle.toml has a TOML syntax error")
params_case("params.xG_08325_nonlinear", {"rigid_body.x_G": 0.8325}, base=PRESTERO2001,
            key="rigid_body.x_G", scenario_base=BASE_NL,
            desc="prestero2001 with x_G = 0.8325: nonlinear mass matrix "
                 "(m - Z_wdot)(I_yy - M_qdot) - (m x_G + Z_qdot)^2 ~ 0")
params_case("params.xG_singular_exact_nonlinear", {"rigid_body.x_G": X_G_SINGULAR},
            base=PRESTERO2001, key="rigid_body.x_G", scenario_base=BASE_NL,
            desc=f"prestero2001 with x_G = {X_G_SINGULAR!r}: nonlinear mass matrix exactly "
                 "singular")
add(id="params.missing_file", kind="cli", args=["simulate", "scenario.toml", "--out", "out"],
    files={"scenario.toml": toml_dumps(with_changes(BASE, {"plant.parameters": "nope.toml"}))},
    file="nope.toml", key=None,
    desc="plant.parameters = \"nope.toml\" (does not exist)")
add(id="params.relative_to_scenario", kind="cli",
    args=["simulate", "sub/scenario.toml", "--out", "out"], expect="OK", check="outputs",
    files={"sub/scenario.toml": toml_dumps(with_changes(BASE, {"plant.parameters": "v.toml"})),
           "sub/v.toml": toml_dumps(CHEN2019)},
    desc="scenario in sub/ with plant.parameters = \"v.toml\" next to it, run from the parent")
add(id="params.relative_uppercase_ext", kind="cli",
    args=["simulate", "sub/scenario.toml", "--out", "out"], expect="OK", check="outputs",
    files={"sub/scenario.toml": toml_dumps(with_changes(BASE, {"plant.parameters": "v.TOML"})),
           "sub/v.TOML": toml_dumps(CHEN2019)},
    desc="plant.parameters = \"v.TOML\" next to the scenario in sub/ (upper-case extension)")
add(id="params.relative_dotdot", kind="cli",
    args=["simulate", "sub/scenario.toml", "--out", "out"], expect="OK", check="outputs",
    files={"sub/scenario.toml": toml_dumps(with_changes(BASE,
                                                        {"plant.parameters": "../v.toml"})),
           "v.toml": toml_dumps(CHEN2019)},
    desc="plant.parameters = \"../v.toml\" relative to the scenario (control)")
add(id="params.is_directory", kind="cli", args=["simulate", "scenario.toml", "--out", "out"],
    files={"scenario.toml": toml_dumps(with_changes(BASE, {"plant.parameters": "d.toml"})),
           "d.toml/keep": "x"}, file="d.toml", key=None,
    desc="plant.parameters names a directory d.toml/")

# ======================================================================================
# 4. The command line
# ======================================================================================

VALID = toml_dumps(BASE)
add(id="cli.no_args", kind="cli", args=[], key="command", desc="afsmc with no arguments")
add(id="cli.unknown_subcommand", kind="cli", args=["frobnicate"], key="frobnicate",
    desc="unknown subcommand")
add(id="cli.simulate_no_scenario", kind="cli", args=["simulate"], key="scenario",
    desc="afsmc simulate without a scenario")
add(id="cli.simulate_out_no_value", kind="cli", args=["simulate", "scenario.toml", "--out"],
    files={"scenario.toml": VALID}, key="--out", desc="--out without a value")
add(id="cli.unknown_option", kind="cli", args=["simulate", "scenario.toml", "--frob"],
    files={"scenario.toml": VALID}, key="--frob", desc="unknown option --frob")
add(id="cli.out_is_file", kind="cli", args=["simulate", "scenario.toml", "--out", "afile"],
    files={"scenario.toml": VALID, "afile": "not a directory\n"}, file="afile", key="--out",
    desc="--out names an existing regular file")
add(id="cli.out_under_file", kind="cli",
    args=["simulate", "scenario.toml", "--out", "afile/sub"],
    files={"scenario.toml": VALID, "afile": "x\n"}, file="afile", key="--out",
    desc="--out afile/sub where afile is a regular file")
add(id="cli.out_dev_null", kind="cli", args=["simulate", "scenario.toml", "--out", "/dev/null"],
    files={"scenario.toml": VALID}, file="/dev/null", key="--out", desc="--out /dev/null")
add(id="cli.out_proc", kind="cli",
    args=["simulate", "scenario.toml", "--out", "/proc/afsmc_corpus_out"],
    files={"scenario.toml": VALID}, file="/proc/afsmc_corpus_out", key="--out",
    desc="--out in /proc (mkdir fails even for root)")
add(id="cli.out_unwritable_dir", kind="cli",
    args=["simulate", "scenario.toml", "--out", "ro/out"], files={"scenario.toml": VALID},
    dirs=["ro"], chmod={"ro": 0o500}, file="ro", key="--out", check="unwritable",
    desc="--out inside a chmod 500 directory")
add(id="cli.out_unwritable_dir_as_nobody", kind="cli",
    args=["simulate", "scenario.toml", "--out", "ro/out"], files={"scenario.toml": VALID},
    dirs=["ro"], chmod={"ro": 0o500}, file="ro", key="--out", run_as_nobody=True, timeout=180,
    desc="--out inside a chmod 500 directory, run as user nobody (setpriv) when the runner is "
         "root")
add(id="cli.out_deep_new", kind="cli",
    args=["simulate", "scenario.toml", "--out", "a/b/c/d/e/f"], files={"scenario.toml": VALID},
    expect="OK", check="outputs", outdir="a/b/c/d/e/f",
    desc="--out a/b/c/d/e/f (non-existent deep path; should be created)")
add(id="cli.out_nonempty_unrelated", kind="cli",
    args=["simulate", "scenario.toml", "--out", "mydata"],
    files={"scenario.toml": VALID, "mydata/thesis.tex": "precious\n",
           "mydata/timeseries.csv": "my own data, not afsmc's\n"},
    file="mydata", key="--overwrite", check="nonempty_out",
    desc="--out an existing non-empty unrelated directory (with a timeseries.csv of its own), "
         "no --overwrite")
add(id="cli.paper_out_is_file", kind="cli", args=["paper", "--out", "afile"],
    files={"afile": "x\n"}, file="afile", key="--out", desc="afsmc paper --out a regular file")
add(id="cli.design_brokenpipe_head", kind="shell",
    cmd="set -o pipefail; {py} -m afsmc.cli design | head -1", expect="OK", check="brokenpipe",
    desc="afsmc design | head -1 (racy: only fails if head exits before design's last write)")
add(id="cli.design_brokenpipe_closed", kind="shell",
    cmd="set -o pipefail; {py} -m afsmc.cli design | true", expect="OK", check="brokenpipe",
    desc="afsmc design | true (reader closes at once)")
add(id="cli.scenarios_brokenpipe_closed", kind="shell",
    cmd="set -o pipefail; {py} -m afsmc.cli scenarios | true", expect="OK", check="brokenpipe",
    desc="afsmc scenarios | true")
add(id="cli.help", kind="cli", args=["--help"], expect="OK", check="help",
    desc="afsmc --help")
add(id="cli.version", kind="cli", args=["--version"], expect="OK", check="plain_ok",
    desc="afsmc --version")
for sub in ("paper", "design", "simulate", "compare", "envelope", "bench", "scenarios",
            "campaign"):
    add(id=f"cli.help.{sub}", kind="cli", args=[sub, "--help"], expect="OK", check="help",
        desc=f"afsmc {sub} --help (has a description?)")
add(id="cli.scenarios", kind="cli", args=["scenarios"], expect="OK", check="plain_ok",
    desc="afsmc scenarios (control)")
# afsmc envelope (trim and envelope issue)
for opt, value in (("--fin-max-deg", "0"), ("--fin-max-deg", "nan"), ("--fin-max-deg", "91"),
                   ("--pitch-max-deg", "-1"), ("--speed", "0"), ("--speed", "inf"),
                   ("--heave-force", "nan"), ("--current", "inf"), ("--pitch-moment", "x")):
    add(id=f"cli.envelope{opt}={value}", kind="cli",
        args=["envelope", "prestero2001", opt, value, "--out", "out"], key=opt,
        desc=f"afsmc envelope {opt} {value}")
add(id="cli.envelope_speed_range_reversed", kind="cli",
    args=["envelope", "prestero2001", "--speed-range", "2", "1", "--out", "out"],
    key="--speed-range", desc="afsmc envelope --speed-range 2 1")
add(id="cli.envelope_unknown_set", kind="cli", args=["envelope", "remus9000", "--out", "out"],
    file="remus9000", key="<file>", desc="afsmc envelope with an unknown parameter set")
add(id="cli.envelope_ok", kind="cli", args=["envelope", "chen2019", "--out", "out"],
    expect="OK", check="plain_ok", desc="afsmc envelope chen2019 (control)")
# afsmc campaign (Monte Carlo campaigns issue)
CAMPAIGN_OK = """schema_version = 1
name = "corpus"
scenario = "paper_case2_afsmc_uncertain"
controllers = ["smc"]
cases = 2
seed = 1
[factors."uncertainty.coefficient_pct.M_uq"]
distribution = "uniform"
low = -10.0
high = 10.0
"""
for cid, old, new, ckey in (
        ("unknown_key", "seed = 1", "seed = 1\ncolour = 2", "colour"),
        ("cases_string", "cases = 2", 'cases = "2"', "cases"),
        ("cases_zero", "cases = 2", "cases = 0", "cases"),
        ("seed_negative", "seed = 1", "seed = -1", "seed"),
        ("controller_unknown", '["smc"]', '["hinf"]', "controllers.0"),
        ("factor_unknown_key", "M_uq", "M_xx", "factors.uncertainty.coefficient_pct.M_xx"),
        ("factor_low_high", "low = -10.0\nhigh = 10.0", "low = 10.0\nhigh = -10.0",
         "factors.uncertainty.coefficient_pct.M_uq"),
        ("factor_out_of_range", "high = 10.0", "high = 150.0",
         "factors.uncertainty.coefficient_pct.M_uq"),
        ("factor_nan", "high = 10.0", "high = nan", "factors.uncertainty.coefficient_pct.M_uq.high"),
        ("factor_distribution", '"uniform"', '"cauchy"',
         "factors.uncertainty.coefficient_pct.M_uq.distribution"),
        ("factor_on_seed", '"uncertainty.coefficient_pct.M_uq"', '"seed"', "factors.seed"),
        ("factor_on_string", '"uncertainty.coefficient_pct.M_uq"', '"plant.model"',
         "factors.plant.model"),
        ("grid_with_cases", "seed = 1", 'seed = 1\ndesign = "grid"', "cases"),
        ("scenario_missing", '"paper_case2_afsmc_uncertain"', '"nowhere.toml"', "scenario")):
    add(id=f"campaign.{cid}", kind="cli", args=["campaign", "run", "campaign.toml", "--out", "out"],
        files={"campaign.toml": CAMPAIGN_OK.replace(old, new, 1)}, file="campaign.toml", key=ckey,
        desc=f"campaign file: {cid}", timeout=240)
for argv, ckey in ((["--workers", "0"], "--workers"), (["--chunk-size", "-3"], "--chunk-size"),
                   (["--scheduler", "tcp://a:1", "--local-cluster", "2"], "--scheduler")):
    add(id=f"campaign.cli{'_'.join(argv)}", kind="cli",
        args=["campaign", "run", "campaign.toml", "--out", "out"] + argv,
        files={"campaign.toml": CAMPAIGN_OK}, key=ckey, desc=f"afsmc campaign run {argv}",
        timeout=240)
add(id="campaign.status_not_a_campaign", kind="cli", args=["campaign", "status", "."],
    key=None, desc="afsmc campaign status on a folder that is not a campaign")
# afsmc tune and --gains (tuning issue)
for tid, extra, tkey in (
        ("unknown_key", "[tuning]\nbogus = 1\n", "tuning.bogus"),
        ("metric_unknown", "[tuning.objective]\nweights = { IAEE = 1.0 }\n",
         "tuning.objective.weights"),
        ("weights_zero", "[tuning.objective]\nweights = { IAE = 0.0 }\n", "tuning.objective"),
        ("level_one", "[tuning.objective]\nrisk = \"cvar\"\nlevel = 1.0\n",
         "tuning.objective.level"),
        ("risk_unknown", "[tuning.objective]\nrisk = \"worst\"\n", "tuning.objective.risk"),
        ("cases_too_many", "[tuning]\ncases = 3\n", "tuning.cases"),
        ("constraint_negative", "[tuning.constraints]\nIAE = -1.0\n", "tuning.constraints.IAE"),
        ("failure_pct_over_100", "[tuning.constraints]\nmax_failure_pct = 150.0\n", "tuning"),
        ("space_unknown_key", "[tuning.space.smc.gain]\nlow = 1.0\nhigh = 2.0\n",
         "tuning.space.smc.gain"),
        ("space_string_key", "[tuning.space.smc.transform]\nlow = 1.0\nhigh = 2.0\n",
         "tuning.space.smc.transform"),
        ("space_reversed", "[tuning.space.smc.rho]\nlow = 2.0\nhigh = 1.0\n",
         "tuning.space.smc.rho"),
        ("space_log_sign", "[tuning.space.smc.K_star]\nlow = -1.0\nhigh = 1.0\nlog = true\n",
         "tuning.space.smc.K_star"),
        ("space_controller_unknown", "[tuning.space.hinf.x]\nlow = 1.0\nhigh = 2.0\n",
         "tuning.space.hinf")):
    add(id=f"tune.{tid}", kind="cli",
        args=["tune", "campaign.toml", "--controller", "smc", "--trials", "2", "--out", "out"],
        files={"campaign.toml": CAMPAIGN_OK + extra}, file="campaign.toml", key=tkey,
        desc=f"tuning table: {tid}", timeout=240)
for argv, tkey in ((["--controller", "smc", "--trials", "0"], "--trials"),
                   (["--controller", "smc", "--controllers", "smc,pid"], "--controller"),
                   (["--controllers", "smc,hinf", "--trials", "2"], "--controllers"),
                   (["--controller", "smc", "--trials", "2", "--seed", "-1"], "--seed"),
                   (["--controller", "smc", "--trials", "2", "--workers", "0"], "--workers")):
    add(id=f"tune.cli{'_'.join(argv)}", kind="cli",
        args=["tune", "campaign.toml", "--out", "out"] + argv,
        files={"campaign.toml": CAMPAIGN_OK}, key=tkey, desc=f"afsmc tune {argv}", timeout=240)
for gid, text, gkey in (
        ("not_controllers", "[controller]\ntype = \"smc\"\n", "controller"),
        ("empty", "", "controllers"),
        ("type_mismatch", "[controllers.smc]\ntype = \"pid\"\n", "controllers.smc.type"),
        ("bad_value", "[controllers.smc]\ntransform = \"qr\"\npoles = [0.5, -1.0, -2.0]\n",
         "controllers.smc.poles.0"),
        ("unknown_controller", "[controllers.hinf]\ngamma = 1.0\n", "controllers.hinf")):
    add(id=f"gains.{gid}", kind="cli",
        args=["simulate", "paper_case1_smc_uncertain", "--gains", "g.toml", "--out", "out"],
        files={"g.toml": text}, file="g.toml", key=gkey, desc=f"--gains file: {gid}")
add(id="gains.missing_file", kind="cli",
    args=["simulate", "paper_case1_smc_uncertain", "--gains", "nowhere.toml", "--out", "out"],
    file="nowhere.toml", key="<file>", desc="--gains with a missing file")
# afsmc report and [requirements] (report issue)
for rid, extra, rkey in (
        ("unknown_metric", "[requirements]\novershot = 10.0\n", "requirements.overshot"),
        ("bool_bound", "[requirements]\nIAE = true\n", "requirements.IAE"),
        ("statistic_unknown", "[requirements]\nIAE = { max = 1.0, statistic = \"mean\" }\n",
         "requirements.IAE.statistic"),
        ("failure_over_100", "[requirements]\nfailure_pct = 150.0\n",
         "requirements.failure_pct"),
        ("not_a_table", "requirements = 3\n", "requirements")):
    add(id=f"report.campaign_{rid}", kind="cli",
        args=["campaign", "run", "campaign.toml", "--out", "out"],
        files={"campaign.toml": CAMPAIGN_OK + extra}, file="campaign.toml", key=rkey,
        desc=f"campaign [requirements]: {rid}", timeout=240)
add(id="report.not_an_output_folder", kind="cli", args=["report", "."], key=None,
    desc="afsmc report on a folder afsmc did not write")
add(id="report.missing_folder", kind="cli", args=["report", "nowhere"], file="nowhere",
    key=None, desc="afsmc report on a folder that does not exist")
add(id="report.requirements_missing_file", kind="cli",
    args=["report", ".", "--requirements", "nowhere.toml"], file="nowhere.toml", key=None,
    desc="afsmc report --requirements with a missing file")
scen("cross.design_point_trim_linear", {"plant.design_point": "trim"},
     key="plant.design_point", desc="design_point = trim with the linear plant")
add(id="cli.bench_scenarios_abc", kind="cli", args=["bench", "--scenarios", "abc"],
    key="--scenarios", desc="afsmc bench --scenarios abc")
add(id="cli.bench_scenarios_neg", kind="cli", args=["bench", "--scenarios", "-1"],
    key="--scenarios", timeout=240,
    desc="afsmc bench --scenarios -1 (runs the other measurements first)")
add(id="cli.design_nonexistent", kind="cli", args=["design", "nope"], file="nope", key=None,
    desc="afsmc design nope")
add(id="cli.simulate_diverging", kind="cli",
    args=["simulate", "nonlinear_step_paper_gains", "--out", "out"], expect="OK",
    check="diverged", desc="afsmc simulate nonlinear_step_paper_gains (diverges by design): "
                           "exit status should be non-zero, outputs still written")

# output validity of the shipped runs
for name in ("paper_case1_smc_nominal", "paper_case2_afsmc_uncertain", "seabed_following",
             "yoyo_noise_waves", "nonlinear_step_remedies"):
    add(id=f"out.simulate.{name}", kind="cli", args=["simulate", name, "--out", "out"],
        expect="OK", check="outputs", timeout=120,
        desc=f"afsmc simulate {name}: strict JSON, no nan/inf in CSV")
for name in ("paper_case1_smc_nominal", "paper_case2_afsmc_uncertain", "seabed_following",
             "nonlinear_step_remedies", "nonlinear_step_paper_gains"):
    add(id=f"out.design.{name}", kind="cli", args=["design", name], expect="OK",
        check="design_json", desc=f"afsmc design {name}: stdout is strict JSON")
add(id="out.paper", kind="cli", args=["paper", "--out", "out"], expect="OK", check="outputs",
    timeout=180, desc="afsmc paper: every .json strict, no nan/inf in CSVs")
add(id="out.simulate.valid_base", kind="cli", args=["simulate", "scenario.toml", "--out", "out"],
    files={"scenario.toml": VALID}, expect="OK", check="outputs",
    desc="the corpus' base scenario (control)")
add(id="out.simulate.nonlinear_base", kind="cli",
    args=["simulate", "scenario.toml", "--out", "out"], files={"scenario.toml":
                                                                toml_dumps(BASE_NL)},
    expect="OK", check="outputs", desc="the corpus' nonlinear base scenario (control)")
add(id="out.simulate.initial_beyond_bound", kind="cli",
    args=["simulate", "scenario.toml", "--out", "out"],
    files={"scenario.toml": toml_dumps(with_changes(BASE, {"plant.initial.z": 2e4}))},
    key="plant.initial.z", file="scenario.toml", check="diverged",
    desc="plant.initial.z = 2e4 m (beyond the divergence bound 1e4): diverges at t = 0")

# ======================================================================================
# 5. Python API
# ======================================================================================

DESIGN2 = ("from afsmc.scenario import Scenario\n"
           "from afsmc.control import AFSMC, SMC\n"
           "sc = Scenario.load('paper_case2_afsmc_uncertain')\n"
           "design = sc.design()\n"
           "X = np.array([0.02, 0.04, 0.1, 2.0])\n")

for cls in ("AFSMC", "SMC"):
    for n in (3, 10):
        py(f"py.{cls}.step_x_len{n}", DESIGN2 + f"""
c = {cls}(design, 1e-3)
x = np.arange({n}, dtype=float) * 0.01
u1, st1, _ = c.step(x, 0.0, c.init())
u2, st2, _ = c.step(x, 0.0, c.init())
note(f"u = {{u1!r}} (again: {{u2!r}}); state = {{st1.tolist()}}")
if u1 != u2: bad("two identical calls gave different u: it reads past the end of x")
""", key="x", desc=f"{cls}.step with a state vector x of length {n}")
    py(f"py.{cls}.step_state_len3", DESIGN2 + f"""
c = {cls}(design, 1e-3)
u, st, _ = c.step(X, 0.0, np.zeros(3))
note(f"u = {{u!r}}, returned state has length {{len(st)}}: {{st.tolist()}}")
""", key="state", desc=f"{cls}.step with a controller state of length 3 (needs 5)")
    py(f"py.{cls}.step_x_2d", DESIGN2 + f"""
c = {cls}(design, 1e-3)
u, st, _ = c.step(np.tile(X, (2, 1)), 0.0, c.init())
note(f"u = {{u!r}}")
""", key="x", desc=f"{cls}.step with a measurement of shape (2, 4)")
    py(f"py.{cls}.nan_then_good", DESIGN2 + f"""
c = {cls}(design, 1e-3)
st = c.init()
u, st, _ = c.step(X, 0.0, st)
u_nan, st, _ = c.step(np.array([np.nan, 0.04, 0.1, 2.0]), 0.0, st)
note(f"NaN step: u = {{u_nan!r}}, state = {{st.tolist()}}")
for k in range(2000):
    u, st, _ = c.step(X, 0.0, st)
if not (np.isfinite(u) and np.all(np.isfinite(st))):
    bad(f"after 1 NaN measurement and 2000 good ones: u = {{u!r}}, state = {{st.tolist()}} "
        "(the NaN stays in the controller state)")
elif not np.isfinite(u_nan):
    bad(f"recovers afterwards, but the NaN measurement itself gave u = {{u_nan!r}} silently")
else:
    good("recovered")
""", key="x", desc=f"{cls}.step: one NaN measurement then 2000 good ones")
py("py.AFSMC.step_zref_nan", DESIGN2 + """
c = AFSMC(design, 1e-3)
u, st, _ = c.step(X, float('nan'), c.init())
note(f"u = {u!r}, state = {st.tolist()}")
""", key="z_ref", desc="AFSMC.step with z_ref = NaN")
py("py.AFSMC.step_x_strings", DESIGN2 + """
c = AFSMC(design, 1e-3)
u, st, _ = c.step(['a', 'b', 'c', 'd'], 0.0, c.init())
""", key="x", desc="AFSMC.step with x = ['a', 'b', 'c', 'd']")
py("py.AfsmcGains.k3_nan", DESIGN2 + """
from afsmc.control import AfsmcGains
c = AFSMC(design, 1e-3, AfsmcGains(k3=float('nan')))
st = c.init()
for k in range(3):
    u, st, _ = c.step(X, 0.0, st)
note(f"u = {u!r}, state = {st.tolist()}")
""", key="k3", desc="AFSMC(design, gains=AfsmcGains(k3=nan)), then step")
py("py.AfsmcGains.k3_negative", DESIGN2 + """
from afsmc.control import AfsmcGains
c = AFSMC(design, 1e-3, AfsmcGains(k3=-30.0))
note("constructed")
""", key="k3", desc="AFSMC with AfsmcGains(k3=-30) (positive-feedback adaptation)")
py("py.SMC.dt_zero", DESIGN2 + "SMC(design, 0.0)\n", key="dt", desc="SMC(design, dt=0)")

SIM = ("from afsmc.scenario import Scenario\n"
       "from afsmc.sim import simulate\n"
       "from afsmc.models import Disturbance, WaveField\n"
       "sc = Scenario.load('paper_case1_smc_nominal')\n"
       "model, ctrl = sc.design_model(), sc.controller()\n"
       "X0 = np.array([0.02, 0.04, 0.1, 2.0])\n"
       "def show(r):\n"
       "    m = r.scenario_metrics(0)\n"
       "    note(f'status {r.status[0].value}, n_logged {r.n_logged.tolist()}, E_z {m[\"E_z\"]!r},'"
       " f' IAE {m[\"IAE\"]!r}')\n"
       "    if any(not math.isfinite(v) for k, v in m.items() if k != 'settling_time'):\n"
       "        bad('non-finite metrics: ' + str({k: v for k, v in m.items()"
       " if not math.isfinite(v)}))\n")
py("py.simulate.t_end_lt_dt", SIM + "show(simulate(model, ctrl, X0, t_end=0.0005, dt=1e-3))\n",
   key="t_end", desc="simulate(t_end=0.0005, dt=0.001)")
py("py.simulate.x0_nan", SIM + "simulate(model, ctrl, [np.nan, 0, 0, 0], t_end=1.0)\n",
   key="x0", desc="simulate with NaN in x0")
py("py.simulate.x0_len3", SIM + "simulate(model, ctrl, [0.0, 0, 0], t_end=1.0)\n",
   key="x0", desc="simulate with x0 of length 3")
py("py.simulate.huge_t_end_log", SIM + "show(simulate(model, ctrl, X0, t_end=1e6, log=True))\n",
   key="t_end", desc="simulate(t_end=1e6 s, log=True): a 112 GiB log")
py("py.simulate.t_end_1e300_nolog", SIM + "show(simulate(model, ctrl, X0, t_end=1e300, log=False))\n",
   key="t_end", desc="simulate(t_end=1e300, log=False) (finite, but 1e303 steps)")
py("py.simulate.heave_force_nan", SIM + """
show(simulate(model, ctrl, X0, t_end=1.0, disturbance=Disturbance(heave_force=float('nan'))))
""", key="heave_force", desc="simulate(disturbance=Disturbance(heave_force=nan))")
py("py.simulate.waves_components_neg", SIM + """
show(simulate(model, ctrl, X0, t_end=1.0, rng=np.random.default_rng(0),
              disturbance=Disturbance(waves=WaveField(Hs=1.0, components=-1))))
""", key="components", desc="simulate with WaveField(Hs=1, components=-1)")
py("py.simulate.waves_Hs_nan", SIM + """
show(simulate(model, ctrl, X0, t_end=1.0, rng=np.random.default_rng(0),
              disturbance=Disturbance(waves=WaveField(Hs=float('nan')))))
""", key="Hs", desc="simulate with WaveField(Hs=nan)")
py("py.simulate.window_reversed", SIM + """
show(simulate(model, ctrl, X0, t_end=1.0, window=(0.8, 0.2)))
""", key="window", desc="simulate(window=(0.8, 0.2))")
py("py.simulate.window_beyond", SIM + """
show(simulate(model, ctrl, X0, t_end=1.0, window=(5.0, 10.0)))
""", key="window", desc="simulate(window=(5, 10)) with t_end = 1")
py("py.simulate.z_ref_nan", SIM + "simulate(model, ctrl, X0, float('nan'), t_end=1.0)\n",
   key="z_ref", desc="simulate with z_ref = NaN")
py("py.simulate.dt_not_divisor", SIM + "simulate(model, ctrl, X0, t_end=1.0, dt=3e-4)\n",
   key="dt", desc="simulate(dt=3e-4) with a 1 ms controller")
py("py.simulate.log_every_zero", SIM + "simulate(model, ctrl, X0, t_end=1.0, log_every=0)\n",
   key="log_every", desc="simulate(log_every=0)")
py("py.simulate.uncertainty_wrong_count", SIM + """
from afsmc.models import no_uncertainty
simulate(model, ctrl, np.tile(X0, (3, 1)), 0.0, [no_uncertainty()] * 2, t_end=1.0)
""", key="uncertainty", desc="simulate with 3 scenarios and 2 uncertainties")
py("py.Sensor.noise_inf", SIM + """
from afsmc.sim import Sensor, Sensors
show(simulate(model, ctrl, X0, t_end=1.0, rng=np.random.default_rng(0),
              sensors=Sensors(z=Sensor(noise_std=float('inf')))))
""", key="noise_std", desc="simulate with Sensor(noise_std=inf)")
py("py.Fins.max_deg_neg", "from afsmc.sim import Fins\nFins(max_deg=-1.0)\n", key="max_deg",
   desc="Fins(max_deg=-1)")

FUZZ = """
from afsmc.fuzzy import FuzzySystem, TermSet
in1 = TermSet.from_breakpoints(("N", "Z", "P"), (-1, -1, 0, 1, 1))
in2 = TermSet.from_breakpoints(tuple(f"T{i}" for i in range(9)), np.linspace(-1, 1, 11))
out = TermSet.from_triangles(("LO", "HI"), ((-1.5, -1, 0), (0, 1, 1.5)))
rules = [["LO" if j < 4 else "HI" for j in range(9)] for i in range(3)]
fs = FuzzySystem(in1, in2, out, rules)
x1 = np.linspace(-1, 1, 50); x2 = np.linspace(-1, 1, 50)
yb = fs(x1, x2)
ys = np.array([fs(a, b) for a, b in zip(x1, x2)])
if not np.allclose(yb, ys):
    bad(f"batch and scalar evaluation differ: max |diff| = {np.abs(yb - ys).max()}")
else:
    good("batch == scalar")
"""
py("py.fuzzy.batch_scratch_boundscheck", FUZZ, expect="OK", key=None, timeout=240,
   env={"NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": "{tmp}/fresh_numba_cache"},
   desc="FuzzySystem(arrays) with input 2 of 9 terms and an output of 2 "
        "(NUMBA_BOUNDSCHECK=1, fresh cache)")
py("py.fuzzy.batch_scratch_nocheck", FUZZ, expect="OK", key=None, timeout=120,
   desc="the same FuzzySystem on arrays, no bounds check (does batch == scalar?)")
py("py.fuzzy.nan_input", """
from afsmc.fuzzy.paper_units import main_unit
fs = main_unit()
y = fs(float('nan'), 0.0); yb = fs(np.array([np.nan, 0.1]), np.array([0.0, np.inf]))
note(f"scalar {y!r}, batch {yb.tolist()}")
if not (np.isfinite(y) and np.all(np.isfinite(yb))): bad("NaN output")
else: good("fallback as documented")
""", expect="OK", desc="main fuzzy unit at NaN / inf inputs (documented: fallback, control)")
py("py.fuzzy.termset_nan", """
from afsmc.fuzzy import TermSet
TermSet(("A",), [[0.0, np.nan, 1.0, 2.0]], (0.0, 2.0))
""", key="mf", desc="TermSet with a NaN breakpoint")

PARAMS = "from afsmc.params import load_vehicle_params, VehicleParams\n"
py("py.params.load_non_utf8", PARAMS + "load_vehicle_params('v.toml')\n", key="v.toml",
   files={"v.toml": NON_UTF8}, desc="load_vehicle_params on a non-UTF-8 file")
py("py.params.load_directory", PARAMS + "load_vehicle_params('d')\n", key="d",
   files={"d/keep": "x"}, desc="load_vehicle_params on a directory")
py("py.params.replace_mass_nan", PARAMS + "load_vehicle_params('chen2019').replace("
   "mass=float('nan'))\n", key="mass", desc="VehicleParams.replace(mass=nan)")
py("py.params.replace_mass_zero", PARAMS + "load_vehicle_params('chen2019').replace("
   "mass=0.0)\n", key="mass", desc="VehicleParams.replace(mass=0)")
py("py.params.replace_name_int", PARAMS + """
p = load_vehicle_params('chen2019').replace(name=5)
note(f"name = {p.name!r}")
""", key="name", desc="VehicleParams.replace(name=5)")
py("py.params.replace_mass_str", PARAMS + "load_vehicle_params('chen2019').replace(mass='30')\n",
   key="mass", desc="VehicleParams.replace(mass='30')")
py("py.linear_model.U_nan", PARAMS + """
from afsmc.models import linear_model
linear_model(load_vehicle_params('chen2019'), float('nan'))
""", key="U", desc="linear_model(params, U=nan)")
py("py.design.repeated_poles", """
from afsmc.scenario import Scenario
from afsmc.design import sliding_surface
rf = Scenario.load('paper_case1_smc_nominal').regular_form()
sliding_surface(rf, poles=[-1.0, -1.0, -1.0])
""", key="poles", desc="sliding_surface(rf, poles=[-1, -1, -1])")
py("py.design.C1_len2", """
from afsmc.scenario import Scenario
from afsmc.design import sliding_surface
rf = Scenario.load('paper_case1_smc_nominal').regular_form()
sliding_surface(rf, C1=[1.0, 1.0])
""", key="C1", desc="sliding_surface(rf, C1=[1, 1]) (needs 3)")
py("py.design.smc_rho_nan", """
from afsmc.scenario import Scenario
from afsmc.design import sliding_surface, smc_design
rf = Scenario.load('paper_case1_smc_nominal').regular_form()
surf = sliding_surface(rf, C1=[1.02, -1.0, -1.46])
d = smc_design(rf, surf, rho=float('nan'))
note(f"rho = {d.rho!r}")
""", key="rho", desc="smc_design(rho=nan)")
py("py.mission.steps_decreasing", """
from afsmc.sim import Mission
Mission.steps([1.0, 0.0], [0.0, 1.0])
""", key="points", desc="Mission.steps with decreasing times")
py("py.mission.yoyo_cycles_float", """
from afsmc.sim import Mission
m = Mission.yoyo(0.0, 1.0, 0.3, 2.5)
note(f"{len(m.xs)} points")
""", key="cycles", desc="Mission.yoyo(cycles=2.5)")


# ======================================================================================
# Running
# ======================================================================================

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


def names_ok(text: str, case: dict) -> list[str]:
    """What the message fails to name."""
    missing = []
    if case.get("file") and case["file"] not in text:
        missing.append(f"file '{case['file']}'")
    if case.get("key") and not key_regex(case["key"]).search(text):
        missing.append(f"key '{case['key']}'")
    return missing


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
            script += '; echo "@@PIPESTATUS ${PIPESTATUS[*]}" >&2'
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


CLASS_ORDER = ["TRACEBACK", "SILENT", "HANG", "REFUSED_UNCLEAR", "CONTROL_FAILED",
               "RUNNER_ERROR", "UNTESTABLE", "REFUSED_CLEANLY", "OK"]


def _clip(s: str, n: int) -> str:
    s = s.replace("```", "'''")
    return s if len(s) <= n else s[:n] + f"... [{len(s):,} chars]"


def write_report(path: Path, results: list[dict], meta: dict):
    counts = {c: 0 for c in CLASS_ORDER}
    for r in results:
        counts[r["class"]] = counts.get(r["class"], 0) + 1
    L = ["# afsmc bad-input corpus: report", ""]
    for k, v in meta.items():
        L.append(f"- **{k}**: {v}")
    L += ["", "## Summary", "", "| class | cases |", "|---|---|"]
    L += [f"| {c} | {n} |" for c, n in counts.items() if n]
    L.append(f"| **total** | {len(results)} |")
    unexpected = [r for r in results if r["class"] != r["expect"]]
    L += ["", f"{len(unexpected)} of {len(results)} cases differ from the expected behaviour "
          "(bad input: REFUSED_CLEANLY; valid input: OK).", ""]
    L += ["## Problems (TRACEBACK, SILENT, HANG, REFUSED_UNCLEAR, CONTROL_FAILED, RUNNER_ERROR)",
          "", "| id | class | exit | input | what happened |", "|---|---|---|---|---|"]
    for c in CLASS_ORDER[:6]:
        for r in results:
            if r["class"] == c:
                L.append(f"| `{r['id']}` | {c} | {r['rc']} | {r['desc'].replace('|', '/')} | "
                         f"{_clip(r['note'], 300).replace('|', '/').replace(chr(10), ' ')} |")
    L += ["", "## Every case", ""]
    for r in results:
        L += [f"### `{r['id']}` — {r['class']}", "",
              f"- input: {r['desc']}", f"- kind: {r['kind']}; command: `{_clip(r['command'], 200)}`",
              f"- expected: {r['expect']}; got: **{r['class']}**; exit code: {r['rc']}; "
              f"{r['elapsed']:.1f} s"]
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
    ap.add_argument("--python", default=str(Path(__file__).resolve().parents[1] / ".venv" / "bin"
                                            / "python"),
                    help="interpreter of the venv where afsmc is installed")
    ap.add_argument("--out", default="REPORT.md", help="report file (Markdown)")
    ap.add_argument("--only", default=None, help="run only the cases whose id contains this")
    ap.add_argument("--list", action="store_true", help="list the case ids and exit")
    ap.add_argument("--keep", action="store_true", help="keep the per-case directories")
    ap.add_argument("--no-warmup", action="store_true", help="skip the warm-up `afsmc paper`")
    ap.add_argument("--numba-cache", default=str(Path(tempfile.gettempdir()) /
                                                 "afsmc_corpus_numba_cache"))
    ap.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "afsmc_corpus_work"))
    ap.add_argument("--mem-limit-gb", type=float, default=4.0,
                    help="address-space limit per child (0: none)")
    ap.add_argument("--json", default=None, help="also write the raw results as JSON here")
    args = ap.parse_args(argv)

    ids = [c["id"] for c in CASES]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        print(f"duplicate case ids: {sorted(dup)}", file=sys.stderr)
        return 2
    cases = [c for c in CASES if args.only is None or args.only in c["id"]]
    if args.list:
        print("\n".join(f"{c['id']:<50} {c['desc']}" for c in cases))
        return 0
    workroot = Path(args.workdir)
    workroot.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.update({"NUMBA_CACHE_DIR": args.numba_cache, "MPLBACKEND": "Agg",
                "PYTHONUNBUFFERED": "1"})
    env.pop("NUMBA_BOUNDSCHECK", None)
    mem = int(args.mem_limit_gb * 2**30) if args.mem_limit_gb > 0 else 0

    probe = run_process([args.python, "-c", "import afsmc, sys; print(afsmc.__file__); "
                         "print(getattr(afsmc, '__version__', '?')); print(sys.version.split()[0])"],
                        workroot, env, 120, mem)
    afsmc_info = probe["stdout"].split() if probe["rc"] == 0 else ["(afsmc not importable: "
                                                                  + probe["stderr"][-300:] + ")"]
    if not args.no_warmup:
        warm = workroot / "warm"
        print("warm-up: afsmc paper --out", warm, flush=True)
        w = run_process([args.python, "-m", "afsmc.cli", "paper", "--out", str(warm)],
                        workroot, env, 900, 0)
        print(f"  exit {w['rc']} in {w['elapsed']:.0f} s", flush=True)

    results = []
    t_start = time.monotonic()
    for i, case in enumerate(cases, 1):
        r = run_case(case, args.python, env, workroot, mem, args.keep)
        results.append(r)
        print(f"[{i}/{len(cases)}] {r['class']:<16} {r['elapsed']:5.1f}s  {case['id']}",
              flush=True)
    meta = {"date": datetime.datetime.now().isoformat(timespec="seconds"),
            "interpreter": args.python, "afsmc": " ".join(afsmc_info),
            "NUMBA_CACHE_DIR": args.numba_cache,
            "running as root": os.geteuid() == 0,
            "per-child address-space limit": f"{args.mem_limit_gb} GiB" if mem else "none",
            "filter": args.only or "(all)", "cases": len(results),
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
