"""The terminal side of the commands that run for a while: warnings as one line each
(``warnings_to``), a one-line progress display (``Progress``) and the summary lines of ``pms
simulate`` (``history_line``, ``settle_line``)."""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from typing import TextIO


@contextlib.contextmanager
def warnings_to(stream: TextIO) -> Iterator[None]:
    """Print every warning raised in the block at once as one line 'warning: ...'."""
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = lambda message, *_a, **_k: print(f"warning: {message}", file=stream)
        yield


class Progress:
    """A one-line progress display on a terminal stream (\\r updates, a newline at the end)."""

    def __init__(self, stream: TextIO, dt: float):
        self.stream, self.dt, self.shown = stream, dt, False

    def __call__(self, done: int, total: int) -> None:
        """Show ``done`` of ``total`` steps."""
        self.stream.write(f"\rsimulate: {100 * done / total:5.1f} %  t = {done * self.dt:.3f} of "
                          f"{total * self.dt:.3f} s")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """End the progress line."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False


def settle_line(check) -> str:
    """One stderr line: settled true/false and the distance from MuJoCo's static answer."""
    if not check.static_converged:
        return f"settled: false (MuJoCo's static solve did not converge: {check.message})"
    return (f"settled: {'true' if check.settled else 'false'}: final state {check.distance_mm:.3g} mm, "
            f"{check.distance_deg:.3g} deg from MuJoCo's static answer (newton_static; tolerance "
            f"{check.tolerance_mm:g} mm, {check.tolerance_deg:g} deg)")


def history_line(path: object, hist) -> str:
    """One stderr line: what ``pms simulate`` wrote to ``path`` (a ``pms_mujoco.dynamics.TimeHistory``): its
    samples and steps, the wall time and the final CG pose (mm, deg)."""
    return (f"{path}: {len(hist.t)} samples, {hist.steps} steps of {hist.dt:.3g} s ({hist.duration_s:.3g} s, "
            f"ramp {hist.ramp_s:g} s) in {hist.wall_s:.2f} s wall; "
            f"final CG {', '.join(f'{x:.4f}' for x in hist.cg_mm[-1])} mm, "
            f"{', '.join(f'{x:.4f}' for x in hist.cg_deg[-1])} deg")
