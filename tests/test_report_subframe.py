"""The validation report's subframe section (``pms.report.subframe``) on the example
models/transverse_subframe.toml: the section and its figures are written, the rigid-ground
twin derived in code is the hand-written models/transverse_3mount_inclined.toml as ``pms
solve`` solves it, the force into the body carries the whole load at 0 Hz on both models,
the twelve modes split six and six and the powertrain's six go over to the rigid-ground ones
as the bushings stiffen, and every MuJoCo check of the section agrees within its tolerance.

The section is built on a run holding only the cross-check it shows (generic strut, set I),
not the whole report's four configurations: about 25 s of CPU, most of it MuJoCo.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pms.checks.statics import crosscheck
from pms.report import modes as report_modes, subframe as report_subframe, vibration as report_vibration
from pms.report.validation import ModelRun
from pms_analytic.linear.modes import operating_body_modes, operating_modes
from pms_analytic.model import tolerances as tol
from pms_analytic.model.model import Model, on_rigid_ground
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model
from pms_analytic.statics.analysis import analyse
from tests.conftest import run_pms

ROOT = Path(__file__).resolve().parents[1]
SUBFRAME = ROOT / "models" / "transverse_subframe.toml"
HAND_WRITTEN = ROOT / "models" / "transverse_3mount_inclined.toml"  #: the same powertrain on rigid ground, by hand
PNG = b"\x89PNG\r\n\x1a\n"


def _on_the_run(test):
    """Marks a test that takes the ``run`` fixture: it runs MuJoCo (the cross-check, the modes
    and frequency-response checks: about 25 s of CPU for whichever such test comes first)."""
    return pytest.mark.slow(pytest.mark.mujoco(test))


@pytest.fixture(scope="module")
def run() -> ModelRun:
    """The example's run as the report makes it, with only the configuration the section shows."""
    model = read_model(SUBFRAME)
    cc = crosscheck(model, options=Options(strut=report_subframe.CONFIG[0], rotational=report_subframe.CONFIG[1]))
    return ModelRun(SUBFRAME.stem, SUBFRAME, model, "", {report_subframe.CONFIG: cc})


@pytest.fixture(scope="module")
def sr(run) -> report_subframe.SubframeRun:
    return report_subframe.subframe_run(run)


def test_the_example_says_it_is_illustrative():
    model = read_model(SUBFRAME)
    assert "(illustrative)" in model.name
    assert "ILLUSTRATIVE DATA" in SUBFRAME.read_text(encoding="utf-8").splitlines()[0]


@_on_the_run
def test_the_section_and_its_figures_are_written(run, sr, tmp_path):
    lines = report_subframe.subframe_section(run, "6.7")
    (tmp_path / "section.md").write_text("\n".join(lines), encoding="utf-8")
    for name, png in report_subframe.figures(run).items():
        (tmp_path / name).write_bytes(png)
    text = (tmp_path / "section.md").read_text(encoding="utf-8")
    assert text.startswith("### 6.7 On a subframe and on rigid ground")
    assert "illustrative" in text and "**DISAGREE**" not in text and "**SOME DISAGREE**" not in text
    for key in report_subframe.FIGURE_TEXT:
        name = f"{SUBFRAME.stem}_{key}.png"
        assert f"]({name})" in text and (tmp_path / name).read_bytes()[:8] == PNG
    assert report_subframe.failures(run) == []


def test_a_model_without_a_body_has_no_section():
    model = read_model(HAND_WRITTEN)
    bare = ModelRun(HAND_WRITTEN.stem, HAND_WRITTEN, model, "", {})
    assert report_subframe.subframe_section(bare, "1.1") == [] and report_subframe.figures(bare) == {}
    assert report_subframe.failures(bare) == [] and on_rigid_ground(model) is model


@_on_the_run
def test_the_twin_is_the_hand_written_model_as_pms_solve_solves_it(sr):
    twin = sr.twin
    assert not twin.bodies and [m.name for m in twin.mounts] == ["engine", "transmission"]
    assert twin.struts[0].between == ("powertrain", "ground")
    for kinematics, solved in (("paper", sr.twin_paper), ("exact", sr.twin_exact)):
        rc, out, err = run_pms("solve", HAND_WRITTEN, "--kinematics", kinematics, "--format", "json")
        assert rc == 0, err
        cases = {c["name"]: c for c in json.loads(out)["cases"]}
        assert [c.name for c in solved.cases] == list(cases)
        for c in solved.cases:
            ref = cases[c.name]
            assert c.converged and ref["converged"]
            assert np.abs(np.subtract(c.cg_translation_mm, ref["cg"]["translation_mm"])).max() <= 1e-12
            assert np.abs(np.subtract(c.cg_rotation_deg, ref["cg"]["rotation_deg"])).max() <= 1e-12
            mounts = {m["name"]: m for m in ref["mounts"]}
            assert sorted(mounts) == sorted(m.name for m in c.mounts)
            for m in c.mounts:
                assert np.abs(np.subtract(m.deflection_mm, mounts[m.name]["deflection_mm"])).max() <= 1e-12
                assert np.abs(np.subtract(m.force_N, mounts[m.name]["force_N"])).max() <= 1e-9


@_on_the_run
def test_the_subframe_changes_the_statics_where_the_strut_pushes_on_it(sr):
    """Measured: on the subframe the reverse torque moves the CG 1.97 mm further (xp) than on
    rigid ground, a vertical load 0.001 mm: the strut is what loads the subframe."""
    diff = {c.name: np.abs(np.subtract(c.cg_translation_mm, t.cg_translation_mm)).max()
            for c, t in zip(sr.exact.cases, sr.twin_exact.cases)}
    assert 1.5 < diff["reverse_max"] < 2.5 and 0.3 < diff["drive_max"] < 0.6
    assert diff["bump_3g"] < 0.01 and diff["static_1g"] == 0.0
    sag = next(b for b in sr.exact.static.bodies if b.name == "subframe").translation_mm[2]
    assert -0.07 < sag < -0.05  # (28 kg + its share of the powertrain) on 4 x 1200 N/mm


@_on_the_run
def test_mujoco_statics_of_the_subframe_agree_within_the_crosschecks_tolerance(run):
    cc = run.checks[report_subframe.CONFIG]
    assert len(cc.cases) == 9 and all(c.agree is True for c in cc.cases)
    for c in cc.cases:
        for d in (c.settle_vs_exact, c.newton_vs_exact):
            assert max(d.cg_translation_mm, d.mount_deflection_mm) <= tol.CROSSCHECK_MM
            assert max(d.cg_rotation_deg, d.mount_rotation_deg) <= tol.CROSSCHECK_DEG
            assert d.force_N <= tol.CROSSCHECK_N
        assert c.inverse_residual_at_exact <= tol.INVERSE_RESIDUAL
    assert any(m.name == "bush_rear_left" for m in cc.exact_result.cases[0].mounts)  # the bushings are compared


@_on_the_run
def test_the_force_into_the_body_at_0_hz_is_the_load_on_both_models(sr):
    for paths in (*sr.paths, *sr.twin_paths):
        assert paths.balance.max() <= 1e-12
        # the paths (powertrain, subframe or strut) add up to the whole
        np.testing.assert_allclose(paths.force[:, 1:].sum(axis=1), paths.force[:, 0], rtol=0, atol=1e-12)
    for paths in (sr.paths[0], sr.twin_paths[0]):  # the unit vertical force: all of it into the body
        np.testing.assert_allclose(paths.force[0, 0], [0.0, 0.0, 1.0], rtol=0, atol=1e-12)
    assert sr.paths[0].names[1:] == ("from the powertrain", "from subframe")
    assert sr.twin_paths[0].names[1:] == ("from the powertrain", "from strut lower_strut")


@_on_the_run
def test_the_subframe_adds_a_resonance_into_the_body_and_isolates_above_it(sr):
    """Measured under the unit vertical force: the bushings pass a local peak of 5.5e-4 N/N at
    63.8 Hz (the subframe's first mode, 65.9 Hz) where the strut on rigid ground has none, and
    1.6e-6 N/N at 200 Hz against the rigid strut's 1.1e-5."""
    f = sr.frf[0].response.frequencies_Hz
    above = report_subframe.isolation_frequency(sr)
    bushings = np.linalg.norm(np.abs(sr.paths[0].force[:, 2]), axis=1)
    strut = np.linalg.norm(np.abs(sr.twin_paths[0].force[:, 2]), axis=1)
    k = report_subframe.local_peak(f, bushings, above)
    assert k is not None and 55.0 < f[k] < 70.0 and 4e-4 < bushings[k] < 7e-4
    assert report_subframe.local_peak(f, strut, above) is None
    assert bushings[-1] < strut[-1] / 5


@_on_the_run
def test_twelve_modes_six_on_each_body_and_mujoco_has_them(run, sr):
    paper, exact = sr.modes
    for bm in sr.modes:
        assert len(bm.frequencies_Hz) == 12
        assert bm.body.count("powertrain") == 6 and bm.body.count("subframe") == 6
    assert 60.0 < exact.frequencies_Hz[6] < 70.0  # the subframe's lowest (bouncing on its bushings)
    rel = np.abs(np.array(exact.frequencies_Hz)[list(exact.powertrain_modes)] / sr.twin_modes[1].frequencies_Hz - 1)
    assert 1e-3 < rel.max() < 1e-2  # measured 5.8e-3: the subframe lowers the powertrain's modes a little
    check = report_modes.modes_run(run).checked
    assert check.all_agree and check.max_relative <= tol.MODES_REL
    p = check.points[0]
    np.testing.assert_allclose([*p.mujoco_hz, *p.mujoco_strut_hz], exact.frequencies_Hz, rtol=tol.MODES_REL)


def _stiffer_bushings(model: Model, factor: float) -> Model:
    """``model`` with every mount between a [[body]] and the ground ``factor`` times stiffer."""
    bodies = {b.name for b in model.bodies}

    def stiffer(m):
        if m.between[0] not in bodies or m.between[1] != "ground":
            return m
        return replace(m, translational=tuple(law.scaled(1.0, factor) for law in m.translational),
                       rotational=tuple(law.scaled(1.0, factor) for law in m.rotational))

    return replace(model, mounts=tuple(stiffer(m) for m in model.mounts))


def test_stiff_bushings_bring_the_powertrain_modes_to_rigid_ground():
    """Measured (exact kinematics, dead weight): the powertrain's six modes differ from rigid
    ground's by 5.8e-3 relative at most with the example's bushings, 6.0e-4 ten times stiffer
    and 6.1e-6 a thousand times stiffer (as 1 / stiffness)."""
    options = Options(kinematics="exact", method="newton")
    model = read_model(SUBFRAME)
    rigid = np.array(operating_modes(analyse(on_rigid_ground(model), options=options), [None],
                                     dynamic=False)[0].frequencies_Hz)
    worst = {}
    for factor in (1.0, 1e3):
        bm = operating_body_modes(analyse(_stiffer_bushings(model, factor), options=options), [None],
                                  dynamic=False)[0]
        assert len(bm.frequencies_Hz) == 12 and bm.body.count("powertrain") == 6
        f = np.array(bm.frequencies_Hz)[list(bm.powertrain_modes)]
        worst[factor] = float(np.abs(f / rigid - 1.0).max())
    assert worst[1.0] > 1e-3 and worst[1e3] < 1e-5
    assert worst[1e3] < 2e-3 * worst[1.0]


@_on_the_run
def test_every_frequency_response_check_agrees(run, sr):
    vertical = report_vibration.vibration_run(run).check
    assert vertical is not None
    for check in (vertical, sr.moment_check):
        assert len(check.rows) == 3 and check.all_agree
        assert max(r.worst[1] for r in check.rows) <= tol.FRF_REL


def test_the_twin_re_attaches_either_side_of_a_mount_on_the_subframe(tmp_path):
    """A mount with the subframe on its side A (its LCS on the powertrain) goes to the ground
    on that side; the bushings (subframe to ground) go; the twin solves."""
    text = SUBFRAME.read_text(encoding="utf-8").replace(
        'name = "engine"\n', 'name = "engine"\nbetween = ["subframe", "powertrain"]\n', 1)
    (tmp_path / "m.toml").write_text(text, encoding="utf-8")
    twin = on_rigid_ground(read_model(tmp_path / "m.toml"))
    assert [(m.name, m.between) for m in twin.mounts] == [("engine", ("ground", "powertrain")),
                                                          ("transmission", ("powertrain", "ground"))]
    assert twin.requirements == () and "on rigid ground" in twin.name
    solved = analyse(twin, options=Options(kinematics="exact", method="newton"))
    assert solved.static.converged and all(c.converged for c in solved.cases)
