"""Viewer costs: HTML replay size of a 10 s run, and the live callback's cost (due / not due).

Run: ``.venv/bin/python bench/viz.py``. Uses the 4-joint primitive test arm and a synthetic 10 s,
1 kHz log (exo_vsa.viz.demo_log) decimated to 30 fps. Prints absolute numbers measured in this
run and the ratio to a 1 ms control tick; nothing here is asserted.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from exo_vsa.viz.demo_log import synthetic_log
from exo_vsa.viz.replay import write_html_replay
from exo_vsa.viz.viewer import LiveViewer

URDF = Path(__file__).resolve().parent.parent / "tests" / "data" / "arm4.urdf"
TICK_S = 1e-3  # [s] a 1 kHz control loop


def main() -> None:
    """Print the replay size and the callback costs."""
    log = synthetic_log(URDF, "hand", duration_s=10.0, rate_hz=1000.0)
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        info = write_html_replay(Path(folder) / "run.html", None, log)
        write_s = time.perf_counter() - start
        bare = write_html_replay(Path(folder) / "bare.html", None, log, overlays=False)
    print(f"HTML replay, 10 s at 1 kHz -> {info.frames} frames at {info.fps:g} fps:")
    print(f"  with overlays    {info.size_bytes / 1e6:.2f} MB (written in {write_s:.2f} s)")
    print(f"  robot only       {bare.size_bytes / 1e6:.2f} MB")

    names = ("stiffness", "spring_torque", "hand_position", "cartesian_stiffness")
    with LiveViewer(URDF, hand_frame="hand", quiet=True) as viewer:
        q, extras = log["q"][0], {k: log[k][0] for k in names}
        viewer.on_state(0.0, q, extras)
        n = 200_000
        start = time.perf_counter()
        for _ in range(n):
            viewer.on_state(1e-6, q, extras)  # not due: within the first period
        not_due = (time.perf_counter() - start) / n
        samples = 150
        start = time.perf_counter()
        for _ in range(samples):
            viewer.draw(q, extras)  # what a due call costs when drawn in the caller's thread
        due = (time.perf_counter() - start) / samples
        start = time.perf_counter()
        for _ in range(samples):
            viewer.draw(q)
        due_bare = (time.perf_counter() - start) / samples
        start = time.perf_counter()
        for i in range(samples):
            viewer.on_state(2000.0 + i, q, extras)  # always due, queued for the drawing thread
        due_queued = (time.perf_counter() - start) / samples
        viewer.flush()
    stream = log["t"][:2001]
    print("Live viewer callback on_state(t, q, extras):")
    print(f"  not due            {not_due * 1e9:.0f} ns  ({not_due / TICK_S:.2e} of a 1 ms tick)")
    print(
        f"  due, background    {due_queued * 1e6:.1f} us (copies the state for the drawing thread)"
    )
    print(
        f"  due, in-thread     {due * 1e3:.2f} ms with overlays, {due_bare * 1e3:.2f} ms robot only"
    )
    for background in (True, False):
        with LiveViewer(URDF, hand_frame="hand", quiet=True, background=background) as viewer:
            start = time.perf_counter()
            due_calls = 0
            for i, t in enumerate(stream):
                extras = {k: log[k][i] for k in names}
                due_calls += viewer.on_state(float(t), log["q"][i], extras)
            stream_s = time.perf_counter() - start
            viewer.flush()
            drawn, skipped = viewer.frames_drawn, viewer.frames_skipped
        per_tick = stream_s / len(stream)
        mode = "background" if background else "synchronous"
        print(
            f"  2 s of 1 kHz ticks, {mode:<11}: {due_calls} due, {drawn} drawn, {skipped} skipped;"
            f" {per_tick * 1e6:.1f} us per tick = {per_tick / TICK_S:.1%} of a 1 ms tick"
        )
    # A stand-in control loop: each 1 ms tick burns WORK_S of Python time, like a simulator step.
    work_s = 200e-6

    def run(viewer: LiveViewer | None) -> float:
        start = time.perf_counter()
        for i, t in enumerate(stream):
            until = time.perf_counter() + work_s
            while time.perf_counter() < until:
                pass
            if viewer is not None:
                viewer.on_state(float(t), log["q"][i], {k: log[k][i] for k in names})
        return time.perf_counter() - start

    bare = run(None)
    ticks = f"{len(stream)} ticks of {work_s * 1e6:.0f} us work"
    print(f"Slowdown of a loop of {ticks} (no viewer: {bare:.2f} s):")
    for background in (True, False):
        with LiveViewer(URDF, hand_frame="hand", quiet=True, background=background) as viewer:
            with_viewer = run(viewer)
            viewer.flush()
            drawn = viewer.frames_drawn
        mode = "background" if background else "synchronous"
        ratio = with_viewer / bare
        print(f"  {mode:<11} viewer: {with_viewer:.2f} s = x{ratio:.3f}, {drawn} frames drawn")


if __name__ == "__main__":
    main()
