"""C99 source of a configured depth controller, for the vehicle's computer.

:func:`generate_c` turns any controller of the family (AFSMC with both fuzzy units, SMC,
boundary-layer SMC, super-twisting SMC, PID, LQR, LQI, ADRC) into a header and a source file:
the design constants baked in as ``static const``, fixed-size arrays, no dynamic allocation,
no other global state, only ``<math.h>``. The interface (``PREFIX.h``)::

    void PREFIX_init(PREFIX_state *state);
    int  PREFIX_step(PREFIX_state *state, const PREFIX_measurements *y,
                     const PREFIX_references *ref, PREFIX_real *fin_command);

with the Python controller's state vector (same length, same slots: ``PREFIX_STATE_<NAME>``)
and sample period (``PREFIX_PERIOD``). The step is the package's compiled law written out in C,
operation for operation (the templates in ``templates/``, one per law); a test compiles it
with ``-std=c99 -Wall -Wextra -Werror -O2 -ffp-contract=off``, flies it in closed loop against
the package's plant with fins and noisy sensors, and checks its fin command against the compiled Python
controller at every sample (:mod:`afsmc.export.c_check`).

With ``estimator=`` (a :class:`~afsmc.estimators.KalmanFilter` or
:class:`~afsmc.estimators.ComplementaryFilter` at the controller's period) the same files also
carry the estimator and the navigation step that flies the law on its estimate, as the
simulator's navigation layer does (:mod:`afsmc.sim.navigation`)::

    void PREFIX_estimator_init(PREFIX_estimator_state *est);
    int  PREFIX_estimate(PREFIX_estimator_state *est, const PREFIX_real y[4],
                         const PREFIX_real fresh[4], PREFIX_real u,
                         PREFIX_real out[PREFIX_EST_OUT_SIZE]);
    void PREFIX_nav_init(PREFIX_nav_state *nav);
    int  PREFIX_step_nav(PREFIX_nav_state *nav, const PREFIX_real y[4],
                         const PREFIX_real fresh[4], const PREFIX_references *ref,
                         PREFIX_real *fin_command, PREFIX_real est_out[PREFIX_EST_OUT_SIZE]);

``PREFIX_estimate`` is the estimator's compiled step (:mod:`afsmc.estimators.contract`: the
same state vector, ``out`` and ``info``), written out in C operation for operation from one
template per estimator (``templates/estimators/NAME.c.j2``, registered in
:data:`_ESTIMATORS`); ``PREFIX_step_nav`` runs it with the last command clipped to the fins'
limit, then the law on the estimate (less the estimated trim with ``offset_free``), then adds
the trim's fin with ``offset_free``: the kernel's ``_estimate_full`` and ``_command_full``.

``precision="float"`` writes the same code in single precision (``float`` constants and
arithmetic, the ``f`` functions of ``<math.h>``), for a vehicle computer with a single-precision
FPU; its deviation from the double build is measured by the same check, not promised.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..control import (ADRC, AFSMC, LQI, LQR, PID, SMC, BoundaryLayerSMC, Controller,
                       SuperTwistingSMC)
from ..control.contract import INFO_SIZE
from ..errors import InputError
from ..estimators import ComplementaryFilter, KalmanFilter
from ..estimators import complementary as _complementary
from ..estimators import kalman as _kalman
from ..estimators.contract import EST_INFO_NAMES, EST_INFO_SIZE, EST_OUT, OUT_NAMES, OUT_P
from ..options import C_PREFIX as DEFAULT_PREFIX

PRECISIONS = ("double", "float")
NOT_CHECKED = ("Not checked at export. `afsmc export c SCENARIO --check` compiles this code with "
               "the system C compiler and flies it in closed loop against afsmc's plant, "
               "comparing its fin command with the Python controller's at every sample.")
NOT_CHECKED_NAV = ("Not checked at export. `afsmc export c SCENARIO --estimator NAME --check` "
                   "compiles this code with the system C compiler and flies it in closed loop "
                   "against afsmc's plant, comparing its fin command and estimate with the "
                   "Python estimator's and controller's at every sample.")

#: The law template (``templates/laws/NAME.c.j2``, the name of the module of its Python law,
#: ``afsmc.control.NAME``) and a one-line description, per noun.
_LAWS = {
    AFSMC: ("afsmc", "adaptive fuzzy SMC, eqs. (29), (31)"),
    SMC: ("smc", "robust SMC, eqs. (11)-(14), (30)"),
    BoundaryLayerSMC: ("bl_smc", "SMC with a boundary layer, Slotine & Li 1991"),
    SuperTwistingSMC: ("stsmc", "super-twisting SMC, Levant 1993"),
    PID: ("pid", "successive-loop PID, Fossen 2021"),
    LQR: ("lqr", "LQR state feedback"),
    LQI: ("lqr", "LQR with the depth integral"),
    ADRC: ("adrc", "linear ADRC cascade, Gao 2003"),
}
_MATH = {"double": dict(fabs="fabs", sqrt="sqrt", exp="exp", copysign="copysign", sin="sin",
                        cos="cos"),
         "float": dict(fabs="fabsf", sqrt="sqrtf", exp="expf", copysign="copysignf",
                       sin="sinf", cos="cosf")}
_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while _Bool _Complex _Imaginary".split())
#: A floating literal of the rendered code (made single precision in a float build).
_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")


def _kalman_context(est: KalmanFilter) -> dict:
    p = est.params
    k = _kalman
    return {"consts": [_const("EST_AD", p.Ad, "discrete state matrix (KF-3)"),
                       _const("EST_BD", p.Bd, "discrete fin input (KF-3)"),
                       _const("EST_QD", p.Qd, "discrete process noise (KF-4)"),
                       _const("EST_R", p.R, "measurement variances w, q, theta, z (KF-5)"),
                       _const("EST_P0", p.P0, "initial variances of the states not sampled"),
                       _const("EST_GATE", p.gate, "innovation gate on nu^2 / S; INFINITY: "
                              "none")],
            "layout": {"N": k.N_S, "FLAG": k.S_FLAG, "X": k.S_X, "P": k.S_P, "T": k.S_T,
                       "V": k.S_V, "RUN": k.S_RUN},
            "max_refused": k.MAX_REFUSED_IN_A_ROW}


def _complementary_context(est: ComplementaryFilter) -> dict:
    p = est.params
    assert est.state_size == _complementary.STATE_SIZE
    return {"consts": [_const("EST_U", p.U, "forward speed (m/s)"),
                       _const("EST_L1", p.l1, "2 / tau (1/s), (CF-1)"),
                       _const("EST_L2", p.l2, "1 / tau^2 (1/s^2), (CF-1)"),
                       _const("EST_DVL_GAIN", p.dvl_gain, "share of a DVL innovation taken")]}


#: The estimator template (``templates/estimators/NAME.c.j2``, the name of the module of its
#: Python step, ``afsmc.estimators.NAME``), a one-line description and the function giving
#: the template's variables (its ``consts``, and what else it reads), per noun. A template
#: defines ``static void estimator_update(real *s, const real y[4], const real fresh[4],
#: real u, real *out, real *info)``: the compiled step of the estimator contract on the state
#: vector ``s``, with the estimator's period ``EST_DT``; the rest (the public functions,
#: the navigation step) is the same for every estimator (``navigation.c.j2``).
_ESTIMATORS = {
    KalmanFilter: ("kalman", "linear Kalman filter, depth plane + load offsets",
                   _kalman_context),
    ComplementaryFilter: ("complementary", "depth-rate complementary filter",
                          _complementary_context),
}


def estimator_of(estimator) -> tuple:
    """(template, description, context function) of an estimator the exporter knows."""
    for cls, entry in _ESTIMATORS.items():
        if type(estimator) is cls:
            return entry
    known = ", ".join(v[0] for v in _ESTIMATORS.values())
    raise InputError("<argument>", "estimator", f"one of afsmc's estimators ({known})",
                     type(estimator).__name__)


@dataclass(frozen=True)
class CSource:
    """Generated files of one controller: ``files`` maps a file name to its text.

    Attributes
    ----------
    prefix : str
        The C names' prefix (the files are ``PREFIX.h`` and ``PREFIX.c``).
    precision : str
        ``"double"`` or ``"float"``.
    controller : str
        The controller's type (``"afsmc"``, ...).
    files : dict
        File name -> its text.
    estimator : str
        The estimator's type (``"kalman"``, ...), "" for the controller alone.
    offset_free : bool
        Whether the navigation step flies the estimate less the estimated trim and adds the
        trim's fin.
    fin_limit : float
        The fins' limit (rad; inf: none) the navigation step clips the estimator's ``u`` to.
    est_state_size : int
        The estimator's state length (0 without one).
    """

    prefix: str
    precision: str
    controller: str
    files: dict
    estimator: str = ""
    offset_free: bool = False
    fin_limit: float = math.inf
    est_state_size: int = 0

    @property
    def header(self) -> str:
        """The text of ``PREFIX.h``, the interface."""
        return self.files[f"{self.prefix}.h"]

    @property
    def source(self) -> str:
        """The text of ``PREFIX.c``, the controller."""
        return self.files[f"{self.prefix}.c"]

    def write(self, folder) -> list[Path]:
        """Write every file into ``folder`` (which must exist); returns the paths.

        Parameters
        ----------
        folder : str or Path
            An existing folder.

        Returns
        -------
        list of Path
            The files written (UTF-8), in the order of ``files``.
        """
        folder = Path(folder)
        paths = []
        for name, text in self.files.items():
            path = folder / name
            path.write_text(text, encoding="utf-8")
            paths.append(path)
        return paths


def literal(x: float) -> str:
    """A C literal that reads back as exactly the double ``x`` (INFINITY for inf)."""
    x = float(x)
    if math.isnan(x):
        raise ValueError("NaN has no place in a controller's constants")
    if math.isinf(x):
        return "INFINITY" if x > 0 else "(-INFINITY)"
    text = repr(x)
    return f"({text})" if text.startswith("-") else text


def _array(values) -> str:
    a = np.asarray(values, dtype=float)
    if a.ndim == 1:
        return "{" + ", ".join(literal(v) for v in a) + "}"
    return "{\n    " + ",\n    ".join(_array(row) for row in a) + "\n}"


def _const(name: str, value, doc: str = "") -> dict:
    a = np.asarray(value, dtype=float)
    dims = "".join(f"[{n}]" for n in a.shape)
    return {"name": name, "decl": f"real {name}{dims}",
            "init": literal(a) if a.ndim == 0 else _array(a), "doc": doc}


def check_prefix(prefix) -> str:
    """A prefix for the C names: an identifier of letters, digits and '_', not a C keyword."""
    if not (isinstance(prefix, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,40}", prefix)
            and prefix not in _C_KEYWORDS):
        raise InputError("<argument>", "prefix", "a C identifier (letters, digits and '_', "
                         "not starting with a digit, at most 41 characters, not a C keyword)",
                         repr(prefix))
    return prefix


def comment_text(text: str) -> str:
    """``text`` made safe inside a C block comment: no comment delimiters, no control
    characters (a file path written into the header)."""
    text = "".join(ch if ch.isprintable() else "?" for ch in str(text))
    return text.replace("*/", "* /").replace("/*", "/ *")


def law_of(controller) -> tuple[str, str]:
    """(template, description) of a controller the exporter knows."""
    for cls, law in _LAWS.items():
        if type(controller) is cls:
            return law
    known = ", ".join(sorted({v[0] for v in _LAWS.values()} | {"lqi"}))
    raise InputError("<argument>", "controller", f"one of afsmc's controllers ({known})",
                     type(controller).__name__)


def _sliding_consts(ctrl) -> list[dict]:
    sa = ctrl.sliding
    return [_const("M", sa.M, "transform of eq. (6)"), _const("C1", sa.C1, "eq. (9)"),
            _const("L", sa.L, "eq. (10)"), _const("K", sa.K, "eq. (10)"),
            _const("K_STAR", sa.K_star, "reaching dynamics, eq. (13)"),
            _const("B2", sa.B2, "regular-form input gain, eq. (7)"),
            _const("P_RIC", sa.P, "Riccati solution, eq. (15)"), _const("RHO", sa.rho),
            _const("SIGMA", sa.sigma), _const("R_D2", sa.r_D2),
            _const("OP_W", sa.op.w, "operating point: heave velocity (m/s)"),
            _const("OP_THETA", sa.op.theta, "pitch (rad)"),
            _const("OP_FIN", sa.op.fin, "fin angle (rad)"),
            _const("TAU_SDOT", ctrl.tau_sdot, "s_dot filter time constant (s), reading R11"),
            _const("U_LIMIT", ctrl.u_limit, "anti-windup limit (rad); INFINITY: off")]


def _unit(tag: str, fis) -> dict:
    centroid = fis.defuzzifier != 0
    return {"tag": tag, "n1": fis.in1.shape[0], "n2": fis.in2.shape[0],
            "no": fis.out_mf.shape[0], "n_grid": fis.grid.shape[0] if centroid else 0,
            "in1": _array(fis.in1), "in2": _array(fis.in2), "out_mf": _array(fis.out_mf),
            "out_centre": _array(fis.out_centre), "grid": _array(fis.grid),
            "rules": "{" + ", ".join(str(int(k)) for k in fis.rules.ravel()) + "}",
            "lo1": literal(fis.lo1), "hi1": literal(fis.hi1), "lo2": literal(fis.lo2),
            "hi2": literal(fis.hi2), "and_min": int(fis.and_method != 0),
            "fallback": literal(fis.fallback), "partition1": int(fis.partition1),
            "partition2": int(fis.partition2), "centroid": centroid}


def _law_context(ctrl) -> dict:
    """The template variables of the law of ``ctrl``: its constants and flags."""
    p = ctrl.params
    if isinstance(ctrl, (AFSMC, SMC, BoundaryLayerSMC, SuperTwistingSMC)):
        consts = _sliding_consts(ctrl)
        ctx = {"sliding": True, "n_sliding": ctrl.sliding.M.shape[0],
               "integral": ctrl.sliding.M.shape[0] == 5}
        if isinstance(ctrl, AFSMC):
            g = ctrl.gains
            consts += [_const("G_K1", g.k1, "main unit's input scalings"), _const("G_K2", g.k2),
                       _const("G_K3", g.k3, "output scaling"),
                       _const("G_A1", g.a1, "auxiliary unit's input scalings"),
                       _const("G_A2", g.a2)]
            units = [_unit("MAIN_UNIT", p.ap.main), _unit("AUX_UNIT", p.ap.aux)]
            ctx.update(fuzzy=True, units=units,
                       any_weighted=any(not u["centroid"] for u in units),
                       any_centroid=any(u["centroid"] for u in units),
                       max_terms=max(max(u["n2"], u["no"]) for u in units))
        elif isinstance(ctrl, BoundaryLayerSMC):
            consts.append(_const("PHI", ctrl.phi, "boundary layer width (units of s)"))
        elif isinstance(ctrl, SuperTwistingSMC):
            consts += [_const("ST_K1", p.k1), _const("ST_K2", p.k2)]
        return {**ctx, "consts": consts}
    if isinstance(ctrl, PID):
        names = {"Kp_z": "KP_Z", "inv_T_z": "INV_T_Z", "theta_max": "THETA_MAX",
                 "Kp_theta": "KP_THETA", "Kd_theta": "KD_THETA", "Ki_theta": "KI_THETA",
                 "T_f": "T_F", "w_ref": "W_REF", "u_limit": "U_LIMIT", "theta0": "THETA0",
                 "fin0": "FIN0", "K_w": "K_W", "w0": "W0"}
        return {"consts": [_const(c, getattr(p, f)) for f, c in names.items()]}
    if isinstance(ctrl, (LQR, LQI)):
        return {"integral": p.K.shape[0] == 5,
                "consts": [_const("K_FB", p.K, "state feedback gain"),
                           _const("U_LIMIT", p.u_limit), _const("OP_W", p.op.w),
                           _const("OP_THETA", p.op.theta), _const("OP_FIN", p.op.fin)]}
    names = ("w_cz", "l1", "l2", "b_z", "theta_max", "kp", "kd", "beta1", "beta2", "beta3",
             "b_theta", "u_limit", "theta0", "fin0")
    return {"consts": [_const(n.upper(), getattr(p, n)) for n in names]}


def _environment():
    import jinja2
    return jinja2.Environment(loader=jinja2.PackageLoader("afsmc.export", "templates"),
                              undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                              autoescape=False)


def _drop_unused(text: str, consts: list[dict]) -> str:
    """Remove the declaration of each constant the code does not use (-Wunused)."""
    for c in consts:
        if len(re.findall(rf"\b{c['name']}\b", text)) == 1:
            text = re.sub(rf"static const {re.escape(c['decl'])} = [^;]*;[^\n]*\n", "", text)
    return text


_COMMENT = re.compile(r"/\*.*?\*/", re.S)


def _single(text: str) -> str:
    """The floating literals of the code (not of its comments) in single precision."""
    parts, at = [], 0
    for m in _COMMENT.finditer(text):
        parts += [_FLOAT_LITERAL.sub(lambda n: n.group(1) + "f", text[at:m.start()]),
                  m.group(0)]
        at = m.end()
    parts.append(_FLOAT_LITERAL.sub(lambda n: n.group(1) + "f", text[at:]))
    return "".join(parts)


def _estimator_context(estimator, controller, offset_free, fin_limit) -> dict | None:
    """The template variables of the estimator and the navigation step (None: no
    estimator)."""
    if estimator is None:
        if offset_free:
            raise InputError("<argument>", "offset_free", "an estimator with load offsets "
                             "(kalman)", "no estimator")
        return None
    template, doc, context = estimator_of(estimator)
    if abs(estimator.dt - controller.dt) > 1e-12 * controller.dt:
        raise InputError("<argument>", "estimator.dt", f"the controller's period "
                         f"{controller.dt} s", repr(estimator.dt))
    if isinstance(fin_limit, bool) or not isinstance(fin_limit, (int, float)) or \
            math.isnan(fin_limit) or not fin_limit > 0:
        raise InputError("<argument>", "fin_limit", "the fins' limit, a number > 0 rad (inf: "
                         "none)", repr(fin_limit))
    trim = None
    if offset_free:
        trim = getattr(estimator, "trim_target", None)
        if trim is None or not estimator.disturbance_states:
            raise InputError("<argument>", "offset_free", "an estimator with load offsets "
                             "(kalman)", estimator.name)
    ctx = {"template": template, "module": template, "doc": doc, "name": estimator.name,
           "state_size": estimator.state_size, "out_size": EST_OUT, "out_p": OUT_P,
           "out_names": OUT_NAMES, "info_size": EST_INFO_SIZE, "info_names": EST_INFO_NAMES,
           "has_covariance": estimator.has_covariance,
           "disturbance_states": estimator.disturbance_states,
           "period_lit": literal(estimator.dt), **context(estimator)}
    nav = [_const("EST_DT", estimator.dt, "estimator period (s): the controller's"),
           _const("FIN_LIMIT_RAD", fin_limit, "fins' limit (rad): the estimator's u is the "
                  "last command clipped to it")]
    if offset_free:
        nav.append(_const("TRIM_TARGET", trim, "[w_ss, theta_ss, u_ss] = TRIM_TARGET [dZ, dM] "
                          "(KF-8)"))
    ctx["consts"] = ctx["consts"] + nav
    return ctx


def generate_c(controller: Controller, *, prefix: str = DEFAULT_PREFIX,
               precision: str = "double", source: str = "", check: str = "",
               estimator=None, offset_free: bool = False,
               fin_limit: float = math.inf) -> CSource:
    """The C99 header and source of ``controller``, and of ``estimator`` with the navigation
    step when one is given (module docstring).

    Parameters
    ----------
    controller : Controller
        One of afsmc's controllers (``afsmc.control``), configured.
    prefix : str
        The C names' prefix (``PREFIX_step``, ``PREFIX.h``).
    precision : str
        "double" or "float".
    source : str
        Where the gains came from (written into the header's comment).
    check : str
        What the README says about how the code was checked (default: how to check it).
    estimator : Estimator, optional
        A :class:`~afsmc.estimators.KalmanFilter` or
        :class:`~afsmc.estimators.ComplementaryFilter` at the controller's period: the code
        also carries ``PREFIX_estimate`` and ``PREFIX_step_nav``.
    offset_free : bool, optional
        The navigation step flies the estimate less the estimated trim and adds the trim's
        fin (an estimator with load offsets needed), as ``simulate(offset_free=True)``.
    fin_limit : float, optional
        The fins' limit (rad; default inf: none): the navigation step gives the estimator the
        last command clipped to it, as the simulator does (``Fins.max_deg`` in radians).

    Returns
    -------
    CSource
        ``PREFIX.h``, ``PREFIX.c`` and ``README.md``.

    Raises
    ------
    InputError
        For a controller or estimator the exporter does not know, a bad prefix or precision,
        an estimator of another period, ``offset_free`` without load offsets, or a fin limit
        that is not > 0.
    """
    from .. import __version__
    template, doc = law_of(controller)
    prefix = check_prefix(prefix)
    if precision not in PRECISIONS:
        raise InputError("<argument>", "precision", " or ".join(PRECISIONS), repr(precision))
    est = _estimator_context(estimator, controller, offset_free, fin_limit)
    ctx = {"sliding": False, "fuzzy": False, "integral": False, **_law_context(controller)}
    consts = ctx["consts"] + [_const("PERIOD", controller.dt, "controller period (s)")]
    ctx.update(consts=consts, P=prefix, P_UP=prefix.upper(), law=template, module=template,
               law_doc=doc, name=controller.name, title=controller.name.upper(),
               version=__version__, real=precision, fn=_MATH[precision],
               period_lit=literal(controller.dt), state_size=controller.state_size,
               state_names=controller.state_names, info_size=INFO_SIZE,
               info_names=controller.info_names, source=comment_text(source or "afsmc"),
               check=check or (NOT_CHECKED_NAV if est else NOT_CHECKED), est=est, offset_free=bool(offset_free),
               fin_limit_lit=literal(fin_limit) if est else "")
    env = _environment()
    header = env.get_template("controller.h.j2").render(**ctx)
    code = _drop_unused(env.get_template("controller.c.j2").render(**ctx),
                        consts + (est["consts"] if est else []))
    readme = env.get_template("README.md.j2").render(**ctx)
    if precision == "float":
        header, code = _single(header), _single(code)
    files = {f"{prefix}.h": header, f"{prefix}.c": code, "README.md": readme}
    return CSource(prefix, precision, controller.name, files,
                   estimator.name if est else "", bool(offset_free),
                   float(fin_limit) if est else math.inf,
                   estimator.state_size if est else 0)
