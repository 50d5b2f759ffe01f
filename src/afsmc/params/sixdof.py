"""Six-degree-of-freedom parameter sets: loading, validation and the frozen :class:`SixDofParams`.

The shipped set ``remus100_fossen`` is the REMUS 100 of Fossen's PythonVehicleSimulator (PVS,
https://github.com/cybergalactic/PythonVehicleSimulator, commit c717e07, MIT licence, author
T. I. Fossen), read from ``tests/data/parity/remus100_fossen_parameters.md`` (facts about PVS,
no code; cite Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd
ed., Wiley, s.8.4.2). Its file holds only the *primitive* numbers the model uses; every derived
quantity (spheroid mass and inertias, Lamb's k-factors, M_RB, M_A, the damping matrix, the hull's
lift slope and parasitic drag, Hoerner's C_d,2D, ...) is a property of
:class:`SixDofParams` computed by the formula its docstring cites.

Parameter files are TOML in the tables ``environment``, ``hull``, ``damping``, ``crossflow``,
``fins``, ``propeller``, ``actuators`` and ``sources`` (SI units, radians, rpm for the
propeller). ``sources`` has one string per coefficient, keyed by the coefficient's name, naming
the document and section it comes from. A file is either fully valid or refused with an
:class:`afsmc.errors.InputError` that names the file, the key, what was expected and what was
found: unknown keys, missing keys, non-finite numbers and numbers of the wrong sign are refused.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .tables import read_set, read_tables, shipped_sets
from ..errors import InputError, is_finite_number, parse_toml, short_repr

SCHEMA_VERSION = 1

#: table -> key -> constraint ("positive", "nonnegative", "fraction" (0 <= x < 1), "any").
_SCHEMA: dict[str, dict[str, str]] = {
    "environment": {"rho": "positive", "g": "positive"},
    "hull": {"length": "positive", "diameter": "positive", "area_fraction": "positive",
             "x_g": "any", "y_g": "any", "z_g": "any", "x_b": "any", "y_b": "any", "z_b": "any",
             "C_d": "positive", "e_O": "positive", "r44": "nonnegative"},
    "damping": {"T_surge": "positive", "T_sway": "positive", "T_heave": "positive",
                "zeta_roll": "positive", "zeta_pitch": "positive", "T_yaw": "positive",
                "speed_decay": "nonnegative"},
    "crossflow": {"hoerner_x_lo": "positive", "hoerner_cd_lo": "positive",
                  "hoerner_x_hi": "positive", "hoerner_cd_hi": "positive"},
    "fins": {"S_fin": "positive", "CL_delta_r": "positive", "CL_delta_s": "positive",
             "x_r": "any", "x_s": "any"},
    "propeller": {"D_p": "positive", "t_d": "fraction", "wake_factor": "positive",
                  "K_T0": "positive", "K_Q0": "positive", "K_Tmax": "nonnegative",
                  "K_Qmax": "nonnegative", "J_max": "positive",
                  "roll_torque_scale": "nonnegative"},
    "actuators": {"T_delta": "positive", "T_n": "positive", "delta_max": "positive",
                  "n_max": "positive"},
}
_EXPECT = {"positive": "a finite number > 0", "nonnegative": "a finite number >= 0",
           "fraction": "a finite number in [0, 1)", "any": "a finite number"}
#: Largest magnitude of any coefficient (SI units).
MAX_MAGNITUDE = 1e9
#: The coefficients of a 6-DOF parameter set, in file order.
SIXDOF_COEFFICIENTS: tuple[str, ...] = tuple(k for ks in _SCHEMA.values() for k in ks)
_TABLE_OF = {k: t for t, ks in _SCHEMA.items() for k in ks}
#: Folder of the shipped 6-DOF sets, inside ``afsmc.params``'s data.
_FOLDER = ("data", "sixdof")


@dataclass(frozen=True)
class SixDofParams:
    """Primitive parameters of a 6-DOF spheroid AUV in the form of Fossen's REMUS 100 (SI units,
    radians, rpm). Immutable. Derived quantities are properties.

    Constructed directly, it is validated like a file, with ``"<argument>"`` as the source in
    messages.

    Attributes
    ----------
    name : str
        The set's name (a shipped set's file name, e.g. ``"remus100_fossen"``).
    source : str
        Where the numbers come from (a citation).
    sources : dict
        Coefficient name -> the document and section it comes from (one per coefficient).
    rho, g : float
        Water density (kg/m^3) and gravity (m/s^2).
    length, diameter : float
        Hull length L and diameter D (m); the hull is a prolate spheroid, L > D.
    area_fraction : float
        S = area_fraction L D, the hull's reference area as a wing (0.7).
    x_g, y_g, z_g : float
        CG relative to the CO (m); z_g > z_b (the CG below the CB).
    x_b, y_b, z_b : float
        CB relative to the CO (m).
    C_d : float
        Axial drag coefficient on the frontal area pi (D/2)^2.
    e_O : float
        Oswald efficiency number of the hull-as-a-wing.
    r44 : float
        Roll added inertia as a fraction of I_x.
    T_surge, T_sway, T_heave, T_yaw : float
        Time constants of the linear damping (s).
    zeta_roll, zeta_pitch : float
        Relative damping ratios in roll and pitch.
    speed_decay : float
        The surge and sway linear damping fade as exp(-speed_decay U_r) (s/m).
    hoerner_x_lo, hoerner_cd_lo, hoerner_x_hi, hoerner_cd_hi : float
        The two digitised points (B/(2T), C_d,2D) of Hoerner's cross-flow curve that bracket
        the hull's B/(2T) = 1/2 (B = T = D).
    S_fin : float
        Area of one fin (m^2); rudder and stern plane are two fins each.
    CL_delta_r, CL_delta_s : float
        Rudder and stern-plane lift coefficients (1/rad).
    x_r, x_s : float
        Longitudinal positions of rudder and stern plane (m).
    D_p : float
        Propeller diameter (m).
    t_d : float
        Thrust deduction number, in [0, 1).
    wake_factor : float
        1 - w: the advance speed is V_a = wake_factor U.
    K_T0, K_Q0, K_Tmax, K_Qmax : float
        Thrust and torque coefficients at J = 0 and at J = J_max (linear in J between).
    J_max : float
        The advance ratio at which K_T = K_Tmax and K_Q = K_Qmax. PVS uses the rounded value
        0.6632 of its stated definition 0.944 * 2.5 / (0.14 * 1525 / 60) = 0.66323 (the trim
        rpm of the parity traces, 896.2432764490 at 1.5 m/s, needs the rounded one; the
        definition gives 896.2240).
    roll_torque_scale : float
        Roll moment = roll_torque_scale Q (1/10).
    T_delta, T_n : float
        Time constants of the fins and of the propeller (s).
    delta_max, n_max : float
        Fin angle limit (rad) and propeller speed limit (rpm).
    """

    name: str
    source: str
    sources: dict
    rho: float
    g: float
    length: float
    diameter: float
    area_fraction: float
    x_g: float
    y_g: float
    z_g: float
    x_b: float
    y_b: float
    z_b: float
    C_d: float
    e_O: float
    r44: float
    T_surge: float
    T_sway: float
    T_heave: float
    zeta_roll: float
    zeta_pitch: float
    T_yaw: float
    speed_decay: float
    hoerner_x_lo: float
    hoerner_cd_lo: float
    hoerner_x_hi: float
    hoerner_cd_hi: float
    S_fin: float
    CL_delta_r: float
    CL_delta_s: float
    x_r: float
    x_s: float
    D_p: float
    t_d: float
    wake_factor: float
    K_T0: float
    K_Q0: float
    K_Tmax: float
    K_Qmax: float
    J_max: float
    roll_torque_scale: float
    T_delta: float
    T_n: float
    delta_max: float
    n_max: float

    def __post_init__(self):
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        _check(data, "<argument>")
        for key in SIXDOF_COEFFICIENTS:
            object.__setattr__(self, key, data[key])
        object.__setattr__(self, "sources", dict(data["sources"]))

    def __hash__(self):
        return hash(tuple(getattr(self, k) for k in ("name",) + SIXDOF_COEFFICIENTS))

    def replace(self, **changes) -> "SixDofParams":
        """A copy with some coefficients changed, validated like a file.

        Parameters
        ----------
        **changes : float
            New values by field name; an unknown name raises :class:`afsmc.errors.InputError`.

        Returns
        -------
        SixDofParams
            The changed, validated copy.
        """
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = set(changes) - set(data)
        if unknown:
            raise InputError("<argument>", sorted(unknown)[0], "a SixDofParams field",
                             "an unknown name")
        data.update(changes)
        return SixDofParams(**data)

    # --- geometry and mass (Fossen 2021, s.8.4.2; parameters file s.2) ---------------------

    @property
    def a(self) -> float:
        """Spheroid semi-axis a = L/2 (m)."""
        return self.length / 2

    @property
    def b(self) -> float:
        """Spheroid semi-axis b = D/2 (m)."""
        return self.diameter / 2

    @property
    def S(self) -> float:
        """Hull reference area S = area_fraction L D (m^2; 0.7 L D: parameters file s.2)."""
        return self.area_fraction * self.length * self.diameter

    @property
    def mass(self) -> float:
        """Spheroid mass m = (4/3) pi rho a b^2 (kg; Fossen 2021 s.8.4.2, parameters s.2)."""
        return 4.0 / 3.0 * math.pi * self.rho * self.a * self.b ** 2

    @property
    def I_x(self) -> float:
        """Roll inertia about the CG, I_x = (2/5) m b^2 (kg m^2; parameters s.2)."""
        return 2.0 / 5.0 * self.mass * self.b ** 2

    @property
    def I_y(self) -> float:
        """Pitch inertia about the CG, I_y = (1/5) m (a^2 + b^2) (kg m^2; parameters s.2)."""
        return 1.0 / 5.0 * self.mass * (self.a ** 2 + self.b ** 2)

    @property
    def I_z(self) -> float:
        """Yaw inertia about the CG, I_z = I_y (kg m^2; parameters s.2)."""
        return self.I_y

    @property
    def weight(self) -> float:
        """W = m g (N; parameters s.2)."""
        return self.mass * self.g

    @property
    def buoyancy(self) -> float:
        """B = W: neutrally buoyant, as PVS ships the model (N; parameters s.2)."""
        return self.weight

    # --- Lamb's k-factors (Fossen 2021 s.8.4.2; parameters s.3) -----------------------------

    @property
    def e(self) -> float:
        """Spheroid eccentricity e = sqrt(1 - (b/a)^2) (parameters s.3)."""
        return math.sqrt(1.0 - (self.b / self.a) ** 2)

    @property
    def alpha0(self) -> float:
        """alpha_0 = 2 (1 - e^2)/e^3 (ln((1+e)/(1-e))/2 - e) (Fossen 2021 s.8.4.2; params s.3)."""
        e = self.e
        return 2 * (1 - e * e) / e ** 3 * (0.5 * math.log((1 + e) / (1 - e)) - e)

    @property
    def beta0(self) -> float:
        """beta_0 = 1/e^2 - (1 - e^2)/(2 e^3) ln((1+e)/(1-e)) (Fossen 2021 s.8.4.2; s.3)."""
        e = self.e
        return 1 / e ** 2 - (1 - e * e) / (2 * e ** 3) * math.log((1 + e) / (1 - e))

    @property
    def k1(self) -> float:
        """Lamb's k_1 = alpha_0 / (2 - alpha_0) (Fossen 2021 s.8.4.2; parameters s.3)."""
        return self.alpha0 / (2 - self.alpha0)

    @property
    def k2(self) -> float:
        """Lamb's k_2 = beta_0 / (2 - beta_0) (Fossen 2021 s.8.4.2; parameters s.3)."""
        return self.beta0 / (2 - self.beta0)

    @property
    def k_prime(self) -> float:
        """Lamb's k' = e^4 (beta_0 - alpha_0) / ((2 - e^2)(2 e^2 - (2 - e^2)(beta_0 -
        alpha_0))) (Fossen 2021 s.8.4.2; parameters s.3)."""
        e, d = self.e, self.beta0 - self.alpha0
        return e ** 4 * d / ((2 - e * e) * (2 * e * e - (2 - e * e) * d))

    # --- mass matrices (parameters s.3) -------------------------------------------------

    @property
    def M_RB(self) -> np.ndarray:
        """Rigid-body mass matrix about the CO, H(r_bg)^T diag(m, m, m, I_x, I_y, I_z)
        H(r_bg) = [[m I, -m S(r_bg)], [m S(r_bg), I_CG - m S(r_bg)^2]] (6, 6) (Fossen 2021
        Ch. 3; parameters s.3)."""
        m = self.mass
        Sr = _skew(self.x_g, self.y_g, self.z_g)
        out = np.zeros((6, 6))
        out[:3, :3] = m * np.eye(3)
        out[:3, 3:] = -m * Sr
        out[3:, :3] = m * Sr
        out[3:, 3:] = np.diag([self.I_x, self.I_y, self.I_z]) - m * Sr @ Sr
        return out

    @property
    def M_A(self) -> np.ndarray:
        """Added mass diag(k_1 m, k_2 m, k_2 m, r44 I_x, k' I_y, k' I_y) (6, 6) (Lamb's
        k-factors of a prolate spheroid, Fossen 2021 s.8.4.2; parameters s.3)."""
        m = self.mass
        return np.diag([self.k1 * m, self.k2 * m, self.k2 * m, self.r44 * self.I_x,
                        self.k_prime * self.I_y, self.k_prime * self.I_y])

    @property
    def M(self) -> np.ndarray:
        """Total mass matrix M = M_RB + M_A (6, 6) (parameters s.3)."""
        return self.M_RB + self.M_A

    # --- damping, lift and drag (parameters s.5) -----------------------------------------

    @property
    def omega_roll(self) -> float:
        """omega_roll = sqrt(W (z_g - z_b) / M_44) (rad/s; parameters s.5)."""
        return math.sqrt(self.weight * (self.z_g - self.z_b) / self.M[3, 3])

    @property
    def omega_pitch(self) -> float:
        """omega_pitch = sqrt(W (z_g - z_b) / M_55) (rad/s; parameters s.5)."""
        return math.sqrt(self.weight * (self.z_g - self.z_b) / self.M[4, 4])

    @property
    def D_linear(self) -> np.ndarray:
        """The linear damping's diagonal before the speed factor (6,): M_11/T_surge,
        M_22/T_sway, M_33/T_heave, 2 zeta_roll omega_roll M_44, 2 zeta_pitch omega_pitch M_55,
        M_66/T_yaw; the first two are multiplied by exp(-speed_decay U_r) (parameters s.5)."""
        M = self.M
        return np.array([M[0, 0] / self.T_surge, M[1, 1] / self.T_sway, M[2, 2] / self.T_heave,
                         2 * self.zeta_roll * self.omega_roll * M[3, 3],
                         2 * self.zeta_pitch * self.omega_pitch * M[4, 4], M[5, 5] / self.T_yaw])

    @property
    def AR(self) -> float:
        """Hull aspect ratio AR = D^2 / S (parameters s.5; Beard & McLain 2012)."""
        return self.diameter ** 2 / self.S

    @property
    def CL_alpha(self) -> float:
        """Hull lift slope CL_alpha = pi AR / (1 + sqrt(1 + (AR/2)^2)) (1/rad; parameters s.5,
        Beard & McLain 2012)."""
        return math.pi * self.AR / (1 + math.sqrt(1 + (self.AR / 2) ** 2))

    @property
    def CD0(self) -> float:
        """Parasitic drag on S, CD0 = C_d pi b^2 / S (parameters s.5; Allen et al. 2000)."""
        return self.C_d * math.pi * self.b ** 2 / self.S

    @property
    def Cd_2D(self) -> float:
        """Hoerner's 2-D cross-flow drag coefficient, linearly interpolated at B/(2T) = 1/2
        (B = T = D) between the two digitised points of the file (parameters s.5)."""
        x = self.diameter / (2 * self.diameter)
        t = (x - self.hoerner_x_lo) / (self.hoerner_x_hi - self.hoerner_x_lo)
        return self.hoerner_cd_lo + t * (self.hoerner_cd_hi - self.hoerner_cd_lo)

    # --- fins and propeller (parameters s.7) -------------------------------------------------

    @property
    def Z_uuds(self) -> float:
        """Stern-plane heave force per U_rv^2 delta_s, -rho A_s CL_delta_s / 2 with A_s =
        2 S_fin (kg/m; parameters s.7)."""
        return -0.5 * self.rho * 2 * self.S_fin * self.CL_delta_s

    @property
    def M_uuds(self) -> float:
        """Stern-plane pitch moment per U_rv^2 delta_s, -x_s Z_uuds (kg; parameters s.7)."""
        return -self.x_s * self.Z_uuds

    @property
    def Y_uudr(self) -> float:
        """Rudder sway force per U_rh^2 delta_r, -rho A_r CL_delta_r / 2 with A_r = 2 S_fin
        (kg/m; parameters s.7)."""
        return -0.5 * self.rho * 2 * self.S_fin * self.CL_delta_r

    @property
    def N_uudr(self) -> float:
        """Rudder yaw moment per U_rh^2 delta_r, x_r Y_uudr (kg; parameters s.7)."""
        return self.x_r * self.Y_uudr


def _skew(x: float, y: float, z: float) -> np.ndarray:
    """S(r), r x v = S(r) v."""
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def available_sixdof_sets() -> list[str]:
    """Names of the 6-DOF parameter sets shipped with the package.

    Returns
    -------
    list of str
        The names, sorted (e.g. ``["remus100_fossen"]``).
    """
    return shipped_sets(_FOLDER)


def load_sixdof_params(name_or_path: str | Path) -> SixDofParams:
    """Load a shipped 6-DOF parameter set by name (``"remus100_fossen"``) or a file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A name of :func:`available_sixdof_sets`, or the path of a TOML file.

    Returns
    -------
    SixDofParams
        The validated set; a file that is not valid raises :class:`afsmc.errors.InputError`.
    """
    text, source = read_set(name_or_path, _FOLDER, "6-DOF parameter set")
    return _parsed(text, source)


@functools.lru_cache(maxsize=16)
def _parsed(text: str, source: str) -> SixDofParams:
    return _from_raw(parse_toml(text, source), source)


def _from_raw(raw: dict, source: str) -> SixDofParams:
    data = read_tables(raw, source, SCHEMA_VERSION, _SCHEMA, _EXPECT)
    data["sources"] = raw.get("sources")
    _check(data, source)
    return SixDofParams(**data)


def _check(data: dict, source: str) -> None:
    """Every coefficient finite and of its sign, one source string per coefficient, and the
    relations the formulas need. Converts the coefficients in ``data`` to float."""
    for key in SIXDOF_COEFFICIENTS:
        constraint, value = _SCHEMA[_TABLE_OF[key]][key], data.get(key)
        where = f"{_TABLE_OF[key]}.{key}"
        ok = isinstance(value, (int, float)) and is_finite_number(value)
        if ok and constraint == "positive":
            ok = value > 0
        elif ok and constraint == "nonnegative":
            ok = value >= 0
        elif ok and constraint == "fraction":
            ok = 0 <= value < 1
        if not ok:
            raise InputError(source, where, _EXPECT[constraint], short_repr(value))
        if abs(value) > MAX_MAGNITUDE:
            raise InputError(source, where, f"a magnitude <= {MAX_MAGNITUDE:g} (SI units)",
                             repr(value))
        data[key] = float(value)
    for meta in ("name", "source"):
        if not isinstance(data.get(meta), str):
            raise InputError(source, meta, "a string", short_repr(data.get(meta)))
    sources = data.get("sources")
    if not isinstance(sources, dict):
        raise InputError(source, "sources", "a table: coefficient name -> where it comes from",
                         short_repr(sources))
    for key in sources:
        if key not in _TABLE_OF:
            raise InputError(source, f"sources.{key}", "the name of a coefficient",
                             "an unknown key")
    for key in SIXDOF_COEFFICIENTS:
        value = sources.get(key)
        if not isinstance(value, str) or not value.strip():
            raise InputError(source, f"sources.{key}", "a non-empty string naming the document "
                             "and section", "nothing (missing)" if value is None
                             else short_repr(value))
    if not data["diameter"] < data["length"]:
        raise InputError(source, "hull.diameter", f"less than hull.length = {data['length']!r}"
                         " (a prolate spheroid)", repr(data["diameter"]))
    if not data["z_g"] > data["z_b"]:
        raise InputError(source, "hull.z_g", f"greater than hull.z_b = {data['z_b']!r} (the CG "
                         "below the CB: the roll and pitch damping need W (z_g - z_b) > 0)",
                         repr(data["z_g"]))
    lo, hi = data["hoerner_x_lo"], data["hoerner_x_hi"]
    if not lo <= 0.5 <= hi or lo == hi:
        raise InputError(source, "crossflow.hoerner_x_lo / crossflow.hoerner_x_hi",
                         "a bracket lo <= 0.5 <= hi, lo < hi (B/(2T) = 1/2 for B = T = D)",
                         f"{lo!r}, {hi!r}")
