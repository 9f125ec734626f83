"""MuJoCo's own interactive viewer on a system, with the mount callback installed, the load
of a case applied as ``dynamics.simulate`` applies it (ramped from the dead-weight
equilibrium, then held, no dof damping: the mounts' damping only) and every mount's current
force shown live in a text overlay (``pms view MODEL --mujoco``).

The simulation runs at about real time in this thread (``mujoco.viewer.launch_passive``:
the viewer only draws); closing the window, or reaching ``duration_s``, ends it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pms_mujoco.dynamics import _sample, stable_timestep
from pms_mujoco.forces import load_vector, mount_forces
from pms_mujoco.system import MjSystem

FRAME_S = 1.0 / 30.0  #: simulated (and wall) time between two drawn frames, s


@dataclass(frozen=True)
class Watched:
    """What a viewer session ended with.

    Attributes:
        t: the simulated time reached, s.
        frames: frames drawn.
        forces_N: (nc, 3) every mount's reaction at the end, PCS, N (as ``simulate`` records).
        names: the mounts' names.
        text: the last overlay shown.
    """

    t: float
    frames: int
    forces_N: np.ndarray
    names: tuple[str, ...]
    text: str


def overlay(names: tuple[str, ...], forces: np.ndarray, t: float, scale: float) -> tuple[str, str]:
    """The two columns of the text overlay: labels and values (|F| and Fx Fy Fz in N)."""
    left = "\n".join(["t (s), load", *names])
    right = "\n".join([f"{t:6.2f}  {100 * scale:5.1f} %"] +
                      [f"|F| {np.linalg.norm(f):8.1f} N  ({f[0]:8.1f} {f[1]:8.1f} {f[2]:8.1f})" for f in forces])
    return left, right


def watch(system: MjSystem, load, ramp_s: float = 0.2, duration_s: float | None = None, *,
          realtime: bool = True, on_frame: Callable[[float], None] | None = None) -> Watched:
    """Open MuJoCo's viewer on ``system`` and run ``load`` (a case name, LoadCase or (force,
    moment)) ramped over ``ramp_s`` s, until the window closes or ``duration_s`` (None: run
    until closed) of simulated time; ``on_frame(t)`` after every drawn frame."""
    import mujoco
    import mujoco.viewer

    if isinstance(load, str):
        load = system.case(load)
    force, moment = load_vector(load)
    m: Any = system.model
    h = stable_timestep(system)
    per_frame = max(1, round(FRAME_S / h))
    saved = (m.opt.timestep, m.dof_damping.copy())
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    names = tuple(c.name for c in system.connections)
    t, frames, text, forces = 0.0, 0, "", np.zeros((len(names), 3))
    try:
        m.opt.timestep = h
        m.dof_damping[:] = 0.0
        with mount_forces(system, (force, moment), damping=True) as cb, \
                mujoco.viewer.launch_passive(m, d) as viewer:
            while viewer.is_running() and (duration_s is None or t < duration_s):
                start = time.perf_counter()
                for _ in range(per_frame):
                    scale = min(1.0, t / ramp_s) if ramp_s > 0 else 1.0
                    cb.force = [scale * x for x in force]
                    cb.moment = [scale * x for x in moment]
                    mujoco.mj_step(m, d)
                    t += h
                mujoco.mj_kinematics(m, d)
                forces = np.array(_sample(system, d)[1], float).reshape(len(names), 3)
                left, right = overlay(names, forces, t, scale)
                text = left + "\n" + right
                with viewer.lock():
                    viewer.set_texts((None, mujoco.mjtGridPos.mjGRID_TOPLEFT, left, right))
                viewer.sync()
                frames += 1
                if on_frame is not None:
                    on_frame(t)
                if realtime:
                    time.sleep(max(0.0, per_frame * h - (time.perf_counter() - start)))
            viewer.close()
            while viewer.is_running():  # let the viewer's thread end before the callback goes and Python exits
                time.sleep(0.05)
    finally:
        m.opt.timestep = saved[0]
        m.dof_damping[:] = saved[1]
    return Watched(t, frames, forces, names, text)

