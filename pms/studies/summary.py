"""A sweep's summary, accumulated chunk by chunk (never the table), and its text: convergence,
pass rates against the requirements, and per output the min, percentiles and max over the
designs."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from collections.abc import Sequence
from typing import Any

import numpy as np

from pms_analytic.model.options import Options
from pms_analytic.model.study import Study

__all__ = ["SAMPLE", "PERCENTILES", "Summary", "summary_text", "summary_notes", "output_rows"]

SAMPLE = 100_000  #: percentiles and the figure use at most this many designs (every k-th)
PERCENTILES = (5, 50, 95)


@dataclass
class Summary:
    """What the summary needs, accumulated chunk by chunk (never the table).

    Attributes:
        metric_names: the per-design numbers (metrics.DESIGN_METRICS + each requirement's
            value, in its unit).
        requirement_labels: the requirements' labels, in order.
        designs: designs summed so far.
        converged: designs with every case converged.
        passed: designs that meet every requirement (and converged).
        rows_not_converged: (design, case) rows that did not converge.
        satisfied: per requirement, designs that meet it.
        low, high: per metric, the min and max so far.
        sample_values, sample_metrics: the designs kept for percentiles and the figure
            (every ``stride``-th design).
        stride: see above.
    """

    metric_names: list[str]
    requirement_labels: list[str]
    stride: int
    designs: int = 0
    converged: int = 0
    passed: int = 0
    rows_not_converged: int = 0
    satisfied: np.ndarray | None = None
    low: np.ndarray | None = None
    high: np.ndarray | None = None
    sample_values: list[np.ndarray] = field(default_factory=list)
    sample_metrics: list[np.ndarray] = field(default_factory=list)

    def add(self, start: int, values: np.ndarray, metrics: np.ndarray, satisfied: np.ndarray,
            design_pass: np.ndarray, converged: np.ndarray, rows_not_converged: int) -> None:
        """Add one chunk's per-design numbers (designs start .. start + len - 1)."""
        self.designs += len(values)
        self.converged += int(converged.sum())
        self.passed += int(design_pass.sum())
        self.rows_not_converged += rows_not_converged
        sat = satisfied.sum(axis=0)
        self.satisfied = sat if self.satisfied is None else self.satisfied + sat
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN column: its min and max are NaN
            lo, hi = np.nanmin(metrics, axis=0), np.nanmax(metrics, axis=0)
        self.low = lo if self.low is None else np.fmin(self.low, lo)
        self.high = hi if self.high is None else np.fmax(self.high, hi)
        keep = (start + np.arange(len(values))) % self.stride == 0
        self.sample_values.append(values[keep])
        self.sample_metrics.append(metrics[keep])


def summary_text(s: Summary, study: Study, options: Options, D: int, K: int, names: Sequence[str] = ()) -> str:
    """The summary as text: convergence, pass rates, and per output min, percentiles, max."""
    lines = [f"Sweep: {D} designs x {K} load cases ({study.method}"
             + (f", seed {study.seed}" if study.method in ("lhs", "random") else "") + f"), kinematics "
             f"{options.kinematics}, strut {options.strut}, rotational {options.rotational}",
             "Parameters: " + ", ".join(f"{p.name} ({p.target}, {p.kind} {p.low:g}..{p.high:g})"
                                          for p in study.parameters),
             f"Converged: {s.designs * K - s.rows_not_converged} of {s.designs * K} cases "
             f"({s.converged} of {s.designs} designs with every case converged)"]
    if s.requirement_labels:
        rate = 100.0 * s.passed / max(s.designs, 1)
        lines.append(f"Requirements: {s.passed} of {s.designs} designs meet every one ({rate:.1f} %)")
        for label, n in zip(s.requirement_labels, s.satisfied if s.satisfied is not None else []):
            lines.append(f"  {label}: {int(n)} of {s.designs} ({100.0 * n / max(s.designs, 1):.1f} %)")
    V = np.concatenate(s.sample_metrics) if s.sample_metrics else np.zeros((0, len(s.metric_names)))
    lines += ["", "Outputs over the designs" + (f" (percentiles from every {s.stride}th design, {len(V)} in all)"
                                                 if s.stride > 1 else "") + ":"]
    header = ["output", "min", *(f"p{p}" for p in PERCENTILES), "max"]
    rows = [[name, *(f"{v:.4g}" for v in values)] for name, *values in output_rows(s)]
    widths = [max(len(r[j]) for r in [header] + rows) for j in range(len(header))]
    for r in [header, ["-" * w for w in widths]] + rows:
        lines.append("  ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in enumerate(zip(r, widths))))
    lines += summary_notes(s.metric_names, s.high)
    return "\n".join(lines) + "\n"


def output_rows(s: Summary) -> list[tuple[Any, ...]]:
    """Per output with a finite value: (name, min, the ``PERCENTILES`` from the kept designs,
    max); min and max over every design."""
    V = np.concatenate(s.sample_metrics) if s.sample_metrics else np.zeros((0, len(s.metric_names)))
    rows = []
    for i, name in enumerate(s.metric_names):
        col = V[:, i] if len(V) else np.zeros(0)
        col = col[np.isfinite(col)]
        if not col.size:
            continue
        pct = np.percentile(col, PERCENTILES)
        assert s.low is not None and s.high is not None  # set with the first chunk that has a finite value
        rows.append((name, float(s.low[i]), *(float(v) for v in pct), float(s.high[i])))
    return rows


def summary_notes(metric_names: Sequence[str], high: np.ndarray | None) -> list[str]:
    """Footnote lines for the summary's table of outputs: a decoupling above 100 % (the
    largest over the designs in ``high``, per metric) is what products of inertia give, not
    an error: with them the kinetic-energy distribution has negative entries beside the
    dominant one (each mode's column still sums to 100 %; docs/method.md, the modes section)."""
    if high is None:
        return []
    over = [n for n, h in zip(metric_names, high) if "decoupling" in n and np.isfinite(h) and h > 100.0]
    if not over:
        return []
    return [f"Note: {', '.join(over)} above 100 %: with products of inertia the kinetic-energy distribution "
            "has negative entries beside the dominant one (each mode's shares still sum to 100 %), so a dominant "
            "share can exceed 100 %; it is not an error (docs/method.md section 7.2)."]
