"""The package layers and who imports whom, read from the source (no module is imported).

    python -m pms.layers          # prints the package dependency graph and checks the layers

Layers, lowest first: ``pms_analytic`` (its ``model`` core, then ``statics`` and ``linear``)
and ``pms_mujoco`` (the independent MuJoCo check, which may use only ``pms_analytic.model``),
then ``pms`` (checks, studies, report, plots, and the command line on top).  The rule is an
allow-list: ``ALLOWED`` names, for each part, every part it may import; anything else is a
violation, and so is any import cycle among modules.  An import inside a function counts the
same.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGES = ("pms_analytic", "pms_mujoco", "pms")
_ANALYTIC = {"pms_analytic", "pms_analytic.model", "pms_analytic.statics", "pms_analytic.linear"}
_NUMERICS = _ANALYTIC | {"pms_mujoco"}
#: each part of the project (a package or sub-package; a module belongs to the longest part
#: that contains it) and the parts it may import; its own part is always allowed
ALLOWED: dict[str, set[str]] = {
    "pms_analytic": _ANALYTIC,  # the package itself (its __init__)
    "pms_analytic.model": set(),
    "pms_analytic.statics": {"pms_analytic.model", "pms_analytic.linear.modes"},  # stability, modal metrics
    "pms_analytic.linear": {"pms_analytic.model", "pms_analytic.statics"},
    "pms_mujoco": {"pms_analytic.model"},  # the independent check: the model core only, no solver
    "pms.plots": _ANALYTIC,
    "pms.animation": _NUMERICS | {"pms.plots"},
    "pms.studies": _ANALYTIC | {"pms.files", "pms.report.requirements"},  # safe writes; checks on a solve
    "pms.checks": _NUMERICS | {"pms.plots"},
    "pms.report": _NUMERICS | {"pms.checks", "pms.studies", "pms.plots", "pms.files"},
    "pms.cli": _NUMERICS | {"pms", "pms.checks", "pms.studies", "pms.report", "pms.plots", "pms.files",
                            "pms.animation"},
    "pms.layers": set(),
    "pms.files": {"pms_analytic.model"},  # the file edge: inputs, outputs, safe writes
    "pms": _NUMERICS | {"pms.checks", "pms.studies", "pms.report", "pms.plots", "pms.cli", "pms.files"},
}


def part_of(module: str, parts: dict[str, set[str]] | None = None) -> str:
    """The part of ``ALLOWED`` a module belongs to (the longest that contains it)."""
    parts = ALLOWED if parts is None else parts
    names = module.split(".")
    for k in range(len(names), 0, -1):
        if ".".join(names[:k]) in parts:
            return ".".join(names[:k])
    raise KeyError(f"{module} is in no part of the layers")


def allowed(src: str, dst: str) -> bool:
    """Whether module ``src`` may import module ``dst``."""
    part = part_of(src)
    if dst == part or dst.startswith(part + ".") or src.startswith(dst + "."):
        return True  # its own part, or a package that contains it (Python imports that anyway)
    return any(dst == a or dst.startswith(a + ".") for a in ALLOWED[part])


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
        for d in sorted(deps):
            if not allowed(mod, d):
                bad.append(f"{mod} imports {d}: {part_of(mod)} may import only "
                           f"{', '.join(sorted(ALLOWED[part_of(mod)])) or 'itself'}")
    return bad


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle among the modules of ``graph`` (its strongly connected components
    of more than one module, each sorted; an import inside a function counts the same).  An
    import of a module's own ancestor package (``from pms import plots`` in ``pms.cli``) is
    left out: Python has run that package's ``__init__`` before the module anyway, so it
    closes no cycle (``pms/__init__`` names the whole public API, imported lazily)."""
    graph = {v: {w for w in deps if not v.startswith(w + ".")} for v, deps in graph.items()}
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
