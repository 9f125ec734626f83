"""pms: powertrain mounting systems under quasi-static loads (Shangguan & Chen 2012), with the
modes, the frequency response, design studies and the MuJoCo cross-checks.

The public API is this package's ``__all__``; each name is imported when it is first used
(PEP 562), so that ``import pms`` and ``pms solve`` load nothing they do not need::

    import pms

    model = pms.read_model("models/shangguan2011.toml")
    system = pms.analyse(model, options=pms.Options(kinematics="exact"))
    dead_weight = pms.operating_modes(system, [None])[0]
    at = pms.band(rpm=range(800, 6001, 100), order=2)            # 2nd order, 26.7-200 Hz
    shake = pms.inline4_excitation(0.45, 40.0, 140.0, at)        # kg, crank radius and rod, mm
    response = pms.frequency_response(system, shake.frequencies_Hz, shake.load)
    result = pms.run_sweep(model, "models/studies/shangguan2011_lhs.toml", out="table.parquet")

Below it: ``pms_analytic`` (the model, the statics, the linear analysis), ``pms_mujoco`` (the
independent MuJoCo check) and ``pms.studies``, ``pms.checks``, ``pms.report``, ``pms.cli``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.2.0"

#: every public name and the module it lives in (imported on first use)
_WHERE: dict[str, str] = {
    # the model and its options
    "read_model": "pms_analytic.model.reader",
    "ModelError": "pms_analytic.model.model",
    "Options": "pms_analytic.model.options",
    # the statics
    "analyse": "pms_analytic.statics.analysis",
    "SolvedSystem": "pms_analytic.statics.analysis",
    # the linear analysis: modes, frequency response, and the excitations it answers
    "operating_modes": "pms_analytic.linear.modes",
    "frequency_response": "pms_analytic.linear.frf",
    "order_frequency": "pms_analytic.model.units",
    "band": "pms_analytic.linear.excitation",
    "Excitation": "pms_analytic.linear.excitation",
    "force_excitation": "pms_analytic.linear.excitation",
    "moment_excitation": "pms_analytic.linear.excitation",
    "inline4_excitation": "pms_analytic.linear.excitation",
    "torque_pulse_excitation": "pms_analytic.linear.excitation",
    # design studies
    "read_study": "pms_analytic.model.study",
    "run_sweep": "pms.studies.run",
    "SweepResult": "pms.studies.run",
    "optimize": "pms.studies.optimize",
    "OptimizeResult": "pms.studies.optimize",
    # the MuJoCo cross-checks and model
    "crosscheck": "pms.checks.statics",
    "modes_crosscheck": "pms.checks.modes",
    "frf_crosscheck": "pms.checks.frf",
    "generate_mjcf": "pms_mujoco.mjcf",
    "load_system": "pms_mujoco.system",
}

__all__ = [
    "Excitation", "ModelError", "OptimizeResult", "Options", "SolvedSystem", "SweepResult", "analyse", "band",
    "crosscheck", "force_excitation", "frequency_response", "frf_crosscheck", "generate_mjcf", "inline4_excitation",
    "load_system", "modes_crosscheck", "moment_excitation", "operating_modes", "optimize", "order_frequency",
    "read_model", "read_study", "run_sweep", "torque_pulse_excitation",
]

if TYPE_CHECKING:  # what the type checker and the API page see; at run time: __getattr__
    from pms_analytic.linear.excitation import (Excitation, band, force_excitation, inline4_excitation,
                                                moment_excitation, torque_pulse_excitation)
    from pms_analytic.linear.frf import frequency_response
    from pms_analytic.linear.modes import operating_modes
    from pms_analytic.model.model import ModelError
    from pms_analytic.model.options import Options
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.units import order_frequency
    from pms_analytic.model.study import read_study
    from pms_analytic.statics.analysis import SolvedSystem, analyse
    from pms_mujoco.mjcf import generate_mjcf
    from pms_mujoco.system import load_system

    from pms.checks.frf import frf_crosscheck
    from pms.checks.modes import modes_crosscheck
    from pms.checks.statics import crosscheck
    from pms.studies.optimize import OptimizeResult, optimize
    from pms.studies.run import SweepResult, run_sweep


def __getattr__(name: str) -> Any:
    """A public name, imported from its module when first asked for (PEP 562)."""
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'pms' has no attribute {name!r}")
    value = getattr(importlib.import_module(where), name)
    globals()[name] = value  # the next look-up does not come here
    return value


def __dir__() -> list[str]:
    """The public names and the module's own."""
    return sorted(set(globals()) | set(__all__))
