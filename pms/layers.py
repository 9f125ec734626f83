"""The package layers and who imports whom, read from the source (no module is imported).

    python -m pms.layers          # prints the package dependency graph and checks the layers

Layers, lowest first: ``pms_analytic`` (model, curves, reader, solvers) and ``pms_mujoco``
(the independent MuJoCo check, which may use only the model data and the spring laws of
``pms_analytic``), then ``pms`` (the command line, cross-check, report, plots). A package may
import only from the layers below it; an import inside a function counts the same.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGES = ("pms_analytic", "pms_mujoco", "pms")
#: what each package may import from the others
ALLOWED = {"pms_analytic": set(), "pms_mujoco": {"pms_analytic"}, "pms": {"pms_analytic", "pms_mujoco"}}
#: modules of pms_analytic that pms_mujoco must not use: the analytic kinematics and solvers
ANALYTIC_SOLVER = ("assembly", "kinematics", "exact", "solver", "analysis")


def _root() -> Path:
    return Path(__file__).resolve().parents[1]


def module_imports(path: Path, package: str) -> set[str]:
    """Absolute names of the project modules imported anywhere in the file ``path`` (a module
    of ``package``), relative imports resolved; e.g. {'pms_analytic.model.model'}."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = package + ("." + base if base else "")
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        out.update(n for n in names if n.split(".")[0] in PACKAGES)
    return out


def import_graph(root: Path | None = None) -> dict[str, set[str]]:
    """Per module ('pms_mujoco.mjcf', ...), the project modules it imports."""
    root = root or _root()
    files = {}
    for top in PACKAGES:
        for f in sorted((root / top).rglob("*.py")):
            parts = f.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            package = name if parts[-1] == "__init__" else name.rsplit(".", 1)[0]
            files[name] = (f, package)
    # keep module names only ('from pms_analytic.model.model import Model' names pms_analytic.model.model)
    return {name: {m for m in module_imports(f, package) if m in files and m != name}
            for name, (f, package) in files.items()}


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The module graph folded to packages: package -> the other packages it imports."""
    out: dict[str, set[str]] = {p: set() for p in PACKAGES}
    for mod, deps in graph.items():
        src = mod.split(".")[0]
        out[src].update(d.split(".")[0] for d in deps if d.split(".")[0] != src)
    return out


def violations(graph: dict[str, set[str]]) -> list[str]:
    """Every import that breaks the layers, one line each (empty: the layers hold)."""
    bad = []
    for mod, deps in sorted(graph.items()):
        src = mod.split(".")[0]
        for d in sorted(deps):
            dst = d.split(".")[0]
            if dst != src and dst not in ALLOWED[src]:
                bad.append(f"{mod} imports {d}: {src} may not import {dst}")
            if src == "pms_mujoco" and dst == "pms_analytic" and d.split(".")[1:2] and \
                    d.split(".")[1] in ANALYTIC_SOLVER:
                bad.append(f"{mod} imports {d}: the MuJoCo check must not use the analytic solver")
    return bad


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle among the modules of ``graph`` (its strongly connected components
    of more than one module, each sorted; an import inside a function counts the same)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def main() -> int:
    """Print the package graph, the cross-package module imports, and any violation."""
    graph = import_graph()
    for pkg, deps in package_graph(graph).items():
        print(f"{pkg} -> {', '.join(sorted(deps)) or '(nothing)'}")
    print()
    for mod, deps in sorted(graph.items()):
        other = sorted(d for d in deps if d.split(".")[0] != mod.split(".")[0])
        if other:
            print(f"  {mod}: {', '.join(other)}")
    bad = violations(graph) + [f"import cycle: {' -> '.join(c)}" for c in cycles(graph)]
    for line in bad:
        print(f"violation: {line}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
