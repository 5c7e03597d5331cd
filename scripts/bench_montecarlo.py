"""Monte Carlo throughput: samples x revolutions per second in-process, in 2 local processes, on Dask.

Target (issue 6): 10^6 samples x 20 revolutions in <= 30 s on a 2-core machine with the
exponential density model and pass-to-pass variability.  The scenario is gto-ariane's GTO and
body with an exponential atmosphere (rho_p = 7e-11 kg/m^3 at 250 km, H_p = 45 km), density
variability (sigma_ln 0.3, correlation 0.5) and dispersions of the density, H, sigma_d and the
initial attitude.  Every run writes its HDF5 file, as ``gtoattitude montecarlo`` does.

Printed, all measured in this one run:
  * in-process rate (the baseline);
  * in-process rate with the orbit dispersed as well (perigee altitude sigma 2 km, inclination
    sigma 0.05 deg), which takes the propagator's per-pass geometry path (Sun, precession,
    geodetic perigee per member): its ratio to the baseline;
  * 2 local processes: rate, ratio to the baseline, and the time of the full target run;
  * Dask LocalCluster (2 single-threaded workers) against 2 local processes on the same work.

With ``--plan`` (issue 13): ``plan`` of docs/examples/marecs-a-amf.toml with 10^5 samples, the
manoeuvre (dispersed pulses), the AMF target orbit, a 2 x 2 attitude-determination covariance
and every budget term (the one-at-a-time runs of 4096 samples, the three burn terms), in-process; target <= 10 s on
2 cores.  Its baseline, measured in the same run, is the plain Monte Carlo of the same scenario
(10^5 samples, no manoeuvre, no budget).

Usage: python scripts/bench_montecarlo.py [--samples 1000000] [--revolutions 20] [--plan]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from importlib import resources
from pathlib import Path

from gtoattitude.montecarlo.engines import DaskEngine, InProcessEngine, ProcessEngine
from gtoattitude.montecarlo.propagation import problem_from_scenario
from gtoattitude.montecarlo.runner import run_montecarlo

EXTRA = """
[variability]
sigma_ln = 0.3
correlation = 0.5

[dispersions.density_multiplier]
distribution = "lognormal"
sigma_ln = 0.3

[dispersions.angular_momentum_Nms]
distribution = "normal"
sigma = 50.0

[dispersions.sigma_d]
distribution = "truncated_normal"
sigma = 0.03
low = 0.9
high = 1.0

[dispersions.initial_attitude]
sigma_deg = 0.1
"""

ORBIT = """
[dispersions.perigee_altitude_km]
distribution = "normal"
sigma = 2.0

[dispersions.inclination_deg]
distribution = "normal"
sigma = 0.05
"""

EXPONENTIAL = """[atmosphere]
model = "exponential"
density_kg_m3 = 7.0e-11
scale_height_km = 45.0
reference_altitude_km = 250.0
"""


def scenario_file(folder: Path, extra: str = "", name: str = "bench") -> Path:
    """gto-ariane with an exponential atmosphere, variability and dispersions (plus ``extra``)."""
    text = resources.files("gtoattitude.scenarios.builtin").joinpath("gto-ariane.toml").read_text()
    head, rest = text.split("[atmosphere]", 1)
    tail = rest[rest.index("\n[", 1):]  # the section after [atmosphere]
    path = folder / f"{name}.toml"
    path.write_text(head + EXPONENTIAL + tail + EXTRA + extra)
    return path


def timed(scenario: Path, folder: Path, engine, samples: int, revolutions: int, name: str) -> float:
    problem, _ = problem_from_scenario(scenario, n_samples=samples, seed=1, chunk_size=65536, block_size=4096,
                                       n_revolutions=revolutions)
    start = time.perf_counter()
    run_montecarlo(problem, folder / f"{name}.h5", engine=engine, overwrite=True)
    seconds = time.perf_counter() - start
    (folder / f"{name}.h5").unlink()
    return seconds


#: a determined-attitude covariance (deg^2, East/North) standing in for a filter file in the plan benchmark
DETERMINATION = """
[dispersions.initial_attitude]
distribution = "covariance"
covariance_deg2 = [[0.0016, -0.0006], [-0.0006, 0.0009]]
"""


def bench_plan(samples: int) -> None:
    """The issue-13 plan (manoeuvre, AMF, budget terms) against the plain Monte Carlo of the same scenario."""
    import dataclasses

    import numpy as np

    from gtoattitude.firing.operations import plan_operations

    example = Path(__file__).resolve().parent.parent / "docs" / "examples" / "marecs-a-amf.toml"
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = folder / "plan.toml"
        text = example.read_text()
        head, found, rest = text.partition("[dispersions.initial_attitude]\nsigma_deg = 0.02\n")
        if not found:
            raise SystemExit(f"{example}: its [dispersions.initial_attitude] table changed; update DETERMINATION")
        scenario.write_text(head + DETERMINATION + rest)
        problem, _ = problem_from_scenario(scenario, n_samples=samples, seed=1, chunk_size=65536, block_size=4096)
        problem = dataclasses.replace(problem, model=problem.model.with_revolutions(3))
        warm = dataclasses.replace(problem, plan=dataclasses.replace(problem.plan, n_samples=4096))
        plan_operations(warm, None, folder / "warm.h5", amf_target=(np.radians(1.0), None), sensitivity_samples=512)
        start = time.perf_counter()
        run_montecarlo(problem, folder / "base.h5", engine=InProcessEngine())
        t_base = time.perf_counter() - start
        start = time.perf_counter()
        plan = plan_operations(problem, None, folder / "plan.h5", amf_target=(np.radians(1.0), None),
                               sensitivity_samples=4096)
        t_plan = time.perf_counter() - start
    verdict = "meets" if t_plan <= 10.0 else "misses"
    print(f"plain Monte Carlo : {samples} samples x 3 rev in {t_base:6.2f} s  (baseline)")
    print(f"plan (issue 13)   : {samples} samples, manoeuvre of {plan.manoeuvres[-1].sequence.n_pulses} dispersed pulses, "
          f"AMF, {len(plan.sensitivity)} Monte Carlo + {0 if plan.burn is None else 3} burn budget terms in "
          f"{t_plan:6.2f} s  ({t_plan / t_base:.2f} x baseline): "
          f"{verdict} the 10 s target")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000, help="samples of the target run")
    parser.add_argument("--revolutions", type=int, default=20)
    parser.add_argument("--plan", action="store_true", help="only the issue-13 plan benchmark (10^5 samples)")
    args = parser.parse_args()
    if args.plan:
        bench_plan(100_000 if args.samples == 1_000_000 else args.samples)
        return
    revs = args.revolutions
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = scenario_file(folder)
        small = min(args.samples, 131072)
        timed(scenario, folder, InProcessEngine(), 4096, 2, "warm-up")
        t_in = timed(scenario, folder, InProcessEngine(), small, revs, "inprocess")
        rate_in = small * revs / t_in
        print(f"in-process      : {small} samples x {revs} rev in {t_in:6.2f} s = {rate_in:10.4g} sample-rev/s"
              "  (baseline)")
        dispersed = scenario_file(folder, ORBIT, "bench-orbit")
        t_orb = timed(dispersed, folder, InProcessEngine(), small, revs, "orbit")
        rate_orb = small * revs / t_orb
        print(f"+ orbit disp.   : {small} samples x {revs} rev in {t_orb:6.2f} s = {rate_orb:10.4g} sample-rev/s"
              f"  ({rate_orb / rate_in:.2f} x baseline; {1e6 / rate_orb:.2f} us per member-pass)")
        with ProcessEngine(2) as engine:
            timed(scenario, folder, engine, 8192, 2, "warm-up")  # start the workers
            t_loc = timed(scenario, folder, engine, args.samples, revs, "local")
        rate_loc = args.samples * revs / t_loc
        target_s = 2e7 / rate_loc  # 1e6 samples x 20 revolutions at the measured rate
        verdict = "meets" if target_s <= 30.0 else "misses"
        print(f"2 local procs   : {args.samples} samples x {revs} rev in {t_loc:6.2f} s = {rate_loc:10.4g} sample-rev/s"
              f"  ({rate_loc / rate_in:.2f} x baseline); 1e6 x 20 takes {target_s:.1f} s: {verdict} the 30 s target")
        same = min(args.samples, 262144)
        with ProcessEngine(2) as engine:
            timed(scenario, folder, engine, 8192, 2, "warm-up")
            t_pp = timed(scenario, folder, engine, same, revs, "local-same")
        try:
            with DaskEngine(local_workers=2) as engine:
                timed(scenario, folder, engine, 8192, 2, "warm-up")
                t_dask = timed(scenario, folder, engine, same, revs, "dask")
        except ImportError as exc:
            print(f"Dask            : not installed ({exc})")
            return
        print(f"Dask (2 workers): {same} samples x {revs} rev in {t_dask:6.2f} s vs {t_pp:6.2f} s with 2 local "
              f"processes: overhead {100.0 * (t_dask / t_pp - 1.0):+.1f} %")


if __name__ == "__main__":
    main()
