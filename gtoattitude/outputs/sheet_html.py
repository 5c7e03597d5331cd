"""One self-contained HTML page: the firing decision sheet (no scripts, no links, no fonts to fetch).

The page is built from plain data (section titles, rows of label / value / check, tables and
PNG images), so it knows nothing of the planner.  Images are embedded as base64 ``data:`` URIs
and the style sheet is inline: opened from disk with the network off it renders completely
(``tests/outputs/test_decision_sheet.py`` loads it in headless chromium and records every
request).  Written atomically (temporary file, then ``os.replace``).
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from ..store.paths import write_text_atomic

#: Check marks of a row: status -> (text, CSS class).
CHECKS = {"ok": ("OK", "ok"), "violated": ("VIOLATED", "bad"), "": ("", "")}

_STYLE = """
body { font-family: sans-serif; margin: 1.2em; color: #111; max-width: 1100px; }
h1 { font-size: 1.3em; margin-bottom: 0.2em; } h2 { font-size: 1.05em; margin: 0.9em 0 0.3em; }
table { border-collapse: collapse; margin-bottom: 0.4em; font-size: 0.9em; }
td, th { border: 1px solid #bbb; padding: 2px 6px; text-align: left; }
th { background: #eee; } td.num { text-align: right; font-family: monospace; }
.ok { color: #060; font-weight: bold; } .bad { color: #b00; font-weight: bold; }
.grid { display: flex; flex-wrap: wrap; gap: 1em; } img { max-width: 520px; border: 1px solid #ccc; }
"""


@dataclass(frozen=True, slots=True)
class Section:
    """One block of the sheet: key/value rows (value, optional check status) and/or a table."""

    title: str
    rows: tuple = ()
    table_header: tuple = ()
    table_rows: tuple = ()
    note: str = ""


@dataclass(frozen=True, slots=True)
class Sheet:
    """The whole page."""

    title: str
    subtitle: str
    sections: tuple
    images: tuple = field(default=())  # (caption, PNG bytes)


def _row(label: str, value: str, check: str = "") -> str:
    text, css = CHECKS[check]
    mark = f'<td class="{css}">{text}</td>' if text else "<td></td>"
    return f"<tr><th>{html.escape(label)}</th><td>{html.escape(value)}</td>{mark}</tr>"


def render(sheet: Sheet) -> str:
    """The page as an HTML string."""
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{html.escape(sheet.title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{html.escape(sheet.title)}</h1><p>{html.escape(sheet.subtitle)}</p>"]
    for s in sheet.sections:
        parts.append(f"<h2>{html.escape(s.title)}</h2>")
        if s.rows:
            parts.append("<table>" + "".join(_row(*r) for r in s.rows) + "</table>")
        if s.table_header:
            head = "".join(f"<th>{html.escape(h)}</th>" for h in s.table_header)
            body = "".join("<tr>" + "".join(f'<td class="num">{html.escape(str(c))}</td>' for c in r) + "</tr>"
                           for r in s.table_rows)
            parts.append(f"<table><tr>{head}</tr>{body}</table>")
        if s.note:
            parts.append(f"<p>{html.escape(s.note)}</p>")
    if sheet.images:
        parts.append('<h2>Plots</h2><div class="grid">')
        for caption, png in sheet.images:
            data = base64.b64encode(png).decode("ascii")
            parts.append(f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        parts.append("</div>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_sheet(path, sheet: Sheet) -> Path:
    """Write the page to ``path`` atomically."""
    return write_text_atomic(path, render(sheet))
