"""MATLAB Fuzzy Logic Toolbox ``.fis`` text files for :class:`FuzzySystem` (docs/fis.md).

What maps to what
-----------------
=====================================  ==============================================
afsmc                                  ``.fis``
=====================================  ==============================================
``Defuzzifier.WEIGHTED_CENTRE``        ``Type='sugeno'``, ``DefuzzMethod='wtaver'``,
(eqs. (27)-(28))                       ``ImpMethod='prod'``, ``AggMethod='sum'``,
                                       output MFs ``'constant'`` at the term centres
``Defuzzifier.CENTROID``               ``Type='mamdani'``, ``DefuzzMethod='centroid'``,
                                       ``ImpMethod='min'``, ``AggMethod='max'``,
                                       output MFs ``trimf`` / ``trapmf``
``AndMethod.PRODUCT`` / ``MIN``        ``AndMethod='prod'`` / ``'min'``
term (a, b, c, d) of eq. (26), b == c  ``'trimf',[a b d]``
any other term (shoulders: a == b or   ``'trapmf',[a b c d]``
c == d)
``TermSet.universe``                   ``Range=[lo hi]``
``rules[i][j] = term k``               ``i+1 j+1, k+1 (1) : 1`` (weight 1, AND)
``rules[i][j] = None``                 no rule line
=====================================  ==============================================

MATLAB's ``wtaver`` with constant outputs is y = sum_r w_r z_r / sum_r w_r with w_r the
rule's firing strength (the product or minimum of its two antecedent degrees) and z_r the
constant: the weighted centre of eqs. (27)-(28) with z_r = the centre of the output term.

Floats are written as Python's shortest round-tripping decimal (``repr``, at most 17
significant digits; ``2.0`` is written ``2``), so a file read back gives the same doubles.

Where MATLAB evaluates differently (the file cannot say it)
----------------------------------------------------------
* **Inputs outside a Range.** afsmc clips an input into its universe; MATLAB's ``evalfis``
  does not (it warns and evaluates the membership functions at the raw value, so the shoulders
  drop to 0 beyond the Range). Saturate the inputs to the Ranges before ``evalfis`` (in
  Simulink, a Saturation block before the Fuzzy Logic Controller) to get afsmc's values.
* **No rule fires.** afsmc returns ``FuzzySystem.fallback``; MATLAB returns the midpoint of
  the output Range. :func:`from_fis` therefore sets ``fallback`` to that midpoint, and
  :func:`to_fis` refuses a system whose fallback differs from it *unless* no finite input can
  reach the fallback (both input term sets are ordered partitions, ``engine.is_partition``,
  every cell of the table has a rule, and, for the centroid, every output term is positive at
  some sample of the output universe). The paper's units pass that test: they export although
  the auxiliary unit's fallback (0) is not the midpoint of its output Range (2/3).
* **Non-finite inputs.** afsmc returns the fallback; MATLAB's result is not specified here.
* **Centroid sampling.** The number of output samples is an ``evalfis`` option, not part of the
  file: call ``evalfis(fis, x, evalfisOptions('NumSamplePoints', N))`` with
  N = ``centroid_points`` (afsmc's default 1001; MATLAB's default is 101), and pass the same
  ``centroid_points`` to :func:`from_fis`.
* **Rounding.** MATLAB may add the rule contributions in another order; agreement is then to
  rounding (about 1e-15 relative), not to the bit.

What is refused
---------------
:func:`from_fis` raises :class:`~afsmc.errors.InputError` (naming the file, the key such as
``[System] DefuzzMethod`` or ``[Rules] line 12`` - the line of the file -, what is expected and
what was found) for anything afsmc cannot represent exactly: other than 2 inputs and 1 output;
other types, defuzzifiers, AND, OR, implication or aggregation methods; input MFs other than
``trimf``/``trapmf``, output MFs other than ``constant`` (sugeno) or ``trimf``/``trapmf``
(mamdani); rule weights other than 1, OR connections, negated (NOT) or "don't care" (0)
antecedents, a rule without output, two rules for the same cell; a Range with lo >= hi;
counts (NumInputs, NumMFs, NumRules) that disagree with the file; malformed lines.
``OrMethod`` may be MATLAB's ``'max'`` or ``'probor'``: no accepted rule uses OR.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import numpy as np

from ..errors import InputError, read_text_file, short_repr
from .membership import TermSet
from .system import AndMethod, Defuzzifier, FuzzySystem

_AND = {AndMethod.PRODUCT: "prod", AndMethod.MIN: "min"}
#: Per type: (DefuzzMethod, ImpMethod, AggMethod, OrMethod written, output MF types read).
_TYPES = {
    "sugeno": ("wtaver", "prod", "sum", "probor", ("constant",)),
    "mamdani": ("centroid", "min", "max", "max", ("trimf", "trapmf")),
}
_DEFUZZ = {Defuzzifier.WEIGHTED_CENTRE: "sugeno", Defuzzifier.CENTROID: "mamdani"}
_OR_METHODS = ("max", "probor")
#: Counts and indices of a .fis file have at most this many digits (a larger one is refused
#: before Python's int() meets it).
MAX_COUNT_DIGITS = 9
_SYSTEM_KEYS = ("Name", "Type", "Version", "NumInputs", "NumOutputs", "NumRules", "AndMethod",
                "OrMethod", "ImpMethod", "AggMethod", "DefuzzMethod")
_PARAM_COUNT = {"trimf": 3, "trapmf": 4, "constant": 1}
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_SECTION = re.compile(r"\[([^\]]*)\]")
_MF = re.compile(r"'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]")
_RULE = re.compile(r"([^,]*),([^(]*)\(([^)]*)\)\s*:\s*(\S+)")


@dataclass(frozen=True)
class FisNames:
    """The names a ``.fis`` file gives that a :class:`FuzzySystem` does not hold: the
    system's, the two inputs' and the output's (keyword arguments of :func:`to_fis`).

    Attributes
    ----------
    name : str
        The system's name (``[System] Name``).
    input_names : tuple of str
        The two inputs' names.
    output_name : str
        The output's name.
    """

    name: str = "afsmc"
    input_names: tuple[str, str] = ("in1", "in2")
    output_name: str = "out"


@dataclass(frozen=True)
class _Mf:
    name: str
    kind: str                      # trimf, trapmf or constant
    params: tuple[float, ...]


@dataclass(frozen=True)
class _Variable:
    name: str
    range: tuple[float, float]
    mfs: tuple[_Mf, ...]


@dataclass(frozen=True)
class _Document:
    """A parsed (or to be written) two-input, one-output ``.fis`` file."""

    name: str
    type: str
    and_method: str
    or_method: str
    inputs: tuple[_Variable, _Variable]
    output: _Variable
    rules: tuple[tuple[int, int, int], ...]     # 1-based (input1 MF, input2 MF, output MF)


# ---------------------------------------------------------------------------------- export

def to_fis(system: FuzzySystem, name: str = "afsmc", input_names=("in1", "in2"),
           output_name: str = "out") -> str:
    """The MATLAB ``.fis`` text of ``system``.

    Parameters
    ----------
    system : FuzzySystem
        Weighted centre (eqs. (27)-(28)) becomes ``Type='sugeno'`` with ``wtaver`` and
        constant outputs at the term centres; the centroid becomes ``Type='mamdani'`` with
        min implication, max aggregation and the output triangles / trapezoids. Input terms
        (eq. (26)) become ``trimf`` (b == c) or ``trapmf``.
    name, input_names, output_name : str
        Names written to the file (a FuzzySystem has none of its own).

    Returns
    -------
    str
        The file's text; floats are written so that they read back bit-exactly.

    Raises
    ------
    InputError
        A name that cannot be written (empty, with a quote or a control character), duplicate
        variable names, or a ``fallback`` that MATLAB would not reproduce: MATLAB returns the
        midpoint of the output Range where no rule fires, so a different fallback is refused
        unless no finite input can reach it (module docstring).
    """
    names = FisNames(name, tuple(input_names), output_name)
    return _render(_document(system, names))


def write_fis(system: FuzzySystem, path, **names) -> Path:
    """Write :func:`to_fis` of ``system`` (keyword arguments as there) to ``path``; returns
    the path. A location that cannot be written is an InputError naming it.

    Parameters
    ----------
    system : FuzzySystem
        The system to write.
    path : str or Path
        The file to write (UTF-8, ``\\n`` line ends).
    **names
        ``name``, ``input_names``, ``output_name`` of :func:`to_fis`.

    Returns
    -------
    Path
        ``path``.
    """
    text = to_fis(system, **names)
    path = Path(path)
    try:
        path.write_text(text, encoding="utf-8", newline="\n")
    except OSError as exc:
        raise InputError(str(path), "", "a writable file",
                         exc.strerror or type(exc).__name__) from None
    return path


def paper_unit_files(main: FuzzySystem | None = None,
                     aux: FuzzySystem | None = None) -> dict[str, str]:
    """``{"main.fis": text, "aux.fis": text}`` for the paper's two units (Tables 1 and 2,
    :mod:`afsmc.fuzzy.paper_units`) or for the given replacements, with the variables named
    after eq. (29): main unit k1_s, k2_sdot -> ucr_dot_over_k3; auxiliary unit a1_s, a2_sdot
    -> a3. Nothing is written: the caller decides where (e.g. an output folder).

    Parameters
    ----------
    main : FuzzySystem, optional
        The main unit; default Table 1's (:func:`afsmc.fuzzy.paper_units.main_unit`).
    aux : FuzzySystem, optional
        The auxiliary unit; default Table 2's (:func:`afsmc.fuzzy.paper_units.aux_unit`).

    Returns
    -------
    dict of str to str
        File name (``"main.fis"``, ``"aux.fis"``) to the file's text (:func:`to_fis`).
    """
    from .paper_units import aux_unit, main_unit
    main = main_unit() if main is None else main
    aux = aux_unit() if aux is None else aux
    return {"main.fis": to_fis(main, "afsmc_main", ("k1_s", "k2_sdot"), "ucr_dot_over_k3"),
            "aux.fis": to_fis(aux, "afsmc_aux", ("a1_s", "a2_sdot"), "a3")}


def _document(system: FuzzySystem, names: FisNames) -> _Document:
    if not isinstance(system, FuzzySystem):
        raise InputError("<argument>", "system", "a FuzzySystem", type(system).__name__)
    _check_names(names)
    _check_fallback(system)
    fis_type = _DEFUZZ[system.defuzzifier]
    for k, term in enumerate(system.output.names):
        _check_name(term, f"output.names[{k}]")
    if fis_type == "sugeno":
        out_mfs = tuple(_Mf(n, "constant", (float(c),))
                        for n, c in zip(system.output.names, system.output.centres))
    else:
        out_mfs = _term_mfs(system.output, "output")
    index = {n: k for k, n in enumerate(system.output.names, start=1)}
    rules = tuple((i, j, index[term])
                  for i, row in enumerate(system.rules, start=1)
                  for j, term in enumerate(row, start=1) if term not in (None, ""))
    return _Document(
        names.name, fis_type, _AND[system.and_method], _TYPES[fis_type][3],
        (_Variable(names.input_names[0], system.input1.universe,
                   _term_mfs(system.input1, "input1")),
         _Variable(names.input_names[1], system.input2.universe,
                   _term_mfs(system.input2, "input2"))),
        _Variable(names.output_name, system.output.universe, out_mfs), rules)


def _term_mfs(terms: TermSet, key: str) -> tuple[_Mf, ...]:
    """trimf [a b d] for a triangle (b == c), else trapmf [a b c d]."""
    mfs = []
    for k, (term, (a, b, c, d)) in enumerate(zip(terms.names, terms.mf)):
        _check_name(term, f"{key}.names[{k}]")
        if b == c:
            mfs.append(_Mf(term, "trimf", (float(a), float(b), float(d))))
        else:
            mfs.append(_Mf(term, "trapmf", (float(a), float(b), float(c), float(d))))
    return tuple(mfs)


def _check_name(name, key: str) -> None:
    """A name MATLAB reads back unchanged between single quotes."""
    if not isinstance(name, str) or not name or "'" in name or not name.isprintable():
        raise InputError("<argument>", key, "a non-empty name without quotes (') or control "
                         "characters", short_repr(name))


def _check_names(names: FisNames) -> None:
    _check_name(names.name, "name")
    if len(names.input_names) != 2:
        raise InputError("<argument>", "input_names", "two names",
                         short_repr(names.input_names))
    for k, n in enumerate(names.input_names):
        _check_name(n, f"input_names[{k}]")
    _check_name(names.output_name, "output_name")
    variables = (*names.input_names, names.output_name)
    if len(set(variables)) != 3:
        raise InputError("<argument>", "input_names, output_name", "three distinct variable "
                         "names", short_repr(variables))


def _midpoint(lo: float, hi: float) -> float:
    """MATLAB's 'mean range value': the output where no rule fires."""
    mid = (lo + hi) / 2
    return mid if math.isfinite(mid) else lo / 2 + hi / 2


def _check_fallback(system: FuzzySystem) -> None:
    mid = _midpoint(*system.output.universe)
    if system.fallback == mid or _fallback_unreachable(system):
        return
    raise InputError(
        "<argument>", "fallback",
        f"the midpoint of the output universe ({mid!r}), which MATLAB returns where no rule "
        "fires, or a system where some rule fires at every input (input term sets that are "
        "ordered partitions and a rule in every cell)", repr(system.fallback))


def _fallback_unreachable(system: FuzzySystem) -> bool:
    """True when every finite input fires a rule with a positive output: both inputs are
    ordered partitions (at every clipped input some term of each has degree >= 1/2, so the
    strength of that cell is >= 1/4), every cell has a rule, and, for the centroid, every
    output term is positive at some sample of the output grid (so the centroid's area is
    positive whenever a rule fires)."""
    arrays = system.arrays
    full = all(term not in (None, "") for row in system.rules for term in row)
    if not (full and arrays.partition1 and arrays.partition2):
        return False
    if system.defuzzifier != Defuzzifier.CENTROID:
        return True
    peak = np.zeros(len(system.output.names))
    for y in arrays.grid:
        peak = np.maximum(peak, system.output.degrees(y))
    return bool(np.all(peak > 0.0))


def _num(x: float) -> str:
    """Shortest decimal that reads back as the same double; ``2.0`` as ``2``."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _vector(values) -> str:
    return "[" + " ".join(_num(v) for v in values) + "]"


def _render(doc: _Document) -> str:
    defuzz, imp, agg = _TYPES[doc.type][:3]
    lines = ["[System]", f"Name='{doc.name}'", f"Type='{doc.type}'", "Version=2.0",
             "NumInputs=2", "NumOutputs=1", f"NumRules={len(doc.rules)}",
             f"AndMethod='{doc.and_method}'", f"OrMethod='{doc.or_method}'",
             f"ImpMethod='{imp}'", f"AggMethod='{agg}'", f"DefuzzMethod='{defuzz}'", ""]
    sections = [("Input1", doc.inputs[0]), ("Input2", doc.inputs[1]), ("Output1", doc.output)]
    for title, var in sections:
        lines += [f"[{title}]", f"Name='{var.name}'", f"Range={_vector(var.range)}",
                  f"NumMFs={len(var.mfs)}"]
        lines += [f"MF{k}='{mf.name}':'{mf.kind}',{_vector(mf.params)}"
                  for k, mf in enumerate(var.mfs, start=1)]
        lines.append("")
    lines.append("[Rules]")
    lines += [f"{i} {j}, {k} (1) : 1" for i, j, k in doc.rules]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------- import

def from_fis(text: str, source: str = "<string>", *, centroid_points: int = 1001,
             fallback: float | None = None) -> FuzzySystem:
    """The :class:`FuzzySystem` of a MATLAB ``.fis`` text.

    Parameters
    ----------
    text : str
        The file's text (``[System]``, ``[Input1]``, ``[Input2]``, ``[Output1]``, ``[Rules]``).
    source : str
        Named in every error (the file's path).
    centroid_points : int
        Output samples for a mamdani (centroid) file: MATLAB's ``NumSamplePoints``, which the
        file does not hold.
    fallback : float, optional
        Output where no rule fires; default the midpoint of ``[Output1] Range``, as MATLAB.

    Returns
    -------
    FuzzySystem
        ``sugeno``/``wtaver`` gives the weighted centre of eqs. (27)-(28), each constant c an
        output term (c, c, c, c) whose centre is exactly c; ``mamdani``/``centroid`` gives the
        centroid. trimf [a b c] becomes the term (a, b, b, c) of eq. (26), trapmf [a b c d]
        the term (a, b, c, d). A cell without a rule is None.

    Raises
    ------
    InputError
        Naming ``source``, the key and what was expected and found, for anything afsmc cannot
        represent exactly (module docstring).
    """
    doc = _parse(text, source)
    return _system(doc, source, centroid_points, fallback)


def read_fis(path, **options) -> FuzzySystem:
    """:func:`from_fis` of the file at ``path`` (options as there); a missing, unreadable or
    non-UTF-8 file is an InputError naming it.

    Parameters
    ----------
    path : str or Path
        The ``.fis`` file.
    **options
        ``centroid_points``, ``fallback`` of :func:`from_fis`.

    Returns
    -------
    FuzzySystem
        The file's system (:func:`from_fis`, with ``path`` as the source in errors).
    """
    return from_fis(read_text_file(path), str(path), **options)


def fis_names(text: str, source: str = "<string>") -> FisNames:
    """The system, input and output names of a ``.fis`` text, as :func:`to_fis` takes them:
    ``to_fis(from_fis(t), **vars(fis_names(t))) == t`` for a text :func:`to_fis` wrote.

    Parameters
    ----------
    text : str
        The ``.fis`` file's text.
    source : str
        Named in every error (the file's path).

    Returns
    -------
    FisNames
        The system's name, the two inputs' and the output's.
    """
    doc = _parse(text, source)
    return FisNames(doc.name, (doc.inputs[0].name, doc.inputs[1].name), doc.output.name)


def _system(doc: _Document, source: str, centroid_points: int,
            fallback: float | None) -> FuzzySystem:
    in1, in2 = (_terms(var, source, f"[Input{k + 1}]") for k, var in enumerate(doc.inputs))
    if doc.type == "sugeno":
        constants = np.array([mf.params[0] for mf in doc.output.mfs])
        with np.errstate(over="ignore"):
            bad = np.flatnonzero(~np.isfinite(constants + constants))
        if bad.size:                      # the centre 0.5 (c + c) overflows for |c| > 8.9e307
            raise InputError(source, f"[Output1] MF{bad[0] + 1}",
                             "a constant of magnitude at most 8.9e307",
                             _num(constants[bad[0]]))
    output = _terms(doc.output, source, "[Output1]")
    table = [[None] * len(doc.inputs[1].mfs) for _ in doc.inputs[0].mfs]
    for i, j, k in doc.rules:
        table[i - 1][j - 1] = output.names[k - 1]
    if fallback is None:
        fallback = _midpoint(*doc.output.range)
    and_method = AndMethod.PRODUCT if doc.and_method == "prod" else AndMethod.MIN
    defuzz = Defuzzifier.WEIGHTED_CENTRE if doc.type == "sugeno" else Defuzzifier.CENTROID
    return FuzzySystem(in1, in2, output, table, and_method, defuzz, fallback, centroid_points)


def _terms(var: _Variable, source: str, section: str) -> TermSet:
    mf = [_trapezoid(m) for m in var.mfs]
    try:
        return TermSet(tuple(m.name for m in var.mfs), np.array(mf, dtype=float), var.range)
    except InputError as exc:            # the file's section, not "<argument>"
        raise InputError(source, section, exc.expected, exc.found) from None


def _trapezoid(mf: _Mf) -> tuple[float, float, float, float]:
    p = mf.params
    if mf.kind == "constant":
        return (p[0],) * 4
    if mf.kind == "trimf":
        return p[0], p[1], p[1], p[2]
    return p


# ---------------------------------------------------------------------------------- parsing

@dataclass(frozen=True)
class _Line:
    number: int          # 1-based line of the file
    text: str


@dataclass(frozen=True)
class _Parser:
    """Reads one text; every error names ``source`` and the key."""

    source: str

    def fail(self, key: str, expected: str, found: str) -> NoReturn:
        raise InputError(self.source, key, expected, found)

    # -- sections
    def sections(self, text: str) -> dict[str, list[_Line]]:
        out: dict[str, list[_Line]] = {}
        current = None
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line or line.startswith("%"):
                continue
            header = _SECTION.fullmatch(line)
            if header:
                current = header.group(1)
                if current not in ("System", "Input1", "Input2", "Output1", "Rules"):
                    self._unknown_section(current, number)
                if current in out:
                    self.fail(f"[{current}]", "each section once",
                              f"a second [{current}] at line {number}")
                out[current] = []
            elif current is None:
                self.fail(f"line {number}", "the [System] section first", short_repr(line))
            else:
                out[current].append(_Line(number, line))
        for title in ("System", "Input1", "Input2", "Output1", "Rules"):
            if title not in out:
                self.fail(f"[{title}]", f"a [{title}] section", "none")
        return out

    def _unknown_section(self, title: str, number: int) -> NoReturn:
        if re.fullmatch(r"Input\d+", title):
            self.fail(f"[{title}]", "exactly 2 inputs ([Input1], [Input2])",
                      f"[{title}] at line {number}")
        if re.fullmatch(r"Output\d+", title):
            self.fail(f"[{title}]", "exactly 1 output ([Output1])",
                      f"[{title}] at line {number}")
        self.fail(f"line {number}", "a section [System], [Input1], [Input2], [Output1] or "
                  "[Rules]", short_repr(f"[{title}]"))

    def keys(self, section: str, lines: list[_Line]) -> dict[str, _Line]:
        out: dict[str, _Line] = {}
        for line in lines:
            key, sep, value = line.text.partition("=")
            key = key.strip()
            if not sep or not re.fullmatch(r"[A-Za-z]\w*", key):
                self.fail(f"[{section}] line {line.number}", "a line Key=value",
                          short_repr(line.text))
            if key in out:
                self.fail(f"[{section}] {key}", "the key once",
                          f"lines {out[key].number} and {line.number}")
            out[key] = _Line(line.number, value.strip())
        return out

    # -- values
    def string(self, section: str, key: str, line: _Line | None) -> str:
        if line is None:
            self.fail(f"[{section}] {key}", f"a line {key}='...'", "none")
        m = re.fullmatch(r"'([^']*)'", line.text)
        if not m:
            self.fail(f"[{section}] {key}", "a quoted string like 'name'",
                      short_repr(line.text))
        return m.group(1)

    def integer(self, section: str, key: str, line: _Line | None) -> int:
        if line is None:
            self.fail(f"[{section}] {key}", f"a line {key}=<count>", "none")
        if not re.fullmatch(r"\d+", line.text):
            self.fail(f"[{section}] {key}", "a whole number", short_repr(line.text))
        if len(line.text) > MAX_COUNT_DIGITS:              # int() of 5,000 digits raises
            self.fail(f"[{section}] {key}", f"a whole number of at most {MAX_COUNT_DIGITS} "
                      "digits", short_repr(line.text))
        return int(line.text)

    def numbers(self, key: str, text: str) -> tuple[float, ...]:
        tokens = [t for t in re.split(r"[\s,]+", text.strip()) if t]
        values = []
        for token in tokens:
            if not _NUMBER.fullmatch(token):
                self.fail(key, "numbers", short_repr(token))
            value = float(token)
            if not math.isfinite(value):
                self.fail(key, "finite numbers", short_repr(token))
            values.append(value)
        return tuple(values)

    def choice(self, key: str, found: str, allowed, what: str = "") -> str:
        if found not in allowed:
            options = " or ".join(f"'{a}'" for a in allowed)
            self.fail(key, f"{options}{what}", f"'{found}'")
        return found

    # -- the document
    def document(self, text: str) -> _Document:
        sections = self.sections(text)
        system = self.keys("System", sections["System"])
        name, fis_type, and_method, or_method = self.header(system)
        inputs = tuple(self.variable(f"Input{k}", sections[f"Input{k}"], ("trimf", "trapmf"))
                       for k in (1, 2))
        output = self.variable("Output1", sections["Output1"], _TYPES[fis_type][4])
        self.distinct_names((*inputs, output))
        rules = self.rules(sections["Rules"], inputs, output)
        n_rules = self.integer("System", "NumRules", system.get("NumRules"))
        if n_rules != len(rules):
            self.fail("[System] NumRules", f"the number of lines in [Rules] ({len(rules)})",
                      str(n_rules))
        return _Document(name, fis_type, and_method, or_method, inputs, output, rules)

    def header(self, system: dict[str, _Line]) -> tuple[str, str, str, str]:
        """[System]: (Name, Type, AndMethod, OrMethod) after checking every key."""
        for key, line in system.items():
            if key not in _SYSTEM_KEYS:
                self.fail(f"[System] {key}", f"one of the keys {', '.join(_SYSTEM_KEYS)}",
                          f"{key} at line {line.number}")
        name = (self.string("System", "Name", system["Name"]) if "Name" in system
                else FisNames.name)
        if "Version" in system and system["Version"].text not in ("2.0", "2"):
            self.fail("[System] Version", "2.0 (the type-1 .fis format)",
                      short_repr(system["Version"].text))
        fis_type = self.choice("[System] Type", self.string("System", "Type", system.get("Type")),
                               tuple(_TYPES), " (type-1 systems)")
        for key, count in (("NumInputs", 2), ("NumOutputs", 1)):
            n = self.integer("System", key, system.get(key))
            if n != count:
                self.fail(f"[System] {key}", f"{count} (afsmc has two inputs and one output)",
                          str(n))
        and_method = self.choice("[System] AndMethod",
                                 self.string("System", "AndMethod", system.get("AndMethod")),
                                 ("prod", "min"))
        or_method = self.choice("[System] OrMethod", self.string("System", "OrMethod",
                                system.get("OrMethod")), _OR_METHODS, " (unused: no OR rules)")
        defuzz, imp, agg = _TYPES[fis_type][:3]
        for key, allowed in (("ImpMethod", imp), ("AggMethod", agg), ("DefuzzMethod", defuzz)):
            self.choice(f"[System] {key}", self.string("System", key, system.get(key)),
                        (allowed,), f" for Type='{fis_type}'")
        return name, fis_type, and_method, or_method

    def distinct_names(self, variables) -> None:
        seen: list[str] = []
        for title, var in zip(("Input1", "Input2", "Output1"), variables):
            if var.name in seen:
                self.fail(f"[{title}] Name", "distinct names for the three variables",
                          f"'{var.name}' a second time")
            seen.append(var.name)

    def variable(self, section: str, lines: list[_Line], kinds) -> _Variable:
        keys = self.keys(section, lines)
        name = self.string(section, "Name", keys.get("Name"))
        if not name:
            self.fail(f"[{section}] Name", "a non-empty name", "''")
        rng = self.universe(section, keys.get("Range"))
        n = self.integer(section, "NumMFs", keys.get("NumMFs"))
        if n < 1:
            self.fail(f"[{section}] NumMFs", "at least 1 membership function", str(n))
        present = sum(1 for key in keys if re.fullmatch(r"MF\d+", key))
        if n > present:                  # before anything of size n is built (1e9: 1.8 GB):
            missing = next(k for k in range(1, present + 2) if f"MF{k}" not in keys)
            self.mf(section, f"MF{missing}", None, kinds)      # the first line it lacks
        allowed = {"Name", "Range", "NumMFs", *(f"MF{k}" for k in range(1, n + 1))}
        for key, line in keys.items():
            if key not in allowed:
                self.fail(f"[{section}] {key}", f"Name, Range, NumMFs and MF1..MF{n} "
                          f"(NumMFs={n})", f"{key} at line {line.number}")
        mfs = tuple(self.mf(section, f"MF{k}", keys.get(f"MF{k}"), kinds)
                    for k in range(1, n + 1))
        names = [mf.name for mf in mfs]
        if len(set(names)) != n:
            self.fail(f"[{section}] MF1..MF{n}", "distinct membership function names",
                      short_repr(names))
        return _Variable(name, rng, mfs)

    def universe(self, section: str, line: _Line | None) -> tuple[float, float]:
        key = f"[{section}] Range"
        if line is None:
            self.fail(key, "a line Range=[lo hi]", "none")
        m = re.fullmatch(r"\[([^\]]*)\]", line.text)
        values = self.numbers(key, m.group(1)) if m else ()
        if len(values) != 2:
            self.fail(key, "[lo hi]: two numbers in brackets", short_repr(line.text))
        if not values[0] < values[1]:
            self.fail(key, "lo < hi", short_repr(line.text))
        return values

    def mf(self, section: str, key: str, line: _Line | None, kinds) -> _Mf:
        where = f"[{section}] {key}"
        if line is None:
            self.fail(where, f"a line {key}='name':'type',[parameters]", "none")
        m = _MF.fullmatch(line.text)
        if not m:
            self.fail(where, "'name':'type',[parameters]", short_repr(line.text))
        name, kind, params = m.group(1), m.group(2), self.numbers(where, m.group(3))
        if not name:
            self.fail(where, "a non-empty membership function name", "''")
        self.choice(where, kind, kinds, f" in [{section}]")
        if len(params) != _PARAM_COUNT[kind]:
            self.fail(where, f"{_PARAM_COUNT[kind]} parameters for {kind}", _vector(params))
        if any(b < a for a, b in zip(params, params[1:])):
            self.fail(where, f"{kind} parameters in non-decreasing order", _vector(params))
        return _Mf(name, kind, params)

    def rules(self, lines: list[_Line], inputs, output) -> tuple[tuple[int, int, int], ...]:
        seen: dict[tuple[int, int], int] = {}
        rules = []
        for line in lines:
            i, j, k = self.rule(line, inputs, output)
            if (i, j) in seen:
                self.fail(f"[Rules] line {line.number}", "one rule per (input 1, input 2) "
                          "pair of terms", f"a second rule for {i} {j} (the first is at line "
                          f"{seen[(i, j)]})")
            seen[(i, j)] = line.number
            rules.append((i, j, k))
        return tuple(rules)

    def rule(self, line: _Line, inputs, output) -> tuple[int, int, int]:
        key = f"[Rules] line {line.number}"
        m = _RULE.fullmatch(line.text)
        if not m:
            self.fail(key, "a rule 'i j, k (weight) : connection' such as '1 1, 7 (1) : 1'",
                      short_repr(line.text))
        antecedent, consequent = m.group(1).split(), m.group(2).split()
        if len(antecedent) != 2 or len(consequent) != 1:
            self.fail(key, "two input indices and one output index ('i j, k')",
                      short_repr(line.text))
        connection = m.group(4)
        if connection == "2":
            self.fail(key, "connection 1 (AND); afsmc has no OR rules", "2 (OR)")
        if connection != "1":
            self.fail(key, "connection 1 (AND)", short_repr(connection))
        weight = self.numbers(key, m.group(3))
        if weight != (1.0,):
            self.fail(key, "rule weight 1 (afsmc's rules are unweighted)",
                      short_repr(m.group(3).strip()))
        i, j = (self.index(key, t, var, f"input {n}")
                for n, (t, var) in enumerate(zip(antecedent, inputs), start=1))
        k = self.index(key, consequent[0], output, "the output")
        return i, j, k

    def index(self, key: str, token: str, var: _Variable, what: str) -> int:
        if not re.fullmatch(r"-?\d{1,%d}" % MAX_COUNT_DIGITS, token):
            self.fail(key, f"a whole-number index for {what}", short_repr(token))
        n, count = int(token), len(var.mfs)
        if n < 0:
            self.fail(key, f"a positive index for {what} (afsmc has no NOT)",
                      f"{token} (NOT {var.mfs[-n - 1].name if -n <= count else token[1:]})")
        if n == 0 and what == "the output":
            self.fail(key, "an output term index (a rule with output 0 does nothing)", "0")
        if n == 0:
            self.fail(key, f"a term for {what} (afsmc has no 'don't care' 0 index)", "0")
        if n > count:
            self.fail(key, f"an index for {what} in 1..{count}", token)
        return n


def _parse(text: str, source: str) -> _Document:
    if not isinstance(text, str):
        raise InputError(source, "<file>", "the text of a .fis file", type(text).__name__)
    return _Parser(source).document(text)
