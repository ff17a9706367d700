"""Run report as JSON: sorted keys, fixed indentation, so equal runs give equal bytes."""

from __future__ import annotations

import json
import math

import numpy as np

from gcodetraj.emit.atomic import atomic_write


def _plain(obj):
    """numpy values to Python ones; non-finite floats as text ("inf"), which JSON lacks."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_plain(v) for v in (obj.tolist() if isinstance(obj, np.ndarray) else obj)]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    return obj


def write_report(report: dict, path) -> None:
    """Write ``report`` as JSON to ``path`` atomically (``-``: standard output)."""
    text = json.dumps(_plain(report), sort_keys=True, indent=2, allow_nan=False) + "\n"
    with atomic_write(path) as f:
        f.write(text)
