"""One self-contained HTML page per run: the metrics in clinical units, the plots, the replay.

:func:`write_run_report` lays out what a run produced for someone without Python: a header
(task, simulated duration, whether the run completed), the metrics table in clinical units
(:func:`exo_vsa.summary.clinical_rows`: mm, deg, N·m, N, N·m/deg), every plot as an inline
base64 PNG with its caption (:data:`exo_vsa.report.CAPTIONS`), and the HTML replay embedded in
an ``<iframe srcdoc>`` (the replay's page, escaped, so its scripts run in their own document).
Nothing loads from the network or from another file: the page can be mailed.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from exo_vsa.report import CAPTIONS

_STYLE = """
body { font: 14px/1.45 sans-serif; margin: 0 auto; max-width: 1100px; padding: 12px 18px;
  color: #222; }
h1 { font-size: 22px; margin: 6px 0; } h2 { font-size: 17px; margin: 22px 0 6px; }
.meta { color: #555; }
table.metrics { border-collapse: collapse; margin: 4px 0; }
table.metrics td, table.metrics th { border-bottom: 1px solid #ddd; padding: 3px 10px; }
table.metrics td.value { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 10px 0 18px; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #444; font-size: 13px; }
iframe.replay { width: 100%; height: 640px; border: 1px solid #ccc; }
.warning { color: #a00; font-weight: 600; }
"""


@dataclass(frozen=True)
class ReportInfo:
    """What :func:`write_run_report` wrote.

    Attributes:
        path: The HTML file.
        size_bytes: Its size [bytes].
        figures: File names of the embedded plots, in page order.
        replay: Whether a replay is embedded.
    """

    path: Path
    size_bytes: int
    figures: tuple[str, ...]
    replay: bool


def _figure(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    caption = CAPTIONS.get(path.name, path.stem.replace("_", " "))
    return (
        f'<figure id="fig-{html.escape(path.stem)}"><img alt="{html.escape(path.name)}" '
        f'src="data:image/png;base64,{data}"><figcaption><b>{html.escape(path.name)}</b>: '
        f"{html.escape(caption)}</figcaption></figure>"
    )


def _table(rows: Sequence[Sequence[str]]) -> str:
    body = "".join(
        f"<tr><td>{html.escape(q)}</td><td class='value'>{html.escape(v)}</td>"
        f"<td>{html.escape(u)}</td></tr>"
        for q, v, u in rows
    )
    return (
        '<table class="metrics" id="metrics"><tr><th>quantity</th><th>value</th>'
        f"<th>unit</th></tr>{body}</table>"
    )


def write_run_report(
    path: str | Path,
    log: Any,
    rows: Sequence[Sequence[str]],
    plots: Sequence[str | Path] = (),
    replay_html: str | Path | None = None,
    title: str | None = None,
) -> ReportInfo:
    """Write the run's report page; return what was written.

    Args:
        path: Output ``.html`` file (its folder is created).
        log: The run's :class:`~exo_vsa.sim.log.SimLog` (task, metrics, completion).
        rows: Metrics table rows ``(quantity, value, unit)`` in clinical units
            (:func:`exo_vsa.summary.clinical_rows`).
        plots: PNG files to embed, in order (a missing file is skipped).
        replay_html: The replay's HTML file (:func:`exo_vsa.viz.write_html_replay`), or None.
        title: Page heading; default ``"<task>: run report"``.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    heading = title or f"{log.task}: run report"
    metrics = getattr(log, "metrics", {}) or {}
    duration = metrics.get("duration_s")
    meta = [f"task <b>{html.escape(str(log.task))}</b>"]
    if isinstance(duration, (int, float)):
        meta.append(f"{duration:.2f} s simulated")
    meta.append(f"{len(log.joint_names)} actuated joints: {', '.join(log.joint_names)}")
    parts = [f"<h1>{html.escape(heading)}</h1>", f'<p class="meta">{" · ".join(meta)}</p>']
    if not getattr(log, "complete", True):
        reason = metrics.get("incomplete_reason") or getattr(log, "error", "") or "stopped early"
        parts.append(f'<p class="warning">Incomplete run: {html.escape(str(reason))}</p>')
    parts += ["<h2>Metrics (clinical units)</h2>", _table(rows)]
    has_replay = replay_html is not None and Path(replay_html).is_file()
    if has_replay:
        page = Path(str(replay_html)).read_text(encoding="utf-8")
        parts += [
            "<h2>Replay</h2>",
            '<p class="meta">The run in 3D (drag to orbit); the legend inside says what each '
            "overlay shows.</p>",
            f'<iframe class="replay" id="replay" title="replay" '
            f'srcdoc="{html.escape(page, quote=True)}"></iframe>',
        ]
    figures = [Path(p) for p in plots if Path(p).is_file()]
    if figures:
        parts.append("<h2>Plots</h2>")
        parts += [_figure(p) for p in figures]
    document = (
        f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{html.escape(heading)}'
        f"</title><style>{_STYLE}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n"
    )
    out.write_text(document, encoding="utf-8")
    return ReportInfo(out, out.stat().st_size, tuple(p.name for p in figures), has_replay)
