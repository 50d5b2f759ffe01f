"""``afsmc export c|fis SCENARIO --out DIR``."""
from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

from ..options import C_PREFIX as DEFAULT_PREFIX
from ..options import add_command, add_gains_option, add_out_options

#: A double build whose fin command differs from the Python controller's by more than this
#: (rad) at any sample fails ``--check`` (the test's bound; the measured difference is 0).
DOUBLE_TOLERANCE = 1e-12
#: A float build beyond this (rad) at any sample fails ``--check`` (a fin resolves about
#: 1.7e-3 rad; measured: 3e-7 to 4e-5 rad).
FLOAT_TOLERANCE = 1e-4
#: A double build with an estimator whose estimate differs from the Python estimator's by
#: more than this, relative to each entry's scale (its largest |value| over the run), at any
#: sample fails ``--check`` (measured: 0). A float build's estimate is measured, not bounded.
DOUBLE_ESTIMATE_TOLERANCE = 1e-12
#: The estimators ``--estimator`` builds.
ESTIMATORS = ("kalman", "complementary")
EXIT_CHECK_FAILED = 1
#: A check longer than this many samples gets a notice of its duration first.
LONG_CHECK_SAMPLES = 500_000
#: Measured cost of one checked sample (s; the Python controller's step is most of it).
CHECK_SECONDS_PER_SAMPLE = 1.2e-4


def _controller(args):
    """(scenario, controller, where its gains come from) of the command's arguments."""
    from ..errors import InputError
    from ..scenario import Scenario
    from ..scenario.gains import gains_option
    scenario = Scenario.load(args.scenario, gains_option(args.gains))
    scenario.check(log=False)                       # an export logs nothing
    if args.controller is None:
        return scenario, scenario.controller(), "[controller]"
    try:
        ctrl, table = scenario.controller_named(args.controller)
    except InputError as exc:
        if exc.source != "--controllers":
            raise
        raise InputError("--controller", "", exc.expected.replace("names from",
                                                                  "a name from"),
                         exc.found) from None
    return scenario, ctrl, table


def _source_text(args, table: str) -> str:
    gains = f" with the gains of {args.gains}" if args.gains else ""
    return f"{args.scenario}, {table}{gains}"


def _estimator(scenario, ctrl, args):
    """The estimator ``--estimator`` names, built on the scenario's design model at its
    design speed, at the controller's period, with its default settings; without the option
    the scenario's own ``[estimator]`` (a kalman or complementary one, with its settings and
    ``offset_free``; an ekf is refused: it has no C yet); None: none."""
    from ..errors import InputError
    own = scenario.spec.estimator
    if args.estimator is None and own.type in ("kalman", "complementary"):
        args.offset_free = bool(args.offset_free or own.offset_free)
        return scenario.estimator(ctrl)
    if args.estimator is None and own.type == "ekf":
        raise InputError(scenario.source, "estimator.type", "kalman or complementary (the "
                         "estimators afsmc exports to C; --estimator names one)", "ekf")
    if args.estimator is None:
        if args.offset_free:
            raise InputError("--offset-free", "", "--estimator kalman (an estimator with "
                             "load offsets)", "no --estimator")
        return None
    from ..estimators import ComplementaryFilter, KalmanFilter
    from ..models import linear_model
    if args.estimator == "complementary":
        if args.offset_free:
            raise InputError("--offset-free", "", "--estimator kalman (an estimator with "
                             "load offsets)", "--estimator complementary")
        return ComplementaryFilter(scenario.design_speed(), ctrl.dt)
    return KalmanFilter(linear_model(scenario.base_vehicle(), scenario.design_speed()),
                        ctrl.dt)


def _generate(ctrl, args, source: str, check: str = "", estimator=None, fin_limit=None):
    from ..errors import InputError
    from .c_code import generate_c
    extra = {} if estimator is None else dict(estimator=estimator,
                                              offset_free=args.offset_free,
                                              fin_limit=fin_limit)
    try:
        return generate_c(ctrl, prefix=args.prefix, precision=args.precision, source=source,
                          check=check, **extra)
    except InputError as exc:
        if exc.key not in ("prefix", "offset_free"):
            raise
        raise InputError("--" + exc.key.replace("_", "-"), "", exc.expected,
                         exc.found) from None


def cmd_export_c(args) -> int:
    from ..outputs import output_folder, print_written, write_json
    scenario, ctrl, table = _controller(args)
    source = _source_text(args, table)
    est = _estimator(scenario, ctrl, args)
    fin_limit = scenario.fins().arrays.max_angle
    src = _generate(ctrl, args, source, estimator=est, fin_limit=fin_limit)
    check = _run_check(scenario, ctrl, src, est) if args.check else None
    passed = check is None or _passed(check, args)
    if check is not None:
        src = _generate(ctrl, args, source, _check_text(check, args, passed), est, fin_limit)
    out = Path(args.out)
    with output_folder(out, "export c", args.overwrite) as tmp:
        names = [p.name for p in src.write(tmp)]
        if check is not None:
            write_json(tmp / "check.json", {**check.record(), "scenario": str(args.scenario),
                                            "passed": passed, "tolerance_rad": _bound(args),
                                            "tolerance_estimate_rel": _est_bound(check, args)})
            names.append("check.json")
    print(f"{ctrl.name}: {args.precision} C99, period {ctrl.dt:g} s, state of "
          f"{ctrl.state_size} ({', '.join(ctrl.state_names)})")
    if est is not None:
        free = ", offset-free" if args.offset_free else ""
        print(f"  on the {est.name} estimator, state of {est.state_size}{free}: "
              f"{src.prefix}_estimate, {src.prefix}_step_nav")
    if check is not None:
        print(f"  {check.summary()}")
        if not passed:
            print(f"  check FAILED: {_failure(check, args)}")
    print_written(out, names)
    return 0 if passed else EXIT_CHECK_FAILED


def _bound(args) -> float:
    return DOUBLE_TOLERANCE if args.precision == "double" else FLOAT_TOLERANCE


def _est_bound(check, args) -> float | None:
    """The bound on the estimate's relative difference (None: not bounded, no estimator or a
    float build)."""
    if check.estimator is None or args.precision != "double":
        return None
    return DOUBLE_ESTIMATE_TOLERANCE


def _passed(check, args) -> bool:
    bound = _est_bound(check, args)
    return check.ok and check.max_abs_du <= _bound(args) and \
        (bound is None or check.max_rel_dout <= bound)


def _failure(check, args) -> str:
    reasons = []
    if not check.max_abs_du <= _bound(args):
        reasons.append(f"max |u_C - u_Python| = {check.max_abs_du:.3g} rad > "
                       f"{_bound(args):g} rad")
    bound = _est_bound(check, args)
    if bound is not None and not check.max_rel_dout <= bound:
        reasons.append(f"the estimate differs by {check.max_rel_dout:.3g} of its scale > "
                       f"{bound:g}")
    if not check.ok:
        flies = (f"afsmc compare {args.scenario} --controllers {check.controller}"
                 if args.controller else f"afsmc simulate {args.scenario}")
        reasons.append(f"the loop {check.status_name} at t = {check.t_flown:.3f} s, so the "
                       f"code was compared over that part only ({flies} shows the run)")
    return "; ".join(reasons)


def _check_text(check, args, passed: bool) -> str:
    from .c_check import C_FLAGS
    verdict = "Passed" if passed else f"FAILED: {_failure(check, args)}"
    who = "the Python controller" if check.estimator is None else \
        ("the Python estimator and controller (afsmc's navigation layer)")
    what = "measurements" if check.estimator is None else \
        "held measurements and mask of fresh samples"
    bound = f"bound {_bound(args):g} rad"
    est = _est_bound(check, args)
    if est is not None:
        bound = f"bounds {_bound(args):g} rad on the command, {est:g} of its scale on the " \
                "estimate"
    elif check.estimator is not None:
        bound += " on the command; the float estimate is measured, not bounded"
    return (f"Compiled by `{check.compiler} {' '.join(C_FLAGS)}` and flown through ctypes in "
            f"closed loop against afsmc's plant on `{args.scenario}` (its plant, fins, "
            f"sensors, disturbance and mission) for {check.t_flown:g} s, {who} "
            f"stepped on the same {what} at every sample: {check.summary()}. {verdict} "
            f"({bound}; `afsmc export c --check`, check.json).")


def _run_check(scenario, ctrl, src, estimator=None):
    from ..errors import InputError
    from ..sim.stepper import PlantStepper
    from .c_check import CompileError, NoCompiler, check_c
    import os
    import sys
    stepper = PlantStepper.from_scenario(scenario, period=ctrl.dt)
    samples = int(round(scenario.spec.duration / ctrl.dt))
    if samples > LONG_CHECK_SAMPLES:
        print(f"afsmc: --check flies {samples:,} samples of {ctrl.dt:g} s; about "
              f"{samples * CHECK_SECONDS_PER_SAMPLE / 60:,.0f} min (Ctrl-C stops it; a shorter "
              "duration in the file checks less)", file=sys.stderr)
    try:
        return check_c(ctrl, stepper, src, samples=samples, estimator=estimator)
    except NoCompiler as exc:
        raise InputError("--check", "CC", "a C compiler (cc, gcc or clang on the PATH, or $CC)",
                         f"{exc}; install one (apt-get install gcc) or export without --check"
                         ) from None
    except CompileError as exc:
        hint = "" if os.environ.get("CC") else \
            " (with a standard gcc or clang this is a bug in afsmc: please report it)"
        raise InputError("--check", "CC", "a C compiler that builds and links the generated "
                         "C99 with the flags of the check", f"{exc}{hint}") from None


def cmd_export_fis(args) -> int:
    from ..control import AFSMC
    from ..errors import InputError
    from ..fuzzy import paper_unit_files
    from ..outputs import output_folder, print_written
    _, ctrl, table = _controller(args)
    if not isinstance(ctrl, AFSMC):
        raise InputError(str(args.scenario), "controller.type" if args.controller is None
                         else "--controller", "an afsmc controller (the fuzzy units belong "
                         "to the AFSMC; --controller afsmc)", repr(ctrl.name))
    files = paper_unit_files(main=ctrl.main, aux=ctrl.aux)
    out = Path(args.out)
    with output_folder(out, "export fis", args.overwrite) as tmp:
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
    print(f"the fuzzy units of {args.scenario}, {table} (MATLAB Fuzzy Logic Toolbox, "
          "readfis; docs/fis.md)")
    print_written(out, files)
    return 0


def add_parser(sub, epilog: str) -> None:
    p = sub.add_parser(
        "export", help="the controller leaves the simulator: C99 source, MATLAB .fis",
        description=textwrap.fill(
            "Export a scenario's controller: 'c' writes C99 source for the vehicle's computer "
            "(docs/export-c.md), 'fis' the AFSMC's fuzzy units as MATLAB Fuzzy Logic Toolbox "
            ".fis files (docs/fis.md).", 92),
        epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    what = p.add_subparsers(dest="export_command", required=True, metavar="WHAT")
    c = add_command(
        what, "c", "C99 header and source of the scenario's controller",
        ("Write PREFIX.h, PREFIX.c and README.md: the scenario's controller (or --controller "
         "NAME of its [controllers] tables or presets) in C99 with its design constants "
         "baked in as static const, fixed-size arrays, no allocation, <math.h> only; "
         "PREFIX_init(state) and PREFIX_step(state, measurements, references, "
         "&fin_command) with the Python controller's state vector and period. --check "
         "compiles it with the system C compiler (-std=c99 -Wall -Wextra -Werror -O2 "
         "-ffp-contract=off) and "
         "flies it in closed loop against afsmc's plant for the scenario's duration, "
         "comparing its fin command with the Python controller's at every sample "
         "(check.json; exit status 1 when the check fails: the loop diverged, or the "
         "commands differ by more than 1e-12 rad, 1e-4 rad for a float build; the files "
         "are written). --estimator NAME adds the state estimator (kalman: the linear "
         "Kalman filter with load offsets on the scenario's design model; complementary: "
         "the depth-rate complementary filter) at the controller's period, with "
         "PREFIX_estimate(est, y, fresh, u, out) and PREFIX_step_nav(nav, y, fresh, "
         "references, &fin_command, est_out), which runs the estimator and then the law on "
         "its estimate as the simulator does (--offset-free: less the estimated trim, plus "
         "its fin); --check then also compares the estimate with the Python estimator's at "
         "every sample (1e-12 of its scale for a double build)."), cmd_export_c, epilog)
    c.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    add_gains_option(c)
    c.add_argument("--controller", default=None, metavar="NAME",
                   help="a controller type of the scenario's [controllers] tables or presets "
                        "(afsmc, smc, bl_smc, stsmc, pid, lqr, lqi, adrc); default: its "
                        "[controller]")
    c.add_argument("--precision", choices=("double", "float"), default="double",
                   help="arithmetic of the generated code (default: double)")
    c.add_argument("--prefix", default=DEFAULT_PREFIX,
                   help=f"prefix of the C names and files (default: {DEFAULT_PREFIX})")
    c.add_argument("--check", action="store_true",
                   help="compile and fly the code against afsmc's plant before writing")
    c.add_argument("--estimator", choices=ESTIMATORS, default=None,
                   help="also export a state estimator and the navigation step that flies "
                        "the law on its estimate (kalman: on the scenario's design model at "
                        "its design speed, default noise; complementary: default tau and DVL "
                        "gain); default: none, the law reads the measurements")
    c.add_argument("--offset-free", action="store_true",
                   help="with --estimator kalman: the law flies the estimate less the "
                        "estimated trim and the trim's fin is added to its command")
    add_out_options(c, "export_c")
    f = add_command(
        what, "fis", "the AFSMC's fuzzy units as MATLAB .fis files",
        ("Write main.fis and aux.fis: the main and auxiliary fuzzy units of the scenario's "
         "AFSMC in the text format of MATLAB's Fuzzy Logic Toolbox (readfis, evalfis): "
         "the weighted centre of eqs. (27)-(28) as a sugeno system with wtaver, a centroid "
         "unit as mamdani. afsmc.fuzzy.read_fis reads them back exactly (docs/fis.md)."),
        cmd_export_fis, epilog)
    f.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    add_gains_option(f)
    f.add_argument("--controller", default=None, metavar="NAME",
                   help="the scenario's controller table to take the units from (afsmc); "
                        "default: its [controller]")
    add_out_options(f, "export_fis")
