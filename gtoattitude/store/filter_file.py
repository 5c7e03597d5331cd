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
  ``n_invalid``.  From a telemetry file (``estimation/telemetry.py``) instead of ``aspect``:
  ``kind``, ``sensor``, ``value`` and ``sigma`` (M,) of ``estimation.measurements.MeasurementSet``
  and the attribute ``earth_sensors`` (their names, in ``sensor`` order); the state then ends
  with the estimated Earth-sensor biases (``state_names``);
* ``/<method>`` for each of ``ekf``, ``ukf`` run: node arrays ``time``, ``kind``, ``index``,
  ``spin_axis`` (K, 3), ``covariance`` (K, n, n) (axis block in the East/North basis of the
  estimate), ``scale_factor``, ``bias``, ``extra_bias`` (K, E) when the state has Earth-sensor
  biases, ``spin_axis_prior``, ``covariance_prior``;
  measurement arrays ``residual``, ``innovation_variance``, ``nis``, ``posterior_residual``,
  ``flag``; with truth also ``truth_axis`` (K, 3), ``error`` (K, n), ``nees`` (K,);
  attributes ``status``, ``status_name``, ``message``, ``gate``, ``n_gated``.  The subgroup
  ``smoothed`` holds ``spin_axis``, ``covariance``, ``scale_factor``, ``bias`` (and
  ``error``, ``nees``) of the RTS smoother.

h5py is imported inside the functions (outputs/ is the only place that uses it).
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np

from .. import __version__
from .paths import atomic_hdf5

FORMAT_NAME = "gtoattitude-filter"
FORMAT_VERSION = 1
_COMPRESSION = dict(compression="gzip", compression_opts=4, shuffle=True)


def put_dataset(group, name: str, data, units: str = "") -> None:
    """Dataset ``name`` in ``group`` (gzip-compressed unless scalar or empty) with a ``units`` attribute."""
    data = np.asarray(data)
    if data.size == 0 or data.ndim == 0:
        ds = group.create_dataset(name, data=data)
    else:
        ds = group.create_dataset(name, data=data, **_COMPRESSION)
    if units:
        ds.attrs["units"] = units


def _history(group, history) -> None:
    put_dataset(group, "spin_axis", history.spin_axis, "-")
    put_dataset(group, "covariance", history.covariance, "rad^2 (axis block, East/North basis), -, rad")
    put_dataset(group, "scale_factor", history.scale_factor, "-")
    put_dataset(group, "bias", history.bias, "rad")
    if history.extra_bias.shape[-1]:
        put_dataset(group, "extra_bias", history.extra_bias, "rad (the Earth-sensor biases ending state_names)")


def _scores(group, history, names, truth_nodes, k_true, b_true) -> None:
    from ..estimation.consistency import estimation_error, nees

    put_dataset(group, "error", estimation_error(history, names, truth_nodes, k_true, b_true), "rad, -, rad")
    put_dataset(group, "nees", nees(history, names, truth_nodes, k_true, b_true), "-")


def write_filter_file(path, run, *, truth=None, run_index: int = 0, scenario_text: str, scenario_name: str,
                      scenario_source: str, seed: int | None, measurements_source: str = "simulated",
                      epoch=None, overwrite: bool = False) -> Path:
    """Write one filter run (``estimation.filter_runs.RunOutput``) to ``path`` atomically.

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
    epoch : numpy.datetime64, optional
        Scenario epoch (UTC) of the node times; default ``truth.epoch`` (needed without truth).
    overwrite : bool

    Returns
    -------
    Path
    """
    first = next(iter(run.results.values()))
    names = first.state_names
    with atomic_hdf5(path, overwrite=overwrite) as f:
        root = {
            "format": FORMAT_NAME, "kind": "filter", "format_version": FORMAT_VERSION,
            "gtoattitude_version": __version__, "scenario_name": scenario_name,
            "scenario_source": scenario_source, "scenario_toml": scenario_text,
            "seed": -1 if seed is None else int(seed), "methods": ", ".join(run.results),
            "state_names": ", ".join(names), "measurements_source": measurements_source,
            "created_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        }
        epoch = truth.epoch if epoch is None and truth is not None else epoch
        if epoch is not None:
            root["epoch"] = str(np.datetime_as_string(np.datetime64(epoch, "ms"), unit="ms")) + "Z"
        for key, value in root.items():
            f.attrs[key] = value
        if truth is not None:
            g = f.create_group("truth")
            put_dataset(g, "pass_times", truth.pass_times, "s")
            put_dataset(g, "spin_axis0", truth.spin_axis0, "-")
            put_dataset(g, "spin_axis_after", truth.after[run_index], "-")
            put_dataset(g, "density_factor", truth.density_factor[run_index], "-")
            g.attrs["scale_factor"] = run.k_true
            g.attrs["bias"] = run.b_true
        m = f.create_group("measurements")
        data = run.data
        put_dataset(m, "time", data.times, "s")
        put_dataset(m, "sun", data.sun, "-")
        if hasattr(data, "kind"):  # a MeasurementSet (telemetry): every row is used, none dropped
            put_dataset(m, "kind", data.kind, "code (0 sun_aspect, 1 chord_width, 2 dihedral, 3 nadir_angle)")
            put_dataset(m, "sensor", data.sensor, "index into earth_sensors (-1: Sun sensor)")
            put_dataset(m, "value", data.value, "rad")
            put_dataset(m, "sigma", data.sigma, "rad")
            m.attrs["earth_sensors"] = ", ".join(s.name for s in data.earth_sensors)
            m.attrs.update(n_eclipse=0, n_out_of_range=0, n_invalid=0)
        else:
            put_dataset(m, "aspect", data.aspect, "rad")
            if data.truth_aspect is not None:
                put_dataset(m, "truth_aspect", data.truth_aspect, "rad")
            put_dataset(m, "is_outlier", data.is_outlier, "bool")
            for key in ("n_eclipse", "n_out_of_range", "n_invalid"):
                m.attrs[key] = getattr(data, key)
        for method, res in run.results.items():
            g = f.create_group(method)
            post, prior = res.posterior, res.prior
            put_dataset(g, "time", post.time, "s")
            put_dataset(g, "kind", post.kind, "code (0 initial, 1 measurement, 2 perigee pass)")
            put_dataset(g, "index", post.index, "index into /measurements or the passes (-1: initial)")
            _history(g, post)
            put_dataset(g, "spin_axis_prior", prior.spin_axis, "-")
            put_dataset(g, "covariance_prior", prior.covariance, "rad^2, -, rad")
            for name, units in (("residual", "rad"), ("innovation_variance", "rad^2"), ("nis", "-"),
                                ("posterior_residual", "rad"), ("flag", "code (0 accepted, 1 gated, 2 not processed)")):
                put_dataset(g, name, getattr(res, name), units)
            g.attrs.update(status=res.status, status_name=_status_name(res.status), message=res.message,
                           gate=res.gate, n_gated=res.n_gated)
            if truth is not None:
                put_dataset(g, "truth_axis", run.truth_nodes, "-")
                _scores(g, post, names, run.truth_nodes, run.k_true, run.b_true)
            if method in run.smoothed:
                s = g.create_group("smoothed")
                _history(s, run.smoothed[method])
                if truth is not None:
                    _scores(s, run.smoothed[method], names, run.truth_nodes, run.k_true, run.b_true)
    return Path(path)


def read_tree(path, format_name: str, what: str) -> dict:
    """A result file of root ``format == format_name`` as nested dicts of arrays (``"attrs"``: attributes).

    Raises ``FileNotFoundError`` (no such file) or ``ValueError`` (another format), naming ``what``.
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist")

    def walk(group) -> dict:
        out = {"attrs": dict(group.attrs)}
        for name, item in group.items():
            out[name] = walk(item) if isinstance(item, h5py.Group) else item[()]
        return out

    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != format_name:
            raise ValueError(f"{str(path)!r} is not a gtoattitude {what} (format = {f.attrs.get('format')!r})")
        return walk(f)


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
    return read_tree(path, FORMAT_NAME, "filter file")
