"""The validation report: the generator runs, writes every figure, and the committed report
matches a fresh solve number by number (so it cannot go stale silently).

The one exception: a table row that the report itself labels ill-posed (exact kinematics
with no rotational stiffness at a strut, where the equilibrium is not unique and another
solver or BLAS lands on another one) holds numbers that are not determined; those numbers
are not compared, the rest of such a row (its labels, its verdict) and every other row are.
"""

import re
from pathlib import Path

import pytest

from pms.report.validation import FIGURE_TEXT, ILL_POSED, generate

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "validation" / "report.md"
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


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    written = generate(ROOT / "models", out)
    return out, written


def test_every_figure_is_written(fresh):
    out, written = fresh
    models = sorted(p.stem for p in (ROOT / "models").glob("*.toml"))
    for stem in models:
        for key in FIGURE_TEXT:
            png = out / f"{stem}_{key}.png"
            assert png in written and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert (ROOT / "validation" / png.name).exists(), f"{png.name} is not committed"


def test_committed_report_matches_a_fresh_solve(fresh):
    out, _ = fresh
    new = _tokens((out / "report.md").read_text())
    old = _tokens(COMMITTED.read_text())
    assert len(new) == len(old), "the report's layout changed: run `pms validate` and commit validation/"
    bad = [(i, a, b) for i, (a, b) in enumerate(zip(old, new)) if not _same(a, b)]
    assert not bad, f"stale numbers in validation/report.md (committed, fresh): {bad[:10]}"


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
