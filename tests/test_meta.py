"""python-control's meta-test: no public function swallows unknown keyword arguments, and
every public function has a docstring; pms_mujoco does not import the analytic solver."""

import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import pms_analytic
import pms_mujoco

PACKAGES = [pms_analytic, pms_mujoco]


def _modules():
    for pkg in PACKAGES:
        for info in pkgutil.iter_modules(pkg.__path__):
            yield importlib.import_module(f"{pkg.__name__}.{info.name}")


def _public_functions():
    for mod in _modules():
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj):
                for mname, meth in vars(obj).items():
                    if inspect.isfunction(meth) and not mname.startswith("_"):
                        yield f"{mod.__name__}.{name}.{mname}", meth


FUNCTIONS = sorted(_public_functions(), key=lambda p: p[0])


@pytest.mark.parametrize("name, fn", FUNCTIONS, ids=[f[0] for f in FUNCTIONS])
def test_rejects_unknown_keywords(name, fn):
    kinds = [p.kind for p in inspect.signature(fn).parameters.values()]
    assert inspect.Parameter.VAR_KEYWORD not in kinds, f"{name} accepts **kwargs"


@pytest.mark.parametrize("name, fn", FUNCTIONS, ids=[f[0] for f in FUNCTIONS])
def test_has_docstring(name, fn):
    cls_doc = None
    if "." in fn.__qualname__:  # a method may inherit its docstring from the protocol
        owner = getattr(importlib.import_module(fn.__module__), fn.__qualname__.split(".")[0])
        cls_doc = inspect.getdoc(getattr(owner, fn.__name__))
    assert inspect.getdoc(fn) or cls_doc, f"{name} has no docstring"


def test_a_public_function_really_rejects_an_unknown_keyword(paper_model):
    from pms_analytic.analysis import analyse
    with pytest.raises(TypeError):
        analyse(paper_model, strut_model="generic")


FORBIDDEN = ("pms_analytic.assembly", "pms_analytic.kinematics", "pms_analytic.solver",
             "pms_analytic.analysis", "pms_analytic.exact")


def test_mujoco_side_is_independent_of_the_analytic_solver():
    root = Path(pms_mujoco.__file__).parent
    for f in root.glob("*.py"):
        text = f.read_text()
        for mod in FORBIDDEN:
            short = mod.split(".")[1]
            assert mod not in text and f"from pms_analytic import {short}" not in text, f"{f.name} imports {mod}"
