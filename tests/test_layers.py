"""The package's layering: no import cycle (at module level or inside functions), and the
arrows one way: application -> engine -> (FMI) -> FMUs -> controllers."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"fuzzycosim": "fuzzycosim", "controllers": "fuzzycosim.controllers", "fmus": "fuzzycosim.fmus",
            "orchestrator": "fuzzycosim.orchestrator", "systems": "fuzzycosim.systems"}


def _modules() -> dict[str, tuple[Path, bool]]:
    mods = {}
    for folder, package in PACKAGES.items():
        for f in (ROOT / folder).rglob("*.py"):
            rel = f.relative_to(ROOT / folder).with_suffix("")
            mods[".".join([package, *rel.parts]).removesuffix(".__init__")] = (f, f.name == "__init__.py")
    return mods


def _imports() -> dict[str, set[str]]:
    """Project modules each project module imports, anywhere in its body."""
    mods = _modules()
    graph: dict[str, set[str]] = {}
    for mod, (path, is_pkg) in mods.items():
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names: list[str] = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                names = [target] + [f"{target}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            found.update(n for n in names if n in mods and n != mod and not n.startswith(mod + "."))
        graph[mod] = found
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle() -> None:
    assert _cycles(_imports()) == []


def test_arrows_go_one_way() -> None:
    graph = _imports()
    for mod, targets in graph.items():
        if mod.startswith("fuzzycosim.orchestrator"):
            bad = {t for t in targets if not t.startswith("fuzzycosim.orchestrator")}
            assert not bad, f"the engine module {mod} imports {sorted(bad)}"
        if mod.startswith("fuzzycosim.controllers"):
            bad = {t for t in targets if not t.startswith("fuzzycosim.controllers")}
            assert not bad, f"{mod} imports {sorted(bad)}"
        if mod.startswith("fuzzycosim.fmus") and not mod.endswith(("builder", "system_loop")):
            bad = {t for t in targets if t.startswith(("fuzzycosim.orchestrator", "fuzzycosim.app",
                                                       "fuzzycosim.cli", "fuzzycosim.sweep"))}
            assert not bad, f"the FMU module {mod} imports {sorted(bad)}"
