"""Real-browser test: headless Chromium draws the HTML replay, and the robot is in the picture."""

import os
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import TASKS
from exo_vsa.viz.replay import write_html_replay

PIL = pytest.importorskip("PIL.Image", reason="pillow is needed to compare screenshots")

#: Flags seen to render meshcat's WebGL in headless Chromium as root (software GL, no network).
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--virtual-time-budget=8000",
    "--no-first-run",
    "--disable-quic",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
WIDTH, HEIGHT = 800, 600


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _screenshot(browser: str, page: Path, png: Path) -> np.ndarray:
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [browser, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--screenshot={png}",
             f"--window-size={WIDTH},{HEIGHT}", page.resolve().as_uri()],
            check=True, capture_output=True, timeout=60,
            env={**os.environ, "HOME": profile},
        )  # fmt: skip
    return np.asarray(PIL.open(png).convert("RGB"), dtype=int)


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory):
    """Screenshots of the replay and of the same page with the robot and overlays hidden."""
    browser = _chromium()
    if browser is None:
        pytest.skip("Chromium is not installed and `make test` could not install it (apt-get)")
    folder = tmp_path_factory.mktemp("browser")
    # A real run: the default exoskeleton and patient, 0.5 s of assist-as-needed reaching.
    log = simulate(load_exoskeleton(), TASKS["assist-reaching"](), 0.5).viz_mapping()
    # Paused at frame 0, so the picture does not depend on when the screenshot is taken.
    write_html_replay(folder / "robot.html", None, log, overlays=False, autoplay=False)
    write_html_replay(folder / "empty.html", None, log, show_model=False, autoplay=False)
    with ThreadPoolExecutor(2) as pool:
        robot, empty = pool.map(
            lambda name: _screenshot(browser, folder / f"{name}.html", folder / f"{name}.png"),
            ("robot", "empty"),
        )
    keep = os.environ.get("EXO_VSA_KEEP_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        for name in ("robot", "empty"):
            shutil.copy(folder / f"{name}.png", Path(keep) / f"{name}.png")
    return robot, empty


def test_webgl_rendered_the_scene(screenshots):
    """The empty page shows meshcat's sky gradient (WebGL ran): top and bottom rows differ."""
    _, empty = screenshots
    assert empty.shape == (HEIGHT, WIDTH, 3)
    top, bottom = empty[5].mean(axis=0), empty[-5].mean(axis=0)
    assert np.abs(top - bottom).sum() > 60


def test_robot_is_drawn_and_framed(screenshots):
    """>= 2 % of the viewport's pixels differ from the robot-hidden page, spanning the view."""
    robot, empty = screenshots
    changed = np.abs(robot - empty).sum(axis=2) > 30
    assert changed.mean() >= 0.02, f"only {changed.mean():.2%} of pixels show the robot"
    rows, cols = np.nonzero(changed)
    # Framed: the camera keeps the whole swept motion in view, so at frame 0 the exoskeleton
    # and arm span at least a third of the view's height, and no part touches an edge.
    box = (rows.min(), rows.max(), cols.min(), cols.max())
    assert rows.max() - rows.min() >= HEIGHT / 3, box
    assert rows.min() > 0.02 * HEIGHT and rows.max() < 0.98 * HEIGHT, box
    assert cols.min() > 0.02 * WIDTH and cols.max() < 0.98 * WIDTH, box
