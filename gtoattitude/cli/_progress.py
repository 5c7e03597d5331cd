"""What a long command shows on stderr while it works: progress bars, an elapsed-time line, the compile notice.

* :func:`bar`: a tqdm bar on a terminal (shown once the work has taken a second); in a log
  or a pipe, occasional plain lines instead (``<desc>: 300/1000 sample (30 %), 12 s``, at most
  one every :data:`LINE_EVERY_S`, and one at the end), never carriage-return updates;
* :func:`elapsed`: for work without countable steps, a line ``<label> ... 12 s`` that appears
  after a second and counts up (rewritten in place on a terminal, printed once otherwise);
* :func:`compile_notice`: while numba compiles kernels (the first run after an install or an
  edit of a kernel; the machine code is then cached in ``__pycache__``), an :func:`elapsed`
  line says so, so that the first run does not look hung.  It listens to numba's
  ``numba:compile`` event, which numba fires only when a signature is compiled, not when it
  is loaded from the cache: a cached run shows nothing.

``--quiet`` turns all of them off.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time

SHOW_AFTER_S = 1.0
"""Work shorter than this shows nothing."""

_TICK_S = 0.5

LINE_EVERY_S = 30.0
"""Outside a terminal, at most one progress line per this many seconds."""


def _is_terminal(stream) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)())


def bar(total: int, desc: str, *, unit: str, quiet: bool, unit_scale: bool = False, stream=None):
    """Progress on stderr (or ``stream``), shown once the work has taken :data:`SHOW_AFTER_S`.

    A tqdm bar on a terminal; elsewhere (a log file, a pipe) a :class:`_Lines` that writes
    plain lines.  Both have ``update(n)`` and are context managers.
    """
    stream = sys.stderr if stream is None else stream
    if not quiet and not _is_terminal(stream):
        return _Lines(total, desc, unit, stream)
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, unit_scale=unit_scale, file=stream, disable=quiet,
                delay=SHOW_AFTER_S, leave=False)


class _Lines:
    """Progress for a stream that is not a terminal: a plain line now and then, no ``\\r``.

    The first line comes with the first update after :data:`SHOW_AFTER_S`, the next ones at
    least :data:`LINE_EVERY_S` apart, and a last one when the work took over SHOW_AFTER_S.
    """

    def __init__(self, total: int, desc: str, unit: str, stream):
        self.total, self.desc, self.unit, self.stream = int(total), desc, unit, stream
        self.n = 0
        self.start = time.monotonic()
        self.last: float | None = None
        self.n_written = -1

    def _line(self, now: float) -> None:
        share = f" ({100.0 * self.n / self.total:.0f} %)" if self.total > 0 else ""
        write_line(self.stream, f"{self.desc}: {self.n}/{self.total} {self.unit}{share}, {now - self.start:.0f} s")
        self.last, self.n_written = now, self.n

    def update(self, n: int = 1) -> None:
        self.n += int(n)
        now = time.monotonic()
        if now - self.start >= SHOW_AFTER_S and (self.last is None or now - self.last >= LINE_EVERY_S):
            self._line(now)

    def close(self) -> None:
        now = time.monotonic()
        if now - self.start >= SHOW_AFTER_S and self.n_written != self.n:
            self._line(now)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False


def _bars_shown() -> bool:
    """Whether a tqdm bar is on screen (then a line of ours must not share its line)."""
    from tqdm import tqdm

    return any(not getattr(b, "disable", True) for b in list(getattr(tqdm, "_instances", ())))


def write_line(stream, text: str) -> None:
    """Write ``text`` and a newline to ``stream`` above any tqdm bar (which is redrawn below it)."""
    from tqdm import tqdm

    with tqdm.external_write_mode(file=stream):
        stream.write(text + "\n")
        stream.flush()


class _Elapsed:
    """A thread that writes ``label ... N s`` to ``stream`` from :data:`SHOW_AFTER_S` on, until stopped.

    On a terminal the count is rewritten in place every :data:`_TICK_S`; otherwise, or while a
    tqdm bar is shown (the kernels a loop compiles at its first call), the label is written
    once as a line of its own.
    """

    def __init__(self, label: str, stream):
        self.label, self.stream = label, stream
        self.start = time.monotonic()
        self.shown = False
        self._ticking = False
        self._stop = threading.Event()
        self._tty = bool(getattr(stream, "isatty", lambda: False)())
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        if self._stop.wait(min(SHOW_AFTER_S, threading.TIMEOUT_MAX)):
            return
        self.shown = True
        if not self._tty or _bars_shown():
            write_line(self.stream, f"{self.label} ...")
            return
        self._ticking = True
        while True:
            self.stream.write(f"\r{self.label} ... {time.monotonic() - self.start:.0f} s")
            self.stream.flush()
            if self._stop.wait(_TICK_S):
                return
            if _bars_shown():  # a bar took the line: leave it a line of our own above it
                self.stream.write("\r\033[K")
                self._ticking = False
                write_line(self.stream, f"{self.label} ...")
                return

    def stop(self) -> float:
        """Stop, clear the counting line (terminal), return the elapsed seconds."""
        self._stop.set()
        self._thread.join()
        if self._ticking:
            self.stream.write("\r\033[K")
            self.stream.flush()
        return time.monotonic() - self.start


@contextlib.contextmanager
def elapsed(label: str, *, quiet: bool, stream=None):
    """Show ``label ... N s`` on stderr while the block runs longer than :data:`SHOW_AFTER_S`."""
    if quiet:
        yield
        return
    line = _Elapsed(label, stream or sys.stderr)
    try:
        yield
    finally:
        line.stop()


COMPILE_LABEL = "compiling numba kernels (once after install; cached for later runs)"

COMPILE_IDLE_S = 2.0
"""A compile that no other follows within this time ends the notice: kernels compile in a row,
some at import and some at their first call, a second or so of set-up apart, and one notice
covers them all."""


class _CompileWatch:
    """Counts nested ``numba:compile`` events; shows the notice from the first, ends it once compiling stops."""

    def __init__(self, stream):
        self.stream = stream
        self.depth = 0
        self.last_end = 0.0
        self.started = 0.0
        self.compiling_s = 0.0
        self.line: _Elapsed | None = None
        self.watcher: threading.Thread | None = None
        self.lock = threading.Lock()
        self.exiting = threading.Event()

    def start(self) -> None:
        with self.lock:
            if self.depth == 0:
                self.started = time.monotonic()
            self.depth += 1
            if self.line is None:
                self.compiling_s = 0.0
                self.line = _Elapsed(COMPILE_LABEL, self.stream)
                self.watcher = threading.Thread(target=self._watch, args=(self.line,), daemon=True)
                self.watcher.start()

    def end(self) -> None:
        with self.lock:
            self.depth -= 1
            self.last_end = time.monotonic()
            if self.depth == 0:
                self.compiling_s += self.last_end - self.started

    def _watch(self, line: _Elapsed) -> None:
        while not self.exiting.wait(0.1):
            with self.lock:
                if self.depth == 0 and time.monotonic() - self.last_end >= COMPILE_IDLE_S:
                    break
        with self.lock:
            self.line = None
            seconds = self.compiling_s + (time.monotonic() - self.started if self.depth else 0.0)
        line.stop()
        if line.shown:
            write_line(self.stream, f"compiled numba kernels in {seconds:.0f} s; later runs load them from the cache")

    def close(self) -> None:
        """End the notice now (the command is over)."""
        self.exiting.set()
        if self.watcher is not None:
            self.watcher.join()


@contextlib.contextmanager
def compile_notice(*, quiet: bool, stream=None):
    """Tell the user while numba compiles, and how long it took; silent when the kernels are cached."""
    if quiet:
        yield
        return
    from numba.core import event

    watch = _CompileWatch(stream or sys.stderr)

    class Listener(event.Listener):
        def on_start(self, ev):
            watch.start()

        def on_end(self, ev):
            watch.end()

    try:
        with event.install_listener("numba:compile", Listener()):
            yield
    finally:
        watch.close()
