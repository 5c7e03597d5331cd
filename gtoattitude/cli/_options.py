"""Checks of command-line values shared by several commands, made before any work starts.

Each raises ``ValueError`` with a one-line message naming the option, its value and the
allowed range (``cli.main`` prints it and exits with code 2).
"""

from __future__ import annotations

import os

SEED_MAX = 2**63 - 1
"""Largest seed: seeds are stored as int64 attributes of the output files."""

SEED_HELP = "random seed (default 0; with --resume, the interrupted run's)"
SEED_HELP_NO_RESUME = "random seed (default 0)"


def default_output(scenario_name: str, command: str) -> str:
    """The result file of ``command`` when ``-o`` is not given: ``<scenario stem>-<command>.h5``.

    The stem is `store.paths.file_stem` of the scenario's name (never a path, never empty).
    """
    from ..store.paths import file_stem

    return f"{file_stem(scenario_name)}-{command}.h5"


def run_seed(seed: int | None, resumed: int | None = None) -> int:
    """The seed a run uses: ``--seed`` if given, else the resumed run's (``resumed``), else
    ``store.run_resume.DEFAULT_SEED``."""
    from ..store.run_resume import DEFAULT_SEED

    check_seed(seed)
    if seed is not None:
        return int(seed)
    return DEFAULT_SEED if resumed is None else int(resumed)

PASS_OVERHEAD_BYTES = 1024
"""Memory per pass shared by all members (the precomputed pass geometry of the shared-orbit
loop): 890 B per pass peak measured with ``tracemalloc`` for one MARECS-A member over 2e4
and 4e4 revolutions (of which 322 B are its records), rounded up."""

MEMBER_PASS_BYTES = 800
"""Memory per member and pass: the 322 B of the recorded fields (``RECORD_FIELDS``), 388 B
peak measured with ``tracemalloc`` for 100 members over 2000 and 4000 revolutions, doubled
for the copy the run file is written from."""


MONTECARLO_MEMBER_PASS_BYTES = 16
"""Memory per member and pass of a Monte Carlo chunk, which records only |delta z| (8 B): 9.5 to
11 B peak measured with ``tracemalloc`` for 2048 MARECS-A members over 400 and 800 revolutions,
rounded up."""


MONTECARLO_SAMPLE_BYTES = 512
"""Disk per sample of a Monte Carlo file: 235 B measured for ``montecarlo marecs-a`` (4096 samples,
gzip), rounded up for scenarios with more dispersed inputs (8 B per input and sample)."""


def check_disk(output, n_samples: int, *, sample_bytes: int = MONTECARLO_SAMPLE_BYTES,
               option: str = "--samples") -> None:
    """Refuse a run whose output file would not fit on the disk of its folder."""
    import shutil
    from pathlib import Path

    folder = Path(output).parent if str(Path(output).parent) else Path(".")
    needed, free = n_samples * sample_bytes, shutil.disk_usage(folder).free
    if needed > free:
        raise ValueError(f"{option} {n_samples} needs about {needed / 2**30:.3g} GiB of disk for {output}, more than "
                         f"the {free / 2**30:.3g} GiB free in {str(folder)!r}; use fewer samples or another folder")


def check_seed(seed: int | None, option: str = "--seed") -> None:
    """Refuse a seed outside [0, 2**63 - 1] (the files store it as int64)."""
    if seed is not None and not 0 <= seed <= SEED_MAX:
        raise ValueError(f"{option} must be an integer in [0, 2**63 - 1], got {seed}")


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(n_revolutions: int, members_in_memory: int, *, member_pass_bytes: int = MEMBER_PASS_BYTES,
                 option: str = "--revolutions") -> None:
    """Refuse a run whose per-pass records would not fit in the available memory.

    The revolution loop keeps every pass of the members it propagates at once in memory
    (:data:`PASS_OVERHEAD_BYTES` + ``member_pass_bytes`` per member, per pass).
    """
    needed = n_revolutions * (PASS_OVERHEAD_BYTES + member_pass_bytes * members_in_memory)
    free = available_memory()
    if free is not None and needed > free:
        raise ValueError(f"{option} {n_revolutions} with {members_in_memory} member(s) in memory needs about "
                         f"{needed / 2**30:.3g} GiB for the per-pass records, more than the {free / 2**30:.3g} GiB "
                         "available; use fewer revolutions or samples")
