"""Write figures atomically and reproducibly (no dates or tool versions in the files)."""

from __future__ import annotations

import os

import matplotlib

from gcodetraj.emit.atomic import atomic_write


def save_figures(figures: dict, outdir: str, stem: str, fmt: str) -> list[str]:
    """Write each figure as OUTDIR/STEM-NAME.FMT; returns the paths written."""
    os.makedirs(outdir, exist_ok=True)
    written = []
    for name, fig in figures.items():
        path = os.path.join(outdir, f"{stem}-{name}.{fmt}")
        meta = {"Date": None} if fmt == "svg" else {"Software": None}
        with matplotlib.rc_context({"svg.hashsalt": "gcodetraj"}), atomic_write(path, "wb") as f:
            fig.savefig(f, format=fmt, metadata=meta)
        written.append(path)
    return written
