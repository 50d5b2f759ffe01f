"""The design's soundness checks a report shows beside the results (``checks.json``).

* **Model**: A, B of the design model and its open-loop poles.
* **Design** of each sliding-mode controller (eqs. (6)-(15)): the transform M, C1 and the
  sliding poles eig(A11 - A12 C1) (all in the left half-plane?), K, H, L (eq. (10)), K*, Q, P
  and the Riccati residual of eq. (15), rho, sigma, r_D2 (eq. (14)); any other controller:
  its gains (:meth:`afsmc.control.Controller.describe`).
* **Reaching condition along the run** (eqs. (16), (25)): with V = s P s, eq. (25) gives
  V' <= -lambda_min(Q) |s|^2 + 2 rho sigma (the uncertainty bound R1 of eq. (24) unknown and
  taken as 0), so V must decrease wherever |s| > s_b = sqrt(2 rho sigma / lambda_min(Q)),
  the boundary layer of the continuous law. The check counts the logged samples with
  |s_k| > s_b and, among them, those with V_{k+1} >= V_k: the share of samples outside the
  boundary layer where V is not decreasing (0 is what the theory promises for the design
  model; a reference step, which moves s itself, or sensor noise shows here).
  Reading R17 in docs/paper-reading.md.
* **Trim and fin authority** at the scenario's speed (nonlinear plant): each trim the run
  needs (level flight, the steepest commanded dive and climb) with its fin and pitch, the fin
  limit and the authority left (:func:`afsmc.design.trim`).
"""
from __future__ import annotations

import math

import numpy as np

from ..design import SMCDesign, Trim
from ..scenario import Scenario
from ..sim import SimResult

FORMAT = "afsmc-checks-1"


def _pairs(z) -> list[list[float]]:
    return [[float(np.real(p)), float(np.imag(p))] for p in np.ravel(z)]


def model_record(model) -> dict:
    """A, B of a linear design model and its open-loop poles (eq. (4)).

    Parameters
    ----------
    model : LinearModel
        The design model.

    Returns
    -------
    dict
        U, the parameter set's name, the state names, A, B and the open-loop poles as
        [re, im] pairs.
    """
    return {"U": model.U, "parameter_set": model.params.name, "state": ["w", "q", "theta", "z"],
            "A": model.A.tolist(), "B": model.B.tolist(),
            "open_loop_poles": _pairs(np.sort_complex(np.linalg.eigvals(model.A)))}


def sliding_record(d: SMCDesign) -> dict:
    """The design chain's matrices and diagnostics (eqs. (6)-(15)).

    Parameters
    ----------
    d : SMCDesign
        A single-input sliding design.

    Returns
    -------
    dict
        M, C1, K, H, L, K*, Q, P, the Riccati residual, rho, sigma, r_D2, the sliding poles
        (as [re, im] pairs), whether they are stable and the boundary layer
        (:func:`boundary_layer`).
    """
    poles = np.asarray(d.sliding_poles)
    return {"M": d.M.tolist(), "C1": d.C1.ravel().tolist(), "K": float(d.K[0, 0]),
            "H": d.H.tolist(), "L": d.L.ravel().tolist(), "K_star": float(d.K_star[0, 0]),
            "Q": float(d.Q[0, 0]), "P": float(d.P[0, 0]),
            "riccati_residual": d.riccati_residual, "rho": d.rho, "sigma": d.sigma,
            "r_D2": d.r_D2, "sliding_poles": _pairs(poles),
            "sliding_poles_stable": bool(np.all(np.real(poles) < 0)),
            "boundary_layer": boundary_layer(d)}


def boundary_layer(d: SMCDesign) -> float:
    """s_b = sqrt(2 rho sigma / lambda_min(Q)): outside |s| <= s_b, eq. (25) makes V' < 0.

    Parameters
    ----------
    d : SMCDesign
        The sliding design (rho, sigma, Q).

    Returns
    -------
    float
        s_b, in the units of s (inf when lambda_min(Q) <= 0).
    """
    lam = float(np.min(np.linalg.eigvalsh(np.atleast_2d(d.Q))))
    return math.sqrt(2.0 * d.rho * d.sigma / lam) if lam > 0 else math.inf


def reaching_check(s: np.ndarray, d: SMCDesign) -> dict:
    """The share of logged samples outside the boundary layer where V = s P s does not
    decrease to the next sample (module docstring; eqs. (16), (25)).

    Parameters
    ----------
    s : ndarray
        The logged sliding variable (non-finite samples are dropped).
    d : SMCDesign
        The design that flew (P and the boundary layer).

    Returns
    -------
    dict
        ``boundary_layer`` (s_b), ``samples`` (pairs of samples), ``outside`` (samples with
        |s_k| > s_b), ``not_decreasing`` (of those, with V_{k+1} >= V_k) and
        ``share_not_decreasing`` (their share, 0 when none is outside).
    """
    s = np.asarray(s, dtype=float)
    s = s[np.isfinite(s)]
    P = float(np.atleast_2d(d.P)[0, 0])
    V = P * s * s
    s_b = boundary_layer(d)
    outside = np.abs(s[:-1]) > s_b
    rising = V[1:] >= V[:-1]
    n_out = int(np.count_nonzero(outside))
    n_bad = int(np.count_nonzero(outside & rising))
    return {"boundary_layer": s_b, "samples": int(max(s.size - 1, 0)),
            "outside": n_out, "not_decreasing": n_bad,
            "share_not_decreasing": n_bad / n_out if n_out else 0.0}


def trim_record(t: Trim | str) -> dict:
    """One trim (or the sentence of a flight without one) as plain numbers, degrees.

    Parameters
    ----------
    t : Trim or str
        The trim, or the sentence saying which flight has none.

    Returns
    -------
    dict
        The flight, speed, climb rate, fin and pitch (degrees), w, the fin limit, margin and
        share used, the pitch limit and ``feasible``; for a sentence, only ``flight`` and
        ``feasible`` (False).
    """
    if isinstance(t, str):
        return {"flight": t, "feasible": False}
    limit = math.degrees(t.fin_limit)
    return {"flight": t.flight(), "U": t.U, "climb_rate": t.climb_rate,
            "fin_deg": math.degrees(t.fin), "theta_deg": math.degrees(t.theta),
            "w": t.w, "fin_limit_deg": limit, "fin_margin_deg": math.degrees(t.fin_margin),
            "fin_used_pct": 100.0 * abs(t.fin) / t.fin_limit if math.isfinite(limit) else 0.0,
            "pitch_limit_deg": math.degrees(t.pitch_limit), "feasible": t.feasible}


def controller_checks(controller, result: SimResult | None = None, i: int = 0) -> dict:
    """A controller's design record and, for a sliding-mode one flown in ``result``
    (scenario ``i``), the reaching check along its logged s.

    Parameters
    ----------
    controller : Controller
        The controller.
    result : SimResult, optional
        A run it flew (with a log) for the reaching check.
    i : int
        The scenario of ``result`` to check.

    Returns
    -------
    dict
        ``type``, ``gains`` (:meth:`afsmc.control.Controller.describe`), and where they
        apply ``sliding`` (:func:`sliding_record`), ``reaching`` (:func:`reaching_check`)
        and ``design_warnings``.
    """
    out = {"type": controller.name, "gains": controller.describe()}
    design = getattr(controller, "design", None)
    if isinstance(design, SMCDesign):
        out["sliding"] = sliding_record(design)
        if result is not None and result.info_names[:1] == ("s",) and result.log is not None:
            out["reaching"] = reaching_check(result.series(i)["s"], design)
    warnings = controller.design_warnings()
    if warnings:
        out["design_warnings"] = warnings
    return out


def checks_document(scenarios: list[dict]) -> dict:
    """``checks.json``: one :func:`scenario_checks` record per scenario flown.

    Parameters
    ----------
    scenarios : list of dict
        The :func:`scenario_checks` records.

    Returns
    -------
    dict
        The document: its ``format`` and the ``scenarios``.
    """
    return {"format": FORMAT, "scenarios": scenarios}


def scenario_checks(scenario: Scenario, runs) -> dict:
    """A scenario's design model and trims, and per run (``runs``: (label, controller,
    result) triples) the controller's checks.

    Parameters
    ----------
    scenario : Scenario
        The scenario flown.
    runs : iterable of tuple
        (label, controller, result) of each run.

    Returns
    -------
    dict
        The scenario's name, plant, speed and fin limit, its design model
        (:func:`model_record`), its trims (:func:`trim_record`) and each run's
        :func:`controller_checks` under its label.
    """
    plant = scenario.spec.plant
    trims = [trim_record(t) for t in scenario.feasibility()]
    return {"scenario": scenario.spec.name, "plant": plant.model, "speed": plant.speed,
            "fin_limit_deg": scenario.spec.fins.max_deg,
            "model": model_record(scenario.design_model()),
            "trim": trims,
            "trim_note": None if trims else "linear plant: no trim (the design is taken about "
                                             "the origin of eq. (4))",
            "runs": [{"label": label, **controller_checks(ctrl, res)}
                     for label, ctrl, res in runs]}
