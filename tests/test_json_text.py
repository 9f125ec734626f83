"""``output.json_text``: the text of ``json.dumps(obj, indent=2)``, written faster - on the
values that trip an encoder (non-finite floats, empty containers, non-ASCII, nesting,
non-string keys, bools among ints) and on a whole solved result."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pms_analytic.model.options import Options
from pms_analytic.model.output import json_text, result_dict
from pms_analytic.model.reader import read_model
from pms_analytic.statics.analysis import analyse

ROOT = Path(__file__).parents[1]

EDGES = [
    {}, [], (), {"a": []}, {"a": {}}, 5, -0.0, "s", None, True, 1.5, 1e-300, 1e16,
    [1, 2.5, True, False, None, "x\u00e9\"\n\\"],
    {"a": {"b": [float("nan"), float("inf"), -float("inf"), 1e-300, -0.0]}},
    [[1.0, 2.0], [3, 4.0], (5.0,), [[]], [{}]],
    {"k": [1.0, float("nan")], "t": (1.0, 2.0), "n": [123456789.0, 0.1 + 0.2]},
    {1: 2, "x": [1.0]}, {"z": [{"x": [{"y": [True, 1]}]}]}, [float("nan")], {"inf": float("inf")},
]


@pytest.mark.parametrize("obj", EDGES, ids=[str(i) for i in range(len(EDGES))])
def test_json_text_is_the_text_json_dumps_writes(obj):
    assert json_text(obj) == json.dumps(obj, indent=2)


def test_json_text_of_a_solved_result():
    model = read_model(ROOT / "models" / "shangguan2011.toml")
    d = result_dict(analyse(model, options=Options(kinematics="exact")))
    text = json_text(d)
    assert text == json.dumps(d, indent=2)
    assert json.loads(text) == json.loads(json.dumps(d))
