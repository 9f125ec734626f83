"""``pms modes`` as a user runs it (a subprocess): the text, JSON and CSV forms, the operating
points, the exit status and one-line errors, never a traceback."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from tests.conftest import PAPER_MODEL, run_pms
from tests.test_modes import EXAMPLES, INERTIA, MASS, four_mounts, model_text

PAPER_TEXT = PAPER_MODEL.read_text()
#: docs/method.md section 7.2, measured on the example (assumed inertia) at the dead weight
PAPER_HZ = {"paper": ["5.262", "7.500", "8.862", "11.085", "13.853", "14.313"],
            "exact": ["5.273", "7.504", "8.863", "11.140", "13.890", "14.358"]}

TOP_KEYS = {"model", "options", "operating_points",
            # beyond the brief's list, pinned as built: the file, whether dynamic_factor was
            # applied, and how the struts are treated
            "source", "dynamic_factor_applied", "struts",
            # per operating point, each mount direction's strain-energy share and deflection per mode
            "mode_energy"}
POINT_KEYS = {"name", "stable", "frequencies_Hz", "ked_percent", "modes",
              "eigenvalue_imaginary_part"}  # the last: beyond the brief's list, as built
MODE_KEYS = {"frequency_Hz", "shape", "dominant", "decoupling_percent"}
TRA_KEYS = {"crank_axis", "direction", "etra_direction", "angle_deg", "roll_share_percent"}


def pms(*args, cwd=None):
    """Run ``pms`` as a user would (in the test process: ``run_pms`` of tests/conftest.py);
    returns (exit status, stdout, stderr), never a traceback."""
    return run_pms(*args, cwd=cwd)


def write(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_text_shows_the_frequencies_of_the_spec(kinematics):
    rc, out, err = pms("modes", PAPER_MODEL, "--kinematics", kinematics)
    assert rc == 0, err
    assert out.index("Operating point static: stable") < out.index("Kinetic energy distribution")
    table = out[out.index("Operating point static"):out.index("Kinetic energy distribution")].splitlines()[3:9]
    assert [row.split()[1] for row in table] == PAPER_HZ[kinematics]
    assert [row.split()[0] for row in table] == ["1", "2", "3", "4", "5", "6"]
    assert "Torque roll axis" in out and f"kinematics {kinematics}" in out


def test_json_has_the_documented_keys_and_static_first():
    rc, out, err = pms("modes", PAPER_MODEL, "--format", "json", "--case", "large_torque", "--case", "typical1")
    assert rc == 0, err
    data = json.loads(out)
    assert set(data) == TOP_KEYS
    assert data["options"]["kinematics"] == "paper" and data["dynamic_factor_applied"] is False
    points = data["operating_points"]
    assert [p["name"] for p in points] == ["static", "large_torque", "typical1"]
    for p in points:
        assert set(p) == POINT_KEYS | {"tra"}
        assert p["stable"] is True
        f = p["frequencies_Hz"]
        assert len(f) == 6 and f == sorted(f) and f[0] > 0
        E = np.array(p["ked_percent"])
        assert E.shape == (6, 6) and np.abs(E.sum(axis=0) - 100).max() < 1e-7
        assert len(p["modes"]) == 6
        for j, m in enumerate(p["modes"]):
            assert set(m) == MODE_KEYS and set(m["shape"]) == {"translation_mm", "rotation_deg"}
            assert m["frequency_Hz"] == f[j]
            shape = np.array(m["shape"]["translation_mm"] + m["shape"]["rotation_deg"])
            assert shape.shape == (6,) and np.abs(shape).max() == 1.0
            assert m["decoupling_percent"] == E[:, j].max()
            assert m["dominant"] == ["x", "y", "z", "rx", "ry", "rz"][int(E[:, j].argmax())]
        t = p["tra"]
        assert set(t) == TRA_KEYS
        assert t["crank_axis"] == [0.0, 1.0, 0.0]  # the file's crank_axis, normalised
        assert len(t["roll_share_percent"]) == 6 and 0.0 <= t["angle_deg"] <= 90.0
        assert abs(np.linalg.norm(t["direction"]) - 1) < 1e-12 and abs(np.linalg.norm(t["etra_direction"]) - 1) < 1e-12
    # the static point is the same whatever cases come with it
    rc, out, _ = pms("modes", PAPER_MODEL, "--format", "json", "--static")
    alone = json.loads(out)["operating_points"]
    assert rc == 0 and len(alone) == 1 and alone[0] == points[0]
    # a loaded point is another operating point: other frequencies
    assert points[1]["frequencies_Hz"] != points[0]["frequencies_Hz"]


def test_without_a_crank_axis_there_is_no_tra(tmp_path):
    text = "".join(line for line in PAPER_TEXT.splitlines(keepends=True) if not line.startswith("crank_axis"))
    assert text != PAPER_TEXT
    rc, out, err = pms("modes", write(tmp_path, text), "--format", "json")
    assert rc == 0, err
    assert "tra" not in json.loads(out)["operating_points"][0]
    rc, out, _ = pms("modes", tmp_path / "m.toml")
    assert rc == 0 and "Torque roll axis" not in out
    rc, out, _ = pms("modes", tmp_path / "m.toml", "--format", "csv")
    assert rc == 0 and all(row["tra_roll_share_percent"] == "" for row in csv.DictReader(io.StringIO(out)))


def test_csv_is_one_row_per_point_and_mode_and_agrees_with_json():
    args = ("modes", PAPER_MODEL, "--case", "typical1", "--kinematics", "exact")
    rc, out, err = pms(*args, "--format", "csv")
    assert rc == 0, err
    rows = list(csv.DictReader(io.StringIO(out)))
    assert list(rows[0]) == ["operating_point", "stable", "mode", "frequency_Hz", "dominant", "decoupling_percent",
                             "x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg",
                             "ked_x_percent", "ked_y_percent", "ked_z_percent", "ked_rx_percent", "ked_ry_percent",
                             "ked_rz_percent", "tra_roll_share_percent"]
    assert [(r["operating_point"], r["mode"]) for r in rows] == \
        [(p, str(j)) for p in ("static", "typical1") for j in range(1, 7)]
    points = json.loads(pms(*args, "--format", "json")[1])["operating_points"]
    for r in rows:
        p = points[["static", "typical1"].index(r["operating_point"])]
        j = int(r["mode"]) - 1
        assert float(r["frequency_Hz"]) == p["frequencies_Hz"][j]
        assert [float(r[f"ked_{c}_percent"]) for c in ("x", "y", "z", "rx", "ry", "rz")] == \
            [p["ked_percent"][i][j] for i in range(6)]
        assert float(r["tra_roll_share_percent"]) == p["tra"]["roll_share_percent"][j]
        assert r["stable"] == "true" and r["dominant"] == p["modes"][j]["dominant"]


def test_output_file(tmp_path):
    rc, out, err = pms("modes", PAPER_MODEL, "--format", "json", "-o", tmp_path / "modes.json")
    assert rc == 0, err
    assert json.loads((tmp_path / "modes.json").read_text())["operating_points"][0]["name"] == "static"


def test_a_model_without_inertia_exits_2_naming_the_key(tmp_path):
    text = "".join(line for line in PAPER_TEXT.splitlines(keepends=True)
                   if not line.startswith(("inertia", "inertia_assumed")))
    for fmt in ("text", "json", "csv"):
        rc, out, err = pms("modes", write(tmp_path, text), "--format", fmt)
        assert rc == 2 and out == ""
        assert len(err.strip().splitlines()) == 1 and "powertrain.inertia" in err


def test_an_unknown_case_exits_2_in_one_line():
    rc, out, err = pms("modes", PAPER_MODEL, "--case", "no_such_case")
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "no_such_case" in err and "typical1" in err


def test_an_unstable_point_is_reported_with_status_0(tmp_path):
    # the inverted pendulum of tests/test_modes.py: mounts 400 mm below the CG, +-15 mm apart
    path = write(tmp_path, model_text(four_mounts(400.0, b_mm=15.0), mass=MASS, inertia=INERTIA))
    rc, out, err = pms("modes", path, "--kinematics", "exact")
    assert rc == 0, err
    assert "Operating point static: UNSTABLE" in out
    rc, out, _ = pms("modes", path, "--kinematics", "exact", "--format", "json")
    p = json.loads(out)["operating_points"][0]
    assert rc == 0 and p["stable"] is False and p["frequencies_Hz"][0] < 0
    rc, out, _ = pms("modes", path, "--format", "json")  # paper kinematics: no geometric stiffness
    assert rc == 0 and json.loads(out)["operating_points"][0]["stable"] is True


def test_no_dynamic_ignores_the_dynamic_factor(tmp_path):
    dyn = "{ translational = 1.3, rotational = 1.3 }"
    path = write(tmp_path, model_text(four_mounts(dynamic=dyn), mass=MASS, inertia=INERTIA))
    plain = write(tmp_path, model_text(four_mounts(), mass=MASS, inertia=INERTIA), "plain.toml")
    runs = {}
    for name, args in (("dyn", (path,)), ("off", (path, "--no-dynamic")), ("plain", (plain,))):
        rc, out, err = pms("modes", *args, "--format", "json")
        assert rc == 0, err
        runs[name] = json.loads(out)
    f = {k: np.array(v["operating_points"][0]["frequencies_Hz"]) for k, v in runs.items()}
    assert runs["dyn"]["dynamic_factor_applied"] is True and runs["off"]["dynamic_factor_applied"] is False
    assert np.abs(f["off"] / f["plain"] - 1).max() < 1e-9
    assert np.abs(f["dyn"] / f["plain"] / np.sqrt(1.3) - 1).max() < 1e-9
    rc, out, _ = pms("modes", path)
    assert rc == 0 and "times the mounts' dynamic_factor" in out


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_the_crank_axis_does_not_enter_the_statics(path, tmp_path):
    text = path.read_text()
    if "crank_axis" not in text:
        pytest.skip("no crank_axis in this model")
    (tmp_path / "with").mkdir()
    (tmp_path / "without").mkdir()
    (tmp_path / "with" / "m.toml").write_text(text)
    for d in ("with", "without"):  # a model's CSV files are read relative to it
        (tmp_path / d / "curves").symlink_to(path.parent / "curves")
    (tmp_path / "without" / "m.toml").write_text(
        "".join(line for line in text.splitlines(keepends=True) if not line.startswith("crank_axis")))
    for kinematics in ("paper", "exact"):
        out = [pms("solve", "m.toml", "--format", "json", "--kinematics", kinematics, cwd=tmp_path / d)
               for d in ("with", "without")]
        assert out[0][0] == out[1][0] == 0, out[0][2]
        assert out[0][1] == out[1][1]
