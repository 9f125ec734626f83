"""``pms layout`` as a user runs it: the four views of the layout in PNG or SVG, a load case
displaced with its scale printed, and one-line errors; and the displacement scale's geometry."""

from __future__ import annotations

import re
import struct

import numpy as np
import pytest

from pms.plots import (
    LAYOUT_DRAWN_FRACTION,
    layout_displacements,
    layout_scale,
    layout_size,
)
from pms_analytic.model.model import connections
from pms_analytic.statics.analysis import analyse
from tests.conftest import PAPER_MODEL, run_pms


def pms(*args):
    """Run ``pms`` as a user would (in the test process: ``run_pms`` of tests/conftest.py);
    returns (exit status, stdout, stderr), never a traceback."""
    return run_pms(*args)


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_layout_png_has_the_four_views(tmp_path):
    out = tmp_path / "layout.png"
    code, stdout, err = pms("layout", PAPER_MODEL, "-o", out)
    assert code == 0, err
    assert stdout == "" and f"{out} written" in err
    w, h = png_size(out.read_bytes())
    assert w >= 1600 and h >= 1000  # readable: the four views and the table at 110 dpi


def test_layout_svg_names_every_mount_and_the_axes(tmp_path):
    out = tmp_path / "layout.svg"
    code, _, err = pms("layout", PAPER_MODEL, "-o", out)
    assert code == 0, err
    svg = out.read_text()
    for word in ("engine", "transmission", "torque_strut/mount1", "torque_strut/mount2", "torque_strut",
                 "TRA", "eTRA", "CG", "Xp", "Yp", "Zp", "top view (Xp-Yp)", "side view (Xp-Zp)",
                 "front view (Yp-Zp)", "isometric view", "Xp (mm)", "199.5"):  # 199.5 mm: mount1's xp from the CG
        assert f">{word}<" in svg or word in svg, word
    # the mount table: each mount point's position from the CG in mm, as the model gives it (VCS - CG)
    assert re.search(r">-24\.7<", svg) and re.search(r">343\.4<", svg)  # engine: 1179.3 - 1203.96, 374.5 - 31.09


def test_layout_with_a_case_prints_its_scale(tmp_path):
    out = tmp_path / "case.png"
    code, _, err = pms("layout", PAPER_MODEL, "--case", "typical1", "-o", out)
    assert code == 0, err
    m = re.search(r"load case typical1 drawn ([0-9.e+]+) times enlarged \(largest displacement ([0-9.e+]+) mm\)", err)
    assert m, err
    scale, largest = float(m.group(1)), float(m.group(2))
    # the scale draws the largest displacement as LAYOUT_DRAWN_FRACTION of the layout's size (the farthest
    # mount point or strut end from the CG: mount2 of the strut, |(366.5, -32.0, -190.0)| mm)
    size_mm = float(np.linalg.norm([1570.5 - 1203.96, -0.9 - 31.09, 183.2 - 373.2]))
    assert scale * largest == pytest.approx(LAYOUT_DRAWN_FRACTION * size_mm, rel=2e-3)  # printed to 3 digits
    # and it is at least the CG's own displacement in that case (pms solve's)
    res = analyse(__import__("pms_analytic.model.reader", fromlist=["read_model"]).read_model(PAPER_MODEL),
                  ["typical1"])
    assert largest >= np.linalg.norm(res.case("typical1").cg_translation_mm) * 0.999
    png_size(out.read_bytes())


@pytest.mark.parametrize("args, said", [
    (["-o", "{tmp}/x.pdf"], "must end in .png or .svg"),
    (["--case", "nope", "-o", "{tmp}/x.png"], "no load case 'nope'"),
    (["-o", str(PAPER_MODEL)], "end in .png or .svg"),
])
def test_layout_bad_input_is_one_line(tmp_path, args, said):
    before = PAPER_MODEL.read_bytes()
    code, stdout, err = pms("layout", PAPER_MODEL, *[a.format(tmp=tmp_path) for a in args])
    assert code == 2 and stdout == ""
    assert len(err.strip().splitlines()) == 1 and said in err, err
    assert PAPER_MODEL.read_bytes() == before
    assert not list(tmp_path.iterdir())


def test_layout_refuses_to_overwrite_the_model(tmp_path):
    model = tmp_path / "m.svg"  # a model file whose name ends in .svg, named as the output too
    model.write_bytes(PAPER_MODEL.read_bytes())
    code, _, err = pms("layout", model, "-o", model)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert model.read_bytes() == PAPER_MODEL.read_bytes()


def test_displacements_of_a_translation_and_a_rotation(paper_model):
    conns = connections(paper_model)
    cg = paper_model.powertrain.cg
    struts = [(s.name, s.mount1.position - cg, s.mount2.position - cg) for s in paper_model.struts]
    poses = np.zeros((2, 6))
    poses[0, :3] = [3e-3, -4e-3, 0.0]  # 5 mm, every powertrain point alike; the strut at rest
    assert layout_displacements(conns, struts, poses) == pytest.approx(5e-3, rel=1e-12)
    assert layout_scale(conns, struts, poses) == pytest.approx(LAYOUT_DRAWN_FRACTION * layout_size(conns, struts)
                                                                / 5e-3)
    poses[:] = 0.0
    poses[1, 3:] = [0.0, 0.0, 1e-3]  # the strut turns 1 mrad about Zp about its centre: its ends move L/2 mrad
    length = np.linalg.norm(struts[0][2] - struts[0][1])
    half_xy = 0.5 * np.linalg.norm((struts[0][2] - struts[0][1])[:2])
    assert layout_displacements(conns, struts, poses) == pytest.approx(half_xy * 2 * np.sin(0.5e-3), rel=1e-9)
    assert half_xy <= 0.5 * length
    assert layout_scale(conns, struts, np.zeros((2, 6))) == 1.0  # nothing moves: drawn as is


def test_mode_shapes_name_the_mounts_and_draw_the_struts(paper_model):
    """``pms modes --plot``'s figure: the same shapes with the mounts named and the strut
    drawn are a different picture (the names and the strut are there), of the same size."""
    from pms.plots import mode_shapes

    cg = paper_model.powertrain.cg
    conns = [c for c in connections(paper_model) if c.body_a == 0]
    mounts = np.array([c.position for c in conns])
    shapes = np.eye(6)[None] * 1e-3
    freq = np.arange(1.0, 7.0)[None]
    plain = mode_shapes(["static"], mounts, shapes, freq, "t")
    named = mode_shapes(["static"], mounts, shapes, freq, "t", names=[c.name for c in conns],
                        struts=[(s.name, s.mount1.position - cg, s.mount2.position - cg) for s in paper_model.struts])
    assert png_size(plain) == png_size(named) and plain != named


def test_frf_rpm_of_an_engine_excitation_plots_newtons_against_rpm(paper_model, monkeypatch):
    """``pms frf --inline4 ... --rpm ... --plot``: the forces themselves (N) against engine
    speed, the modes at 60 f / order; a unit load stays a transmissibility against Hz."""
    from pms import plots
    from pms.cli.excitation import excitation_from
    from pms.cli.formats.frf import plot_png
    from pms.cli.main import build_parser
    from pms_analytic.linear.frf_run import run_frf, transmissibility

    args = build_parser("frf").parse_args(["frf", str(PAPER_MODEL), "--inline4", "0.45", "40", "140", "--rpm",
                                           "1000:6000:500"])
    real = plot_png(run_frf(analyse(paper_model, []), None, excitation_from(args, paper_model, print)))
    png_size(real)  # the order-track figure draws
    seen = {}

    def capture(frequencies, ratios, names, modes_hz, unit, title, **kw):
        seen.update(f=frequencies, values=ratios, unit=unit, **kw)
        return b""

    monkeypatch.setattr(plots, "transmissibility", capture)
    system = analyse(paper_model, [])

    def fail(msg):
        raise AssertionError(msg)

    for argv in (["--inline4", "0.45", "40", "140", "--rpm", "1000:6000:500"],
                 ["--force", "0", "0", "1", "--frequencies", "1:40:1"]):
        args = build_parser("frf").parse_args(["frf", str(PAPER_MODEL), *argv])
        run = run_frf(system, None, excitation_from(args, paper_model, fail))
        plot_png(run)
        if argv[0] == "--inline4":
            assert seen["unit"] == "N" and not seen["per_unit"] and seen["order"] == 2.0
            assert np.array_equal(seen["speeds_rpm"], np.arange(1000.0, 6001.0, 500.0))
            assert np.allclose(seen["values"], np.abs(run.response.transmitted[:, :, :3]), rtol=0, atol=0)
            assert np.allclose(seen["f"], seen["speeds_rpm"] * 2 / 60)
        else:
            assert seen["unit"] == "N/N" and seen["per_unit"] and seen["speeds_rpm"] is None
            assert np.allclose(seen["values"], transmissibility(run))
