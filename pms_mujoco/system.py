"""A compiled MuJoCo model of a pms system, rebuilt from the MJCF text alone.

``load_system(xml or path)`` compiles the MJCF written by ``mjcf.generate_mjcf`` and reads its
``pms.*`` custom data back: the mount curves, LCS matrices, static preload, damping, body
and site ids, the powertrain mass and the load cases.  Nothing of pms_analytic's kinematics
is used; poses are in the convention of ``statics`` (per body: translation of its reference
point from the reference pose, m, and rotation vector, rad, world axes).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence
from typing import Any

import numpy as np

from pms_analytic.model.curves import SpringLaw
from pms_analytic.model.options import Options, RotationalSet, StrutModel
from pms_analytic.model.model import GROUND, LoadCase, Model, ModelError, find_case
from pms_analytic.model.reader import read_text_file

from pms_mujoco.linear import Linearization, linearize
from pms_mujoco.mjcf import FORMAT, decode_curve, disable_native_springs, load_cases_from
from pms_mujoco.rotations import matrix_from_rotvec, quat_from_rotvec, rotvec_from_quat
from pms_mujoco.series import with_body_side


@dataclass(frozen=True)
class FluidLink:
    """A hydraulic mount's fluid path in the time domain (``mount_dynamics``; SI).

    Attributes:
        direction: the mount direction, 0-2 (u v w).
        k1, k2: the upper-chamber and lower-chamber stiffnesses, N/m.
        fluid_mass: m_f, kg.  fluid_damping: c_f, N s/m.  rubber_damping: c_r, N s/m (the
            MJCF's damping of that direction).
        body, qpos_adr, dof_adr: the fluid body's MuJoCo id and its slide joint's addresses.
        origin: (3,) the fluid body's position at qpos0 (world), m.
        axis: (3,) the slide joint's axis (world): the direction's LCS axis.
        offset: y at qpos0, m: k1 / (k1 + k2) x the direction's preload (the fluid at rest
            under the dead weight), so that y = offset + (x_fluid - origin) . axis.
    """

    direction: int
    k1: float
    k2: float
    fluid_mass: float
    fluid_damping: float
    rubber_damping: float
    body: int
    qpos_adr: int
    dof_adr: int
    origin: np.ndarray
    axis: np.ndarray
    offset: float

    @property
    def static_share(self) -> float:
        """k1 k2 / (k1 + k2), N/m: the fluid path's stiffness at rest (the static curve holds it)."""
        return self.k1 * self.k2 / (self.k1 + self.k2)


@dataclass(frozen=True)
class BranchLink:
    """A Maxwell series in the time domain (``mount_dynamics``; SI).

    Attributes:
        direction: the mount direction, 0-5 (u v w, ru rv rw).
        branches: ((k_i N/m or N m/rad, tau_i s), ...).
        k0: the stiffness at 0 Hz (None: the static tangent); MuJoCo's static curve carries
            it (a check scales the curve's slope to k0 about the operating point).
    """

    direction: int
    branches: tuple[tuple[float, float], ...]
    k0: float | None = None


@dataclass(frozen=True)
class MjConnection:
    """One mount between two bodies, as the callback uses it.

    Attributes:
        name: as in ``pms_analytic.model.model.connections``.
        body_a, body_b: pms body indices (POWERTRAIN = 0, strut j = j + 1, GROUND = -1).
        mj_body_a, mj_body_b: MuJoCo body ids (0 = world).
        site_a, site_b: MuJoCo site ids.
        position: mount point in the world (= PCS) at the reference pose, m.
        lcs: A (3x3), rows u, v, w in PCS (maps PCS to LCS).
        translational, rotational: the six curves (m -> N, rad -> N m) of the total
            deflections: where the mount has an attachment in series (body_side), the pair
            (``series.MjSeries``).
        preload: (U0 u v w m, phi0 u v w rad).
        damping: viscous damping along/about u v w (N s/m, N m s/rad).
        damping_given: (translational, rotational) given by the model (else the default).
        fixed_arm: the conventional (simplified) model's flag (information only: MuJoCo's
            kinematics are exact).
        fluid: the hydraulic fluid paths of its directions (an MJCF written with
            ``time_domain_mounts``; else empty).
        branches: the Maxwell series of its directions (likewise).
    """

    name: str
    body_a: int
    body_b: int
    mj_body_a: int
    mj_body_b: int
    site_a: int
    site_b: int
    position: np.ndarray
    lcs: np.ndarray
    translational: tuple[SpringLaw, ...]
    rotational: tuple[SpringLaw, ...]
    preload: tuple[float, ...]
    damping: tuple[float, ...]
    damping_given: tuple[bool, bool]
    fixed_arm: bool
    fluid: tuple[FluidLink, ...] = ()
    branches: tuple[BranchLink, ...] = ()


@dataclass
class MjSystem:
    """A compiled system: MjModel, a scratch MjData and the pms data.

    Attributes:
        xml: the MJCF text it was built from.
        model, data: MjModel and an MjData (used by the helpers; treat as scratch).
        name, source: model name and file.
        strut, rotational: the analysis options.
        gravity: m/s^2 (along -Z).
        powertrain_mass: kg; powertrain_cg_vcs: m; inertia: 3x3 kg m^2 (PCS, about the CG).
        strut_mass: kg per strut body.
        body_names: MuJoCo names of the moving bodies (powertrain first).
        body_labels: the model's names of those bodies ('powertrain', the strut names, the
            [[body]] names).
        body_ids: MuJoCo body ids of the moving bodies; qpos_adr / dof_adr: their free joints.
        reference: (nb, 3) reference positions of the bodies' origins (world), m.
        connections: the mounts.
        load_cases: the model's load cases.
        warnings: warnings written by the generator.
    """

    xml: str
    model: Any  #: mujoco.MjModel (mujoco ships no type information)
    data: Any  #: mujoco.MjData
    name: str
    source: str
    strut: str
    rotational: str
    gravity: float
    powertrain_mass: float
    powertrain_cg_vcs: np.ndarray
    inertia: np.ndarray
    strut_mass: float
    body_names: tuple[str, ...]
    body_labels: tuple[str, ...]
    body_ids: tuple[int, ...]
    qpos_adr: tuple[int, ...]
    dof_adr: tuple[int, ...]
    reference: np.ndarray
    connections: tuple[MjConnection, ...]
    load_cases: tuple[LoadCase, ...]
    warnings: tuple[str, ...]

    @property
    def nb(self) -> int:
        """Number of moving bodies."""
        return len(self.body_ids)

    @property
    def strut_bodies(self) -> list[int]:
        """pms indices of the strut bodies (gravity-compensated; MuJoCo names 'strut<j>')."""
        return [b for b, n in enumerate(self.body_names) if n.startswith("strut")]

    @property
    def preload(self) -> np.ndarray:
        """(nc, 6) static preload (U0 m, phi0 rad) per connection."""
        return np.array([c.preload for c in self.connections])

    def case(self, name: str) -> LoadCase:
        """The load case called ``name`` (ModelError naming the known ones otherwise)."""
        return find_case(self.load_cases, name, self.source or self.name)

    def qpos_from_poses(self, poses: np.ndarray) -> np.ndarray:
        """qpos of the poses (nb, 6): translation m, rotation vector rad (world axes)."""
        poses = np.asarray(poses, float).reshape(self.nb, 6)
        q = np.array(self.model.qpos0, dtype=float)
        for b, a in enumerate(self.qpos_adr):
            q[a:a + 3] = self.reference[b] + poses[b, :3]
            q[a + 3:a + 7] = quat_from_rotvec(poses[b, 3:])
        return q

    def poses_from_qpos(self, qpos: np.ndarray) -> np.ndarray:
        """Inverse of ``qpos_from_poses`` (rotation angle in [0, pi])."""
        out = np.zeros((self.nb, 6))
        for b, a in enumerate(self.qpos_adr):
            out[b, :3] = qpos[a:a + 3] - self.reference[b]
            out[b, 3:] = rotvec_from_quat(qpos[a + 3:a + 7])
        return out

    def rotation(self, poses: np.ndarray, body: int) -> np.ndarray:
        """3x3 rotation of pms body ``body`` at ``poses`` (I for the ground)."""
        return np.eye(3) if body == GROUND else matrix_from_rotvec(np.asarray(poses)[body, 3:])


def _custom_data(m) -> tuple[dict[str, list[float]], dict[str, str]]:
    import mujoco

    nums, texts = {}, {}
    for i in range(m.nnumeric):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_NUMERIC, i)
        a, n = int(m.numeric_adr[i]), int(m.numeric_size[i])
        nums[name] = m.numeric_data[a:a + n].tolist()
    for i in range(m.ntext):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TEXT, i)
        a, n = int(m.text_adr[i]), int(m.text_size[i])
        texts[name] = bytes(m.text_data[a:a + n]).split(b"\0", 1)[0].decode("utf-8")
    return nums, texts


def mjcf_text(source: str | Path) -> str:
    """The MJCF text of ``source``: XML text (a str whose first non-blank character is
    ``<``), or a file, given as a ``pathlib.Path`` or as a str that names an existing file
    ending in ``.xml``.  Anything else raises ModelError saying which it wants."""
    if isinstance(source, str) and source.lstrip("\ufeff \t\r\n").startswith("<"):
        return source
    if isinstance(source, (str, Path)):
        path = Path(source)
        if isinstance(source, Path) or (source.endswith(".xml") and path.is_file()):
            if not path.exists() and not path.is_symlink():
                raise ModelError(f"MJCF: {path}: no such file")
            try:  # a regular text file of bounded size: never a FIFO or device waited on
                return read_text_file(path)
            except ModelError as exc:
                raise ModelError(f"MJCF: {exc}") from None
        shown = source if len(source) <= 60 else source[:57] + "..."
        if source.endswith(".xml"):
            raise ModelError(f"MJCF: {shown}: no such file")
        raise ModelError(f"MJCF: expected MJCF text (starting with '<') or the path of an .xml file, "
                         f"got the string {shown!r}")
    raise ModelError(f"MJCF: expected MJCF text (str starting with '<') or a path (pathlib.Path, or a "
                     f"str naming an .xml file), got {type(source).__name__}")


def load_system(source: str | Path) -> MjSystem:
    """Compile an MJCF written by ``generate_mjcf`` and read its custom data.

    Args:
        source: the MJCF text (a str starting with ``<``) or its file (a ``pathlib.Path``, or
            a str naming an existing file that ends in ``.xml``); see ``mjcf_text``.

    Raises ModelError when ``source`` is neither, or the text is not a pms MJCF;
    RuntimeError when a MuJoCo passive callback is installed (MuJoCo cannot compile while
    one is).
    """
    import mujoco

    xml = mjcf_text(source)
    if mujoco.get_mjcb_passive() is not None:
        raise RuntimeError("load_system: a MuJoCo passive callback is installed; models cannot be "
                           "compiled while it is (leave the mount_forces context first)")
    try:
        m = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ModelError(f"MJCF: {exc}") from None
    disable_native_springs(m)  # the callback carries the mounts; the file's native springs are for plain MuJoCo
    nums, texts = _custom_data(m)
    if texts.get("pms.format") != FORMAT:
        raise ModelError(f"MJCF: not a pms MJCF (pms.format is {texts.get('pms.format')!r}, expected {FORMAT!r})")
    try:
        return _build(xml, m, nums, texts)
    except (KeyError, IndexError) as exc:
        raise ModelError(f"MJCF: custom data incomplete: {exc}") from None


def _body_law(nums: dict[str, list[float]], key: str) -> SpringLaw | None:
    """The attachment's law written under ``key`` (body_side), or None: rigid."""
    return decode_curve(nums[key]) if key in nums else None


def _build(xml: str, m, nums: dict[str, list[float]], texts: dict[str, str]) -> MjSystem:
    import mujoco

    nb, nc, ncase = (int(x) for x in nums["pms.counts"])
    strut, rotational = texts["pms.options"].split()
    names = [texts[f"pms.body{b}"].split(" ", 1)[0] for b in range(nb)]  # powertrain, strut<j>, body<i>
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
    if min(ids) < 0:
        raise ModelError(f"MJCF: missing body among {names}")
    qadr = [int(m.jnt_qposadr[m.body_jntadr[b]]) for b in ids]
    dadr = [int(m.jnt_dofadr[m.body_jntadr[b]]) for b in ids]
    reference = np.array([m.qpos0[a:a + 3] for a in qadr])
    conns = []
    for i in range(nc):
        p = f"pms.c{i}."
        ba, bb, fixed = nums[p + "bodies"]
        ba, bb = int(ba), int(bb)
        sa = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"c{i}_a")
        sb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"c{i}_b")
        if sa < 0 or sb < 0:
            raise ModelError(f"MJCF: missing site c{i}_a or c{i}_b")
        given = nums[p + "damping_given"]
        conns.append(MjConnection(
            name=texts[p + "name"], body_a=ba, body_b=bb,
            mj_body_a=ids[ba], mj_body_b=0 if bb == GROUND else ids[bb],
            site_a=sa, site_b=sb,
            position=np.array(nums[p + "position"]),
            lcs=np.array(nums[p + "lcs"]).reshape(3, 3),
            translational=with_body_side(tuple(decode_curve(nums[p + f"t{k}"]) for k in range(3)),
                                         tuple(_body_law(nums, p + f"bt{k}") for k in range(3))),
            rotational=with_body_side(tuple(decode_curve(nums[p + f"r{k}"]) for k in range(3)),
                                      tuple(_body_law(nums, p + f"br{k}") for k in range(3))),
            preload=tuple(nums[p + "preload"]),
            damping=tuple(nums[p + "damping"]),
            damping_given=(bool(given[0]), bool(given[1])),
            fixed_arm=bool(fixed),
            **_time_domain_links(m, nums, i),
        ))
    pt = nums["pms.powertrain"]
    warns = []
    j = 0
    while f"pms.warning{j}" in texts:
        warns.append(texts[f"pms.warning{j}"])
        j += 1
    return MjSystem(
        xml=xml, model=m, data=mujoco.MjData(m), name=texts.get("pms.model", ""),
        source=texts.get("pms.source", ""), strut=strut, rotational=rotational,
        gravity=nums["pms.gravity"][0], powertrain_mass=pt[0], powertrain_cg_vcs=np.array(pt[1:4]),
        inertia=np.array(nums["pms.inertia"]).reshape(3, 3), strut_mass=nums["pms.strut_mass"][0],
        body_names=tuple(names),
        body_labels=tuple(texts[f"pms.body{b}"].split(" ", 1)[1] for b in range(nb)), body_ids=tuple(ids), qpos_adr=tuple(qadr), dof_adr=tuple(dadr),
        reference=reference, connections=tuple(conns),
        load_cases=load_cases_from(nums, texts, ncase), warnings=tuple(warns))


# -- time-domain mount laws (issue 20: hydraulic fluid bodies, Maxwell branches) ------------

def _time_domain_links(m, nums: dict[str, list[float]], i: int) -> dict[str, tuple]:
    """``fluid`` and ``branches`` of connection ``i`` from its ``pms.c<i>.law<j>`` custom data
    (``mjcf._time_domain_custom``): [1, k1, k2, m_f, c_f, c_r] a hydraulic fluid path (its body
    ``fluid<i>_<j>``), [2, has_k0, k0, k_1, tau_1, ...] a Maxwell series."""
    import mujoco

    fluid, branches = [], []
    pre = nums[f"pms.c{i}.preload"]
    for j in range(6):
        v = nums.get(f"pms.c{i}.law{j}")
        if v is None:
            continue
        if int(v[0]) == 1:
            k1, k2, m_f, c_f, c_r = v[1:6]
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"fluid{i}_{j}")
            if b < 0:
                raise ModelError(f"MJCF: missing body fluid{i}_{j}")
            jnt = int(m.body_jntadr[b])
            fluid.append(FluidLink(j, k1, k2, m_f, c_f, c_r, b, int(m.jnt_qposadr[jnt]), int(m.jnt_dofadr[jnt]),
                                   np.array(m.body_pos[b], dtype=float), np.array(m.jnt_axis[jnt], dtype=float),
                                   k1 / (k1 + k2) * pre[j]))
        else:
            k0 = v[2] if v[1] else None
            pairs = v[3:]
            branches.append(BranchLink(j, tuple((pairs[2 * k], pairs[2 * k + 1]) for k in range(len(pairs) // 2)), k0))
    return {"fluid": tuple(fluid), "branches": tuple(branches)}


def time_domain_laws(system: MjSystem) -> bool:
    """True when some connection carries a hydraulic fluid path or a Maxwell series."""
    return any(c.fluid or c.branches for c in system.connections)


def build_system(model: Model, options: Options | None = None, *, strut: StrutModel | None = None,
                 rotational: RotationalSet | None = None,
                 strut_mass: float | None = None, time_domain_mounts: bool = False) -> MjSystem:
    """``load_system(generate_mjcf(model, options, ...))``: the usual way in from a pms Model
    (its ``<option timestep>`` is the stable dynamic step, see ``generate_mjcf``); the
    arguments as there."""
    from pms_mujoco.mjcf import generate_mjcf

    return load_system(generate_mjcf(model, options, strut=strut, rotational=rotational, strut_mass=strut_mass,
                                     time_domain_mounts=time_domain_mounts))


def site_pairs(system: MjSystem) -> list[tuple[int, int, bool]]:
    """(site A, site B, B is the world) per connection, for ``preload``."""
    return [(c.site_a, c.site_b, c.body_b == GROUND) for c in system.connections]


def reference_linearization(system: MjSystem) -> Linearization:
    """B and M at the reference pose of ``system`` (``linear.linearize``)."""
    return linearize(system.model, site_pairs(system))


def damping_coefficients(system: MjSystem) -> np.ndarray:
    """(nc, 6) mount damping along / about u v w (N s/m, N m s/rad)."""
    return np.array([c.damping for c in system.connections], dtype=float).reshape(len(system.connections), 6)


def origin_slopes(system: MjSystem) -> tuple[np.ndarray, np.ndarray]:
    """(nc, 3) translational and rotational origin slopes (N/m, N m/rad)."""
    kt = np.array([[cv.origin_slope for cv in c.translational] for c in system.connections])
    kr = np.array([[cv.origin_slope for cv in c.rotational] for c in system.connections])
    return kt, kr


def max_slopes(system: MjSystem) -> tuple[np.ndarray, np.ndarray]:
    """(nc, 3) largest slopes of every curve (the stiffest the mount can be)."""
    kt = np.array([[cv.max_slope for cv in c.translational] for c in system.connections])
    kr = np.array([[cv.max_slope for cv in c.rotational] for c in system.connections])
    return kt, kr


def poses_array(system: MjSystem, poses: Sequence[Sequence[float]] | None) -> np.ndarray:
    """``poses`` as an (nb, 6) array (None: the reference pose, zeros)."""
    if poses is None:
        return np.zeros((system.nb, 6))
    a = np.asarray(poses, float)
    if a.size != system.nb * 6:
        raise ValueError(f"poses must be ({system.nb}, 6), got shape {a.shape}")
    return a.reshape(system.nb, 6)
