"""``pms view`` as a user runs it, and the page checked in a real browser: headless Chromium
loads the file (offline, from disk), the test fails on any JavaScript error (the console as
Chromium logs it, and the errors the page itself caught), checks what the browser drew (one
trace per mount in the layout, one group of frames per mode) and that a screenshot of the 3-D
layout is not blank.  Skipped, with the reason, where Chromium is not installed or cannot
start (.ci/run installs Debian's package)."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import PAPER_MODEL

BROWSER = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
FLAGS = ["--headless", "--no-sandbox", "--disable-dev-shm-usage", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--hide-scrollbars", "--no-first-run", "--allow-file-access-from-files",
         "--enable-logging=stderr", "--v=0", "--virtual-time-budget=30000"]


def pms(*args):
    """Run ``pms`` as a user would; returns (exit status, stdout, stderr)."""
    p = subprocess.run([sys.executable, "-m", "pms.cli.main", *map(str, args)], check=False, capture_output=True, text=True,
                       timeout=600)
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout, p.stderr
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("view") / "paper.html"
    code, stdout, err = pms("view", PAPER_MODEL, "-o", out)
    assert code == 0 and stdout == "", err
    assert re.search(r"pms view: .* written \([0-9.]+ MB: 4 mounts, 6 load cases, 6 modes\)", err), err
    return out


def browser(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    if BROWSER is None:
        pytest.skip("no Chromium here (apt-get install chromium; .ci/run does)")
    p = subprocess.run([BROWSER, *FLAGS, *args], check=False, capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0 and not p.stdout:
        pytest.skip(f"Chromium cannot run here: {p.stderr.strip().splitlines()[-1:]}")
    return p


def console_errors(stderr: str) -> list[str]:
    """The JavaScript errors Chromium logged (uncaught exceptions, console.error)."""
    return [line for line in stderr.splitlines() if "CONSOLE" in line and
            re.search(r"Uncaught|Error|error", line.split("CONSOLE", 1)[1])]


def test_the_page_is_self_contained(page):
    text = page.read_text()
    assert not re.search(r"<script[^>]+src=", text)  # no script fetched from anywhere: plotly is inline
    assert not re.search(r"<link[^>]+href=\"?https?:", text)
    assert "Plotly" in text and len(text) > 3_000_000  # plotly.js itself, embedded
    for table in ("pms-preloads", "pms-load-cases", "pms-modes-table"):
        assert f'id="{table}"' in text
    assert text.count("<tr>") >= 1 + 4 + 1 + 6 + 1 + 7 * 6  # headers and rows of the three tables


def test_the_browser_draws_every_mount_and_mode_without_an_error(page):
    p = browser("--dump-dom", page.as_uri())
    assert console_errors(p.stderr) == [], console_errors(p.stderr)
    m = re.search(r'<pre id="pms-check">(.*?)</pre>', p.stdout, re.DOTALL)
    assert m and m.group(1).strip(), "the page's check did not run (JavaScript did not finish)"
    report = json.loads(html.unescape(m.group(1)))
    assert report["errors"] == []
    figs = report["figures"]
    assert set(figs) == {"pms-layout", "pms-cases", "pms-modes", "pms-curves", "pms-frf"}
    mounts = [t["name"] for t in figs["pms-layout"]["traces"] if t["meta"] == "mount"]
    assert mounts == ["engine", "transmission", "torque_strut/mount1", "torque_strut/mount2"]  # one trace each
    assert {t["name"] for t in figs["pms-layout"]["traces"]} >= {"CG", "TRA", "eTRA", "strut torque_strut"}
    frames = figs["pms-modes"]["frames"]
    by_mode = {}
    for name in frames:
        by_mode.setdefault(int(re.match(r"mode (\d) ", name).group(1)), []).append(name)
    assert sorted(by_mode) == [1, 2, 3, 4, 5, 6] and {len(v) for v in by_mode.values()} == {16}
    # the frequencies in the frame names are the dead weight's (docs/method.md 7.2, paper kinematics, no dynamic factor)
    assert [re.search(r"\(([0-9.]+) Hz\)", v[0]).group(1) for _, v in sorted(by_mode.items())] == \
        ["5.26", "7.50", "8.86", "11.08", "13.85", "14.31"]  # 11.0849 Hz
    displaced = [t["name"] for t in figs["pms-cases"]["traces"] if t["meta"] == "displaced"]
    assert len(displaced) == 6  # one per load case
    assert figs["pms-layout"]["gl"]  # drawn in WebGL


def test_a_screenshot_shows_the_3d_layout(page, tmp_path):
    from PIL import Image

    shot = tmp_path / "shot.png"
    browser(f"--screenshot={shot}", "--window-size=1280,900", page.as_uri())
    assert shot.exists(), "Chromium wrote no screenshot"
    img = np.asarray(Image.open(shot).convert("RGB"), float)
    assert img.shape[:2] == (900, 1280)
    plot = img[230:880, 150:1000]  # the layout's 3-D scene (WebGL), below its title and left of its legend
    grey = plot.mean(axis=2)
    assert grey.std() > 8.0  # not one flat colour
    colours = {tuple(c) for c in plot[::4, ::4].reshape(-1, 3).astype(int).tolist()}
    assert len(colours) > 50  # lines in several colours, antialiased: a drawn scene, not a blank canvas
    red = (plot[..., 0] > 150) & (plot[..., 1] < 100) & (plot[..., 2] < 100)
    blue = (plot[..., 2] > 150) & (plot[..., 0] < 100)
    assert red.sum() > 30 and blue.sum() > 30  # the Xp (red) and Zp (blue) axes and the mount frames are there


def test_view_bad_input_is_one_line(tmp_path):
    code, out, err = pms("view", PAPER_MODEL, "-o", tmp_path / "x.png")
    assert code == 2 and out == "" and "must end in .html" in err and len(err.strip().splitlines()) == 1
    code, out, err = pms("view", PAPER_MODEL, "--case", "nope", "-o", tmp_path / "x.html")
    assert code == 2 and "no load case 'nope'" in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_a_model_without_inertia_has_no_modes_on_its_page(tmp_path):
    model = tmp_path / "m.toml"
    model.write_text("\n".join(line for line in PAPER_MODEL.read_text().splitlines()
                               if not line.startswith(("inertia", "crank_axis"))) + "\n")
    out = tmp_path / "m.html"
    code, _, err = pms("view", model, "-o", out)
    assert code == 0 and "4 mounts, 6 load cases, 0 modes" in err, err
    text = out.read_text()
    assert 'id="pms-layout"' in text and 'id="pms-cases"' in text and 'id="pms-curves"' in text
    assert 'id="pms-modes"' not in text and 'id="pms-frf"' not in text and "no powertrain.inertia" in text


XVFB = shutil.which("Xvfb")


@pytest.fixture()
def display():
    """A virtual X display (Xvfb, started and stopped here), or a skip with the reason."""
    if XVFB is None:
        pytest.skip("no Xvfb here (apt-get install xvfb): MuJoCo's viewer needs a display")
    import os

    read, write = os.pipe()
    server = subprocess.Popen([XVFB, "-displayfd", str(write), "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                              pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as f:
        number = f.readline().strip()
    if not number:
        server.kill()
        pytest.skip("Xvfb did not start")
    yield f":{number}"
    server.terminate()
    server.wait(timeout=30)


def test_mujoco_viewer_shows_the_live_forces(display, tmp_path):
    """``pms view --mujoco``: MuJoCo's viewer opens on the model with the mount callback and
    the case's load, draws (a screenshot of the display is not blank and shows the overlay's
    white text on its dark panel), and ends after --duration with every mount's force."""
    import os
    import time

    from PIL import Image, ImageGrab

    p = subprocess.Popen([sys.executable, "-m", "pms.cli.main", "view", str(PAPER_MODEL), "--mujoco", "--case",
                          "typical1", "--duration", "0.3"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env={**os.environ, "DISPLAY": display})
    shot = None
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and p.poll() is None:
        time.sleep(2.0)
        img = np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB"), float)
        if img.std() > 20 and (img > 240).all(axis=2).sum() > 200:  # the window drawn, the overlay's text on it
            shot = img
            break
    out, err = p.communicate(timeout=600)
    assert p.returncode == 0 and out == "" and "Traceback" not in err, err
    assert shot is not None, "the viewer never drew a window with text on the display"
    Image.fromarray(shot.astype(np.uint8)).save(tmp_path / "viewer.png")  # kept for a look when it fails
    lines = err.splitlines()
    assert re.match(r"pms view --mujoco: \d+ frames, 0\.3\d s simulated", lines[0]), err
    forces = {line.split(":")[0].strip(): [float(v) for v in line.split(":")[1].split()] for line in lines[1:]}
    assert list(forces) == ["engine", "transmission", "torque_strut/mount1", "torque_strut/mount2"]
    assert all(np.isfinite(v).all() and len(v) == 3 for v in forces.values())
    # 0.3 s after a 0.2 s ramp the lateral load (1954.5 N along Yp) is carried by the mounts: their lateral
    # reactions on the powertrain are against it, within the transient
    lateral = sum(forces[n][1] for n in ("engine", "transmission", "torque_strut/mount1"))
    assert -2.0 * 1954.5 < lateral < -0.3 * 1954.5


def test_mujoco_viewer_without_a_display_is_one_line():
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, "-m", "pms.cli.main", "view", str(PAPER_MODEL), "--mujoco"], check=False,
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 2 and "no display" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_mujoco_viewer_at_the_dead_weight_shows_the_preloads(display):
    """No case: the model rests at its dead-weight equilibrium, and the forces the viewer
    shows are the static preload table's reactions (pms solve --preloads)."""
    import csv
    import io
    import os

    p = subprocess.run([sys.executable, "-m", "pms.cli.main", "view", str(PAPER_MODEL), "--mujoco", "--duration",
                        "0.1"], check=False, capture_output=True, text=True, env={**os.environ, "DISPLAY": display},
                       timeout=600)
    assert p.returncode == 0, p.stderr
    shown = {line.split(":")[0].strip(): [float(v) for v in line.split(":")[1].split()]
             for line in p.stderr.splitlines()[1:]}
    _, text, _ = pms("solve", PAPER_MODEL, "--preloads", "--format", "csv")
    for row in csv.DictReader(io.StringIO(text)):
        want = [float(row[k]) for k in ("Fx_N", "Fy_N", "Fz_N")]
        assert shown[row["mount"]] == pytest.approx(want, abs=0.01), row["mount"]  # printed to 0.01 N
