"""One home of compilation: the numba options, the plain / compiled / auto switch, kernels compiled on demand.

A `Kernel` is a loop written once in plain Python (scalar code on float64) that runs one of
two ways:

* ``"plain"``: its own source in CPython -- no compiler, no numba start-up;
* ``"compiled"``: compiled by numba (``njit`` with `OPTIONS`; machine code cached on disk
  next to the source, so only the first run after an install compiles, later processes load).

The functions a kernel calls are declared with `helper` or `inline` (numba's public
``register_jitable``): plain Python functions in CPython, compiled into the compiled kernel.
Kernels take ``math`` from `kernel_math` (``from .._jit import kernel_math as math``): the
``math`` functions with numpy float64 results in CPython, the ``math`` functions themselves
when compiled, so that both paths divide by zero alike (inf, as numba's
``error_model="numpy"``).  `standalone` runs one such function by itself on either path (for
its tests); `jit` compiles a loop whose plain counterpart is a separately written reference.

Which path runs is chosen by the switch, and nothing else: a ``path`` argument of the call,
else the innermost ``with use(path)``, else the process default (`set_path`; initially the
environment variable GTOATTITUDE_JIT, else ``"auto"``).  ``"auto"`` compiles when the work
reaches the kernel's threshold -- the larger of the call's work and the work the enclosing
job declared with ``with job(work)`` (the revolution loop declares members x revolutions) --
and runs plain below it: a pure function of the work size, not of what ran before.  A small
job (``gtoattitude propagate marecs-a``: one satellite, three passes) thus neither compiles
nor loads anything; the thresholds sit where the plain path would cost about what loading
the compiled kernel from numba's cache costs in a fresh process (~0.5 s; scripts/bench_kick.py
--compile-time), so a large job compiles once after an install and loads later.

The two paths give the same numbers bit for bit: IEEE arithmetic without fast-math (no
reassociation, no fused multiply-add), integer powers written as products, each operation in
the same order on float64 scalars (numpy float64 in CPython, whose x/0 is inf; floating-point
warnings off), the same libm functions and the correctly rounded square root
(tests/test_jit.py checks every kernel on both paths; the kernels' own tests run on both,
``jit_path`` in tests/conftest.py).
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import threading
import types as pytypes
from collections.abc import Callable, Hashable, Mapping

import numpy as np

#: numba options of every kernel: on-disk cache, no fast-math (IEEE results as numpy, no reassociation or
#: contraction: the vectorised and the one-by-one loops give the same bits), GIL released, IEEE division
#: (x/0 = inf, 0/0 = nan, as numpy) instead of Python's ZeroDivisionError checks
OPTIONS = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}
#: the same for the functions compiled into a kernel (cached with the kernel that calls them)
HELPER_OPTIONS = {k: v for k, v in OPTIONS.items() if k != "cache"}



def _cached_njit(func: Callable, signature=None):
    """``njit(**OPTIONS)(func)`` (compiled now for ``signature`` if given, as ``njit([signature])``),
    whose machine code is not kept when numba's cache cannot be written (a full disk: the
    kernel runs, and compiles again in the next process) instead of failing the run."""
    from numba import njit

    kernel = njit(**OPTIONS)(func)
    cache = getattr(kernel, "_cache", None)  # numba's FunctionCache (enable_caching)
    if cache is not None and hasattr(cache, "save_overload"):
        save = cache.save_overload

        def save_overload(sig, data):
            try:
                save(sig, data)
            except OSError:  # ENOSPC, EDQUOT, EFBIG, EROFS ...: the cache is an optimisation only
                pass

        cache.save_overload = save_overload
    if signature is not None:
        kernel.compile(signature)
        kernel.disable_compile()
    return kernel


PATHS = ("plain", "compiled", "auto")
ENVIRONMENT = "GTOATTITUDE_JIT"


def _checked(path: str, name: str = "path") -> str:
    if path not in PATHS:
        raise ValueError(f"{name} must be one of {', '.join(PATHS)}, got {path!r}")
    return path


_default = _checked(os.environ.get(ENVIRONMENT, "auto"), ENVIRONMENT)
_path: contextvars.ContextVar[str | None] = contextvars.ContextVar("gtoattitude_jit_path", default=None)
_job_work: contextvars.ContextVar[float] = contextvars.ContextVar("gtoattitude_jit_job_work", default=0.0)


def set_path(path: str) -> None:
    """Set the process default of the switch: ``"plain"``, ``"compiled"`` or ``"auto"``."""
    global _default
    _default = _checked(path)


def current_path() -> str:
    """The switch as it stands here: the innermost `use`, else the process default."""
    return _path.get() or _default


@contextlib.contextmanager
def use(path: str):
    """Run the kernels of the block on ``path`` (``"plain"``, ``"compiled"`` or ``"auto"``)."""
    token = _path.set(_checked(path))
    try:
        yield
    finally:
        _path.reset(token)


@contextlib.contextmanager
def job(work: float):
    """Declare the work of the block (e.g. members x revolutions) for ``"auto"``'s threshold decision."""
    token = _job_work.set(max(float(work), _job_work.get()))
    try:
        yield
    finally:
        _job_work.reset(token)


def chosen_path(work: float, threshold: float, path: str | None = None) -> str:
    """``"plain"`` or ``"compiled"``: ``path`` (else `current_path`), with ``"auto"`` resolved by the work size."""
    path = _checked(path) if path is not None else current_path()
    if path == "auto":
        return "compiled" if max(work, _job_work.get()) >= threshold else "plain"
    return path


def helper(func: Callable) -> Callable:
    """``func`` unchanged in CPython, compiled (a call) into the compiled kernels that call it."""
    from numba.extending import register_jitable

    return register_jitable(**HELPER_OPTIONS)(func)


def inline(func: Callable) -> Callable:
    """As `helper`, inlined into the compiled caller (numba IR inlining, so that LLVM can vectorise loops)."""
    from numba.extending import register_jitable

    return register_jitable(inline="always", **HELPER_OPTIONS)(func)


_standalone: dict[Callable, Callable] = {}  # compiled code of `standalone` made in this process (not a path choice)


def standalone(func: Callable, path: str | None = None) -> Callable:
    """A `helper` or `inline` function callable by itself on ``path`` (else the switch; ``"auto"``: compiled).

    For the tests of the one-step functions a kernel calls: compiled alone (``njit`` with
    `OPTIONS`, so cached on disk as a kernel is), or plain as `Kernel.plain` runs code (float
    arguments as float64, floating-point warnings off).
    """
    path = _checked(path) if path is not None else current_path()
    if path == "plain":
        def plain(*args):
            with np.errstate(all="ignore"):
                return func(*_float64_arguments(args))

        return plain
    compiled = _standalone.get(func)
    if compiled is None:
        compiled = _standalone.setdefault(func, _cached_njit(func))
    return compiled


def jit(func: Callable) -> Callable:
    """``func`` compiled with `OPTIONS` on its first call, whatever the switch.

    For loops whose plain counterpart is a separately written reference that their caller
    chooses by its own argument (``spin_resolved``'s RK4 kernel: ``compiled=False`` runs the
    numpy right-hand side built from the models' functions), not the loop's own source.
    """
    return _cached_njit(func)


def _math_namespace():
    """``math`` for kernels: float64 results in CPython (sqrt NaN for x < 0, as compiled), ``math`` when compiled."""
    from numba.extending import overload

    namespace = pytypes.ModuleType("gtoattitude._jit.kernel_math", "math for kernels (gtoattitude._jit)")
    for name in ("pi", "e", "tau", "inf", "nan"):
        setattr(namespace, name, getattr(math, name))

    def one(f):
        def plain(x):
            return np.float64(f(x))

        overload(plain, inline="always")(lambda x: lambda x: f(x))
        return plain

    def two(f):
        def plain(x, y):
            return np.float64(f(x, y))

        overload(plain, inline="always")(lambda x, y: lambda x, y: f(x, y))
        return plain

    for name in ("exp", "erfc", "erf", "tan", "atan", "acos", "asin", "sin", "cos", "log"):
        setattr(namespace, name, one(getattr(math, name)))
    namespace.atan2 = two(math.atan2)
    # libm's hypot, as compiled (CPython's math.hypot has its own algorithm: 0.6 % of results differ by one ulp)
    def hypot(x, y):
        return np.hypot(x, y)

    overload(hypot, inline="always")(lambda x, y: lambda x, y: math.hypot(x, y))
    namespace.hypot = hypot

    def sqrt(x):
        return np.sqrt(x)  # correctly rounded as math.sqrt

    overload(sqrt, inline="always")(lambda x: lambda x: math.sqrt(x))
    namespace.sqrt = sqrt
    return namespace


kernel_math = _math_namespace()


def _float64_arguments(args):
    """Python floats (also inside tuples) as numpy float64, so that the plain path's arithmetic is numpy's."""
    return tuple(np.float64(a) if isinstance(a, float) else
                 tuple(np.float64(x) if isinstance(x, float) else x for x in a) if isinstance(a, tuple) else a
                 for a in args)


#: every `Kernel` made, in order (the benchmarks compile them all before timing compiled code)
KERNELS: list[Kernel] = []


class Kernel:
    """A loop run as plain Python or compiled by numba, as the switch says (module docstring).

    Parameters
    ----------
    func : function
        The kernel's Python source (not decorated); what it calls is `helper` / `inline`.
    threshold : float
        Work (in the units of the calls' ``work``, e.g. members) from which ``"auto"`` compiles.
    signatures : dict, optional
        key -> numba signature of the specialisation for ``key``: one compiled function per
        key, no other argument types compiled.  None: numba compiles for the argument types
        of each call.
    """

    def __init__(self, func: Callable, *, threshold: float, signatures: Mapping[Hashable, object] | None = None):
        self.func, self.threshold = func, threshold
        self.signatures = None if signatures is None else dict(signatures)
        self._compiled: dict[Hashable, Callable] = {}  # compiled code made in this process (not a path choice)
        self._lock = threading.Lock()
        KERNELS.append(self)

    def __call__(self, work: float, *args, key: Hashable = None, path: str | None = None):
        """Run the kernel on ``args`` (``work`` units of work, specialisation ``key``) on the chosen path."""
        return self.pick(work, key, path)(*args)

    def pick(self, work: float, key: Hashable = None, path: str | None = None) -> Callable:
        """What runs ``work`` units of work: the compiled specialisation for ``key``, or `plain` (`chosen_path`)."""
        # `chosen_path` written out: this runs once per kernel call (a few per perigee pass)
        path = (_path.get() or _default) if path is None else _checked(path)
        if path == "auto":
            path = "compiled" if work >= self.threshold or _job_work.get() >= self.threshold else "plain"
        if path == "compiled":
            kernel = self._compiled.get(key)
            return kernel if kernel is not None else self.compiled(key)
        return self.plain

    def plain(self, *args):
        """The kernel's source in CPython on ``args``, floats as numpy float64, floating-point warnings off."""
        with np.errstate(all="ignore"):
            return self.func(*_float64_arguments(args))

    def compiled(self, key: Hashable = None) -> Callable:
        """The compiled specialisation for ``key`` (loaded from numba's cache, or compiled, on first use)."""
        kernel = self._compiled.get(key)
        if kernel is None:
            with self._lock:
                kernel = self._compiled.get(key)
                if kernel is None:  # with signatures: compiled (or loaded) now, for this signature only
                    kernel = _cached_njit(self.func, None if self.signatures is None else self.signatures[key])
                    self._compiled[key] = kernel
        return kernel

    def compile_all(self) -> None:
        """Every specialisation compiled (or loaded from the cache): for benchmarks that time compiled code."""
        for key in self.signatures or ():
            self.compiled(key)
