"""The modes cross-check: the analytic exact-kinematics modes against MuJoCo's own linearisation.

At each operating point (the dead weight, then each load case) MuJoCo solves its own static
equilibrium (``pms_mujoco.statics.newton_static``; at the dead weight that is the reference
pose), and ``pms_mujoco.modal`` linearises its forces there and solves K phi = w^2 M phi.

What is compared is the configuration of the printed table, as far as MuJoCo can have it:

- kinematics: MuJoCo is exact (it has no small-angle form), so the analytic side is the exact
  kinematics.  When the printed table is the paper kinematics, the check's own table gives
  the exact-kinematics frequencies it compared, and how far the printed paper ones are from
  them (a statement of the difference, not a test: the two kinematics are different models);
- dynamic factor: a slope scaling at the operating point, which MuJoCo applies as well: its
  laws become F(x_ref) + s (F(x) - F(x_ref)) about its own operating deflections
  (``pms_mujoco.forces.scaled_slopes``) before it linearises, so both sides carry the
  mounts' ``dynamic_factor`` (or neither, ``dynamic=False``);
- strut mass: massless struts (the default) are condensed on both sides (MuJoCo's strut dofs
  condensed, their mass ignored); with a strut mass both sides keep the struts' mass and
  inertia (``model.strut_inertia``) and the struts' own modes are compared too.

Required: every frequency to ``tolerances.MODES_REL`` relative.  An exact equilibrium that is
ill-posed (no rotational stiffness at a strut) is reported, not required to agree; nor is a
point whose MuJoCo or analytic solve did not converge (that one fails).

``ringdowns`` rings each of MuJoCo's modes at one operating point (``pms_mujoco.modal.ringdown``):
the free oscillation's frequency must be within ``tolerances.RINGDOWN_REL`` of the linear one.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import STATIC, SolvedSystem, analyse
from pms_analytic.model.model import Model
from pms_analytic.linear.modes import Modes, StrutModes, operating_modes, operating_modes_with_struts
from pms_analytic.model.options import Options


@dataclass(frozen=True)
class PointCheck:
    """The modes of one operating point, analytic exact against MuJoCo.

    Attributes:
        name: 'static' or the load case.
        exact: the analytic modes (exact kinematics, static tangent stiffness).
        exact_struts: the analytic struts' own modes (None when massless).
        mujoco_hz: MuJoCo's six powertrain frequencies, ascending, Hz.
        mujoco_strut_hz: MuJoCo's strut modes, Hz (empty when massless).
        mujoco_ked: (6, 6) MuJoCo's KED, % (rows x y z rx ry rz in PCS axes, columns modes).
        relative: per powertrain mode |f_MuJoCo / f_exact - 1|.
        strut_relative: the same for the strut modes (empty when massless).
        ked_difference: largest |KED_MuJoCo - KED_exact|, percentage points.
        mass_difference: largest |M_MuJoCo - M_exact| of the powertrain's block in PCS axes
            (MuJoCo's, turned from its body-frame rotations: T M T^T), relative to its largest
            entry.
        mujoco_residual: max |Q| of MuJoCo's forces at its pose, N and N m.
        mujoco_converged: MuJoCo's static solve converged.
        ill_posed: the exact equilibrium is not unique (no agreement required).
        agree: every frequency within MODES_REL (None when ill-posed).
    """

    name: str
    exact: Modes
    exact_struts: StrutModes | None
    mujoco_hz: tuple[float, ...]
    mujoco_strut_hz: tuple[float, ...]
    mujoco_ked: np.ndarray
    relative: tuple[float, ...]
    strut_relative: tuple[float, ...]
    ked_difference: float
    mass_difference: float
    mujoco_residual: float
    mujoco_converged: bool
    ill_posed: bool
    agree: bool | None

    @property
    def max_relative(self) -> float:
        """The largest relative frequency difference of the point (powertrain and struts)."""
        return max(self.relative + self.strut_relative)


@dataclass(frozen=True)
class ModesCheck:
    """A model's modes cross-check.

    Attributes:
        model: model name.
        mujoco_version: the MuJoCo that ran.
        options: strut model and rotational set (kinematics: exact).
        strut_mass_kg: the struts' mass on both sides, kg, or None (massless: condensed).
        mujoco_strut_mass_kg: the MJCF's strut body mass, kg (ignored when massless).
        points: one PointCheck per operating point, the dead weight first.
        dynamic: both sides carry the mounts' dynamic factors (False: static tangents).
        printed_kinematics: the kinematics of the printed table ('exact': the check compared
            the printed numbers themselves; 'paper': see ``printed_hz``).
        printed_hz: per point the printed (paper-kinematics) frequencies, Hz, when they are
            not the ones checked; empty when the printed ones were checked.
    """

    model: str
    mujoco_version: str
    options: Options
    strut_mass_kg: float | None
    mujoco_strut_mass_kg: float
    points: tuple[PointCheck, ...]
    dynamic: bool = False
    printed_kinematics: str = "exact"
    printed_hz: tuple[tuple[float, ...], ...] = ()

    @property
    def printed_checked(self) -> bool:
        """The printed frequencies are the ones MuJoCo checked."""
        return not self.printed_hz

    def printed_difference(self) -> tuple[float, str, int]:
        """(largest |f_printed / f_exact - 1|, its point, its mode 1..6) when the printed
        frequencies are not the checked ones; (0, '', 0) when they are."""
        best = (0.0, "", 0)
        for p, printed in zip(self.points, self.printed_hz):
            for j, (a, b) in enumerate(zip(printed, p.exact.frequencies_Hz)):
                r = abs(a / b - 1.0) if b else math.inf
                if r > best[0]:
                    best = (r, p.name, j + 1)
        return best

    @property
    def all_agree(self) -> bool:
        """Every point that must agree does."""
        return all(p.agree is not False for p in self.points)

    @property
    def max_relative(self) -> float:
        """The largest relative frequency difference over the points that must agree (0 if none)."""
        return max((p.max_relative for p in self.points if p.agree is not None), default=0.0)


def mujoco_system(model: Model, options: Options, strut_mass: float | None = None):
    """The compiled MuJoCo model (``build_system``) under ``options``, with ``strut_mass`` kg
    struts (None: the MJCF's default); its generator's warnings are not repeated here."""
    from pms_mujoco.system import build_system

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_system(model, strut=options.strut, rotational=options.rotational, strut_mass=strut_mass)


def slope_factors(system: SolvedSystem, mj) -> np.ndarray:
    """(nc, 6) the mounts' dynamic factors in the order of MuJoCo's connections ``mj``
    (matched by name): translational u v w, rotational u v w."""
    by_name = system.dynamic_factors
    return np.array([by_name[c.name] for c in mj.connections], dtype=float).reshape(len(mj.connections), 6)


def mujoco_point(mj, name: str, factors: np.ndarray | None = None):
    """MuJoCo's static answer and linearisation at the operating point ``name`` ('static':
    the dead weight): (MjStatic, MjLinearization); with ``factors`` (nc, 6) its laws' slopes
    scaled by them about its operating deflections (``forces.scaled_slopes``) first."""
    from pms_mujoco.forces import scaled_slopes
    from pms_mujoco.modal import linearize_at
    from pms_mujoco.statics import newton_static

    load = None if name == STATIC else name
    static = newton_static(mj, load)
    qpos = mj.qpos_from_poses(static.poses)
    lin_system = mj if factors is None or np.all(factors == 1.0) else scaled_slopes(mj, qpos, factors)
    return static, linearize_at(lin_system, qpos, load)


def _ked(shapes: np.ndarray, M: np.ndarray) -> np.ndarray:
    """KED (%) of the powertrain's coordinates: rows x..rz, columns modes; shapes (n, 6)
    as columns over the n dofs of M (n, n), as a share of each mode's whole kinetic energy."""
    Mphi = M @ shapes
    return 100.0 * (shapes * Mphi)[:6] / np.einsum("ij,ij->j", shapes, Mphi)[None, :]


def check_point(exact: SolvedSystem, mj, name: str, exact_modes: Modes, exact_struts: StrutModes | None,
                ill_posed: bool, converged: bool, factors: np.ndarray | None = None) -> PointCheck:
    """Compare ``exact_modes`` (and ``exact_struts``) of ``exact`` at ``name`` with MuJoCo's
    (``mj``: the compiled system; struts massless when ``exact_struts`` is None; ``factors``:
    the dynamic factors MuJoCo scales its slopes by, as ``exact_modes`` were computed)."""
    from pms_mujoco.modal import modes_of

    static, lin = mujoco_point(mj, name, factors)
    massless = exact_struts is None
    mm = modes_of(lin, massless=massless)
    pt, rest = mm.powertrain_modes(), mm.strut_modes()
    f_mj = mm.frequencies_hz[pt]
    rel = np.abs(f_mj / np.array(exact_modes.frequencies_Hz) - 1.0)
    s_mj = mm.frequencies_hz[rest]
    if exact_struts is None or not len(s_mj):
        s_rel = np.zeros(0)
    else:
        s_rel = np.abs(s_mj / np.array(exact_struts.frequencies_Hz) - 1.0)
    ked = _ked(mm.shapes[:, pt], mm.mass)
    a = lin.dof_adr[0]
    T = lin.to_world()
    m_mj = (T @ lin.mass @ T.T)[a:a + 6, a:a + 6]
    m_an = exact.mass_matrix(name)[:6, :6]
    ok = bool(converged and static.converged and np.all(np.isfinite(rel)) and np.all(np.isfinite(s_rel))
              and max(rel.max(), s_rel.max(initial=0.0)) <= tol.MODES_REL)
    return PointCheck(name, exact_modes, exact_struts, tuple(f_mj.tolist()), tuple(s_mj.tolist()), ked,
                      tuple(rel.tolist()), tuple(s_rel.tolist()), float(np.abs(ked - exact_modes.ked_percent).max()),
                      float(np.abs(m_mj - m_an).max() / np.abs(m_an).max()), float(static.max_residual),
                      bool(static.converged), ill_posed, None if ill_posed else ok)


def check_solved(exact: SolvedSystem, mj, strut_mass: float | None = None, *, dynamic: bool = False,
                 printed: Sequence[Modes] | None = None, printed_struts: Sequence[StrutModes] | None = None,
                 printed_kinematics: str = "exact") -> ModesCheck:
    """The modes cross-check of a solved exact-kinematics system against the compiled MuJoCo
    model ``mj`` of the same model and options, at the dead weight and every solved case;
    ``strut_mass`` kg on both sides (None: massless, MuJoCo's strut dofs condensed);
    ``dynamic``: the mounts' dynamic factors on both sides.  ``printed`` (and
    ``printed_struts``): the modes the command printed, when they are ``exact``'s with the
    same ``dynamic`` and ``strut_mass`` (they are then the ones compared, not computed again);
    ``printed_kinematics`` 'paper' with ``printed`` the paper-kinematics modes: the exact
    ones are computed and compared, and the printed ones kept to say how far they are."""
    import mujoco

    points = [STATIC] + [c.name for c in exact.cases]
    if printed is not None and printed_kinematics == "exact":
        ex = list(printed)
        struts: list[StrutModes | None] = [None] * len(points)
        if strut_mass is not None and printed_struts is not None:
            struts = list(printed_struts)
    elif strut_mass is None:
        ex, struts = operating_modes(exact, points, dynamic=dynamic), [None] * len(points)
    else:
        ex, with_struts = operating_modes_with_struts(exact, points, strut_mass, dynamic=dynamic)
        struts = list(with_struts)
    factors = slope_factors(exact, mj) if dynamic else None
    ill = {c.name: c.ill_posed for c in exact.cases}
    conv = {c.name: c.converged for c in exact.cases}
    static_ill = exact.ill_posed
    out = tuple(check_point(exact, mj, p, e, s, ill.get(p, static_ill), conv.get(p, exact.static.converged), factors)
                for p, e, s in zip(points, ex, struts))
    shown = (tuple(tuple(m.frequencies_Hz) for m in printed)
             if printed is not None and printed_kinematics != "exact" else ())
    return ModesCheck(exact.model.name, mujoco.__version__, exact.options, strut_mass, float(mj.strut_mass), out,
                      bool(dynamic), printed_kinematics, shown)


def modes_crosscheck(model: Model, cases: Sequence[str] | None = None, *, options: Options | None = None,
                     strut_mass: float | None = None, dynamic: bool = False,
                     printed: Sequence[Modes] | None = None) -> ModesCheck:
    """The modes of ``model`` at the dead weight and at its load cases (all, or those named):
    analytic exact kinematics against MuJoCo, under ``options`` (strut model, rotational set;
    its kinematics are exact here), with ``strut_mass`` kg struts on both sides (None:
    massless; MuJoCo's struts then keep the MJCF's default mass, condensed) and the dynamic
    factors on both sides (``dynamic``).  ``printed``: the paper-kinematics modes the command
    printed (their difference from the checked exact ones is reported)."""
    given = (options or Options()).kinematics
    options = (options or Options()).with_(kinematics="exact", method="newton")
    exact = analyse(model, cases, options=options)
    return check_solved(exact, mujoco_system(model, options, strut_mass), strut_mass, dynamic=dynamic,
                        printed=printed, printed_kinematics=given if printed is not None else "exact")


def ringdowns(mj, name: str = STATIC) -> tuple:
    """``pms_mujoco.modal.ringdown`` of each of MuJoCo's six powertrain modes (struts with the
    MJCF's mass) at the operating point ``name``: a tuple of ``Ringdown``."""
    from pms_mujoco.modal import modes_of, ringdown

    _, lin = mujoco_point(mj, name)
    mm = modes_of(lin, massless=False)
    return tuple(ringdown(mj, lin, mm, int(j)) for j in mm.powertrain_modes())
