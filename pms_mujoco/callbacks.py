"""Which mount-force callback a MuJoCo run installs: the compiled one (``compiled_forces``,
numba) or the Python one (``forces.mount_forces``), by what the system holds and what the
run does.  Above both modules (each imports neither of this): numba is imported only when
the compiled callback is chosen."""

from __future__ import annotations

import sys

from pms_mujoco.forces import compiled_supported, mount_forces
from pms_mujoco.system import MjSystem, time_domain_laws

__all__ = ["undamped_mount_forces"]

_COMPILED = "pms_mujoco.compiled_forces"  #: the module of the compiled callback (imports numba)


def undamped_mount_forces(system: MjSystem, data, load=None, *, also=None, stepping: bool = False):
    """The mount forces without damping and with ``load`` held (a context manager as
    ``mount_forces``; its object's ``force`` and ``moment`` may be set between calls), for
    the MjData ``data`` and, if given, a second one ``also``.

    The compiled callback (``compiled_forces``: the same forces to round-off, without the
    interpreter in every call) where it takes the system (``compiled_supported``), no law
    has a state of its own (``system.time_domain_laws``) and loading it pays: for a time
    stepping (``stepping``: hundreds to thousands of calls), or when ``compiled_forces`` is
    loaded already (importing numba and loading the cached callback take about 0.7 s of CPU,
    more than the few hundred calls of a Newton solve cost in Python).  Else the Python one
    (``mount_forces``, which serves any MjData of the model).  numba is imported only when
    the compiled one is used."""
    if ((stepping or _COMPILED in sys.modules) and not time_domain_laws(system)
            and compiled_supported(system)):
        from pms_mujoco.compiled_forces import compiled_mount_forces

        return compiled_mount_forces(system, data, load, damping=False, also=also)
    return mount_forces(system, load, damping=False)
