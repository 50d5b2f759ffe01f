"""The public API's docstrings, checked in the manner of python-control's
``tests/docstrings_test.py``.

The public API is the names in each subpackage's ``__all__`` (:data:`PACKAGES`; for the lazy
packages, :mod:`afsmc._lazy`, ``__all__`` lists the names its ``__getattr__`` serves);
``afsmc.analysis`` exports nothing from its ``__init__``, so its public API is the public names
(no leading underscore) defined in its public submodules (:data:`MODULES`).

The public callables are those names' functions and classes, and every class's public methods
and properties (defined in the class or in a base class of afsmc's; public: no leading
underscore, or ``__call__``). The rule, for each of them:

1. **Docstring.** It has one (its own or one inherited from the method it overrides, as
   autodoc shows it).
2. **Parameters.** A function or method whose signature has parameters (``self``/``cls``
   aside) has a numpydoc ``Parameters`` (or ``Other Parameters``) section naming every one of
   them, ``*args``/``**kwargs`` as such, and naming nothing that is not in the signature. A
   class's constructor parameters (its ``__init__``/``__new__`` when afsmc defines it, a
   dataclass's or NamedTuple's fields, a pydantic model's fields) are named in the class
   docstring's ``Parameters`` or ``Attributes`` section; a ``Parameters`` section names nothing
   else. Enums and classes whose constructor comes from another library are checked for a
   docstring only.
3. **Returns.** A function or method that returns something has a ``Returns`` (or
   ``Yields``) section: "returns something" is a return annotation other than ``None`` /
   ``NoReturn``, or, without an annotation, a ``return <value>`` (other than ``return None``)
   or a ``yield`` in its own body. A function annotated ``-> None`` has no ``Returns``
   section. Properties and constructors are exempt (a property's docstring describes its
   value).

Sections are read by :func:`sections`, a small parser of numpydoc's layout, so that the test
extra does not need numpydoc; where numpydoc is installed (the ``docs`` extra), the parser is
checked against ``numpydoc.docscrape`` on every docstring checked here, and numpydoc must read
every one of them without a warning.

There are no exemptions: every check of every public callable must pass.
"""
from __future__ import annotations

import ast
import dataclasses
import enum
import importlib
import inspect
import pkgutil
import textwrap
import typing
import warnings
from pathlib import Path

import pytest

#: Subpackages whose public API is their ``__all__``.
PACKAGES = ("params", "models", "design", "fuzzy", "control", "estimators", "sim", "scenario",
            "campaign", "tune", "report", "export", "interop", "gym")

#: Subpackages whose ``__init__`` exports nothing: their public submodules are the API.
MODULES = ("analysis",)

#: Subpackages that are not part of the library's API (their docstrings say so).
NOT_API = ("bench",)

SECTIONS_PARAMS = ("Parameters", "Other Parameters")
SECTIONS_RETURNS = ("Returns", "Yields")


# --- a small numpydoc section reader --------------------------------------------------------

def sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of ``doc``: header -> its lines (as ``numpydoc.docscrape`` finds
    them, a header line followed by a line of at least as many dashes)."""
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, list[str]] = {}
    current = None
    i = 0
    while i < len(lines):
        head = lines[i].strip()
        under = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if (head and under and not lines[i].startswith(" ") and set(under) == {"-"}
                and len(under) >= len(head)):
            current = head
            out[current] = []
            i += 2
            continue
        if current is not None:
            out[current].append(lines[i])
        i += 1
    return out


def entry_names(lines: list[str]) -> list[str]:
    """The names of a parameter list: the part before `` : `` of each line at the list's
    indentation, split at commas."""
    body = [ln for ln in lines if ln.strip()]
    if not body:
        return []
    indent = min(len(ln) - len(ln.lstrip()) for ln in body)
    names = []
    for ln in body:
        if len(ln) - len(ln.lstrip()) != indent:
            continue
        head = ln.strip()
        head = head.split(" : ", 1)[0] if " : " in head else head.rstrip(":")
        names.extend(n.strip() for n in head.split(",") if n.strip())
    return names


def documented(doc: str, headers) -> list[str]:
    """The names the sections ``headers`` of ``doc`` list."""
    found = sections(doc)
    return [n for h in headers for n in entry_names(found.get(h, []))]


def has_section(doc: str, headers) -> bool:
    """Whether ``doc`` has one of the sections ``headers``, not empty."""
    found = sections(doc)
    return any(ln.strip() for h in headers for ln in found.get(h, []))


# --- the public API -------------------------------------------------------------------------

def public_names():
    """``(where, name, object)`` for every public name of the API."""
    for pkg in PACKAGES:
        module = importlib.import_module(f"afsmc.{pkg}")
        for name in module.__all__:
            yield f"afsmc.{pkg}", name, getattr(module, name)
    for pkg in MODULES:
        package = importlib.import_module(f"afsmc.{pkg}")
        for info in pkgutil.iter_modules(package.__path__):
            if info.name.startswith("_"):
                continue
            module = importlib.import_module(f"afsmc.{pkg}.{info.name}")
            for name, obj in vars(module).items():
                if (not name.startswith("_") and (inspect.isclass(obj) or callable(obj))
                        and getattr(obj, "__module__", None) == module.__name__):
                    yield module.__name__, name, obj


def _function(obj):
    """The Python function behind ``obj`` (a numba dispatcher's ``py_func``, a wrapper's
    ``__wrapped__``)."""
    obj = getattr(obj, "py_func", obj)
    return inspect.unwrap(obj)


def _ours(obj) -> bool:
    return (getattr(obj, "__module__", None) or "").startswith("afsmc")


@dataclasses.dataclass(frozen=True)
class Item:
    """One public callable to check."""

    qualname: str               # where it is defined: module.qualname
    kind: str                   # function, method, classmethod, staticmethod, property, class
    obj: object
    owner: type | None = None   # the class a method is read from


def _constructor(cls) -> inspect.Signature | None:
    """The signature of ``cls``'s constructor when afsmc defines it, else None."""
    if issubclass(cls, enum.Enum):
        return None
    try:
        import pydantic
        if issubclass(cls, pydantic.BaseModel):
            return inspect.signature(cls)
    except ImportError:                                       # pragma: no cover
        pass
    for klass in cls.__mro__:
        if "__init__" in vars(klass) or "__new__" in vars(klass):
            return inspect.signature(cls) if _ours(klass) else None
    return None                                                # pragma: no cover


def items() -> list[Item]:
    """Every public callable of the API, each once (by where it is defined)."""
    seen: dict[str, Item] = {}

    def add(item: Item):
        seen.setdefault(item.qualname, item)

    for _, _, obj in public_names():
        if inspect.isclass(obj):
            if not _ours(obj):
                continue
            add(Item(f"{obj.__module__}.{obj.__qualname__}", "class", obj))
            for klass in obj.__mro__:
                if not _ours(klass):
                    continue
                for name, attr in vars(klass).items():
                    if name.startswith("_") and name != "__call__":
                        continue
                    if name in seen_names(obj, klass):
                        continue
                    if isinstance(attr, property):
                        fn, kind = attr.fget, "property"
                    elif isinstance(attr, staticmethod):
                        fn, kind = attr.__func__, "staticmethod"
                    elif isinstance(attr, classmethod):
                        fn, kind = attr.__func__, "classmethod"
                    elif inspect.isfunction(attr) or hasattr(attr, "py_func"):
                        fn, kind = attr, "method"
                    else:
                        continue
                    fn = _function(fn)
                    add(Item(f"{fn.__module__}.{fn.__qualname__}", kind, fn, obj))
        elif callable(obj):
            fn = _function(obj)
            if inspect.isfunction(fn) and _ours(fn):
                add(Item(f"{fn.__module__}.{fn.__qualname__}", "function", fn))
    return sorted(seen.values(), key=lambda it: it.qualname)


def seen_names(cls, klass) -> set[str]:
    """Names that a class before ``klass`` in ``cls``'s MRO defines (overridden there)."""
    names: set[str] = set()
    for k in cls.__mro__:
        if k is klass:
            break
        names |= set(vars(k))
    return names


ITEMS = items()


def docstring(item: Item) -> str | None:
    """The docstring autodoc shows: the object's own, else the one it inherits."""
    if item.kind == "class":
        doc = item.obj.__doc__
        cls = item.obj
        if doc and (dataclasses.is_dataclass(cls) or hasattr(cls, "_fields")) and \
                doc.startswith(f"{cls.__name__}("):
            return None                 # the signature dataclass / namedtuple write, no text
        return doc
    if item.owner is not None:
        name = item.obj.__name__
        for klass in item.owner.__mro__:
            attr = vars(klass).get(name)
            if attr is None:
                continue
            fn = attr.fget if isinstance(attr, property) else getattr(attr, "__func__", attr)
            fn = _function(fn)
            if fn.__doc__:
                return fn.__doc__
        return None
    return item.obj.__doc__


def signature_names(item: Item) -> list[str] | None:
    """The parameters a docstring must name, or None if the item is not checked for them."""
    if item.kind == "property":
        return None
    if item.kind == "class":
        sig = _constructor(item.obj)
        if sig is None:
            return None
    else:
        sig = inspect.signature(item.obj)
    params = list(sig.parameters.values())
    if item.kind in ("method", "classmethod") and params:
        params = params[1:]
    names = []
    for p in params:
        if p.kind is p.VAR_POSITIONAL:
            names.append(f"*{p.name}")
        elif p.kind is p.VAR_KEYWORD:
            names.append(f"**{p.name}")
        else:
            names.append(p.name)
    return names


def _returns_value(fn) -> bool:
    """Whether ``fn``'s own body (not a nested function's) returns a value or yields."""
    try:
        source = textwrap.dedent(inspect.getsource(fn))
    except (OSError, TypeError):                               # pragma: no cover
        return False
    tree = ast.parse(source)
    func = tree.body[0]

    def walk(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda,
                                  ast.ClassDef)):
                continue
            if isinstance(child, (ast.Yield, ast.YieldFrom)):
                return True
            if isinstance(child, ast.Return) and child.value is not None and not (
                    isinstance(child.value, ast.Constant) and child.value.value is None):
                return True
            if walk(child):
                return True
        return False

    return walk(func)


def returns_something(item: Item) -> bool | None:
    """True if a Returns section is required, False if forbidden, None if either is fine."""
    if item.kind in ("class", "property"):
        return None
    fn = item.obj
    try:
        hints = typing.get_type_hints(fn)
    except Exception:                                          # an unresolvable annotation
        hints = {}
    raw = inspect.signature(fn).return_annotation
    if raw is inspect.Signature.empty:
        return True if _returns_value(fn) else None
    ret = hints.get("return", raw)
    if ret in (None, type(None), "None", typing.NoReturn, "NoReturn"):
        return False
    if getattr(typing, "Never", None) is not None and ret is typing.Never:
        return False
    return True


# --- the checks -----------------------------------------------------------------------------

def problems(item: Item, check: str) -> list[str]:
    """What ``item`` lacks for ``check`` (docstring, parameters, returns); empty if none."""
    doc = docstring(item)
    if check == "docstring":
        return [] if doc and doc.strip() else ["no docstring"]
    if not doc:
        return []                                   # reported by the docstring check
    if check == "parameters":
        wanted = signature_names(item)
        if wanted is None:
            return []
        headers = SECTIONS_PARAMS + (("Attributes",) if item.kind == "class" else ())
        named = documented(doc, headers)
        in_params = documented(doc, SECTIONS_PARAMS)

        def norm(n):
            return n.lstrip("*")

        named_set = {norm(n) for n in named}
        out = [f"parameter {n!r} not documented" for n in wanted if norm(n) not in named_set]
        allowed = {norm(n) for n in wanted}
        out += [f"documents {n!r}, not in the signature" for n in in_params
                if norm(n) not in allowed]
        return out
    if check == "returns":
        need = returns_something(item)
        has = has_section(doc, SECTIONS_RETURNS)
        if need is True and not has:
            return ["no Returns section (it returns a value)"]
        if need is False and has:
            return ["a Returns section, but it returns None"]
        return []
    raise ValueError(check)                                    # pragma: no cover


CHECKS = ("docstring", "parameters", "returns")


def _cases():
    for item in ITEMS:
        for check in CHECKS:
            yield pytest.param(item, check, id=f"{item.qualname}-{check}")


@pytest.mark.parametrize(("item", "check"), list(_cases()))
def test_docstring(item, check):
    assert not problems(item, check), f"{item.qualname}: {'; '.join(problems(item, check))}"


def test_every_subpackage_is_classified_and_has_a_page():
    """A new subpackage must be named in PACKAGES, MODULES or NOT_API, and each public one
    has its page in the API reference (docs/api), with each public submodule of MODULES."""
    import afsmc
    found = {m.name for m in pkgutil.iter_modules(afsmc.__path__) if m.ispkg}
    assert found == set(PACKAGES) | set(MODULES) | set(NOT_API)
    pages = Path(__file__).resolve().parents[1] / "docs" / "api"
    for pkg in PACKAGES + MODULES:
        page = pages / f"{pkg}.rst"
        assert page.is_file(), f"no page {page.name} in docs/api"
        text = page.read_text()
        assert f".. automodule:: afsmc.{pkg}\n" in text
        assert f"   {pkg}\n" in (pages / "index.rst").read_text(), f"{pkg} not in the toctree"
    for pkg in MODULES:
        package = importlib.import_module(f"afsmc.{pkg}")
        text = (pages / f"{pkg}.rst").read_text()
        for info in pkgutil.iter_modules(package.__path__):
            if not info.name.startswith("_"):
                assert f".. automodule:: afsmc.{pkg}.{info.name}\n" in text


def test_api_is_covered():
    """The enumeration finds the API (a guard against an empty parametrisation)."""
    kinds = {it.kind for it in ITEMS}
    assert {"function", "class", "method", "property"} <= kinds
    assert len(ITEMS) > 100


# --- the parser against numpydoc ------------------------------------------------------------

def test_parser_agrees_with_numpydoc():
    """Where numpydoc is installed, it reads every docstring checked here without a warning,
    and finds the parameters and returns the parser above finds."""
    docscrape = pytest.importorskip("numpydoc.docscrape")
    bad = []
    for item in ITEMS:
        doc = docstring(item)
        if not doc:
            continue
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            parsed = docscrape.NumpyDocString(doc)
        if caught:
            bad.append(f"{item.qualname}: numpydoc warns: {caught[0].message}")
        for header in SECTIONS_PARAMS + ("Attributes",):
            theirs = [n.strip() for p in parsed[header] for n in p.name.split(",")
                      if n.strip()]
            ours = documented(doc, (header,))
            if theirs != ours:
                bad.append(f"{item.qualname} {header}: numpydoc {theirs}, parser {ours}")
        for header in SECTIONS_RETURNS:
            if bool(parsed[header]) != has_section(doc, (header,)):
                bad.append(f"{item.qualname} {header}: numpydoc and parser disagree")
    assert not bad, "\n".join(bad)


def test_sections_reader():
    """The parser on a small docstring of each layout."""
    doc = """Summary.

    Parameters
    ----------
    a, b : float
        Two numbers (m).
    c : int    compact form
    *args
        More.

    Returns
    -------
    float
        The sum.
    """
    assert documented(doc, SECTIONS_PARAMS) == ["a", "b", "c", "*args"]
    assert documented(doc, SECTIONS_RETURNS) == ["float"]
    assert has_section(doc, SECTIONS_RETURNS) and not has_section(doc, ("Yields",))
    assert sections("One line.") == {}
