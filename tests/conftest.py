"""Session-wide test settings."""

from __future__ import annotations

import pytest

# The sub-folders' conftest.py files are conftests, not modules for --doctest-modules to collect: two of
# them, both named "conftest" (no __init__.py), would clash when a run selects both folders.
collect_ignore_glob = ["*/conftest.py"]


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


BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run"]


@pytest.fixture
def render_offline():
    """``render(path) -> (body text, [(complete, natural width)] of the images, every URL requested)``: an HTML
    file in headless Debian chromium (playwright) with every request but ``file:`` and ``data:`` aborted.

    Skips without playwright or ``/usr/bin/chromium`` (``.ci/run`` installs both).
    """
    from pathlib import Path

    playwright = pytest.importorskip("playwright.sync_api")
    if not Path("/usr/bin/chromium").exists():
        pytest.skip("Debian chromium is not installed (.ci/run installs it)")

    def render(path):
        requests = []
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=BROWSER_ARGS)
            page = browser.new_page(viewport={"width": 1100, "height": 900})
            page.on("request", lambda r: requests.append(r.url))
            page.route("**/*", lambda route: route.continue_() if route.request.url.startswith(("file:", "data:"))
                       else route.abort())
            page.goto(Path(path).as_uri())
            text = page.inner_text("body")
            sizes = page.eval_on_selector_all("img", "els => els.map(e => [e.complete, e.naturalWidth])")
            browser.close()
        return text, sizes, requests

    return render
