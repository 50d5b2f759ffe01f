"""The package's shape, as the README's map states it: layers with one-way imports, no import
cycle between modules, no private name imported from another module.

Read from the source (the ``import`` statements at module level, ``if TYPE_CHECKING:`` blocks
included: a cycle for the type checker is a cycle for the reader); imports inside functions
are the package's deliberate lazy ones and are not counted.
"""
import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "afsmc"

#: The layers, lowest first (README, "The package"): a module may import from its own layer
#: and the ones below it, never from a layer above.
LAYERS = (
    {"errors", "jit", "_lazy", "options", "outputs", "__init__", "__main__"},
    {"params"}, {"models"}, {"design"}, {"fuzzy"}, {"control", "estimators"}, {"sim"}, {"scenario"},
    {"analysis", "campaign", "tune", "report", "export", "interop", "gym"},
    {"bench", "cli"},
)


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _top_level_imports(tree):
    """Import nodes at module level, and inside top-level if/try blocks."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.If, ast.Try)):
            stack.extend(node.body + node.orelse + getattr(node, "finalbody", [])
                         + [n for h in getattr(node, "handlers", []) for n in h.body])


def _graph():
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    edges, private = {m: set() for m in modules}, []
    for mod, path in modules.items():
        is_pkg = path.name == "__init__.py"
        tree = ast.parse(path.read_text())
        for node in _top_level_imports(tree):
            if isinstance(node, ast.Import):
                targets = [(a.name, None) for a in node.names]
            else:
                if node.module == "__future__":
                    continue
                if node.level:
                    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    base = base[:len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                targets = []
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    targets.append((sub, None) if sub in modules else (target, a.name))
            for target, name in targets:
                if not target.startswith("afsmc"):
                    continue
                while target not in modules and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target != mod:
                    edges[mod].add(target)
                if name and name.startswith("_") and not name.startswith("__") \
                        and target != mod:
                    private.append(f"{mod} imports {name} from {target}")
    return modules, edges, private


MODULES, EDGES, PRIVATE = _graph()


def _layer(mod: str) -> int:
    parts = mod.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    for k, layer in enumerate(LAYERS):
        if top in layer:
            return k
    raise AssertionError(f"{mod}: in no layer of LAYERS (add its package to the map)")


def test_every_module_has_a_layer():
    for mod in MODULES:
        _layer(mod)


def test_imports_go_down_the_layers():
    up = [f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
          for m, ts in EDGES.items() for t in ts if _layer(t) > _layer(m)
          and not (m == "afsmc" or m.endswith("__main__"))]
    assert not up, "\n".join(sorted(up))


def _cycles():
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in EDGES[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))
    for v in sorted(EDGES):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    # a package's __init__ importing its own modules, which import each other's names
    # through it, is the one shape allowed: drop the package nodes
    cycles = [[m for m in c if MODULES[m].name != "__init__.py"] for c in _cycles()]
    cycles = [c for c in cycles if len(c) > 1]
    assert not cycles, cycles


def test_no_private_name_imported_from_another_module():
    assert not PRIVATE, "\n".join(PRIVATE)


def test_the_checks_see_a_cycle_and_an_upward_import():
    """The graph itself: a cycle put into it is found."""
    EDGES.setdefault("afsmc.sim.simulate", set()).add("afsmc.scenario.build")
    try:
        assert any("afsmc.sim.simulate" in c for c in _cycles())
        with pytest.raises(AssertionError):
            test_imports_go_down_the_layers()
    finally:
        EDGES["afsmc.sim.simulate"].discard("afsmc.scenario.build")
