"""python-control's meta-test: no public function swallows unknown keyword arguments, and
every public function has a docstring; the packages import downward only, and pms_mujoco
does not use the analytic solver."""

import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

import pms
import pms_analytic
import pms_mujoco
from pms.layers import cycles, import_graph, package_graph, violations

PACKAGES = [pms_analytic, pms_mujoco, pms]


def _modules():
    for pkg in PACKAGES:
        for info in pkgutil.walk_packages(pkg.__path__, prefix=f"{pkg.__name__}."):
            if not info.name.endswith("__main__"):
                yield importlib.import_module(info.name)


def _public_functions(mod):
    """(qualified name, function) of every public function and public method of a public
    class defined in ``mod``."""
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
            continue
        if inspect.isfunction(obj):
            yield f"{mod.__name__}.{name}", obj
        elif inspect.isclass(obj):
            for mname, meth in vars(obj).items():
                if inspect.isfunction(meth) and not mname.startswith("_"):
                    yield f"{mod.__name__}.{name}.{mname}", meth


MODULES = sorted(_modules(), key=lambda m: m.__name__)


def _has_docstring(fn) -> bool:
    if inspect.getdoc(fn):
        return True
    if "." in fn.__qualname__:  # a method may inherit its docstring from the protocol
        owner = getattr(importlib.import_module(fn.__module__), fn.__qualname__.split(".")[0])
        return bool(inspect.getdoc(getattr(owner, fn.__name__)))
    return False


def _takes_kwargs(fn) -> bool:
    return any(p.kind is inspect.Parameter.VAR_KEYWORD for p in inspect.signature(fn).parameters.values())


def test_the_checks_see_every_public_function():
    names = [name for mod in MODULES for name, _ in _public_functions(mod)]
    assert len(names) > 300 and "pms_analytic.statics.analysis.analyse" in names
    assert len(MODULES) > 50


@pytest.mark.parametrize("mod", MODULES, ids=[m.__name__ for m in MODULES])
def test_public_functions_have_docstrings_and_reject_unknown_keywords(mod):
    functions = list(_public_functions(mod))
    assert [name for name, fn in functions if _takes_kwargs(fn)] == [], "these accept **kwargs"
    assert [name for name, fn in functions if not _has_docstring(fn)] == [], "these have no docstring"


def _documented(a, *, b=1):
    """Documented."""


def _bare(**kw):
    pass


def test_the_checks_see_a_missing_docstring_and_kwargs():
    assert _has_docstring(_documented) and not _takes_kwargs(_documented)
    assert not _has_docstring(_bare) and _takes_kwargs(_bare)


def test_a_public_function_really_rejects_an_unknown_keyword(paper_model):
    from pms_analytic.statics.analysis import analyse
    with pytest.raises(TypeError):
        analyse(paper_model, strut_model="generic")


def test_the_layers_hold():
    graph = import_graph()
    assert violations(graph) == []
    assert cycles(graph) == []  # no module imports, at any depth, one that imports it back
    assert package_graph(graph) == {"pms_analytic": set(), "pms_mujoco": {"pms_analytic"},
                                    "pms": {"pms_analytic", "pms_mujoco"}}


def test_the_layer_check_sees_an_import_inside_a_function(tmp_path):
    for pkg in ("pms_analytic", "pms_mujoco", "pms"):
        (tmp_path / pkg).mkdir()
    for sub in ("model", "statics"):
        (tmp_path / "pms_analytic" / sub).mkdir()
    (tmp_path / "pms_analytic" / "model" / "bad.py").write_text("def f():\n    from pms_mujoco import system\n")
    (tmp_path / "pms_mujoco" / "system.py").write_text("from pms_analytic.statics.newton import newton\n")
    (tmp_path / "pms_analytic" / "statics" / "newton.py").write_text("")
    bad = violations(import_graph(tmp_path))
    assert len(bad) == 2
    assert bad[0].startswith("pms_analytic.model.bad imports pms_mujoco.system: pms_analytic.model may import only")
    assert bad[1].startswith("pms_mujoco.system imports pms_analytic.statics.newton: pms_mujoco may import only "
                             "pms_analytic.model")


def test_the_cycle_check_sees_a_cycle_hidden_in_a_function(tmp_path):
    for pkg in ("pms_analytic", "pms_mujoco", "pms"):
        (tmp_path / pkg).mkdir()
    (tmp_path / "pms_analytic" / "analysis.py").write_text("from .exact import f\n")
    (tmp_path / "pms_analytic" / "exact.py").write_text("from . import model\nfrom .batch import g\n")
    (tmp_path / "pms_analytic" / "batch.py").write_text("def g():\n    from .analysis import h\n")
    (tmp_path / "pms_analytic" / "model.py").write_text("")
    assert cycles(import_graph(tmp_path)) == [["pms_analytic.analysis", "pms_analytic.batch", "pms_analytic.exact"]]


def _loaded_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
                         capture_output=True, text=True, check=True).stdout.split()
    return {m.split(".")[0] for m in out}


def test_importing_pms_analytic_loads_neither_mujoco_nor_matplotlib():
    mods = ";".join(f"import pms_analytic.{m.name}" for m in pkgutil.iter_modules(pms_analytic.__path__))
    loaded = _loaded_after(mods)
    assert "mujoco" not in loaded and "matplotlib" not in loaded


def test_pms_solve_loads_no_mujoco(tmp_path):
    from tests.conftest import PAPER_MODEL

    code = (f"from pms.cli.main import main; import contextlib, io\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    assert main(['solve', {str(PAPER_MODEL)!r}]) == 0")
    loaded = _loaded_after(code)
    assert "pms_analytic" in loaded and "mujoco" not in loaded and "matplotlib" not in loaded


def test_mujoco_side_is_independent_of_the_analytic_solver():
    for mod, deps in import_graph().items():
        if mod.startswith("pms_mujoco"):
            assert not {d for d in deps if d.split(".")[-1] in ("assembly", "kinematics", "exact", "solver",
                                                               "analysis")}, mod
