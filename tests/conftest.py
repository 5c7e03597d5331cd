"""Session-wide test settings."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def no_timing_dependent_output(monkeypatch):
    """Progress bars, elapsed lines and the compile notice appear only after a second of work
    (``cli/_progress.py``), so what a command writes to stderr would depend on how busy the
    machine is; tests see none of them unless they ask (``tests/test_cli_progress.py``)."""
    from gtoattitude.cli import _progress

    monkeypatch.setattr(_progress, "SHOW_AFTER_S", float("inf"))
