"""Tests of the run report page: self-contained, the metrics, the plots and the replay inside."""

import base64
import html
import re

from _viz_data import ARM_URDF, short_log

from exo_vsa.plotting import pyplot, save
from exo_vsa.run_report import write_run_report
from exo_vsa.sim.log import SimLog
from exo_vsa.viz.replay import write_html_replay


def _log(**metrics):
    arrays = {"t": short_log()["t"]}
    return SimLog(arrays, "demo-task", ("a", "b"), "hand", "<robot/>", 1e-3, dict(metrics))


def _png(path):
    fig, ax = pyplot().subplots()
    ax.plot([0, 1], [0, 1])
    return save(fig, path)


def test_report_holds_metrics_plots_and_the_replay_verbatim(tmp_path):
    """The table has every row; each PNG is inline and decodes to the file's bytes; the iframe's
    srcdoc, unescaped, is the replay page byte for byte."""
    replay = tmp_path / "replay.html"
    write_html_replay(replay, ARM_URDF, short_log())
    plots = [_png(tmp_path / "hand_path.png"), _png(tmp_path / "custom.png")]
    rows = [("tracking rms hand", "4.3", "mm"), ("interaction torque peak", "5.5", "N·m")]
    info = write_run_report(tmp_path / "r.html", _log(duration_s=1.5), rows, plots, replay)
    page = info.path.read_text()
    assert info.figures == ("hand_path.png", "custom.png") and info.replay
    assert page.count("<tr>") == 1 + len(rows) and "4.3" in page and "N·m" in page
    images = re.findall(
        r'src="data:image/png;base64,([^"]+)"',
        page.split("<iframe")[0] + page.split("</iframe>")[1],
    )
    assert [base64.b64decode(i) for i in images] == [p.read_bytes() for p in plots]
    srcdoc = re.search(r'srcdoc="([^"]*)"', page).group(1)
    assert html.unescape(srcdoc) == replay.read_text()
    assert "Hand path from above" in page  # the caption of a known figure
    assert "1.50 s simulated" in page


def test_report_without_replay_and_with_an_incomplete_run(tmp_path):
    """No replay: no iframe; an incomplete run says so at the top."""
    log = _log(complete=False, incomplete_reason="diverged at t = 0.2 s")
    info = write_run_report(tmp_path / "r.html", log, [("x", "1", "mm")])
    page = info.path.read_text()
    assert "<iframe" not in page and not info.replay
    assert "Incomplete run: diverged at t = 0.2 s" in page
