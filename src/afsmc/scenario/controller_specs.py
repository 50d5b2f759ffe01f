"""The ``[controller]`` table of a scenario file, one class per controller type, and how each
builds its :class:`afsmc.control.Controller`.

Every table shares ``period`` (s, a whole multiple of the scenario's dt) and ``anti_windup``
(hold the controller's integrators while the fin command is at the fin limit). Each type adds
its own keys; unknown keys are refused. Adding a controller: one class here (with ``build``),
one entry in ``ControllerSpec`` below (docs/adding-a-controller.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Callable, Literal, Union

import numpy as np
from pydantic import (Field, StrictBool, ValidationInfo, field_validator,
                      model_validator)

from ..control import (ADRC, AFSMC, LQI, LQR, PID, SMC, AfsmcGains, BoundaryLayerSMC,
                       Controller, SuperTwistingSMC)
from ..design import (SMCDesign, adrc_design, augment_with_integral, lqr_design, pid_design,
                      regular_form, sliding_surface, smc_design, super_twisting_gains)
from ..design.adrc import ADRC_DEFAULTS
from ..design.lqr import bryson_weights
from ..design.pid import DESIGNED_KEYS, GIVEN_GAINS, PID_METHODS, PID_PRESETS
from ..errors import DesignError, InputError
from ..models import LinearModel
from .ranges import (MAX_GAIN, MAX_TIME, MIN_DT, Gain, NegativeGain, NonNegGain, Strict,
                     bounded)


@dataclass(frozen=True)
class BuildContext:
    """What a controller table needs of its scenario to build its law, and nothing more: the
    specs do not reach back into :class:`afsmc.scenario.Scenario`.

    Parameters
    ----------
    source : str
        The scenario file, for messages.
    fin_max_deg : float
        The fins' angle limit (deg; inf: none): the anti-windup limit and ADRC's.
    design_model : callable
        ``design_model()`` -> the :class:`afsmc.models.LinearModel` the laws are designed on
        (called only by the tables that design: it may trim the vehicle).
    """

    source: str
    fin_max_deg: float
    design_model: Callable[[], LinearModel]


class _ControllerBase(Strict):
    period: bounded(MIN_DT, MAX_TIME) = 1e-3
    anti_windup: StrictBool = False

    def u_limit(self, ctx: BuildContext) -> float:
        """The anti-windup limit.

        Parameters
        ----------
        ctx : BuildContext

        Returns
        -------
        float
            The fin limit (rad) when ``anti_windup``, else inf.
        """
        return math.radians(ctx.fin_max_deg) if self.anti_windup else math.inf

    @property
    def preset_name(self) -> str | None:
        """The named gain set this table stands on (None: the type has no presets)."""
        return None

    def build(self, ctx: BuildContext, key: str) -> Controller:  # pragma: no cover
        """The law of this table.

        Parameters
        ----------
        ctx : BuildContext
            What the table needs of its scenario.
        key : str
            The table's dotted key in the file, for messages.

        Returns
        -------
        Controller
        """
        raise NotImplementedError


def _design_error(source: str, key: str, expected: str, exc: Exception) -> InputError:
    return InputError(source, key, expected, str(exc))


# -- the sliding-mode family ---------------------------------------------------------------
class SlidingSpec(_ControllerBase):
    """The sliding-mode family's common table (the surface, eqs. (6)-(9)): ``transform`` is
    required, the fitted "paper" M (reading R5) or the Householder "qr"."""

    transform: Literal["paper", "qr"]
    integral_action: StrictBool = False
    C1: list[bounded(-MAX_GAIN, MAX_GAIN)] | None = None
    poles: list[NegativeGain] | None = None
    K_star: NegativeGain = -1.0
    Q: Gain = 2.3
    rho: NonNegGain = 1.0
    sigma: Gain = 1.5
    r_D2: Gain = 0.8

    @field_validator("C1", "poles")
    @classmethod
    def _surface_size(cls, v, info: ValidationInfo):
        if v is None:
            return v
        integral = info.data.get("integral_action", False)
        n = 5 if integral else 4
        what = "values" if info.field_name == "C1" else "poles"
        if len(v) != n - 1:
            raise ValueError(f"{n - 1} {what} for a {n}-state design"
                             f"{' (with integral action)' if integral else ''}, not {len(v)}")
        if info.field_name == "poles" and len(set(v)) != len(v):
            raise ValueError("distinct poles (a single fin places each real pole once)")
        return v

    @model_validator(mode="after")
    def _surface(self):
        if (self.C1 is None) == (self.poles is None):
            raise ValueError("give exactly one of C1 and poles (real sliding-mode poles)")
        return self

    def regular_form(self, model: LinearModel):
        """Eqs. (6)-(7) for the design model (augmented with the depth integral if asked)."""
        A, B = model.A, model.B
        if self.integral_action:
            A, B = augment_with_integral(A, B)
        return regular_form(A, B, self.transform)

    def design(self, model: LinearModel, source: str, key: str) -> SMCDesign:
        """The SMC design of eqs. (6)-(15); an impossible one is refused naming the key."""
        try:
            rf = self.regular_form(model)
        except DesignError as exc:
            raise _design_error(source, f"{key}.transform", "a transform that puts the design "
                                "model in regular form (eqs. 6-7)", exc) from None
        where = f"{key}.C1" if self.C1 is not None else f"{key}.poles"
        try:
            surface = (sliding_surface(rf, C1=np.array(self.C1)) if self.C1 is not None
                       else sliding_surface(rf, poles=self.poles))
        except (DesignError, ValueError) as exc:
            raise _design_error(source, where, "a sliding surface (eq. 9) whose sliding-mode "
                                "poles are all in the open left half-plane", exc) from None
        try:
            return smc_design(rf, surface, self.K_star, self.Q, self.rho, self.sigma, self.r_D2)
        except DesignError as exc:
            raise _design_error(source, key, "a feasible SMC design (eqs. 10-15)", exc) from None

    def surface_keys(self) -> dict:
        """The keys every sliding-mode type shares (to fly another law on this surface)."""
        return {k: getattr(self, k) for k in SlidingSpec.model_fields}


class AfsmcSpec(Strict):
    k1: Gain = 1.5
    k2: Gain = 1.0
    k3: Gain = 30.0
    a1: Gain = 1.0
    a2: Gain = 2.0
    tau_sdot: bounded(0.0, 1e3, lo_open=True) = 0.02


class SmcControllerSpec(SlidingSpec):
    type: Literal["smc"]

    def build(self, ctx, key):
        model = ctx.design_model()
        d = self.design(model, ctx.source, key)
        return SMC(d, self.period, u_limit=self.u_limit(ctx),
                   operating_point=model.operating_point)


class AfsmcControllerSpec(SlidingSpec):
    type: Literal["afsmc"]
    afsmc: AfsmcSpec = AfsmcSpec()

    def build(self, ctx, key):
        model = ctx.design_model()
        d = self.design(model, ctx.source, key)
        return AFSMC(d, self.period, AfsmcGains(**self.afsmc.model_dump(),
                                                u_limit=self.u_limit(ctx)),
                     operating_point=model.operating_point)


class BlSmcControllerSpec(SlidingSpec):
    """``phi``: width of the boundary layer, in the units of s."""

    type: Literal["bl_smc"]
    phi: Gain = 0.2

    def build(self, ctx, key):
        model = ctx.design_model()
        d = self.design(model, ctx.source, key)
        return BoundaryLayerSMC(d, self.phi, self.period, u_limit=self.u_limit(ctx),
                                operating_point=model.operating_point)


class StsmcControllerSpec(SlidingSpec):
    """``L_fin`` (rad/s): bound on the rate of the matched disturbance, as a fin angle;
    ``k1``, ``k2``: gains (default: from L_fin, afsmc.design.super_twisting);
    ``require_condition``: refuse gains that do not satisfy Levant's condition (ST-1)."""

    type: Literal["stsmc"]
    L_fin: Gain = 0.05
    k1: Gain | None = None
    k2: Gain | None = None
    require_condition: StrictBool = True

    def build(self, ctx, key):
        model = ctx.design_model()
        d = self.design(model, ctx.source, key)
        try:
            g = super_twisting_gains(float(d.B2[0, 0]), self.L_fin, self.k1, self.k2,
                                     self.require_condition)
        except DesignError as exc:
            L = abs(float(d.B2[0, 0])) * self.L_fin
            which = "k2" if self.k2 is not None and self.k2 <= L else \
                ("k1" if self.k1 is not None else "L_fin")
            raise _design_error(ctx.source, f"{key}.{which}", "super-twisting gains that "
                                "satisfy condition ST-1 (docs/controllers.md)", exc) from None
        return SuperTwistingSMC(d, g, self.period, u_limit=self.u_limit(ctx),
                                operating_point=model.operating_point)


# -- the other families --------------------------------------------------------------------
PidPreset = Literal[tuple(PID_PRESETS)]  # type: ignore[valid-type]


class PidControllerSpec(_ControllerBase):
    """Fossen's successive-loop PID. ``preset`` gives every gain; a key given here overrides
    it. ``T_z = inf``: no depth integral; ``ki_ratio = 0``: no pitch integral. Method
    ``"given"`` takes the pitch gains ``Kp_theta``, ``Kd_theta``, ``Ki_theta`` as stated (in
    Fossen's convention, magnitudes), the designed methods take ``w_theta``, ``zeta``,
    ``ki_ratio``; a key of the other kind given here is refused. ``K_w``: heave-velocity
    feedback (rad per m/s), with either."""

    type: Literal["pid"]
    preset: PidPreset = "tuned"
    Kp_z: Gain | None = None
    T_z: bounded(0.0, MAX_TIME, lo_open=True, inf=True) | None = None
    theta_max_deg: bounded(0.0, 90.0, lo_open=True) | None = None
    w_theta: Gain | None = None
    zeta: Gain | None = None
    ki_ratio: NonNegGain | None = None
    Kp_theta: NonNegGain | None = None
    Kd_theta: NonNegGain | None = None
    Ki_theta: NonNegGain | None = None
    K_w: NonNegGain | None = None
    T_f: bounded(0.0, 1e3) | None = None
    w_ref: bounded(0.0, 1e3) | None = None
    method: Literal[PID_METHODS] | None = None  # type: ignore[valid-type]

    @property
    def preset_name(self) -> str:
        return self.preset

    def _given_here(self) -> dict[str, float]:
        return {k: v for k, v in self.model_dump(exclude={"type", "preset", "period",
                                                          "anti_windup"}).items()
                if v is not None}

    def gains(self) -> dict[str, float]:
        """The preset with the keys given here applied, keeping only the keys of the
        resulting method (a preset's designed keys are dropped under ``"given"`` and the
        other way round)."""
        merged = {**PID_PRESETS[self.preset], **self._given_here()}
        drop = DESIGNED_KEYS if merged["method"] == "given" else GIVEN_GAINS
        return {k: v for k, v in merged.items() if k not in drop}

    def build(self, ctx, key):
        g = self.gains()
        method = g["method"]
        wrong = DESIGNED_KEYS if method == "given" else GIVEN_GAINS
        needed = GIVEN_GAINS if method == "given" else DESIGNED_KEYS
        for k in wrong:
            if k in self._given_here():
                raise InputError(ctx.source, f"{key}.{k}", "no such key with method "
                                 f"\"{method}\" (the pitch gains are "
                                 f"{'stated' if method == 'given' else 'designed'}: "
                                 f"{', '.join(needed)})", repr(self._given_here()[k]))
        for k in needed:
            if k not in g:
                raise InputError(ctx.source, f"{key}.{k}", f"a value (method \"{method}\" "
                                 f"needs {', '.join(needed)})", "nothing (missing)")
        if method == "given":
            shape = {"gains": tuple(g[k] for k in GIVEN_GAINS)}
        else:
            shape = {"w_theta": g["w_theta"], "zeta": g["zeta"], "ki_ratio": g["ki_ratio"]}
        try:
            d = pid_design(ctx.design_model(), Kp_z=g["Kp_z"], T_z=g["T_z"],
                           theta_max=math.radians(g["theta_max_deg"]), T_f=g["T_f"],
                           w_ref=g["w_ref"], method=method, K_w=g.get("K_w", 0.0), **shape)
        except DesignError as exc:
            raise _design_error(ctx.source, key, "a PID design (docs/controllers.md)",
                                exc) from None
        return PID(d, self.period, u_limit=self.u_limit(ctx))


class LqrControllerSpec(_ControllerBase):
    """``Q``: 4 diagonal weights of [w, q, theta, z] (5 for lqi: the last weighs the depth
    integral); ``R``: weight of the fin angle. Defaults: Bryson's rule (afsmc.design.lqr)."""

    type: Literal["lqr", "lqi"]
    Q: list[NonNegGain] | None = None
    R: Gain | None = None

    @field_validator("Q")
    @classmethod
    def _q_size(cls, v, info: ValidationInfo):
        kind = info.data.get("type", "lqr")
        n = 5 if kind == "lqi" else 4
        if v is not None and len(v) != n:
            raise ValueError(f"{n} weights for {kind} ([w, q, theta, z"
                             f"{', int (z - z_ref)' if n == 5 else ''}]), not {len(v)}")
        return v

    def weights(self) -> tuple[list[float], float]:
        Q, R = bryson_weights(self.type == "lqi")
        return (list(self.Q) if self.Q is not None else Q), (self.R if self.R is not None else R)

    def build(self, ctx, key):
        Q, R = self.weights()
        try:
            d = lqr_design(ctx.design_model(), Q, R, integral_action=self.type == "lqi")
        except DesignError as exc:
            raise _design_error(ctx.source, f"{key}.Q", "weights with a stabilising "
                                "Riccati solution (eq. LQ-1)", exc) from None
        cls = LQI if self.type == "lqi" else LQR
        return cls(d, self.period, u_limit=self.u_limit(ctx))


class AdrcControllerSpec(_ControllerBase):
    """Bandwidths in rad/s (afsmc.design.adrc); ``b_theta_scale`` scales the model's fin
    authority the observer assumes. The pitch observer is always fed the command limited to
    the fin limit (``anti_windup`` changes nothing here)."""

    type: Literal["adrc"]
    w_cz: Gain = ADRC_DEFAULTS["w_cz"]
    w_oz: Gain = ADRC_DEFAULTS["w_oz"]
    w_c: Gain = ADRC_DEFAULTS["w_c"]
    w_o: Gain = ADRC_DEFAULTS["w_o"]
    theta_max_deg: bounded(0.0, 90.0, lo_open=True) = ADRC_DEFAULTS["theta_max_deg"]
    b_theta_scale: bounded(0.01, 100.0) = ADRC_DEFAULTS["b_theta_scale"]

    def build(self, ctx, key):
        try:
            d = adrc_design(ctx.design_model(), w_cz=self.w_cz, w_oz=self.w_oz,
                            w_c=self.w_c, w_o=self.w_o,
                            theta_max=math.radians(self.theta_max_deg), period=self.period,
                            b_theta_scale=self.b_theta_scale)
        except DesignError as exc:
            raise _design_error(ctx.source, key, "an ADRC design (docs/controllers.md)",
                                exc) from None
        # the pitch observer must see the fin angle the fins can make, anti_windup or not
        return ADRC(d, u_limit=math.radians(ctx.fin_max_deg))


ControllerSpec = Annotated[Union[SmcControllerSpec, AfsmcControllerSpec, BlSmcControllerSpec,
                                 StsmcControllerSpec, PidControllerSpec, LqrControllerSpec,
                                 AdrcControllerSpec], Field(discriminator="type")]
#: Every controller type a scenario file may name, in the order of docs/controllers.md.
CONTROLLER_TYPES = ("afsmc", "smc", "bl_smc", "stsmc", "pid", "lqr", "lqi", "adrc")
SLIDING_TYPES = ("afsmc", "smc", "bl_smc", "stsmc")
#: The keys a sliding-mode entry of ``[controllers]`` inherits from ``[controller]``.
SURFACE_KEYS = ("transform", "integral_action", "C1", "poles", "K_star", "Q", "rho", "sigma",
                "r_D2", "period", "anti_windup")
#: The sliding surface a sliding-mode law is flown on when the scenario's own controller is not
#: a sliding-mode one: the re-designed surface of nonlinear_step_remedies.toml (integral action,
#: poles -0.5 ... -0.8, Householder transform), with that file's k3 = 0.5 for the AFSMC.
SLIDING_PRESET = {"transform": "qr", "integral_action": True,
                  "poles": [-0.5, -0.6, -0.7, -0.8]}
AFSMC_PRESET = {"afsmc": {"k3": 0.5}}
#: Keys that define a surface: an entry that gives any of them gives its own surface.
SURFACE_DEFINING = ("transform", "integral_action", "C1", "poles")
