"""The vehicle library: what each shipped parameter set is, where its numbers come from, and how
it flies open loop at its design speed. ``tools/vehicles_doc.py`` writes ``docs/vehicles.md``
from :func:`vehicles_markdown` (a test checks the file is up to date); ``afsmc params list`` and
``afsmc params show`` print :func:`library_rows` and :func:`coefficient_rows`.

The open-loop summary of a set at its design speed U gives two linear models:

* eq. (4), :func:`afsmc.models.linear_model`: the paper's model, about level flight at the
  origin, without hydrostatics (no z_G W restoring moment, no net buoyancy);
* the Jacobian at the level trim, :func:`afsmc.design.trim` and :func:`afsmc.design.linearize`:
  the nonlinear plant's heave-pitch linearisation with its hydrostatics, about the trim the
  set flies as shipped.

and the level trim's fin angle as shipped and with the buoyancy B = W + 7 N (the REMUS 100's
measured excess, Prestero 2001).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..design.trim import linearize, trim
from ..models import linear_model
from ..params import VehicleParams, available_parameter_sets, load_vehicle_params
from ..params.prime import PRIME_POWER
from ..params.vehicle import COEFFICIENT_TABLES, COEFFICIENT_UNITS, COEFFICIENTS

#: Net buoyancy (N) of the second trim of the summary: the REMUS 100's B - W = 306 - 299 N.
TRIM_BUOYANCY_EXCESS = 7.0


class VehicleInfo(NamedTuple):
    """What a shipped set is: the vehicle, its design speed and where that speed is from.

    Parameters
    ----------
    vehicle : str
        The vehicle's name.
    speed : float
        Design (cruise) speed, m/s: the speed of the open-loop summary.
    speed_source : str
        Where the speed comes from (a citation).
    """

    vehicle: str
    speed: float
    speed_source: str


#: The shipped sets' vehicles and design speeds.
VEHICLES: dict[str, VehicleInfo] = {
    "chen2019": VehicleInfo("REMUS 100 (as printed by Chen et al.)", 1.5,
                            "reading R4 (docs/paper-reading.md): REMUS 100 cruise"),
    "prestero2001": VehicleInfo("REMUS 100", 1.5, "Prestero (2001): 1.51 m/s at 1500 rpm; "
                                "cruise 1.54 m/s (Table 8.1) [port]"),
    "prestero2001_sea": VehicleInfo("REMUS 100 (sea-trial tuned)", 1.5,
                                    "as prestero2001"),
    "remus100_fossen": VehicleInfo("REMUS 100 (Fossen's model)", 1.5,
                                   "the REMUS 100 cruise speed of this project (reading R4); "
                                   "Fossen's level trim at 1.5 m/s is 896 rpm"),
    "npsauv2": VehicleInfo("NPS AUV II", 0.012 * 1300.0 * 2.0 * math.pi / 60.0,
                           "MSS npsauv.m/SIMnpsauv.m @736a3d1: the propeller balances the "
                           "drag at u = 0.012 n (rad/s); n = 1300 rpm gives 1.634 m/s [port]"),
    "dsrv": VehicleInfo("DSRV (Healey 1992)", 4.11, "MSS DSRV.m @736a3d1: U0 = 4.11 m/s "
                        "= 8 knots [port]"),
}
#: The design speed of a set not in :data:`VEHICLES` (m/s).
DEFAULT_DESIGN_SPEED = 1.5


def library_rows() -> list[tuple[str, str, str]]:
    """(name, vehicle, source) of every shipped parameter set, by name.

    Returns
    -------
    list of (str, str, str)
        The set's name, its vehicle (``"-"`` when unknown) and its ``source`` citation.
    """
    rows = []
    for name in available_parameter_sets():
        p = load_vehicle_params(name)
        info = VEHICLES.get(name)
        rows.append((name, info.vehicle if info else "-", p.source))
    return rows


def coefficient_rows(params: VehicleParams) -> list[dict]:
    """One record per coefficient of ``params``: name, file key, value, unit and source.

    Parameters
    ----------
    params : VehicleParams
        The set.

    Returns
    -------
    list of dict
        ``{"name", "key", "value", "unit", "source"}`` in the file's order.
    """
    return [{"name": k, "key": f"{COEFFICIENT_TABLES[k]}.{k}", "value": getattr(params, k),
             "unit": COEFFICIENT_UNITS[k], "source": params.sources[k]} for k in COEFFICIENTS]


class OpenLoop(NamedTuple):
    """The open-loop summary of a set (module docstring). Angles in degrees.

    Attributes
    ----------
    speed : float
        The design speed, m/s.
    eig_eq4 : ndarray
        Eigenvalues of eq. (4)'s A (1/s), sorted.
    eig_trim : ndarray
        Eigenvalues of the Jacobian at the level trim as shipped (1/s), sorted.
    fin_deg, theta_deg : float
        Level trim as shipped: stern plane and pitch, deg.
    fin7_deg, theta7_deg : float
        Level trim with B = W + TRIM_BUOYANCY_EXCESS, deg.
    """

    speed: float
    eig_eq4: np.ndarray
    eig_trim: np.ndarray
    fin_deg: float
    theta_deg: float
    fin7_deg: float
    theta7_deg: float


def _sorted(eigs) -> np.ndarray:
    e = np.asarray(eigs, dtype=complex)
    return e[np.lexsort((e.imag, e.real))]


def open_loop(params: VehicleParams, speed: float) -> OpenLoop:
    """Eigenvalues of eq. (4) and of the trim linearisation, and the level trims, at ``speed``.

    Parameters
    ----------
    params : VehicleParams
        The set.
    speed : float
        Forward speed, m/s.

    Returns
    -------
    OpenLoop
        The summary (module docstring).
    """
    t = trim(params, speed)
    buoyant = params.replace(buoyancy=params.weight + TRIM_BUOYANCY_EXCESS)
    t7 = trim(buoyant, speed)
    return OpenLoop(speed, _sorted(np.linalg.eigvals(linear_model(params, speed).A)),
                    _sorted(np.linalg.eigvals(linearize(params, t).A)),
                    math.degrees(t.fin), math.degrees(t.theta), math.degrees(t7.fin),
                    math.degrees(t7.theta))


def format_eigs(eigs) -> str:
    """Eigenvalues as text, 4 decimals, a conjugate pair once as ``a ± bj``.

    Parameters
    ----------
    eigs : array of complex
        Eigenvalues (any order).

    Returns
    -------
    str
        e.g. ``"0, -0.9219, -0.7224 ± 0.5418j"``.
    """
    out, seen = [], []
    for e in _sorted(eigs):
        re, im = round(float(e.real), 4) + 0.0, round(abs(float(e.imag)), 4)
        if im == 0.0:
            out.append(f"{re:.4g}" if re == 0 else f"{re:.4f}")
        elif (re, im) not in seen:
            seen.append((re, im))
            out.append(f"{re:.4f} ± {im:.4f}j")
    return ", ".join(out)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def vehicles_markdown() -> str:
    """The text of ``docs/vehicles.md``: the library, the prime system, the open-loop summary
    and one provenance table per shipped set.

    Returns
    -------
    str
        Markdown, ending in a newline; deterministic (the test compares it with the file).
    """
    names = available_parameter_sets()
    sets = {n: load_vehicle_params(n) for n in names}
    L = ["# Vehicle library", "",
         "<!-- generated by tools/vehicles_doc.py from afsmc.analysis.vehicles; do not edit -->",
         "",
         "Every shipped parameter set (`afsmc params list`, `afsmc params show NAME`), where "
         "each of its numbers comes from, and how it flies open loop. A source marked "
         "**[port]** was taken from a public transcription or code port that cites the "
         "original, not checked against the original itself. Numbers carried over from MSS "
         "(Fossen's Marine Systems Simulator, MIT licence) are facts with a citation; no code "
         "is copied.", "",
         "| set | vehicle | source |", "|---|---|---|"]
    L += [f"| `{n}` | {_cell(v)} | {_cell(s)} |" for n, v, s in library_rows()]
    L += ["", "## Prime system to SI", "",
          "Healey & Lienard (1993) and Healey (1992) publish non-dimensional (prime) "
          "coefficients: forces by 1/2 rho U^2 L^2, moments by 1/2 rho U^2 L^3, lengths by L, "
          "speeds by U (SNAME 1950; Fossen 2021, App. D.2). This package's coefficients are "
          "divided by the powers of U they multiply, so each becomes prime x 1/2 rho L^n "
          "(`afsmc.params.prime`):", "",
          "| coefficient | n |", "|---|---|"]
    L += [f"| `{k}` | {n} |" for k, n in PRIME_POWER.items()]
    L += ["", "The restoring moment M_theta (N m) is M'_theta U^2 x 1/2 rho L^3. Example: "
          "the NPS AUV II's Z'_w = -0.30 with rho = 1025 kg/m^3, L = 5.3 m gives Z_uw = "
          "-0.30 x 0.5 x 1025 x 5.3^2 = -4318.8 kg/m.", "",
          "## Open loop at the design speed", "",
          "Eigenvalues (1/s) of eq. (4) (`linear_model`: about the origin, no hydrostatics) "
          "and of the nonlinear plant's Jacobian at the level trim as shipped (`trim`, "
          "`linearize`: with the z_G W restoring moment and the net buoyancy), states "
          "[w, q, theta, z]; the level trim's stern plane (deg, positive: trailing edge "
          f"down) as shipped and with B = W + {TRIM_BUOYANCY_EXCESS:g} N.", "",
          "| set | U (m/s) | speed from | eq. (4) eigenvalues | trim eigenvalues | fin as "
          f"shipped | fin, B = W + {TRIM_BUOYANCY_EXCESS:g} N (pitch) |",
          "|---|---|---|---|---|---|---|"]
    for n, p in sets.items():
        info = VEHICLES.get(n)
        U = info.speed if info else DEFAULT_DESIGN_SPEED
        o = open_loop(p, U)
        L.append(f"| `{n}` | {U:.4g} | {_cell(info.speed_source if info else '-')} | "
                 f"{format_eigs(o.eig_eq4)} | {format_eigs(o.eig_trim)} | "
                 f"{o.fin_deg + 0.0:+.2f} | {o.fin7_deg + 0.0:+.2f} ({o.theta7_deg + 0.0:+.2f}) |")
    if "dsrv" in sets:
        p = sets["dsrv"]
        alt = p.replace(Z_uq=p.Z_uq - p.mass)
        U = VEHICLES["dsrv"].speed
        o = open_loop(alt, U)
        L += ["", "`dsrv` read the other way (its notes, item 1: Z'_q holding the m U q term, "
              f"Z_uq = {alt.Z_uq:.1f} kg/rad): trim eigenvalues {format_eigs(o.eig_trim)}. "
              "MSS DSRV.m as written (no U/L time scale) has these multiplied by L/U0 = "
              f"{5.0 / U:.3f}."]
    L += ["", "Eq. (4) has no hydrostatics, so theta and z give two zero eigenvalues for every "
          "set; at the trim the z_G W restoring moment (where z_G is not 0) moves the one of "
          "theta. `prestero2001_sea` differs from "
          "`prestero2001` only in M_q|q|, a quadratic term that neither linearisation "
          "contains.", ""]
    for n, p in sets.items():
        L += [f"## `{n}`", "", f"{_cell(p.source)}.", ""]
        if p.notes:
            L += [p.notes.strip(), ""]
        L += ["| coefficient | value | unit | source |", "|---|---|---|---|"]
        L += [f"| `{r['key']}` | {r['value']!r} | {r['unit']} | {_cell(r['source'])} |"
              for r in coefficient_rows(p)]
        L.append("")
    return "\n".join(L)
