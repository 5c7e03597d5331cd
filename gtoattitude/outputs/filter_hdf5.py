"""HDF5 filter files (``gtoattitude filter``): truth, measurements, estimates, covariances, residuals.

Written atomically like the run files (temporary file in the destination folder, then
``os.replace``).  Layout (angles in rad, times in s from the root attribute ``epoch``):

* root attributes: ``format = "gtoattitude-filter"``, ``kind = "filter"`` (what
  ``gtoattitude plot`` dispatches on), ``format_version``, ``gtoattitude_version``,
  ``scenario_name``, ``scenario_source``, ``scenario_toml``, ``seed`` (-1: none),
  ``epoch`` (ISO UTC), ``methods``, ``state_names``, ``measurements_source``
  ("simulated" or the CSV path), ``created_utc``;
* ``/truth`` (simulated truth; absent for measured data): ``pass_times`` (P,),
  ``spin_axis0`` (3,), ``spin_axis_after`` (P, 3), ``density_factor`` (P,), attributes
  ``scale_factor`` and ``bias``;
* ``/measurements``: ``time`` (M,), ``aspect`` (M,), ``sun`` (M, 3), and for simulated
  data ``truth_aspect`` and ``is_outlier``; attributes ``n_eclipse``, ``n_out_of_range``,
  ``n_invalid``;
* ``/<method>`` for each of ``ekf``, ``ukf`` run: node arrays ``time``, ``kind``, ``index``,
  ``spin_axis`` (K, 3), ``covariance`` (K, n, n) (axis block in the East/North basis of the
  estimate), ``scale_factor``, ``bias``, ``spin_axis_prior``, ``covariance_prior``;
  measurement arrays ``residual``, ``innovation_variance``, ``nis``, ``posterior_residual``,
  ``flag``; with truth also ``truth_axis`` (K, 3), ``error`` (K, n), ``nees`` (K,);
  attributes ``status``, ``status_name``, ``message``, ``gate``, ``n_gated``.  The subgroup
  ``smoothed`` holds ``spin_axis``, ``covariance``, ``scale_factor``, ``bias`` (and
  ``error``, ``nees``) of the RTS smoother.

h5py is imported inside the functions (outputs/ is the only place that uses it).
"""

from __future__ import annotations

import datetime as _dt
import os
import tempfile
from pathlib import Path

import numpy as np

from .. import __version__
from .hdf5 import check_output_path, default_file_mode

FORMAT_NAME = "gtoattitude-filter"
FORMAT_VERSION = 1
_COMPRESSION = dict(compression="gzip", compression_opts=4, shuffle=True)


def _put(group, name: str, data, units: str = "") -> None:
    data = np.asarray(data)
    if data.size == 0 or data.ndim == 0:
        ds = group.create_dataset(name, data=data)
    else:
        ds = group.create_dataset(name, data=data, **_COMPRESSION)
    if units:
        ds.attrs["units"] = units


def _history(group, history) -> None:
    _put(group, "spin_axis", history.spin_axis, "-")
    _put(group, "covariance", history.covariance, "rad^2 (axis block, East/North basis), -, rad")
    _put(group, "scale_factor", history.scale_factor, "-")
    _put(group, "bias", history.bias, "rad")


def _scores(group, history, names, truth_nodes, k_true, b_true) -> None:
    from ..estimation.consistency import estimation_error, nees

    _put(group, "error", estimation_error(history, names, truth_nodes, k_true, b_true), "rad, -, rad")
    _put(group, "nees", nees(history, names, truth_nodes, k_true, b_true), "-")


def write_filter_file(path, run, *, truth=None, run_index: int = 0, scenario_text: str, scenario_name: str,
                      scenario_source: str, seed: int | None, measurements_source: str = "simulated",
                      overwrite: bool = False) -> Path:
    """Write one filter run (``estimation.runner.RunOutput``) to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
    run : RunOutput
    truth : TruthArc, optional
        The simulated truth; omit for measured data (then no errors or NEES are stored).
    run_index : int
        Which run of ``truth`` ``run`` is.
    scenario_text, scenario_name, scenario_source : str
    seed : int or None
    measurements_source : str
    overwrite : bool

    Returns
    -------
    Path
    """
    import h5py

    path = check_output_path(path, overwrite=overwrite)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.",
                                    suffix=".tmp")
    os.close(fd)
    first = next(iter(run.results.values()))
    names = first.state_names
    try:
        with h5py.File(tmp_name, "w") as f:
            root = {
                "format": FORMAT_NAME, "kind": "filter", "format_version": FORMAT_VERSION,
                "gtoattitude_version": __version__, "scenario_name": scenario_name,
                "scenario_source": scenario_source, "scenario_toml": scenario_text,
                "seed": -1 if seed is None else int(seed), "methods": ", ".join(run.results),
                "state_names": ", ".join(names), "measurements_source": measurements_source,
                "created_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
            }
            if truth is not None:
                root["epoch"] = str(np.datetime_as_string(truth.epoch, unit="ms")) + "Z"
            for key, value in root.items():
                f.attrs[key] = value
            if truth is not None:
                g = f.create_group("truth")
                _put(g, "pass_times", truth.pass_times, "s")
                _put(g, "spin_axis0", truth.spin_axis0, "-")
                _put(g, "spin_axis_after", truth.after[run_index], "-")
                _put(g, "density_factor", truth.density_factor[run_index], "-")
                g.attrs["scale_factor"] = run.k_true
                g.attrs["bias"] = run.b_true
            m = f.create_group("measurements")
            data = run.data
            _put(m, "time", data.times, "s")
            _put(m, "aspect", data.aspect, "rad")
            _put(m, "sun", data.sun, "-")
            if data.truth_aspect is not None:
                _put(m, "truth_aspect", data.truth_aspect, "rad")
            _put(m, "is_outlier", data.is_outlier, "bool")
            for key in ("n_eclipse", "n_out_of_range", "n_invalid"):
                m.attrs[key] = getattr(data, key)
            for method, res in run.results.items():
                g = f.create_group(method)
                post, prior = res.posterior, res.prior
                _put(g, "time", post.time, "s")
                _put(g, "kind", post.kind, "code (0 initial, 1 measurement, 2 perigee pass)")
                _put(g, "index", post.index, "index into /measurements or the passes (-1: initial)")
                _history(g, post)
                _put(g, "spin_axis_prior", prior.spin_axis, "-")
                _put(g, "covariance_prior", prior.covariance, "rad^2, -, rad")
                for name, units in (("residual", "rad"), ("innovation_variance", "rad^2"), ("nis", "-"),
                                    ("posterior_residual", "rad"), ("flag", "code (0 accepted, 1 gated, 2 not processed)")):
                    _put(g, name, getattr(res, name), units)
                g.attrs.update(status=res.status, status_name=_status_name(res.status), message=res.message,
                               gate=res.gate, n_gated=res.n_gated)
                if truth is not None:
                    _put(g, "truth_axis", run.truth_nodes, "-")
                    _scores(g, post, names, run.truth_nodes, run.k_true, run.b_true)
                if method in run.smoothed:
                    s = g.create_group("smoothed")
                    _history(s, run.smoothed[method])
                    if truth is not None:
                        _scores(s, run.smoothed[method], names, run.truth_nodes, run.k_true, run.b_true)
        os.chmod(tmp_name, default_file_mode())
        os.replace(tmp_name, path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    return path


def _status_name(code: int) -> str:
    from ..estimation.result import STATUS

    return STATUS[int(code)]


def is_filter_file(path) -> bool:
    """True if ``path`` is an HDF5 file written by :func:`write_filter_file` (root ``kind = "filter"``)."""
    import h5py

    if not h5py.is_hdf5(path):
        return False
    with h5py.File(path, "r") as f:
        return f.attrs.get("kind") == "filter"


def read_filter_file(path) -> dict:
    """Read a filter file into nested dicts of arrays; ``"attrs"`` keys hold the attributes.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a filter file (wrong ``format``).
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"filter file {str(path)!r} does not exist")

    def walk(group) -> dict:
        out = {"attrs": dict(group.attrs)}
        for name, item in group.items():
            out[name] = walk(item) if isinstance(item, h5py.Group) else item[()]
        return out

    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT_NAME:
            raise ValueError(f"{str(path)!r} is not a gtoattitude filter file (format = {f.attrs.get('format')!r})")
        return walk(f)
