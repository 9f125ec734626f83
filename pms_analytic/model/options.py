"""The analysis options: one validated type, with the choices and the defaults in one place.

The command line takes its choices and defaults from here, ``analyse`` and the cross-check
take an ``Options``, and the MJCF writer reads its strut model, rotational set and strut mass
from one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Literal, get_args

from pms_analytic.model.errors import ModelError

KinematicsName = Literal["paper", "exact"]  #: the values of ``Options.kinematics``
StrutModel = Literal["generic", "simplified"]  #: of ``Options.strut``
RotationalSet = Literal["all", "strut-mount1", "none"]  #: of ``Options.rotational``
Method = Literal["newton", "range-iteration"]  #: of ``Options.method``
Engine = Literal["numpy", "compiled"]  #: of ``Options.engine``

#: the choices of every option that has a fixed set of values
CHOICES: dict[str, tuple[str, ...]] = {
    "kinematics": get_args(KinematicsName),
    "strut": get_args(StrutModel),
    "rotational": get_args(RotationalSet),
    "method": get_args(Method),
    "engine": get_args(Engine),
}

HELP: dict[str, str] = {
    "kinematics": "paper: the paper's reading, which reproduces its tables; exact: finite rotations, "
                  "equilibrium in the current configuration",
    "strut": "generic: each strut a body with two mounts; simplified: the conventional model, one mount "
             "per strut fixed to the body, no rotational stiffness",
    "rotational": "rotational stiffness kept: all (set I), strut-mount1 (set II), none (set III); the "
                  "simplified model has none",
    "method": "newton: globalised Newton with load stepping as the fallback; range-iteration: the "
              "paper's procedure (section 3.4), for comparison",
    "strut_mass": "mass of each MuJoCo strut body, kg (the analytic struts are massless)",
    "engine": "numpy: the readable reference implementation; compiled: the numba kernel of the batch "
              "statics (compiled once, then cached), for many designs or cases",
}


@dataclass(frozen=True)
class Options:
    """How a model is analysed.

    Attributes:
        kinematics: 'paper' (the paper's small-angle reading) or 'exact' (finite rotations).
        strut: 'generic' or 'simplified' (the conventional model).
        rotational: 'all' (set I), 'strut-mount1' (set II) or 'none' (set III); None means
            the default of the strut model: 'all' for generic, 'none' for simplified (which
            has no rotational stiffness, so only 'none' goes with it).
        method: 'newton' or 'range-iteration'.
        strut_mass: kg per strut body in MuJoCo, or None for its default (1e-3 of the
            powertrain mass); the analytic struts are massless whatever it is.
        engine: 'numpy' (the reference implementation) or 'compiled' (the numba kernel of
            the batch statics); both give the same numbers.
    """

    kinematics: KinematicsName = "paper"
    strut: StrutModel = "generic"
    rotational: RotationalSet | None = None
    method: Method = "newton"
    strut_mass: float | None = None
    engine: Engine = "numpy"

    def __post_init__(self) -> None:
        if self.rotational is None:
            object.__setattr__(self, "rotational", "none" if self.strut == "simplified" else "all")
        for key, allowed in CHOICES.items():
            value = getattr(self, key)
            if value not in allowed:
                raise ModelError(f"option {key}: must be one of {', '.join(allowed)}, got {value!r}")
        if self.strut == "simplified" and self.rotational != "none":
            raise ModelError(f"option rotational: {self.rotational!r} does not apply to the simplified strut "
                             "model (it has no rotational stiffness at all)")
        m = self.strut_mass
        if m is not None and (isinstance(m, bool) or not isinstance(m, (int, float)) or not (m > 0 and math.isfinite(m))):
            raise ModelError(f"option strut_mass: must be a positive finite number of kg, got {m!r}")

    @property
    def rotational_set(self) -> RotationalSet:
        """``rotational`` as resolved at construction (never None)."""
        assert self.rotational is not None  # __post_init__ resolves it
        return self.rotational

    def with_(self, *, kinematics: KinematicsName | None = None, strut: StrutModel | None = None,
              rotational: RotationalSet | None = None, method: Method | None = None,
              strut_mass: float | None = None, engine: Engine | None = None) -> Options:
        """A copy with the given options changed (validated again); changing the strut model
        without naming a rotational set takes that model's default set."""
        if rotational is None:
            rotational = None if strut is not None else self.rotational
        return replace(self, kinematics=self.kinematics if kinematics is None else kinematics,
                       strut=self.strut if strut is None else strut, rotational=rotational,
                       method=self.method if method is None else method,
                       strut_mass=self.strut_mass if strut_mass is None else strut_mass,
                       engine=self.engine if engine is None else engine)

    @staticmethod
    def resolve(options: Options | None, *, kinematics: KinematicsName | None = None, strut: StrutModel | None = None,
                rotational: RotationalSet | None = None, method: Method | None = None,
                strut_mass: float | None = None, engine: Engine | None = None) -> Options:
        """``options`` as given, or built from the options named one by one (a convenience
        of ``analyse`` and ``crosscheck``); giving both is a TypeError."""
        named = [k for k, v in (("kinematics", kinematics), ("strut", strut), ("rotational", rotational),
                                ("method", method), ("strut_mass", strut_mass), ("engine", engine))
                 if v is not None]
        if options is not None and named:
            raise TypeError(f"give options or {', '.join(named)}, not both")
        if options is not None:
            return options
        return DEFAULTS.with_(kinematics=kinematics, strut=strut, rotational=rotational, method=method,
                              strut_mass=strut_mass, engine=engine)

    def as_dict(self) -> dict[str, Any]:
        """The JSON form: every option by name."""
        return asdict(self)


DEFAULTS = Options()  #: the default of every option


def default(name: str) -> Any:
    """The default value of option ``name`` (as ``Options()`` has it)."""
    if name not in {f.name for f in fields(Options)}:
        raise KeyError(name)
    return getattr(DEFAULTS, name)
