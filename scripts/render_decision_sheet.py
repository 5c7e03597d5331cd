"""Render a decision sheet (``gtoattitude plan --report plan.html``) to PNG in headless Debian chromium.

Makes docs/images/marecs-a-ses-decision-sheet.png of the README's worked example:

    gtoattitude batch marecs-a-ses --seed 7 --write-measurements tm.csv -o batch.h5
    gtoattitude filter docs/examples/marecs-a-ses-amf.toml --measurements tm.csv -o filt.h5
    gtoattitude plan docs/examples/marecs-a-ses-amf.toml --initial-from filt.h5 --samples 20000 \\
        -o plan.h5 --report plan.html --ccsds target.xml
    python scripts/render_decision_sheet.py plan.html docs/images/marecs-a-ses-decision-sheet.png

The page is loaded from disk with every request other than file: and data: aborted (the sheet
needs none), cut below the first plot.
"""

from __future__ import annotations

import argparse
from pathlib import Path

BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("html", type=Path)
    parser.add_argument("png", type=Path)
    parser.add_argument("--width", type=int, default=1000)
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=BROWSER_ARGS)
        page = browser.new_page(viewport={"width": args.width, "height": 800})
        page.route("**/*", lambda route: route.continue_() if route.request.url.startswith(("file:", "data:"))
                   else route.abort())
        page.goto(args.html.resolve().as_uri())
        top = page.evaluate("document.querySelector('h2:last-of-type').getBoundingClientRect().top + window.scrollY")
        page.screenshot(path=str(args.png), full_page=True,
                        clip={"x": 0, "y": 0, "width": args.width, "height": min(int(top) + 560, 4000)})
        browser.close()
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
