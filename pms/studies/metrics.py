"""The design metrics: the per-design numbers a sweep summarises and the optimiser's
objectives are chosen from (``DESIGN_METRICS``), computed in one place for both the batch
results of a sweep and the solved system of ``pms solve`` (``design_metrics``)."""

from __future__ import annotations

import numpy as np

from pms_analytic.model.requirements import CaseQuantities

__all__ = ["DESIGN_METRICS", "design_metrics"]

#: per-design numbers kept for the summary, the figure and the optimiser (besides the
#: requirements' values), in this order (the columns of ``design_metrics``)
DESIGN_METRICS = ("max_cg_translation_mm", "max_cg_rotation_deg", "max_mount_travel_mm", "max_mount_force_N",
                  "min_decoupling_percent", "mean_decoupling_percent",
                  *(f"frequency_mode{j}_Hz" for j in range(1, 7)),
                  *(f"decoupling_mode{j}_percent" for j in range(1, 7)),
                  "min_damping_ratio",
                  *(f"dynamic_frequency_mode{j}_Hz" for j in range(1, 7)),
                  *(f"damping_mode{j}_ratio" for j in range(1, 7)))


def design_metrics(quantities: CaseQuantities, frequencies_Hz: np.ndarray | None = None,
                   decoupling_percent: np.ndarray | None = None, dynamic_Hz: np.ndarray | None = None,
                   damping_ratio: np.ndarray | None = None) -> np.ndarray:
    """The design metrics of D designs.

    Parameters
    ----------
    quantities : CaseQuantities
        The designs' load cases: (D, K, ...) CG motion, mount deflections and forces (SI,
        read through its mm and deg views), and which case converged.
    frequencies_Hz : numpy.ndarray, optional
        (D, 6) the modes' frequencies, Hz (None: the modal metrics are NaN).
    decoupling_percent : numpy.ndarray, optional
        (D, 6) each mode's largest share of kinetic energy, %.
    dynamic_Hz, damping_ratio : numpy.ndarray, optional
        (D, 6) the modes at the stiffness of their own frequency (a model with
        frequency-dependent laws), Hz, and their modal damping ratios (None: NaN).

    Returns
    -------
    numpy.ndarray
        (D, len(DESIGN_METRICS)) in the order of ``DESIGN_METRICS``: the largest CG
        translation (mm, the norm) and rotation (deg) over the cases, the largest mount
        travel (mm, any direction) and force (N, the norm) over the cases and mounts, the
        smallest and mean decoupling (%), then the six frequencies (Hz) and decouplings (%),
        the smallest modal damping ratio of the modes at their own frequency (NaN where a
        mode did not converge), their six frequencies (Hz) and damping ratios.
        A design with a case that did not converge gets NaN for the four case-based ones.
    """
    q = quantities
    D = q.converged.shape[0]
    out = np.full((D, len(DESIGN_METRICS)), np.nan)
    ok = q.converged.all(axis=1) if q.converged.size else np.ones(D, dtype=bool)
    if q.cases:
        with np.errstate(invalid="ignore"):
            out[:, 0] = np.linalg.norm(q.cg_mm, axis=-1).max(axis=1)
            out[:, 1] = np.linalg.norm(q.cg_deg, axis=-1).max(axis=1)
            out[:, 2] = np.abs(q.deflection_mm).max(axis=(1, 2, 3))
            out[:, 3] = np.linalg.norm(q.force_N, axis=-1).max(axis=(1, 2))
        out[~ok, :4] = np.nan
    if frequencies_Hz is not None and decoupling_percent is not None:
        out[:, 4] = decoupling_percent.min(axis=1)
        out[:, 5] = decoupling_percent.mean(axis=1)
        out[:, 6:12] = frequencies_Hz
        out[:, 12:18] = decoupling_percent
    if dynamic_Hz is not None and damping_ratio is not None:
        with np.errstate(invalid="ignore"):
            out[:, 18] = np.where(np.isfinite(damping_ratio).all(axis=1), damping_ratio.min(axis=1), np.nan)
        out[:, 19:25] = dynamic_Hz
        out[:, 25:31] = damping_ratio
    return out
