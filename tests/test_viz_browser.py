"""Real-browser tests: headless Chromium draws the HTML replay (the robot is in the picture, the
legend and the time readout are on the page and the readout advances while it plays) and the
run report, and neither page asks the network for anything.

``EXO_VSA_KEEP_SCREENSHOTS=DIR`` copies the screenshots there (they are under pytest's tmp dir
otherwise): ``robot.png``/``empty.png`` (framing), ``replay.png`` (the replay with its body,
overlays and legend), ``report.png`` (the top of the run report).
"""

import json
import os
import re
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from exo_vsa.report import plot_allocator, plot_hand_path
from exo_vsa.robot import load_exoskeleton
from exo_vsa.run_report import write_run_report
from exo_vsa.sim import simulate
from exo_vsa.summary import COMMON, clinical_rows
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


def _chromium_run(
    browser: str,
    page: Path,
    action: list[str],
    size: tuple[int, int] = (WIDTH, HEIGHT),
    budget_ms: int = 8000,
    netlog: Path | None = None,
) -> str:
    """Load ``page`` in headless Chromium with ``action`` (``--screenshot=...``, ``--dump-dom``);
    return its stdout (the DOM for ``--dump-dom``). ``netlog``: write Chromium's network log."""
    extra = [f"--log-net-log={netlog}"] if netlog is not None else []
    with tempfile.TemporaryDirectory() as profile:
        result = subprocess.run(
            [browser, *CHROMIUM_FLAGS, f"--virtual-time-budget={budget_ms}",
             f"--user-data-dir={profile}", *extra, *action,
             f"--window-size={size[0]},{size[1]}", page.resolve().as_uri()],
            check=True, capture_output=True, timeout=90, text=True,
            env={**os.environ, "HOME": profile},
        )  # fmt: skip
    return result.stdout


def _screenshot(browser: str, page: Path, png: Path, **kwargs) -> np.ndarray:
    _chromium_run(browser, page, [f"--screenshot={png}"], **kwargs)
    return np.asarray(PIL.open(png).convert("RGB"), dtype=int)


def page_requests(netlog: Path) -> list[str]:
    """URLs the page itself requested (Chromium's own background requests, whose initiator is
    ``"not an origin"``, left out)."""
    log = json.loads(netlog.read_text())
    start = log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    return [
        event["params"]["url"]
        for event in log["events"]
        if event["type"] == start
        and "url" in event.get("params", {})
        and event["params"].get("initiator") != "not an origin"
    ]


def _keep(folder: Path, names: tuple[str, ...]) -> None:
    keep = os.environ.get("EXO_VSA_KEEP_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        for name in names:
            shutil.copy(folder / name, Path(keep) / name)


@pytest.fixture(scope="module")
def browser():
    """The Chromium binary, or skip."""
    found = _chromium()
    if found is None:
        pytest.skip("Chromium is not installed and `make test` could not install it (apt-get)")
    return found


@pytest.fixture(scope="module")
def run_log():
    """A real run: the default exoskeleton and patient, 0.5 s of assist-as-needed reaching."""
    task = TASKS["assist-reaching"]()
    return simulate(load_exoskeleton(), task, 0.5), task


@pytest.fixture(scope="module")
def screenshots(browser, run_log, tmp_path_factory):
    """Screenshots of the robot alone and of the same page with the robot hidden (no body, no
    legend: the framing of the exoskeleton and arm is what is compared)."""
    folder = tmp_path_factory.mktemp("browser")
    log = run_log[0].viz_mapping()
    # Paused at frame 0, so the picture does not depend on when the screenshot is taken.
    plain = {"autoplay": False, "body": False, "legend": False}
    write_html_replay(folder / "robot.html", None, log, overlays=False, **plain)
    write_html_replay(folder / "empty.html", None, log, show_model=False, **plain)
    with ThreadPoolExecutor(2) as pool:
        robot, empty = pool.map(
            lambda name: _screenshot(browser, folder / f"{name}.html", folder / f"{name}.png"),
            ("robot", "empty"),
        )
    _keep(folder, ("robot.png", "empty.png"))
    return robot, empty


@pytest.fixture(scope="module")
def pages(browser, run_log, tmp_path_factory):
    """The full replay (paused: screenshot and DOM; playing: DOM) and the run report
    (screenshot), each with Chromium's network log."""
    folder = tmp_path_factory.mktemp("pages")
    log, task = run_log
    mapping = log.viz_mapping()
    write_html_replay(folder / "paused.html", None, mapping, autoplay=False)
    write_html_replay(folder / "playing.html", None, mapping, autoplay=True)
    plots = [plot_hand_path(log, folder, task), plot_allocator(log, folder)]
    rows = clinical_rows(log.metrics, [*COMMON, *task.metrics(log)])
    write_run_report(folder / "report.html", log, rows, plots, folder / "playing.html")
    jobs = {  # one browser run each: screenshot and DOM together
        "paused": ("paused.html", [f"--screenshot={folder / 'replay.png'}", "--dump-dom"]),
        "playing": ("playing.html", ["--dump-dom"]),
        "report": ("report.html", [f"--screenshot={folder / 'report.png'}"]),
    }
    sizes = {"paused": (1000, 700), "playing": (WIDTH, HEIGHT), "report": (1000, 1500)}

    def load(name):
        page, action = jobs[name]
        netlog = folder / f"{name}.netlog.json"
        return name, _chromium_run(browser, folder / page, action, sizes[name], 4000, netlog)

    with ThreadPoolExecutor(2) as pool:
        out = dict(pool.map(load, jobs))
    _keep(folder, ("replay.png", "report.png"))
    return folder, out


def _readout(dom: str) -> dict[str, str]:
    match = re.search(r'<span id="exo-vsa-time"([^>]*)>([^<]*)</span>', dom)
    assert match, "no time readout in the page"
    attributes = dict(re.findall(r'(data-[a-z]+)="([^"]*)"', match.group(1)))
    return {**attributes, "text": match.group(2)}


def test_replay_page_has_a_legend_colour_bar_and_time_readout(pages):
    """The rendered page holds the title with the task's name, the legend with its colour bar
    (nine bins) and the time readout."""
    _, out = pages
    dom = out["paused"]
    assert 'id="exo-vsa-legend"' in dom and "joint stiffness" in dom
    bar = re.search(r'<div id="exo-vsa-colourbar">(.*?)</div>', dom)
    assert bar and bar.group(1).count("<span") == 9
    assert re.search(r'<div id="exo-vsa-title">assist-reaching', dom)
    assert _readout(dom)["text"] == "0.00"


def test_time_readout_advances_while_the_replay_plays(pages):
    """Playing, the readout changes several times and stays inside the run; paused, it stays at
    the first frame (it follows the animation, not a clock of its own)."""
    _, out = pages
    playing, paused = _readout(out["playing"]), _readout(out["paused"])
    assert int(playing["data-changes"]) >= 2, playing
    assert 0.0 < float(playing["data-time"]) <= 0.5, playing
    assert int(paused["data-changes"]) == 0 and float(paused["data-time"]) == 0.0, paused


def test_replay_screenshot_shows_the_body_overlays_and_legend(pages):
    """The replay's screenshot is not blank: the legend panel (light, bottom left) and the
    scene's many colours are drawn."""
    folder, _ = pages
    picture = np.asarray(PIL.open(folder / "replay.png").convert("RGB"), dtype=int)
    assert picture.shape == (700, 1000, 3)
    legend = picture[560:690, 20:300]  # the legend's box: near-white
    assert legend.mean() > 200
    colours = {tuple(c) for c in (picture[::7, ::7] // 32).reshape(-1, 3)}
    assert len(colours) > 25  # sky, body, floor, exo, rings, legend


def test_report_renders_and_embeds_everything(pages):
    """The report's screenshot shows a page (white background, text, the embedded replay's
    sky), and the file holds the metrics table, the replay iframe and the inline plots."""
    folder, _ = pages
    picture = np.asarray(PIL.open(folder / "report.png").convert("RGB"), dtype=int)
    assert (picture[5:60, :].mean(axis=(0, 1)) > 230).all()  # white page header
    sky = (picture[..., 2] > 180) & (picture[..., 0] < 170)  # the replay's blue sky
    assert sky.mean() > 0.05
    text = (folder / "report.html").read_text()
    assert 'id="metrics"' in text and "<iframe" in text and text.count("<figure") == 2


def test_no_page_loads_anything_from_the_network(pages):
    """Chromium's network log shows no request made by the replay or the report."""
    folder, _ = pages
    for name in ("paused", "playing", "report"):
        assert page_requests(folder / f"{name}.netlog.json") == [], name


def test_network_check_sees_a_page_request(browser, tmp_path):
    """The network check itself works: a page with an external image is caught."""
    page = tmp_path / "control.html"
    page.write_text('<html><body><img src="http://127.0.0.1:9/x.png"></body></html>')
    _chromium_run(browser, page, ["--dump-dom"], budget_ms=1000, netlog=tmp_path / "n.json")
    assert page_requests(tmp_path / "n.json") == ["http://127.0.0.1:9/x.png"]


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
