"""Numba kernels compiled only when compiling pays: otherwise their own source runs in CPython.

Compiling the kick kernel costs ~15 s of CPU once after an install (numba caches the machine
code in ``__pycache__``), loading it from that cache ~0.5 s in a fresh process (most of it
numba's set-up of its code generator), while one member of one perigee pass costs ~0.5 ms when
the same source runs in plain CPython.  A call of an `OnDemand` kernel therefore runs

1. the compiled kernel when this process has it;
2. otherwise the kernel's *plain twin* -- the same Python function, with every numba function
   it calls replaced by its own twin -- while the work done that way in this process (``work``
   of the calls: members) stays within ``load_budget``;
3. beyond that, the compiled kernel from numba's on-disk cache when it is there (loaded);
4. otherwise the plain twin while the work stays within ``budget``;
5. beyond that, compiles the kernel (numba caches it) and runs it.

This is the rent-or-buy rule: the plain twin serves until what it has cost reaches about a
load or a compilation (budgets = load or compile seconds / plain seconds per unit of work,
measured by scripts/bench_kick.py --compile-time), so a small job -- ``gtoattitude propagate
marecs-a`` (one satellite, three passes), one ``gtoattitude kick`` -- neither compiles nor
loads anything, and a long or large one pays at most about twice the compilation.

The twin gives the kernel's numbers bit for bit: the kernels use IEEE arithmetic without
fast-math (no reassociation, no fused multiply-add), integer powers are written as products,
and the twin runs each operation in the kernel's order on float64 scalars (``numpy.float64``,
whose x/0 is inf, as numba's ``error_model="numpy"``; warnings off) with the same libm
functions (``math``) and the correctly rounded square root.  Which path served a call can thus
not change a result (tests/propagator/test_on_demand.py checks the two paths for equality on
every kernel that uses this module).
"""

from __future__ import annotations

import math
import threading
import types as pytypes
from collections.abc import Callable, Hashable, Mapping

import numpy as np

#: math functions the twins call, returning numpy float64 (so that later divisions by zero give inf)
_FLOAT_FUNCTIONS = ("exp", "erfc", "erf", "tan", "atan", "atan2", "acos", "asin", "sin", "cos", "log", "hypot")


def _float64_result(f):
    return lambda *args: np.float64(f(*args))


#: ``math`` as the twins see it: float64 results; sqrt from numpy (correctly rounded as math.sqrt, NaN for x < 0 as
#: numba's instead of ValueError)
_TWIN_MATH = pytypes.SimpleNamespace(**{name: getattr(math, name) for name in dir(math) if not name.startswith("_")})
for _name in _FLOAT_FUNCTIONS:
    setattr(_TWIN_MATH, _name, _float64_result(getattr(math, _name)))
_TWIN_MATH.sqrt = np.sqrt

_twin_namespaces: dict[int, dict] = {}

#: every `OnDemand` kernel, in the order made (scripts/bench_*.py compile them; tests run them both ways)
KERNELS: list[OnDemand] = []


def _is_dispatcher(value) -> bool:
    from numba.core.dispatcher import Dispatcher

    return isinstance(value, Dispatcher)


def _twin_namespace(module_globals: dict) -> dict:
    """The globals of a module's twins: its numba functions replaced by their twins, ``math`` by `_TWIN_MATH`."""
    key = id(module_globals)
    if key not in _twin_namespaces:
        namespace = dict(module_globals)
        _twin_namespaces[key] = namespace
        for name, value in module_globals.items():
            if _is_dispatcher(value):
                namespace[name] = plain_twin(value.py_func)
            elif value is math:
                namespace[name] = _TWIN_MATH
    return _twin_namespaces[key]


def plain_twin(func: Callable) -> Callable:
    """``func`` (a Python function or the ``py_func`` of a numba function) with its module's numba functions as twins.

    Only the numba functions of ``func``'s own module are replaced (the kernels keep what they
    call in their module, as numba's cache requires).  Float arguments should be numpy float64
    (`OnDemand` converts them).
    """
    func = getattr(func, "py_func", func)
    return pytypes.FunctionType(func.__code__, _twin_namespace(func.__globals__), func.__name__, func.__defaults__,
                                func.__closure__)


def _float64_arguments(args):
    """Python floats (also inside tuples) as numpy float64, so that the twin's arithmetic is numpy's."""
    return tuple(np.float64(a) if isinstance(a, float) else
                 tuple(np.float64(x) if isinstance(x, float) else x for x in a) if isinstance(a, tuple) else a
                 for a in args)


class OnDemand:
    """A numba kernel run compiled, or as its plain twin while that is cheaper (module docstring).

    Parameters
    ----------
    func : function
        The kernel's Python source (not decorated).
    options : dict
        ``numba.njit`` options (``cache=True`` among them: the on-disk cache is what step 3 of
        the module docstring looks in).
    signatures : dict
        key -> numba signature of the specialisation for ``key`` (one compiled function per key;
        no other argument types are compiled).
    budget : float
        Work (in the units of the calls' ``work``) that the plain twin may do in this process
        before the kernel is compiled.
    load_budget : float
        The same before the kernel is loaded from numba's cache (at most ``budget``).
    """

    def __init__(self, func: Callable, *, options: dict, signatures: Mapping[Hashable, object], budget: float,
                 load_budget: float = 0.0):
        self.func, self.options, self.signatures = func, options, dict(signatures)
        self.budget, self.load_budget = budget, min(load_budget, budget)
        self.plain_work = 0.0
        self._compiled: dict[Hashable, Callable] = {}
        self._not_on_disk: set[Hashable] = set()
        self._plain: Callable | None = None
        self._lock = threading.Lock()
        KERNELS.append(self)

    def __call__(self, work: float, *args, key: Hashable = None):
        """Run the kernel on ``args`` (``work`` units of work, specialisation ``key``) by the rule above."""
        return self.pick(work, key)(*args)

    def pick(self, work: float, key: Hashable = None) -> Callable:
        """What runs a call of ``work`` units of work for ``key``: the compiled kernel, or `run_plain` (rule above)."""
        kernel = self._compiled.get(key)
        if kernel is None:
            kernel = self._choose(work, key)
            if kernel is None:
                return self.run_plain
        return kernel

    def run_plain(self, *args):
        """The plain twin (`plain_twin` of ``func``) on ``args``, floats as numpy float64, floating-point warnings off."""
        if self._plain is None:
            self._plain = plain_twin(self.func)
        with np.errstate(all="ignore"):
            return self._plain(*_float64_arguments(args))

    def _choose(self, work: float, key: Hashable):
        """The compiled kernel (loaded or compiled) once a budget is spent, else None (the twin): steps 2-5."""
        with self._lock:
            if key in self._compiled:
                return self._compiled[key]
            if self.plain_work + work <= self.load_budget:
                self.plain_work += work
                return None
            if key not in self._not_on_disk:
                kernel = self._load(key)
                if kernel is not None:
                    return kernel
                self._not_on_disk.add(key)
            if self.plain_work + work <= self.budget:
                self.plain_work += work
                return None
            return self.compile(key)

    def _dispatcher(self):
        from numba import njit

        return njit(**self.options)(self.func)

    def _load(self, key: Hashable):
        """The specialisation for ``key`` from numba's on-disk cache (None when absent or stale)."""
        from numba.core.compiler_lock import global_compiler_lock

        dispatcher = self._dispatcher()
        signature = self.signatures[key]
        with global_compiler_lock:  # as numba's Dispatcher.compile does before compiling
            cres = dispatcher._cache.load_overload(signature, dispatcher.targetctx)
            if cres is None:
                return None
            dispatcher.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
            dispatcher.add_overload(cres)
        return self._keep(key, dispatcher)

    def compile(self, key: Hashable = None) -> Callable:
        """The compiled specialisation for ``key``: compiled now (or loaded from the cache) if not yet in memory."""
        if key not in self._compiled:
            dispatcher = self._dispatcher()
            dispatcher.compile(self.signatures[key])
            self._keep(key, dispatcher)
        return self._compiled[key]

    def compile_all(self) -> None:
        """Every specialisation compiled (or loaded from the cache): for benchmarks that time the compiled kernel."""
        for key in self.signatures:
            self.compile(key)

    def _keep(self, key: Hashable, dispatcher):
        dispatcher.disable_compile()  # only the signature given: other argument types raise TypeError
        self._compiled[key] = dispatcher
        return dispatcher
