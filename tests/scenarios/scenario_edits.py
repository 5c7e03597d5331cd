"""Helpers of the scenario tests: edit one line of a built-in scenario, find a line."""

from __future__ import annotations


def edit(text: str, old: str, new: str) -> str:
    """Replace ``old`` on the first non-comment line that starts with it."""
    lines = text.splitlines(keepends=True)
    for n, line in enumerate(lines):
        if line.startswith(old):
            lines[n] = line.replace(old, new, 1)
            return "".join(lines)
    raise AssertionError(f"{old!r} not found: the edit must hit the template, or the test tests nothing")


def line_of(text: str, needle: str) -> int:
    """1-based number of the first line starting with ``needle``."""
    return next(n for n, line in enumerate(text.splitlines(), 1) if line.startswith(needle))
