"""The modes of every body with a mass (``pms modes`` on a model with a subframe or a strut
with a mass): ``body_modes_lines`` (text tables) and ``body_modes_dict`` (JSON)."""

from __future__ import annotations

from typing import Any

from pms_analytic.linear.modes import COORDINATES, BodyModes
from pms_analytic.model.output import num, text_table

__all__ = ["body_modes_dict", "body_modes_lines"]


def _massive(b: BodyModes) -> list[int]:
    """Indices of the bodies that take kinetic energy in some mode (the massless struts do not)."""
    return [i for i in range(len(b.bodies)) if b.body_share_percent[i].max() > 0.0]


def body_modes_lines(points: list[BodyModes], notes: list[str]) -> list[str]:
    """Per operating point: every mode of the bodies with a mass, the body it lives on, each
    body's share of its kinetic energy (%), and the KED per coordinate of each body; then the
    notes (the massless struts' difference)."""
    lines: list[str] = []
    for b in points:
        heavy = _massive(b)
        pt = set(b.powertrain_modes)
        lines += [f"Every mode at {b.name}: the bodies with a mass together ({', '.join(b.bodies[i] for i in heavy)}); "
                  "'*' marks the six reported as the powertrain's; kinetic energy share per body (%)"]
        lines += text_table(["mode", "f (Hz)", "lives on", *(b.bodies[i] for i in heavy)],
                            [[f"{j + 1}{'*' if j in pt else ''}", num(f, 3), b.body[j],
                              *(num(b.body_share_percent[i, j], 1) for i in heavy)]
                             for j, f in enumerate(b.frequencies_Hz)])
        for i in heavy[1:]:
            lines += ["", f"Kinetic energy distribution of {b.bodies[i]} (% of each mode's whole kinetic energy; "
                          "rows its coordinates at its reference point, columns the modes)"]
            lines += text_table(["", *(str(j + 1) for j in range(len(b.frequencies_Hz)))],
                                [[c, *(num(v, 1) for v in b.ked_percent[6 * i + k])] for k, c in enumerate(COORDINATES)])
        lines.append("")
    lines += [f"warning: {n}" for n in notes]
    return lines


def body_modes_dict(points: list[BodyModes], notes: list[str]) -> dict[str, Any]:
    """The JSON form: per operating point every mode, its body and the energy shares."""
    return {"body_modes": [{"name": b.name, "bodies": list(b.bodies), "frequencies_Hz": list(b.frequencies_Hz),
                            "lives_on": list(b.body), "body_share_percent": b.body_share_percent.tolist(),
                            "ked_percent": b.ked_percent.tolist(), "powertrain_modes": list(b.powertrain_modes)}
                           for b in points],
            "strut_mass_warnings": list(notes)}
