"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest


@pytest.fixture
def rolling_horizon_only(monkeypatch):
    """Coupled mode without the polish (plan/polish.py), which retimes the rolling horizon's plan:
    for the tests of the rolling horizon's own search, which runs alone wherever a run is past
    the polish's budget."""
    from gcodetraj.plan import polish

    monkeypatch.setattr(polish, "refine_factor", lambda ns, reference_time: 0)
