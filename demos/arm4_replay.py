"""Write the HTML replay and the .npz log of a synthetic 10 s run of the 4-joint test arm."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from exo_vsa.viz.demo_log import synthetic_log
from exo_vsa.viz.replay import write_html_replay

URDF = Path(__file__).resolve().parent.parent / "tests" / "data" / "arm4.urdf"


def main(out: Path) -> None:
    """Write ``out/arm4_replay.html`` and ``out/arm4_log.npz``; print their sizes."""
    out.mkdir(parents=True, exist_ok=True)
    log = synthetic_log(URDF, "hand", duration_s=10.0, rate_hz=1000.0)  # 1 kHz, 10 s
    np.savez_compressed(out / "arm4_log.npz", **log)
    info = write_html_replay(out / "arm4_replay.html", None, log)
    print(
        f"wrote {info.path} ({info.size_bytes / 1e6:.2f} MB, {info.frames} frames at"
        f" {info.fps:g} fps, {info.duration_s:.1f} s; ellipsoid radii capped in"
        f" {info.ellipsoid_clipped_frames} frames) and {out / 'arm4_log.npz'}"
    )
    print(f"replay it live: exo-vsa view {out / 'arm4_log.npz'} --open")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/viz"))
