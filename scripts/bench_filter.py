"""Measurements processed per second by the EKF and the UKF (one core), 1e4-measurement run.

Problem: the built-in ``filter-tuning`` scenario (MARECS-A, 3 passes) with one Sun-sensor sample
every 8 s instead of 60 s, which gives ~1.1e4 measurements; state (d_1, d_2, k).  Timed: the
filter alone (``run_ekf`` / ``run_ukf``), then the RTS smoother.  Baseline, measured in the
same run: a bare filterpy ``ExtendedKalmanFilter.update`` loop of the same dimension with a
linear measurement (the floor set by filterpy itself); the ratio shows our per-step overhead
(tangent-plane charts, re-centering, gating, records).

Second part (issue 12): the one-day ``marecs-a-ses`` arc (~1440 Sun aspect + ~1620 Earth-sensor
chord/dihedral measurements, three passes), timed for the batch least squares
(``mixed.run_batch``: two-cone start, Levenberg-Marquardt, editing, covariance) and for the EKF
with the mounting biases as states on the same data; target <= 1 s each on one core (each
figure is printed with its ratio to that target).  Baselines in the same run: one vectorised
evaluation of the measurement model over all rows (the floor of one batch iteration) and the
bare filterpy loop above; the Earth-sensor kernel's fast path against its quartic reference;
the EKF's closed-form scalar update (``ekf.joseph_update``) against the same run through
filterpy's ``ExtendedKalmanFilter.update`` (the reference path, CPU time, with the relative
difference of the covariances); and the filters' one-row horizon kernel (``crossing_row``,
``models/earth_sensor.py``) compiled against the same source run as plain Python over the same
rows.

Run: ``python scripts/bench_filter.py`` (OPENBLAS_NUM_THREADS=1 is set unless given; pin to one core
with ``taskset -c 0`` if available).  The targets are for a quiet machine: compare CPU times.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: the targets are CPU times on one core

import time
from dataclasses import replace

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from gtoattitude.estimation.config import load_filter_scenario
from gtoattitude.estimation.ekf import EKFBackend, run_ekf
from gtoattitude.estimation.engine import FilterProblem, run_filter
from gtoattitude.estimation.filter_runs import run_one, simulate_truth
from gtoattitude.estimation.smoother import smooth
from gtoattitude.estimation.ukf import run_ukf

TARGET = 1.0
"""s, the issue-12 target for the batch and for the EKF on the one-day mixed arc (one core)."""


def baseline_rate(n: int, dim: int) -> float:
    """Updates per second of a bare filterpy EKF with a linear scalar measurement."""
    kf = ExtendedKalmanFilter(dim_x=dim, dim_z=1)
    kf.x = np.zeros(dim)
    H = np.zeros((1, dim))
    H[0, 0] = 1.0
    R = np.array([[1e-6]])
    zs = np.random.default_rng(0).normal(0.0, 1e-3, n)
    start = time.perf_counter()
    for z in zs:
        kf.update(np.array([z]), lambda x: H, lambda x: x[:1], R=R)
    return n / (time.perf_counter() - start)


def main() -> None:
    scenario, fsc = load_filter_scenario("filter-tuning")
    fsc = replace(fsc, sensor=replace(fsc.sensor, sample_interval=8.0), smoother=False)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=1)
    run = run_one(truth, fsc, 0, seed=1, methods=("ekf",))
    m = len(run.data)
    kicks = replace(truth.kicks, rho_p=truth.kicks.rho_p / run.k_true)
    problem = FilterProblem(run.data, kicks, 0.0)
    base = baseline_rate(m, fsc.filter.dim)
    print(f"{m} measurements, {truth.pass_times.size} perigee passes, state {fsc.filter.state_names}")
    print(f"baseline (bare filterpy EKF update, linear h): {base:10.0f} updates/s")
    for name, runner in (("EKF", run_ekf), ("UKF", run_ukf)):
        start = time.perf_counter()
        res = runner(problem, fsc.filter, run.initial)
        elapsed = time.perf_counter() - start
        rate = m / elapsed
        print(f"{name}: {rate:10.0f} measurements/s ({elapsed:.2f} s; {base / rate:.1f}x the baseline cost), "
              f"status {res.status}, {res.n_gated} gated")
        start = time.perf_counter()
        smooth(res)
        print(f"{name} RTS smoother: {res.posterior.time.size / (time.perf_counter() - start):10.0f} nodes/s")
    mixed_arc()


def mixed_arc() -> None:
    """Batch and EKF on the marecs-a-ses arc (issue 12)."""
    from gtoattitude.estimation import measurements as M
    from gtoattitude.estimation import sensor_arcs as mixed
    from gtoattitude.estimation.config import InitialEstimate
    from gtoattitude.models import earth_sensor as es

    scenario, fsc = load_filter_scenario("marecs-a-ses")
    setup = mixed.EarthSetup.from_scenario(scenario)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=1)
    meas, _ = mixed.simulate_run(truth, fsc, setup, 0, seed=1)
    print(f"marecs-a-ses: {len(meas)} measurements {meas.counts()}, {truth.pass_times.size} passes")
    layout = M.BiasLayout.for_sensors(meas.earth_sensors, estimated=setup.bias_names)
    z = np.tile(truth.spin_axis0, (len(meas), 1))
    start = time.perf_counter()
    M.predict(meas, z, layout, np.zeros(len(setup.bias_names)))
    floor = time.perf_counter() - start
    start, cpu = time.perf_counter(), time.process_time()
    res = mixed.run_batch(meas, truth.kicks, fsc, setup)
    batch, batch_cpu = time.perf_counter() - start, time.process_time() - cpu
    print(f"batch: {batch:.3f} s wall, {batch_cpu:.3f} s CPU ({batch_cpu / TARGET:.2f}x the 1 s target; "
          f"{res.n_iterations} iterations, {batch / floor:.0f}x one model evaluation of {floor * 1e3:.1f} ms), "
          f"status {res.status}")
    config = replace(fsc.filter, extra_biases=setup.bias_names)
    P0 = np.diag(np.square([fsc.sigma_axis0] * 2 + [fsc.sigma_scale_factor0] + [setup.sigma_mounting_bias0] * 2))
    initial = InitialEstimate(res.spin_axis0, P0, extra_biases=(0.0, 0.0))
    base = baseline_rate(len(meas), config.dim)
    problem = FilterProblem(meas, truth.kicks, 0.0)
    warm = meas.subset(np.arange(len(meas)) < 200)  # load the numba kernels before either timing
    run_ekf(FilterProblem(warm, truth.kicks, 0.0), config, initial)
    cpu = time.process_time()
    ref = run_filter(problem, config, initial, EKFBackend(config.dim, reference=True))
    ref_cpu = time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    filt = run_ekf(problem, config, initial)
    ekf, ekf_cpu = time.perf_counter() - start, time.process_time() - cpu
    diff = np.abs(filt.posterior.covariance - ref.posterior.covariance).max() / np.abs(ref.posterior.covariance).max()
    print(f"EKF (mixed, iterated updates): {ekf:.3f} s wall, {ekf_cpu:.3f} s CPU ({ekf_cpu / TARGET:.2f}x the "
          f"1 s target; {base * ekf / len(meas):.1f}x the bare filterpy loop), status {filt.status}")
    print(f"  against the same EKF through filterpy's update (the reference path): {ref_cpu:.3f} s CPU, "
          f"{ref_cpu / ekf_cpu:.2f}x faster now; max relative covariance difference {diff:.1e}")
    one_row_kernels(meas, res.spin_axis0)
    rows = meas.kind != M.SUN_ASPECT
    args = (z[rows], meas.sun[rows], meas.r_sat[rows], meas.pole[rows], np.full(int(rows.sum()), 80 * np.pi / 180))
    timing = {}
    for method in ("fast", "quartic"):
        start = time.perf_counter()
        es._crossings(*args, es.HorizonEllipsoid(), method)
        timing[method] = time.perf_counter() - start
    print(f"horizon crossings of {int(rows.sum())} rows: fast {timing['fast'] * 1e3:.1f} ms, quartic reference "
          f"{timing['quartic'] * 1e3:.1f} ms ({timing['quartic'] / timing['fast']:.1f}x)")


def one_row_kernels(meas, z) -> None:
    """The filters' horizon kernel per row: compiled (numba) against its source run as plain Python."""
    from gtoattitude.estimation import measurements as M
    from gtoattitude.models import earth_sensor as es

    rows = np.flatnonzero(meas.kind != M.SUN_ASPECT)
    cfg = meas.earth_sensors[0]
    radii = es.horizon_radii(cfg.horizon_height)
    out = np.empty(es.SLOTS)
    timing = {}
    for path in ("plain", "compiled"):
        kernel = es.CROSSING_KERNEL.pick(rows.size, path=path)
        kernel(z, meas.sun, meas.r_sat, meas.pole, int(rows[0]), cfg.mounting_angle, *radii, True, out)  # warm-up
        start = time.perf_counter()
        for i in rows:
            kernel(z, meas.sun, meas.r_sat, meas.pole, int(i), cfg.mounting_angle, *radii, True, out)
        timing[path] = time.perf_counter() - start
    print(f"one-row horizon kernel over {rows.size} rows: compiled {timing['compiled'] * 1e6 / rows.size:.1f} us/row, "
          f"plain Python {timing['plain'] * 1e6 / rows.size:.1f} us/row "
          f"({timing['plain'] / timing['compiled']:.0f}x)")


if __name__ == "__main__":
    main()
