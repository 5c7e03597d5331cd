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


@pytest.fixture(params=["plain", "compiled"])
def jit_path(request):
    """Run the test once with every kernel of ``gtoattitude._jit`` as plain Python, once compiled.

    What a compiled kernel's tests check must hold on both paths (the switch of
    ``gtoattitude._jit``; ``GTOATTITUDE_JIT`` outside the tests), as sgp4's suite runs once per
    implementation.
    """
    from gtoattitude import _jit

    with _jit.use(request.param):
        yield request.param
