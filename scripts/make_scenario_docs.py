"""Rewrite the "## Keys" part of docs/scenarios.md from the scenario schema.

Run after adding or changing a table or key in ``gtoattitude/scenarios/schema.py``::

    .venv/bin/python scripts/make_scenario_docs.py

Everything from the "## Keys" heading to the end of the file is replaced by
``schema_markdown()``; the text above it is kept.  ``tests/scenarios/test_loader.py`` fails
while the docs and the schema disagree.
"""

from __future__ import annotations

import sys
from pathlib import Path

from gtoattitude.scenarios.schema import schema_markdown

DOC = Path(__file__).parents[1] / "docs" / "scenarios.md"
HEADING = "## Keys\n\n"


def main(argv: list[str] | None = None) -> int:
    """Regenerate the file; print what was done."""
    text = DOC.read_text(encoding="utf-8")
    if HEADING not in text:
        print(f"{DOC}: no {HEADING.strip()!r} heading", file=sys.stderr)
        return 2
    new = text[: text.index(HEADING) + len(HEADING)] + schema_markdown()
    DOC.write_text(new, encoding="utf-8")
    print(f"{DOC}: {'unchanged' if new == text else 'updated'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
