"""``pms animate``: a GIF of a mode and of a load case's MuJoCo history, written in tmp_path."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from pms.cli.main import main
from tests.conftest import PAPER_MODEL, ROOT

LONGITUDINAL = ROOT / "models" / "longitudinal_4mount.toml"


def _frames(path) -> list[np.ndarray]:
    im = Image.open(io.BytesIO(path.read_bytes()))
    assert im.format == "GIF"
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB"), dtype=int))
    return out


def test_animate_a_mode_writes_a_gif_that_moves(tmp_path, capsys):
    out = tmp_path / "mode.gif"
    assert main(["animate", str(PAPER_MODEL), "--mode", "2", "--frames", "12", "-o", str(out)]) == 0
    assert capsys.readouterr().err == ""
    frames = _frames(out)
    assert len(frames) == 12 and frames[0].shape[1] >= 800  # wide enough to read (issue 22)
    assert np.abs(frames[3] - frames[9]).sum() > 0  # a quarter and three quarters of a period: moved apart
    assert out.stat().st_size < 2_000_000


def test_animate_a_load_case_plays_the_mujoco_history(tmp_path, capsys):
    out = tmp_path / "case.gif"
    assert main(["animate", str(LONGITUDINAL), "--case", "drive_max", "--duration", "0.3", "--frames", "8",
                 "-o", str(out)]) == 0
    assert capsys.readouterr().err == ""
    frames = _frames(out)
    assert len(frames) == 8 and np.abs(frames[0] - frames[-1]).sum() > 0


@pytest.mark.parametrize("args, message", [
    (["--mode", "7"], "six modes"),
    (["--mode", "1", "--case", "drive_max"], "not allowed with"),
    (["--case", "nope"], "no load case 'nope'"),
    (["--mode", "1", "--duration", "1"], "--duration goes with --case"),
])
def test_animate_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    assert main(["animate", str(LONGITUDINAL), *args, "-o", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1 and message in err
    assert not (tmp_path / "x.gif").exists()


def test_every_mount_is_named_in_the_frames():
    """The labels drawn beside the points: every connection's name once (a mount on the
    powertrain at its moving point, a strut's body-side mount at its fixed point)."""
    from pms.animation import Layout
    from pms_analytic.model.model import connections
    from pms_analytic.model.reader import read_model

    model = read_model(PAPER_MODEL)
    layout = Layout(model, "generic", "all")
    named = layout.powertrain_names + [n for n in layout.ground_names if n]
    assert sorted(named) == sorted(c.name for c in connections(model, "generic", "all"))
    assert "torque_strut/mount2" in layout.ground_names
