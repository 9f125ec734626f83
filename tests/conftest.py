"""Shared fixtures: the paper's model, read once, from the project's own copy."""

from pathlib import Path

import pytest

from pms_analytic.reader import read_model

ROOT = Path(__file__).resolve().parents[1]
PAPER_MODEL = ROOT / "models" / "shangguan2011.toml"


@pytest.fixture(scope="session")
def paper_model():
    return read_model(PAPER_MODEL)
