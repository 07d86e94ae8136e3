"""The matplotlib set-up every plot of the library shares (files only, no screen)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg (file) backend, imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: Path, dpi: int = 110, caption_lines: int = 0) -> Path:
    """Lay out, write ``fig`` to ``path`` (PNG) and close it; returns the path.

    Args:
        caption_lines: Lines of caption text placed at the figure's foot (``fig.text`` at
            y = 0.01); the layout leaves that much room below the axes.
    """
    bottom = min(0.3, caption_lines * 0.13 / max(fig.get_size_inches()[1], 1.0))
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path
