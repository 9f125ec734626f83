"""Every tolerance has one home: ``pms_analytic/model/tolerances.py`` (the MuJoCo side's check
tolerances: ``pms_mujoco/tolerances.py``), each constant there with a comment saying what it
bounds; and the compiled kernels' cache is tied to the modules whose constants they compile in."""

from __future__ import annotations

import ast
import re

from pms_analytic.statics.compiled.driver import CONSTANT_SOURCES

from .conftest import ROOT

HOMES = {"pms_analytic/model/tolerances.py", "pms_mujoco/tolerances.py"}
#: a module-level name that says it is a tolerance, a cut-off or a finite-difference step
TOLERANCE_NAME = re.compile(r"(^|_)(TOL|RTOL|RCOND|EPS|ARMIJO|QUIET)($|_)|^FD_STEP$|_SETTLE_|^SETTLE_")
#: kept where they are, with the reason: machine epsilon as the compiled bisection's bracket
#: (no tolerance to tune: the numpy twin bisects STATIC_BISECTIONS times to the same accuracy)
ELSEWHERE = {("pms_analytic/statics/compiled/static.py", "EPS")}


def _numeric(node: ast.expr) -> bool:
    """A number written out (a literal, or arithmetic on literals: 2.0**-30, 1.0 + 1e-12)."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
    if isinstance(node, ast.UnaryOp):
        return _numeric(node.operand)
    if isinstance(node, ast.BinOp):
        return _numeric(node.left) and _numeric(node.right)
    return False


def _module_constants(path):
    tree = ast.parse(path.read_text())
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        value = getattr(node, "value", None)
        for t in targets:
            if isinstance(t, ast.Name) and value is not None:
                yield t.id, value, node.lineno


def test_no_tolerance_is_defined_outside_the_tolerance_modules():
    found = []
    for package in ("pms", "pms_analytic", "pms_mujoco"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel in HOMES:
                continue
            for name, value, line in _module_constants(path):
                if TOLERANCE_NAME.search(name) and _numeric(value) and (rel, name) not in ELSEWHERE:
                    found.append(f"{rel}:{line} {name}")
    assert not found, "tolerances outside tolerances.py: " + ", ".join(found)


def test_every_constant_in_the_tolerance_modules_says_what_it_bounds():
    for rel in sorted(HOMES):
        lines = (ROOT / rel).read_text().splitlines()
        for name, _, line in _module_constants(ROOT / rel):
            if not name.isupper():
                continue
            own = lines[line - 1]
            above = lines[line - 2] if line >= 2 else ""
            assert "#:" in own or above.lstrip().startswith("#:"), f"{rel}:{line} {name}: no '#:' comment"


def test_the_kernels_cache_covers_the_modules_whose_constants_they_import():
    """A kernel module that imports a constant from a module of pms_analytic outside
    statics/compiled names that module in CONSTANT_SOURCES (or the cache would keep the old
    value when it changes)."""
    compiled = ROOT / "pms_analytic" / "statics" / "compiled"
    missing = []
    for path in sorted(compiled.glob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if not isinstance(node, ast.ImportFrom) or not (node.module or "").startswith("pms_analytic."):
                continue
            rel = node.module.removeprefix("pms_analytic.").replace(".", "/") + ".py"
            if rel.startswith("statics/compiled/"):
                continue
            constants = [a.name for a in node.names if a.name.isupper()]
            if constants and rel not in CONSTANT_SOURCES:
                missing.append(f"{path.name}: {', '.join(constants)} from {rel}")
    assert not missing, missing
