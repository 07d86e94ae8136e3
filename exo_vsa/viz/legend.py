"""The replay's on-page explanation: title, time readout, legend and colour bar (HTML + CSS + JS).

:func:`legend_html` says what every drawn thing is and on what scale, from the same constants
the overlays are drawn with (:mod:`exo_vsa.viz.overlays`, :mod:`exo_vsa.viz.scene`), so the
legend cannot drift from the picture. :func:`readout_script` shows the animation's time, read
from meshcat's animator every frame, as the log's time [s].

Element ids the browser test reads: ``exo-vsa-title``, ``exo-vsa-time`` (``data-time`` [s],
``data-changes``: how many times the shown time changed), ``exo-vsa-legend``,
``exo-vsa-colourbar``.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

from exo_vsa.viz import overlays as ov
from exo_vsa.viz import scene as sc

STYLE = """
#exo-vsa-title { position: absolute; top: 8px; left: 10px; font: 600 15px sans-serif;
  color: #fff; text-shadow: 0 0 3px #000; pointer-events: none; }
#exo-vsa-title .readout { font: 500 14px monospace; display: block; margin-top: 2px; }
#exo-vsa-legend { position: absolute; bottom: 8px; left: 8px; max-width: 330px;
  background: rgba(255, 255, 255, 0.86); border-radius: 4px; padding: 6px 8px;
  font: 11.5px/1.35 sans-serif; color: #222; }
#exo-vsa-legend .row { display: flex; align-items: center; margin: 1px 0; }
#exo-vsa-legend .sw { flex: 0 0 22px; height: 10px; margin-right: 6px; border-radius: 2px; }
#exo-vsa-colourbar { display: flex; height: 10px; margin: 2px 0 0 28px; }
#exo-vsa-colourbar span { flex: 1; }
#exo-vsa-legend .ticks { display: flex; justify-content: space-between; margin-left: 28px;
  font-size: 10.5px; color: #444; }
#exo-vsa-legend .note { color: #555; font-size: 10.5px; margin-top: 3px; }
"""


@dataclass(frozen=True)
class LegendContent:
    """What the replay draws, for its legend.

    Attributes:
        task: Task name shown in the title (empty: none).
        t0: Log time of the first frame [s].
        duration: Animated duration [s].
        stiffness_range: Collar colour scale (k_min, k_max) [N·m/rad].
        colour_bins: Number of collar colours.
        overlays: Whether the overlays are drawn.
        target_ellipsoid: Whether the target stiffness ellipsoid is drawn.
        reference: Whether a reference hand path is drawn.
        target_point: Whether a target point is drawn.
        stature: The drawn body's height [m], or None when no body is drawn.
    """

    task: str
    t0: float
    duration: float
    stiffness_range: tuple[float, float]
    colour_bins: int
    overlays: bool = True
    target_ellipsoid: bool = False
    reference: bool = False
    target_point: bool = False
    stature: float | None = None


def _css(rgb: tuple[float, float, float]) -> str:
    r, g, b = (int(round(255 * c)) for c in rgb)
    return f"rgb({r}, {g}, {b})"


def _row(swatch_style: str, text: str) -> str:
    return f'<div class="row"><span class="sw" style="{swatch_style}"></span>{text}</div>'


def _k(value: float) -> str:
    return f"{value:.3g}"


def legend_html(content: LegendContent) -> str:
    """Return the title, time readout and legend ``<div>`` elements of a replay page."""
    name = html.escape(content.task)
    title = (
        f'<div id="exo-vsa-title">{name or "exo_vsa replay"}'
        f'<span class="readout">t = <span id="exo-vsa-time" data-time="{content.t0:.3f}" '
        f'data-changes="0">{content.t0:.2f}</span> s '
        f"(of {content.t0:.2f}-{content.t0 + content.duration:.2f} s)</span></div>"
    )
    rows = []
    if content.overlays:
        k_min, k_max = content.stiffness_range
        bins = content.colour_bins
        colours = "".join(
            f'<span style="background:{_css(ov.colour_at((b + 0.5) / bins))}"></span>'
            for b in range(bins)
        )
        geometric_mid = (k_min * k_max) ** 0.5
        rows.append(
            _row(
                f"background:{_css(ov.colour_at(0.5))};border-radius:6px;"
                "border:2px solid #888;height:6px",
                "ring round each actuator: joint stiffness (log scale)",
            )
        )
        rows.append(f'<div id="exo-vsa-colourbar">{colours}</div>')
        rows.append(
            f'<div class="ticks"><span>{_k(k_min)}</span><span>{_k(geometric_mid)}</span>'
            f"<span>{_k(k_max)} N·m/rad</span></div>"
        )
        per_decade = 100 * ov.METRES_PER_DECADE
        radii = ", ".join(
            f"{k:g} N/m {100 * float(ov.log_radius(k)):.0f} cm" for k in (100.0, 1e3, 1e4)
        )
        rows.append(
            _row(
                f"background:{_css(sc.ELLIPSOID_RGB)};border:1px solid #999;border-radius:5px",
                f"ellipsoid at the hand: achieved hand stiffness, semi-axis {per_decade:g} cm "
                f"per decade ({radii})",
            )
        )
        if content.target_ellipsoid:
            rows.append(
                _row(
                    f"border:2px dashed {_css(sc.TARGET_ELLIPSOID_RGB)};height:6px",
                    "wireframe at the hand: the task's target hand stiffness (same scale)",
                )
            )
        bar_cm = 100 * ov.METRES_PER_NEWTON_METRE
        rows.append(
            _row(
                f"background:{_css(sc.TORQUE_RGB)};height:4px",
                f"bar out of each ring: spring torque, {bar_cm:g} cm per N·m (capped at "
                f"{100 * ov.MAX_BAR_LENGTH:g} cm), its side the torque's sign",
            )
        )
        if content.reference:
            rows.append(
                _row(f"background:{_css(sc.REFERENCE_RGB)};height:3px", "reference hand path")
            )
        if content.target_point:
            rows.append(
                _row(
                    f"background:{_css(sc.TARGET_RGB)};border-radius:5px;width:10px;"
                    "flex-basis:10px;margin-right:18px",
                    "target",
                )
            )
    notes = []
    if content.stature is not None:
        notes.append(
            f"Body and floor: the patient ({content.stature:.2f} m tall, Winter's proportions), "
            "context only. Floor grid: 0.5 m squares."
        )
    notes.append("Drag to orbit, scroll to zoom; play/pause in the Animations panel.")
    notes_html = "".join(f'<div class="note">{html.escape(n)}</div>' for n in notes)
    return f'{title}<div id="exo-vsa-legend">{"".join(rows)}{notes_html}</div>'


def readout_script(t0: float) -> str:
    """Return the ``<script>`` that writes the animation time + ``t0`` [s] into the readout."""
    return f"""<script>
(function () {{
  var readout = document.getElementById("exo-vsa-time"), t0 = {float(t0)!r}, changes = 0;
  function show() {{
    var actions = viewer.animator.actions, longest = null;
    for (var i = 0; i < actions.length; i++) {{
      if (!longest || actions[i].getClip().duration > longest.getClip().duration) {{
        longest = actions[i];
      }}
    }}
    var t = t0 + (longest ? longest.time : 0);
    var text = t.toFixed(2);
    if (text !== readout.textContent) {{
      readout.textContent = text;
      readout.setAttribute("data-time", t.toFixed(3));
      readout.setAttribute("data-changes", String(++changes));
    }}
    requestAnimationFrame(show);
  }}
  requestAnimationFrame(show);
}})();
</script>"""
