"""Vehicle parameter sets: loading, validation and the frozen :class:`VehicleParams`.

Parameter files are TOML, grouped in tables (``rigid_body``, ``added_mass``,
``linear_damping``, ``quadratic_damping``, ``fins``), SI units, radians. A file is either
fully valid or refused with an :class:`afsmc.errors.InputError` that names the file, the key,
what was expected and what was found.

An optional ``[sources]`` table states where each coefficient comes from: its keys are
coefficient names (``Z_ww = "Prestero (2001), Table C.2"``), plus an optional ``notes`` string.
A coefficient the table does not name has the source :data:`NOT_STATED`; a key that is not a
coefficient is refused. Every shipped set states a source for every coefficient (tested).
Some coefficients are optional (:data:`OPTIONAL_DEFAULTS`, declared there once): the
speed-independent linear damping ``Z_w`` and ``M_q`` of ``[linear_damping]``, and the surge
coefficients of the tables ``[surge]`` and ``[propeller]`` (the surge plant,
:mod:`afsmc.models.surge`), which a file may leave out whole. A set without surge data (``X_uu``
0) flies the vertical-plane plants only.
"""
from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .tables import read_set, read_tables, shipped_sets
from ..errors import InputError, is_finite_number, parse_toml, short_repr

SCHEMA_VERSION = 1
#: Where the shipped sets are, below afsmc/params.
_FOLDER = ("data",)

# table -> key -> (constraint, description). Constraint is "positive", "negative", "any".
_SCHEMA: dict[str, dict[str, str]] = {
    "rigid_body": {"mass": "positive", "weight": "positive", "buoyancy": "positive",
                   "I_yy": "positive", "x_G": "any", "z_G": "any", "x_B": "any", "z_B": "any"},
    "added_mass": {"Z_wdot": "nonpositive", "Z_qdot": "any", "M_wdot": "any",
                   "M_qdot": "nonpositive"},
    "linear_damping": {"Z_uw": "any", "Z_uq": "any", "M_uw": "any", "M_uq": "any",
                       "Z_w": "nonpositive", "M_q": "nonpositive"},
    "quadratic_damping": {"Z_ww": "nonpositive", "Z_qq": "any", "M_ww": "any",
                          "M_qq": "nonpositive"},
    "surge": {"X_udot": "nonpositive", "X_uu": "nonpositive", "X_u": "nonpositive",
              "X_u_fade": "nonnegative", "X_wq": "any", "X_qq": "any",
              "X_uu_dsds": "nonpositive"},
    "propeller": {"T_nn": "nonnegative", "T_nu": "any", "t_d": "fraction"},
    "fins": {"Z_uu_ds": "any", "M_uu_ds": "any"},
}
#: The coefficients a file may leave out, and the value they then take (SI units): the
#: speed-independent linear damping in heave (kg/s) and pitch (kg m^2/s) of Fossen's models,
#: and every surge and propeller coefficient (0: no surge data, no propeller).
OPTIONAL_DEFAULTS: dict[str, float] = {
    "Z_w": 0.0, "M_q": 0.0, "X_udot": 0.0, "X_uu": 0.0, "X_u": 0.0, "X_u_fade": 0.0,
    "X_wq": 0.0, "X_qq": 0.0, "X_uu_dsds": 0.0, "T_nn": 0.0, "T_nu": 0.0, "t_d": 0.0}
#: The source of a coefficient whose file has no ``[sources]`` entry for it.
NOT_STATED = "not stated"
#: The source of a coefficient :meth:`VehicleParams.replace` changed.
CHANGED_BY_USER = "changed by the user"
#: Largest magnitude of any coefficient (SI units): far beyond any vehicle, short of overflow.
MAX_MAGNITUDE = 1e9
#: Standard gravity, m/s^2; the weight must be m g within WEIGHT_TOLERANCE (g varies by 0.5 %).
G = 9.81
WEIGHT_TOLERANCE = 0.01
_EXPECT = {"positive": "a finite number > 0", "nonpositive": "a finite number <= 0 "
           "(hydrodynamic added mass / damping opposes motion)", "any": "a finite number",
           "nonnegative": "a finite number >= 0", "fraction": "a finite number in [0, 1)"}


class Sources(Mapping):
    """Read-only mapping coefficient name -> where its value comes from (a citation).

    Immutable and hashable (a :class:`VehicleParams` holding it stays hashable); it holds an
    entry for every coefficient (:data:`NOT_STATED` where nothing was said).

    Parameters
    ----------
    entries : mapping of str to str, optional
        Sources by coefficient name; coefficients it leaves out get :data:`NOT_STATED`.
    """

    __slots__ = ("_items",)

    def __init__(self, entries: Mapping | None = None):
        given = dict(entries or {})
        object.__setattr__(self, "_items", tuple(
            (k, str(given.get(k, NOT_STATED))) for k in COEFFICIENTS))

    def __setattr__(self, name, value):
        raise AttributeError("Sources is read-only")

    def __getitem__(self, key: str) -> str:
        for k, v in self._items:
            if k == key:
                return v
        raise KeyError(key)

    def __iter__(self):
        return (k for k, _ in self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(self._items)

    def __eq__(self, other) -> bool:
        if isinstance(other, Sources):
            return self._items == other._items
        return isinstance(other, Mapping) and dict(self._items) == dict(other)

    def __reduce__(self):
        return (Sources, (dict(self._items),))

    def __repr__(self) -> str:
        return f"Sources({dict(self._items)!r})"


@dataclass(frozen=True)
class VehicleParams:
    """Vertical-plane parameters of an AUV (SI units, radians). Immutable.

    Names follow Prestero (2001): ``Z_ww`` is Z_w|w|, ``Z_uu_ds`` is Z_uu_delta_s, etc.
    Constructed directly, it is validated like a file (finite values of the right sign,
    positive definite inertia), with ``"<argument>"`` as the source in messages.

    Attributes
    ----------
    name : str
        The set's name (a shipped set's file name, e.g. ``"chen2019"``).
    source : str
        Where the numbers come from (a citation).
    mass : float
        m, kg (> 0).
    weight : float
        W = m g, N (> 0; within 1 % of m g, g = 9.81 m/s^2).
    buoyancy : float
        B0, N (> 0).
    I_yy : float
        Pitch moment of inertia, kg m^2 (> 0).
    x_G, z_G : float
        Centre of gravity in body axes, m.
    x_B, z_B : float
        Centre of buoyancy in body axes, m.
    Z_wdot : float
        Added mass in heave, kg (<= 0).
    Z_qdot : float
        Heave added mass due to q_dot, kg m / rad.
    M_wdot : float
        Pitch added inertia due to w_dot, kg m.
    M_qdot : float
        Added inertia in pitch, kg m^2 / rad (<= 0).
    Z_uw, Z_uq : float
        Linear heave damping (multiplied by the forward speed U), kg / m and kg / rad.
    M_uw, M_uq : float
        Linear pitch damping (multiplied by U), kg and kg m / rad.
    Z_w : float
        Speed-independent linear heave damping, kg / s (<= 0; optional in a file, default 0).
    M_q : float
        Speed-independent linear pitch damping, kg m^2 / (s rad) (<= 0; optional, default 0).
    Z_ww : float
        Z_w|w|, quadratic heave damping, kg / m (<= 0).
    Z_qq : float
        Z_q|q|, kg m / rad^2.
    M_ww : float
        M_w|w|, kg.
    M_qq : float
        M_q|q|, quadratic pitch damping, kg m^2 / rad^2 (<= 0).
    Z_uu_ds, M_uu_ds : float
        Stern-plane heave force and pitch moment per U^2 delta_s, kg / (m rad) and kg / rad
        (not both zero).
    X_udot : float
        Added mass in surge, kg (<= 0; optional, default 0; table ``[surge]``).
    X_uu : float
        X_u|u|, quadratic axial drag, kg / m (<= 0; 0: the set has no surge data).
    X_u : float
        Linear axial damping, kg / s (<= 0), faded as exp(-X_u_fade |u|).
    X_u_fade : float
        The fade of X_u, s / m (>= 0; Fossen's REMUS 100: 3).
    X_wq, X_qq : float
        Added-mass surge force per w q (kg / rad) and q^2 (kg m / rad^2).
    X_uu_dsds : float
        Stern-plane drag per u^2 delta_s^2, kg / (m rad^2) (<= 0).
    T_nn : float
        Propeller thrust per n|n| at zero advance, N / (rev/s)^2 (>= 0; table
        ``[propeller]``; 0: no propeller model, the surge plant holds a thrust command).
    T_nu : float
        Thrust per |n| u (the advance speed's share, linear in J), N s / (m rev).
    t_d : float
        Thrust deduction number, in [0, 1).
    sources : Sources
        Where each coefficient comes from (read-only mapping, every coefficient a key;
        :data:`NOT_STATED` where the file says nothing, :data:`CHANGED_BY_USER` after
        :meth:`replace`). A plain mapping given to the constructor is converted.
    notes : str
        The ``[sources]`` table's ``notes`` (disagreements between sources, choices made).
    """

    name: str
    source: str
    mass: float
    weight: float
    buoyancy: float
    I_yy: float
    x_G: float
    z_G: float
    x_B: float
    z_B: float
    Z_wdot: float
    Z_qdot: float
    M_wdot: float
    M_qdot: float
    Z_uw: float
    Z_uq: float
    M_uw: float
    M_uq: float
    Z_ww: float
    Z_qq: float
    M_ww: float
    M_qq: float
    Z_uu_ds: float
    M_uu_ds: float
    Z_w: float = OPTIONAL_DEFAULTS["Z_w"]
    M_q: float = OPTIONAL_DEFAULTS["M_q"]
    X_udot: float = OPTIONAL_DEFAULTS["X_udot"]
    X_uu: float = OPTIONAL_DEFAULTS["X_uu"]
    X_u: float = OPTIONAL_DEFAULTS["X_u"]
    X_u_fade: float = OPTIONAL_DEFAULTS["X_u_fade"]
    X_wq: float = OPTIONAL_DEFAULTS["X_wq"]
    X_qq: float = OPTIONAL_DEFAULTS["X_qq"]
    X_uu_dsds: float = OPTIONAL_DEFAULTS["X_uu_dsds"]
    T_nn: float = OPTIONAL_DEFAULTS["T_nn"]
    T_nu: float = OPTIONAL_DEFAULTS["T_nu"]
    t_d: float = OPTIONAL_DEFAULTS["t_d"]
    sources: Sources = field(default_factory=Sources)
    notes: str = ""

    def __post_init__(self):
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        _check(data, "<argument>")
        for key in COEFFICIENTS:
            object.__setattr__(self, key, data[key])
        object.__setattr__(self, "sources", data["sources"])

    @property
    def R(self) -> np.ndarray:
        """Rigid-body plus added-mass inertia block R of eq. (3) (x_G = 0)."""
        return _inertia(vars(self), x_G=0.0)

    @property
    def mass_matrix(self) -> np.ndarray:
        """The heave-pitch inertia the nonlinear plant inverts (Fossen 2011, eq. (7.8)-(7.9)
        in the vertical plane): [[m - Z_wdot, -(m x_G + Z_qdot)], [-(m x_G + M_wdot),
        I_yy - M_qdot]]. Equal to :attr:`R` when x_G = 0."""
        return _inertia(vars(self), x_G=self.x_G)

    def replace(self, **changes: float) -> "VehicleParams":
        """A copy with some coefficients changed, validated like a file.

        Parameters
        ----------
        **changes : float
            New values by field name (SI units); an unknown name raises
            :class:`afsmc.errors.InputError`.

        Returns
        -------
        VehicleParams
            The changed, validated copy; the source of every coefficient whose value changed
            is :data:`CHANGED_BY_USER`.
        """
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = set(changes) - set(data)
        if unknown:
            raise InputError("<argument>", sorted(unknown)[0], "a VehicleParams field",
                             "an unknown name")
        if "sources" not in changes:
            new = dict(self.sources)
            for key, value in changes.items():
                if key in new and value != data[key]:
                    new[key] = CHANGED_BY_USER
            data["sources"] = Sources(new)
        data.update(changes)
        return _validated(data, "<argument>")


#: The numeric coefficients of a parameter set (the keys ``coefficient_pct`` may change).
COEFFICIENTS: tuple[str, ...] = tuple(k for ks in _SCHEMA.values() for k in ks)

#: The SI unit of each coefficient (its table's key in a file is ``TABLE.NAME``).
COEFFICIENT_UNITS: dict[str, str] = {
    "mass": "kg", "weight": "N", "buoyancy": "N", "I_yy": "kg m^2", "x_G": "m", "z_G": "m",
    "x_B": "m", "z_B": "m", "Z_wdot": "kg", "Z_qdot": "kg m/rad", "M_wdot": "kg m",
    "M_qdot": "kg m^2/rad", "Z_uw": "kg/m", "Z_uq": "kg/rad", "M_uw": "kg", "M_uq": "kg m/rad",
    "Z_w": "kg/s", "M_q": "kg m^2/(s rad)", "Z_ww": "kg/m", "Z_qq": "kg m/rad^2", "M_ww": "kg",
    "M_qq": "kg m^2/rad^2", "Z_uu_ds": "kg/(m rad)", "M_uu_ds": "kg/rad", "X_udot": "kg",
    "X_uu": "kg/m", "X_u": "kg/s", "X_u_fade": "s/m", "X_wq": "kg/rad", "X_qq": "kg m/rad^2",
    "X_uu_dsds": "kg/(m rad^2)", "T_nn": "N/(rev/s)^2", "T_nu": "N s/(m rev)", "t_d": "-"}
#: The file table of each coefficient.
COEFFICIENT_TABLES: dict[str, str] = {k: t for t, ks in _SCHEMA.items() for k in ks}


def available_parameter_sets() -> list[str]:
    """Names of the parameter sets shipped with the package.

    Returns
    -------
    list of str
        The names, sorted (e.g. ``["chen2019", "prestero2001"]``).
    """
    return shipped_sets(_FOLDER)


def load_vehicle_params(name_or_path: str | Path) -> VehicleParams:
    """Load a shipped parameter set by name (``"chen2019"``) or a TOML file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A name of :func:`available_parameter_sets`, or the path of a parameter file.

    Returns
    -------
    VehicleParams
        The validated set; a file that is not valid raises :class:`afsmc.errors.InputError`.
    """
    text, source = _read(name_or_path)
    return _parsed(text, source)


@functools.lru_cache(maxsize=64)
def _parsed(text: str, source: str) -> VehicleParams:
    """The checked set of a file's text (cached by content: a campaign reads the same file for
    every case; VehicleParams is frozen, so sharing it is safe)."""
    return _from_raw(parse_toml(text, source), source)


def _read(name_or_path: str | Path) -> tuple[str, str]:
    return read_set(name_or_path, _FOLDER, "parameter set")


def _from_raw(raw: dict, source: str) -> VehicleParams:
    data = read_tables(raw, source, SCHEMA_VERSION, _SCHEMA, _EXPECT, OPTIONAL_DEFAULTS)
    data["sources"], data["notes"] = _sources_table(raw.get("sources", {}), source)
    return _validated(data, source)


def _sources_table(table, source: str) -> tuple["Sources", str]:
    """The ``[sources]`` table of a file: (Sources, notes). Keys are coefficient names (and
    ``notes``), values non-empty strings; anything else is refused."""
    if not isinstance(table, dict):
        raise InputError(source, "sources", "a table: coefficient name = \"where its value "
                         "comes from\"", short_repr(table))
    entries, notes = {}, ""
    for key, value in table.items():
        if key != "notes" and key not in COEFFICIENTS:
            raise InputError(source, f"sources.{key}", "a coefficient name (one of "
                             f"{', '.join(COEFFICIENTS)}) or notes", "an unknown key")
        if not isinstance(value, str) or not value.strip():
            raise InputError(source, f"sources.{key}", "a non-empty string", short_repr(value))
        if key == "notes":
            notes = value
        else:
            entries[key] = value
    return Sources(entries), notes


def _validated(data: dict, source: str) -> VehicleParams:
    _check(data, source)                 # first with the file's name in the messages
    return VehicleParams(**data)


def _check(data: dict, source: str) -> None:
    """Every coefficient finite and of its sign; both inertia matrices positive definite.
    Converts the coefficients in ``data`` to float."""
    keyed = {k: f"{t}.{k}" for t, ks in _SCHEMA.items() for k in ks}
    for key, constraint in ((k, c) for ks in _SCHEMA.values() for k, c in ks.items()):
        value = data[key]
        ok = isinstance(value, (int, float)) and is_finite_number(value)
        if ok and constraint == "positive":
            ok = value > 0
        if ok and constraint == "nonpositive":
            ok = value <= 0
        if ok and constraint == "nonnegative":
            ok = value >= 0
        if ok and constraint == "fraction":
            ok = 0 <= value < 1
        if not ok:
            raise InputError(source, keyed[key], _EXPECT[constraint], short_repr(value))
        if abs(value) > MAX_MAGNITUDE:
            raise InputError(source, keyed[key], f"a magnitude <= {MAX_MAGNITUDE:g} (SI units)",
                             repr(value))
        data[key] = float(value)
    for meta in ("name", "source"):
        if not isinstance(data.get(meta), str):
            raise InputError(source, meta, "a string", repr(data.get(meta)))
    if not isinstance(data.get("notes", ""), str):
        raise InputError(source, "sources.notes", "a string", short_repr(data.get("notes")))
    given = data.get("sources")
    if given is None:
        given = Sources()
    if not isinstance(given, Mapping):
        raise InputError(source, "sources", "a mapping coefficient name -> source",
                         short_repr(given))
    if not isinstance(given, Sources):
        for key, value in given.items():
            if key not in COEFFICIENTS:
                raise InputError(source, f"sources.{key}", "a coefficient name",
                                 "an unknown key")
            if not isinstance(value, str):
                raise InputError(source, f"sources.{key}", "a string", short_repr(value))
        given = Sources(given)
    data["sources"] = given
    m, xg = data["mass"], data["x_G"]
    if abs(data["weight"] - m * G) > WEIGHT_TOLERANCE * data["weight"]:
        raise InputError(source, "rigid_body.weight", f"the weight of the mass, m g = {m * G:.6g}"
                         f" N (g = {G}, within {WEIGHT_TOLERANCE:.0%})", repr(data["weight"]))
    if data["Z_uu_ds"] == 0.0 and data["M_uu_ds"] == 0.0:
        raise InputError(source, "fins.Z_uu_ds / fins.M_uu_ds", "a stern plane that acts: at "
                         "least one of them non-zero", "both 0.0")
    for name, matrix, formula in (
            ("matrix R of eq. (3)", _inertia(data, 0.0),
             "[[m - Z_wdot, -Z_qdot], [-M_wdot, I_yy - M_qdot]]"),
            ("mass matrix of the nonlinear plant", _inertia(data, xg),
             "[[m - Z_wdot, -(m x_G + Z_qdot)], [-(m x_G + M_wdot), I_yy - M_qdot]]")):
        _check_inertia(matrix, source, name, formula)


def _inertia(c, x_G: float) -> np.ndarray:
    """[[m - Z_wdot, -(m x_G + Z_qdot)], [-(m x_G + M_wdot), I_yy - M_qdot]] from the
    coefficients ``c`` (a mapping): R of eq. (3) at x_G = 0, the nonlinear plant's otherwise."""
    mx = c["mass"] * x_G
    return np.array([[c["mass"] - c["Z_wdot"], -(mx + c["Z_qdot"])],
                     [-(mx + c["M_wdot"]), c["I_yy"] - c["M_qdot"]]])


def _check_inertia(matrix: np.ndarray, source: str, name: str, formula: str) -> None:
    """A physical inertia matrix is positive definite; a singular one cannot be inverted by
    the plant (its determinant is compared with the product of its diagonal)."""
    det = float(np.linalg.det(matrix))
    diag = float(abs(matrix[0, 0] * matrix[1, 1]))
    sym_eigs = np.linalg.eigvalsh(0.5 * (matrix + matrix.T))
    if not (det > 1e-9 * diag and np.all(sym_eigs > 0)):
        why = "singular" if abs(det) <= 1e-9 * diag else "not positive definite"
        raise InputError(source, f"rigid_body / added_mass ({name})",
                         f"a positive definite {formula}",
                         f"{np.round(matrix, 6).tolist()}, det = {det:.3g} ({why})")
