"""The JSON records that ``gcodetraj parse`` prints, one per program item."""

from __future__ import annotations

from gcodetraj.geometry.base import Dwell, Event, Segment, Stop


def item_record(item) -> dict | None:
    if isinstance(item, Segment):
        return item.to_json()
    if isinstance(item, Dwell):
        return {"line": item.line, "kind": "dwell", "seconds": item.seconds}
    if isinstance(item, Stop):
        return {"line": item.line, "kind": "stop", "code": item.code}
    if isinstance(item, Event):
        rec = {"line": item.line, "kind": "event", "code": item.code}
        if item.value is not None:
            rec["value"] = item.value
        return rec
    return None
