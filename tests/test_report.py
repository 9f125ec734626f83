"""The validation report: the generator runs, writes every figure, and the committed report
matches a fresh solve number by number (so it cannot go stale silently).

The pieces on one small model (the four-mount one, no strut: its run, its section of the
report against the committed one, its figures) in a folder of its own; the whole ``pms
validate`` of models/ once (slow: minutes of MuJoCo runs and figures).

The one exception: a table row that the report itself labels ill-posed (exact kinematics
with no rotational stiffness at a strut, where the equilibrium is not unique and another
solver or BLAS lands on another one) holds numbers that are not determined; those numbers
are not compared, the rest of such a row (its labels, its verdict) and every other row are.
"""

import re
import shutil
from pathlib import Path

import pytest

from pms.report.validation import FIGURE_TEXT, ILL_POSED, figures, render, run_model
from tests.conftest import run_pms

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "validation" / "report.md"
SMALL = "longitudinal_4mount"  #: the quickest model of models/: four mounts, no strut, no curve files
NUMBER = re.compile(r"^[-+]?\d+(\.\d+)?(e[-+]\d+)?$")
NEGLIGIBLE = 1e-6  #: deviations and residuals below this are noise: any two such values match
NOT_DETERMINED = "<not determined>"  #: what a number in a row labelled ill-posed is compared as
#: at most this share of the report's numbers may sit in rows labelled ill-posed
MAX_UNDETERMINED_SHARE = 0.15


def _row_tokens(line: str) -> list[str]:
    tokens = [t for t in re.split(r"[\s|,()/]+", line) if t]
    if line.lstrip().startswith("|") and ILL_POSED in line:
        return [NOT_DETERMINED if NUMBER.match(t) else t for t in tokens]
    return tokens


def _tokens(text: str) -> list[str]:
    text = re.sub(r"MuJoCo \d+\.\d+\.\d+", "MuJoCo <version>", text)
    return [t for line in text.splitlines() for t in _row_tokens(line)]


def _same(a: str, b: str) -> bool:
    if a == b:
        return True
    if not (NUMBER.match(a) and NUMBER.match(b)):
        return False
    x, y = float(a), float(b)
    if "e" in a or "e" in b:
        return (abs(x) < NEGLIGIBLE and abs(y) < NEGLIGIBLE) or abs(x - y) <= 0.05 * max(abs(x), abs(y))
    decimals = len(a.split(".")[1]) if "." in a else 0
    return abs(x - y) <= 1.5 * 10.0 ** -decimals  # one unit in the last printed digit


def _section(text: str, title: str) -> str:
    """The section of the model titled ``title`` ('## N. title' up to the next '## '), its
    heading numbers as 'N'."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if re.fullmatch(rf"## \d+\. {re.escape(title)}", line))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    return "\n".join(re.sub(r"^(#+) \d+(\.\d+)?", r"\1 N\2", line) for line in lines[start:end])


def _compare(new: str, old: str) -> None:
    new_t, old_t = _tokens(new), _tokens(old)
    assert len(new_t) == len(old_t), "the report's layout changed: run `pms validate` and commit validation/"
    bad = [(i, a, b) for i, (a, b) in enumerate(zip(old_t, new_t)) if not _same(a, b)]
    assert not bad, f"stale numbers in validation/report.md (committed, fresh): {bad[:10]}"


# -- the pieces, on one small model ----------------------------------------------------------

@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The run of the small model (every configuration solved and cross-checked), from a
    folder of its own."""
    folder = tmp_path_factory.mktemp("models")
    shutil.copy(ROOT / "models" / f"{SMALL}.toml", folder)
    return run_model(folder / f"{SMALL}.toml")


def test_the_small_models_section_matches_the_committed_report(small):
    import mujoco

    text = render([small], mujoco.__version__, "models")
    assert text.startswith("# Validation report") and f"`models/{SMALL}.toml`" in text
    _compare(_section(text, small.model.name), _section(COMMITTED.read_text(), small.model.name))


@pytest.mark.slow
def test_every_figure_of_the_small_model_is_drawn_and_committed(small):
    drawn = figures(small)
    assert sorted(drawn) == sorted(f"{SMALL}_{key}.png" for key in FIGURE_TEXT)
    for name, png in drawn.items():
        assert png[:8] == b"\x89PNG\r\n\x1a\n", name
        assert (ROOT / "validation" / name).exists(), f"{name} is not committed"


# -- the whole report, once --------------------------------------------------------------------

@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """``pms validate --out TMP`` from the project folder (the models of models/), as a user
    runs it."""
    out = tmp_path_factory.mktemp("validation")
    rc, stdout, err = run_pms("validate", "--out", out, cwd=ROOT)
    assert rc == 0, err  # every comparison the report makes agrees
    written = sorted(out.iterdir())
    assert stdout == f"wrote {len(written)} files to {out}/\n"
    return out, written


@pytest.mark.slow
def test_every_figure_is_written(fresh):
    out, written = fresh
    models = sorted(p.stem for p in (ROOT / "models").glob("*.toml"))
    for stem in models:
        for key in FIGURE_TEXT:
            png = out / f"{stem}_{key}.png"
            assert png in written and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert (ROOT / "validation" / png.name).exists(), f"{png.name} is not committed"


@pytest.mark.slow
def test_committed_report_matches_a_fresh_solve(fresh):
    out, _ = fresh
    _compare((out / "report.md").read_text(), COMMITTED.read_text())


@pytest.mark.slow
def test_only_a_small_part_of_the_report_is_not_determined(fresh):
    out, _ = fresh
    tokens = _tokens((out / "report.md").read_text())
    numbers = sum(1 for t in tokens if NUMBER.match(t))
    undetermined = tokens.count(NOT_DETERMINED)
    assert 0 < undetermined <= MAX_UNDETERMINED_SHARE * (numbers + undetermined)


def test_comparison_is_strict_enough():
    assert not _same("0.076", "0.078") and _same("0.076", "0.077")
    assert not _same("2.1e-03", "4.0e-03") and _same("2.1e-09", "7.5e-08")
    assert not _same("agree", "DISAGREE")


def test_only_rows_labelled_ill_posed_skip_their_numbers():
    labelled = "| typical1 | ill-posed | yes | yes | 8.4e-14 | 140.084 |"
    assert _row_tokens(labelled) == ["typical1", "ill-posed", "yes", "yes", NOT_DETERMINED, NOT_DETERMINED]
    assert not _same(_row_tokens(labelled)[2], "NO")  # a label in such a row still counts
    plain = "| typical1 | well-posed | yes | yes | 8.4e-14 | 140.084 |"
    assert _row_tokens(plain)[-1] == "140.084"
    prose = "the cross-check marks these cases ill-posed: 140.084 deg"  # not a table row
    assert _row_tokens(prose)[-2] == "140.084"
