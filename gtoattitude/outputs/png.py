"""PNG files of the plots: a pyplot-free Agg figure written whole or not at all.

Every plot is a ``matplotlib.figure.Figure`` drawn without pyplot (the user's backend is left
alone); :func:`save_png` renders it with Agg into a temporary file beside the target and renames
it into place (``store.paths.atomic_file``), so a full disk or an interruption leaves no
truncated PNG.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..store.paths import atomic_file


def save_png(fig: Figure, path, *, dpi="figure", overwrite: bool = True) -> Path:
    """Write ``fig`` as a PNG at ``path`` (``dpi``: dots per inch, default the figure's); returns the path.

    An existing file is refused without ``overwrite`` (FileExistsError naming it).
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"plot file {str(path)!r} exists; use --overwrite to replace it")
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path
