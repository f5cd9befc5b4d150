"""The report's figures: matplotlib on a backend without a display (they are files), and the
finish every chart of one team and world shares."""
from __future__ import annotations

from pathlib import Path
from typing import Any


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_chart(fig: Any, ax: Any, title: str, path: Path) -> Path:
    """Title, legend and layout of a chart, written to ``path`` and closed."""
    ax.set_title(title, fontsize="small")
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    pyplot().close(fig)
    return path
