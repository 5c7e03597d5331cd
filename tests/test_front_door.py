"""The front door: ``from gtoattitude import ...`` gives every public name, cheaply.

``import gtoattitude`` must not load numba, scipy or matplotlib (they cost seconds); importing
every module of the package -- what ``pytest --doctest-modules`` does -- must not load the
optional Dask or Basilisk.  Both run in a fresh interpreter, whose ``sys.modules`` is clean.
"""

import importlib
import subprocess
import sys

import pytest

import gtoattitude

HEAVY = ("numpy", "numba", "scipy", "matplotlib", "h5py")
OPTIONAL = ("dask", "distributed", "Basilisk")


def _fresh(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


def test_import_is_cheap():
    loaded = _fresh(f"import sys, gtoattitude; print([m for m in {HEAVY!r} if m in sys.modules])")
    assert loaded.strip() == "[]"


@pytest.mark.parametrize("name", [n for n in gtoattitude.__all__ if n != "__version__"])
def test_every_public_name_is_its_home_modules_object(name):
    module, _, attribute = gtoattitude._HOMES[name].partition(":")
    home = importlib.import_module(f"gtoattitude.{module}")
    assert getattr(gtoattitude, name) is getattr(home, attribute or name)
    assert name in dir(gtoattitude)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'gtoattitude' has no attribute 'perigee_kik'"):
        gtoattitude.perigee_kik  # noqa: B018


def test_importing_every_module_leaves_the_optional_dependencies_alone():
    code = (
        "import importlib, pkgutil, sys, gtoattitude\n"
        "names = [m.name for m in pkgutil.walk_packages(gtoattitude.__path__, 'gtoattitude.')"
        " if not m.name.endswith('__main__')]\n"
        "for name in names: importlib.import_module(name)\n"
        f"print(len(names), [m for m in {OPTIONAL!r} if m in sys.modules])"
    )
    count, loaded = _fresh(code).split(" ", 1)
    assert int(count) > 40 and loaded.strip() == "[]"  # > 40: the walk found the package's modules
