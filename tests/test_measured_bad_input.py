"""Bad measured-curve input, run as a user runs pms: one line on stderr naming the model
file, the key (and the CSV file and its line where there is one), exit status 2, no
traceback."""

import pytest

from tests.conftest import run_pms

GOOD = "# rig\ndeflection,force\n-2,-50\n-1,-10\n0,0\n1,8\n3,40\n"

MODEL = """
[powertrain]
mass = 40.0
cg = [0, 0, 0]

[[mount]]
name = "engine"
position = [0, 300, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = CURVE

[[mount]]
name = "other"
position = [0, -300, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = { linear = 100 }

[[mount]]
name = "rear"
position = [400, 0, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = { linear = 100 }

[[load_case]]
name = "up"
force = [0, 0, 100]
"""

KEY = "m.toml: mount 'engine' translational.w"


def pms_solve(tmp_path, curve: str, csv: str | bytes | None = GOOD):
    (tmp_path / "curves").mkdir(exist_ok=True)
    if isinstance(csv, bytes):
        (tmp_path / "curves" / "rig.csv").write_bytes(csv)
    elif csv is not None:
        (tmp_path / "curves" / "rig.csv").write_text(csv)
    (tmp_path / "m.toml").write_text(MODEL.replace("CURVE", curve))
    return run_pms("solve", "m.toml", cwd=tmp_path)  # in the test process, as a user runs it


FILE = '{ file = "curves/rig.csv" }'

CASES = [
    # (id, curve, csv, the parts the one line must hold)
    ("missing file", '{ file = "curves/none.csv" }', GOOD,
     [f"{KEY}.file: curves/none.csv: cannot read the file", "No such file or directory"]),
    ("a folder, not a file", '{ file = "curves" }', GOOD, [f"{KEY}.file: curves: cannot read the file", "Is a directory"]),
    ("a path through a file", '{ file = "m.toml/rig.csv" }', GOOD,
     [f"{KEY}.file: m.toml/rig.csv: cannot read the file", "Not a directory"]),
    ("not text", FILE, b"\xff\xfe\x00\x01\x80", [f"{KEY}.file: curves/rig.csv: not a text file"]),
    ("empty file", FILE, "", [f"{KEY}.file: curves/rig.csv: no data rows"]),
    ("comments and a header only", FILE, "# nothing\nd,f\n", [f"{KEY}.file: curves/rig.csv: no data rows"]),
    ("one point", FILE, "d,f\n0,0\n", [f"{KEY}.file: curves/rig.csv: needs at least two points, found 1 (line 2)"]),
    ("NaN", FILE, "d,f\n-1,-5\n0,nan\n1,5\n", [f"{KEY}.file: curves/rig.csv: line 3: the force 'nan' is not a finite number"]),
    ("a bad number", FILE, "d,f\n-1,-5\n0,0\n1,5O\n", [f"{KEY}.file: curves/rig.csv: line 4: the force '5O' is not a number"]),
    ("too many columns", FILE, "d,f\n-1,-5\n0,0,0\n1,5\n", [f"{KEY}.file: curves/rig.csv: line 3: too many columns"]),
    ("deflections not increasing", FILE, "d,f\n-1,-5\n0,0\n0,1\n1,5\n",
     [f"{KEY}.file: curves/rig.csv: line 4: the deflection 0 repeats line 3", "deflections must increase"]),
    ("decreasing force", FILE, "d,f\n-1,-5\n0,0\n1,5\n2,4\n",
     [f"{KEY}.file: curves/rig.csv: line 5: the force 4 is below 5 (line 4)", "negative stiffness"]),
    ("a zero offset, strict", FILE, "d,f\n-1,-2\n0,3\n1,8\n",
     [f"{KEY}.file: curves/rig.csv: the curve must pass through the origin; it gives 3 at 0", 'zero = "subtract"']),
    ("not spanning the origin", FILE, "d,f\n1,5\n2,9\n",
     [f"{KEY}.file: curves/rig.csv: the points must span the origin (deflection 0): from 1 to 2 mm"]),
    ("a loop without branch", FILE, "d,f\n-1,-6\n0,0\n1,6\n0.5,2\n-1,-4\n",
     [f"{KEY}.file: curves/rig.csv: the deflections rise to 1 (line 4) and then fall", "a loop (a rising and a falling branch)",
      "`branch"]),
    ("unknown interpolation", '{ file = "curves/rig.csv", interpolation = "cubic" }', GOOD,
     [f"{KEY}.interpolation: must be one of 'linear', 'pchip', got 'cubic'"]),
    ("unknown zero", '{ file = "curves/rig.csv", zero = "offset" }', GOOD,
     [f"{KEY}.zero: must be one of 'strict', 'subtract', got 'offset'"]),
    ("unknown branch", '{ file = "curves/rig.csv", branch = "up" }', GOOD,
     [f"{KEY}.branch: must be one of 'rising', 'falling', 'mean', 'loading', 'unloading', got 'up'"]),
    ("branch on inline points that are not a loop", '{ points = [[-1, -5], [0, 0], [1, 5]], branch = "mean" }', None,
     [f"{KEY}.branch: the data is not a loop", "remove it"]),
    ("interpolation on a five-range curve",
     '{ stiffness = [1, 1, 1, 1, 1], tuning = [-2, -1, 1, 2], interpolation = "pchip" }', None,
     [f"{KEY}.interpolation: goes only with `points` or `file`"]),
    ("file beside points", '{ file = "curves/rig.csv", points = [[0, 0], [1, 1]] }', GOOD,
     [f"{KEY}: give exactly one of `stiffness` + `tuning`, `linear`, `points` or `file`"]),
    ("file not a string", "{ file = 3 }", GOOD, [f"{KEY}.file: must be a non-empty string, got 3"]),
]


@pytest.mark.parametrize("curve, csv, parts", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_measured_curve_is_one_clear_line(tmp_path, curve, csv, parts):
    rc, out, err = pms_solve(tmp_path, curve, csv)
    assert rc == 2 and not out
    assert len(err.strip().splitlines()) == 1, err
    for part in parts:
        assert part in err, (part, err)


def test_the_good_file_solves(tmp_path):
    for curve in (FILE, '{ file = "curves/rig.csv", interpolation = "pchip" }',
                  '{ points = [[-1, -6], [0, 0], [1, 6], [0.5, 2], [-1, -4]], branch = "loading" }'):
        rc, out, err = pms_solve(tmp_path, curve)
        assert rc == 0 and "converged" in out and not err, err
