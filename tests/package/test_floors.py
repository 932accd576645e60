"""The package's floors (docs/architecture.md section 1): a lower floor never imports a higher one, `sim` never
imports `grasping`, inside `grasping` the thesis's order 5.2 <- 5.3 <- 5.5-5.6 holds, there is no import circle, no
private name crosses a module, each module has one alias across the repository, and no module passes 500 lines
without saying why. Every import counts, function-level ones too (for the floors, annotation-only ones as well)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest
from conftest import ROOT

PKG = ROOT / "pipeline"
#: what each floor may import besides itself (`pipeline` itself: its __version__)
ALLOWED = {
    "core": set(),
    "shapes": {"core"},
    "chop": {"core"},
    "experiments": {"core", "shapes", "chop"},
    "objects": {"core", "shapes"},  # the objects' silhouettes are a shape dataset (3.4.3-3.4.4)
    "sim": {"core", "objects"},
    "grasping": {"core", "objects", "sim"},
}
TOP = {"reporting", "config", "schemas"}  # above the floors: may import anything
GRASPING = {"generative": set(), "evaluative": {"generative"}, "evaluation": {"generative", "evaluative"}}
MAX_LINES = 500
REASON = "over 500 lines because"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_only(tree: ast.AST) -> set[int]:
    """ids of the nodes under `if TYPE_CHECKING:`: annotations only, never imported at run time."""
    inside = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            inside |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return inside


def imports(path: Path, runtime: bool = False) -> list[tuple[str, str, int]]:
    """(imported module, imported name or '', line) of every `pipeline` import in a file, at any depth; with
    `runtime`, without those under `if TYPE_CHECKING:`."""
    out = []
    tree = ast.parse(path.read_text())
    skip = _type_checking_only(tree) if runtime else set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("pipeline"):
            out += [(node.module, a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [(a.name, "", node.lineno) for a in node.names if a.name.startswith("pipeline")]
    return out


MODULES = {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def resolve(module: str, name: str) -> str:
    """The module an import reaches: `from pipeline.sim import hand` reaches pipeline.sim.hand."""
    full = f"{module}.{name}"
    return full if full in MODULES else module


def floor(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def edges(modules=MODULES) -> dict[str, set[str]]:
    """The run-time import graph between modules."""
    graph = defaultdict(set)
    for mod, path in modules.items():
        for target, name, _ in imports(path, runtime=True):
            graph[mod].add(resolve(target, name))
    return graph


def floor_violations(modules=MODULES, root: Path = ROOT) -> list[str]:
    out = []
    for mod, path in modules.items():
        src = floor(mod)
        if src in TOP or src == "":
            continue
        for target, name, line in imports(path):
            dst = floor(resolve(target, name))
            if dst in ("", src):
                if src == dst == "grasping":
                    a, b = mod.split(".")[2:3], resolve(target, name).split(".")[2:3]
                    if a and b and a != b and b[0] not in GRASPING.get(a[0], set()):
                        out.append(f"{path.relative_to(root)}:{line}: grasping.{a[0]} imports grasping.{b[0]}")
                continue
            if dst not in ALLOWED.get(src, set()):
                out.append(f"{path.relative_to(root)}:{line}: {src} imports {dst} ({target})")
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), i.e. import circles."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def test_no_floor_imports_a_higher_one():
    assert not floor_violations(), "\n".join(floor_violations())


def test_the_checks_see_planted_violations(tmp_path):
    planted = tmp_path / "pipeline" / "sim" / "planted.py"
    planted.parent.mkdir(parents=True)
    planted.write_text("def f():\n    from pipeline.grasping.generative import model\n")
    found = floor_violations({"pipeline.sim.planted": planted}, tmp_path)
    assert found == ["pipeline/sim/planted.py:2: sim imports grasping (pipeline.grasping.generative)"]
    planted.write_text("from pipeline.grasping.evaluation import trial\n")
    found = floor_violations({"pipeline.grasping.generative.planted": planted}, tmp_path)
    assert found == ["pipeline/sim/planted.py:1: grasping.generative imports grasping.evaluation"]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle():
    found = cycles(edges())
    assert not found, found


def test_no_private_name_crosses_a_module():
    bad = []
    for path in [*PKG.rglob("*.py"), *(ROOT / "workflow").rglob("*.py"), *(ROOT / "benchmarks").glob("*.py")]:
        tree = ast.parse(path.read_text())
        alias = {}
        for target, name, line in imports(path):
            if name.startswith("_") and not name.startswith("__"):
                bad.append(f"{path.relative_to(ROOT)}:{line}: imports {target}.{name}")
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pipeline"):
                alias.update({a.asname or a.name: f"{node.module}.{a.name}" for a in node.names})
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in alias
                    and node.attr.startswith("_") and not node.attr.startswith("__")):  # fmt: skip
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {alias[node.value.id]}.{node.attr}")
    assert not bad, "\n".join(bad)


def test_one_alias_per_module_across_the_repository():
    by_module, by_alias = defaultdict(set), defaultdict(set)
    files = [p for d in ("pipeline", "workflow", "tests", "benchmarks", "scripts") for p in (ROOT / d).rglob("*.py")]
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(("pipeline", "tests.helpers")):
                for a in node.names:
                    full = f"{node.module}.{a.name}"
                    if a.asname and (full in MODULES or full.startswith("tests.helpers")):
                        by_module[full].add(a.asname)
                        by_alias[a.asname].add(full)
    assert not {m: a for m, a in by_module.items() if len(a) > 1}
    assert not {a: m for a, m in by_alias.items() if len(m) > 1}


@pytest.mark.parametrize("name", sorted(MODULES))
def test_modules_stay_readable(name):
    path = MODULES[name]
    n = len(path.read_text().splitlines())
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    assert n <= MAX_LINES or REASON in doc, f"{path.relative_to(ROOT)}: {n} lines and no '{REASON} ...' reason"
