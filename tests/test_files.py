"""Outputs are written whole or not at all: an interrupted write leaves the old file (or no
file) and no temporary behind."""

import os

import pytest

from pms import files
from pms.cli import main

from .conftest import PAPER_MODEL


def test_interrupted_write_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "report.md"
    target.write_text("old")

    def interrupted(src, dst):
        raise KeyboardInterrupt  # as if the run was stopped between write and rename

    monkeypatch.setattr(files.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        files.atomic_write(target, "new " * 100000)
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["report.md"]


def test_failure_while_writing_leaves_nothing(tmp_path):

    target = tmp_path / "out.csv"
    with pytest.raises(TypeError):
        files.atomic_write(target, 12345)  # not text or bytes: fails inside the write
    assert os.listdir(tmp_path) == []


def test_written_file_has_the_usual_mode(tmp_path):
    target = tmp_path / "m.xml"
    files.atomic_write(target, b"<mujoco/>")
    assert target.read_bytes() == b"<mujoco/>"
    assert (target.stat().st_mode & 0o777) == (0o666 & ~files._umask())


def test_cli_writes_no_file_for_a_bad_model(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[powertrain]\nmass = -1\ncg = [0, 0, 0]\n")
    out = tmp_path / "result.json"
    assert main(["solve", str(bad), "--format", "json", "-o", str(out)]) == 2
    assert not out.exists()
    assert main(["mjcf", str(bad), "-o", str(tmp_path / "m.xml")]) == 2
    assert not (tmp_path / "m.xml").exists()


def test_cli_output_file_is_complete(tmp_path):
    out = tmp_path / "result.csv"
    assert main(["solve", str(PAPER_MODEL), "--format", "csv", "-o", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 1 + 6 * 4 and lines[0].startswith("case,converged")
