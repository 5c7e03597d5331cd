"""What long commands show while they work: the numba compile notice, elapsed lines, the tuning bar."""

from __future__ import annotations

import io
import re
import time

import numba
import numpy as np
import pytest

from gtoattitude.cli import _progress, main


@pytest.fixture
def prompt(monkeypatch):
    """Show at once (not after a second) and end a compile notice 50 ms after the last compile."""
    monkeypatch.setattr(_progress, "SHOW_AFTER_S", 0.0)
    monkeypatch.setattr(_progress, "COMPILE_IDLE_S", 0.05)


def _fresh_kernel():
    # a new function object each time: numba compiles it on its first call (no cache)
    @numba.njit
    def add(x):
        return x + 1.0

    return add


def test_compile_notice_while_numba_compiles(prompt):
    stream = io.StringIO()
    with _progress.compile_notice(quiet=False, stream=stream):
        assert _fresh_kernel()(np.float64(1.0)) == 2.0
        time.sleep(0.3)  # the notice ends on its own once compiling has stopped
        ended_before_exit = "compiled numba kernels in" in stream.getvalue()
    text = stream.getvalue()
    assert text.startswith(_progress.COMPILE_LABEL + " ...\n")  # not a terminal: one line, no \r updates
    assert re.search(r"compiled numba kernels in \d+ s; later runs load them from the cache\n$", text)
    assert ended_before_exit


def test_no_notice_when_nothing_compiles_or_quiet(prompt):
    kernel = _fresh_kernel()
    kernel(np.float64(1.0))  # compiled before the block: a cached signature fires no compile event
    stream = io.StringIO()
    with _progress.compile_notice(quiet=False, stream=stream):
        kernel(np.float64(2.0))
    with _progress.compile_notice(quiet=True, stream=stream):
        _fresh_kernel()(np.float64(1.0))
    assert stream.getvalue() == ""


def test_elapsed_line(prompt):
    stream = io.StringIO()
    with _progress.elapsed("filter: working", quiet=False, stream=stream):
        time.sleep(0.2)
    assert stream.getvalue() == "filter: working ...\n"
    stream = io.StringIO()
    with _progress.elapsed("filter: working", quiet=True, stream=stream):
        time.sleep(0.2)
    assert stream.getvalue() == ""


def test_tuning_shows_a_bar_of_its_runs(tmp_path, capsys, monkeypatch):
    from gtoattitude.scenarios.loader import builtin_text

    monkeypatch.setattr(_progress, "SHOW_AFTER_S", 0.0)
    text = builtin_text("filter-tuning")
    # a 1 x 2 grid of 2 runs each, 2 passes, one sample every 20 min: 4 runs of the EKF
    text = re.sub(r"(?m)^runs = .*$", "runs = 2", text)
    text = re.sub(r"(?m)^measurement_sigma_factors = .*$", "measurement_sigma_factors = [1.0]", text)
    text = re.sub(r"(?m)^sigma_ln_factors = .*$", "sigma_ln_factors = [0.0, 1.0]", text)
    text = re.sub(r"(?m)^revolutions = .*$", "revolutions = 2", text)
    text = re.sub(r"(?m)^sample_interval_s = .*$", "sample_interval_s = 1200.0", text)
    path = tmp_path / "tuning.toml"
    path.write_text(text)
    assert main(["filter", str(path), "--tuning", "--method", "ekf", "--seed", "1"]) == 0
    out, err = capsys.readouterr()
    # capsys is not a terminal: plain lines of the 4 runs (the first update's, the last), no \r
    assert re.search(r"(?m)^filter --tuning: 1/4 run \(25 %\), \d+ s$", err), err
    assert re.search(r"(?m)^filter --tuning: 4/4 run \(100 %\), \d+ s$", err) and "\r" not in err, err
    assert "ANEES" in out or "anees" in out.lower()


@pytest.mark.parametrize(("argv", "notice"), [
    (["propagate", "marecs-a", "--revolutions", "1"], True),
    (["propagate", "marecs-a", "--revolutions", "1", "--quiet"], False),
    (["kick", "marecs-a"], True),
    (["scenarios"], None),
])
def test_commands_that_run_kernels_listen_for_compiles(tmp_path, capsys, monkeypatch, argv, notice):
    import contextlib

    seen = []

    @contextlib.contextmanager
    def record(*, quiet):
        seen.append(not quiet)
        yield

    monkeypatch.setattr(_progress, "compile_notice", record)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 0
    assert seen == ([] if notice is None else [notice])  # None: the command runs no kernel, no listener


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_bar_in_a_log_is_occasional_plain_lines(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(_progress.time, "monotonic", lambda: clock[0])
    monkeypatch.setattr(_progress, "SHOW_AFTER_S", 1.0)
    stream = io.StringIO()
    with _progress.bar(800, "montecarlo", unit="sample", quiet=False, stream=stream) as b:
        for _ in range(400):  # 400 updates 0.125 s apart (exact in binary): 50 s of work
            clock[0] += 0.125
            b.update(2)
    lines = stream.getvalue().splitlines()
    # the first update past 1 s, one LINE_EVERY_S = 30 s later, and the end
    assert lines == ["montecarlo: 16/800 sample (2 %), 1 s", "montecarlo: 496/800 sample (62 %), 31 s",
                     "montecarlo: 800/800 sample (100 %), 50 s"], lines
    assert "\r" not in stream.getvalue()
    # work shorter than SHOW_AFTER_S, or quiet: nothing
    quick = io.StringIO()
    with _progress.bar(10, "plan", unit="sample", quiet=False, stream=quick) as b:
        b.update(10)
    with _progress.bar(10, "plan", unit="sample", quiet=True, stream=quick) as b:
        clock[0] += 5.0
        b.update(10)
    assert quick.getvalue() == ""


def test_bar_on_a_terminal_is_tqdm(monkeypatch):
    monkeypatch.setattr(_progress, "SHOW_AFTER_S", 0.0)
    stream = _Terminal()
    with _progress.bar(3, "propagate", unit="pass", quiet=False, stream=stream) as b:
        for _ in range(3):
            b.update(1)
    assert stream.getvalue().startswith("\rpropagate: ")  # tqdm redraws in place (at its own pace)
