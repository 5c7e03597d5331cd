"""Monte Carlo throughput of a realistic campaign against the clean case, measured in one run.

The scenario is gto-ariane (NRLMSIS 2.1 at F10.7 = F10.7a = 150 sfu, Ap = 15; J2; gravity-gradient,
solar-pressure and eddy-current torques with the IGRF field).  Cases, all in-process, each
``--samples`` members x ``--revolutions`` passes in one chunk of blocks of 4096:

* clean: identical members (no dispersion), the baseline;
* realistic, shared orbit: every dispersion but the orbit's -- F10.7, F10.7a and Ap per
  member, density multiplier and pass-to-pass variability, sigma_d, centre of mass, H, initial
  attitude, the factor on each torque -- with the NRLMSIS index table
  (``atmosphere.member_indices = "table"``, the default) and with direct MSIS calls;
* realistic, dispersed injection orbit as well (perigee and apogee height, inclination, node,
  argument of perigee): each member its own perigee, with the orbit map
  (``propagator/loop/orbit_map.py``, the default) and with every member's orbit stepped exactly
  (``propagation.member_orbits = "exact"``), with the tables about the nominal orbit's perigees
  (``models/perigee_table.py``, the default) and with direct MSIS calls;
* the injection orbit and the body dispersed, the space weather not (every member at the
  scenario's indices): the perigee tables without their index grid, and direct calls.

Printed per case: member-passes per second (wall), its ratio to the clean case, member-passes
per CPU second of the run (the figure a shared, loaded machine distorts least) and the peak resident
set (``resource.getrusage``) of the forked process that ran it (it starts from the warmed-up
parent's, printed first); then the orbit map against exact orbits and the tables against direct
calls.  Manoeuvres and burns are not part of these cases.

Usage: python scripts/bench_montecarlo_realistic.py [--samples 4096] [--revolutions 10]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import resource
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from gtoattitude.montecarlo.propagation import problem_from_scenario
from gtoattitude.montecarlo.runner import run_in_memory
from gtoattitude._jit import KERNELS

#: Space weather: F10.7, F10.7a and Ap per member.
SPACE_WEATHER = """
[dispersions.f107]
distribution = "truncated_normal"
sigma = 20.0
low = 90.0
high = 250.0

[dispersions.f107a]
distribution = "truncated_normal"
sigma = 10.0
low = 110.0
high = 200.0

[dispersions.ap]
distribution = "lognormal"
sigma_ln = 0.3
"""

#: Density, body, H, attitude, torque factors.
BODY = """
[dispersions.density_multiplier]
distribution = "lognormal"
sigma_ln = 0.2

[dispersions.density_variability]
sigma_ln = 0.2
correlation = 0.5

[dispersions.sigma_d]
distribution = "truncated_normal"
sigma = 0.03
low = 0.85
high = 1.0

[dispersions.cm_offset_z_m]
distribution = "normal"
sigma = 0.02

[dispersions.angular_momentum_Nms]
distribution = "normal"
sigma = 60.0

[dispersions.initial_attitude]
sigma_deg = 0.1

[dispersions.torque_scale_gravity_gradient]
distribution = "truncated_normal"
sigma = 0.1
low = 0.5
high = 1.5

[dispersions.torque_scale_solar_pressure]
distribution = "truncated_normal"
sigma = 0.2
low = 0.2
high = 1.8

[dispersions.torque_scale_eddy_current]
distribution = "truncated_normal"
sigma = 0.3
low = 0.1
high = 1.9
"""

#: Everything but the orbit: space weather, density, body, H, attitude, torque factors.
MEMBERS = SPACE_WEATHER + BODY

#: The injection orbit (J2 mean elements about gto-ariane's).
ORBIT = """
[dispersions.perigee_altitude_km]
distribution = "normal"
sigma = 2.0

[dispersions.apogee_altitude_km]
distribution = "normal"
sigma = 30.0

[dispersions.inclination_deg]
distribution = "normal"
sigma = 0.03

[dispersions.raan_deg]
distribution = "normal"
sigma = 0.1

[dispersions.arg_perigee_deg]
distribution = "normal"
sigma = 0.1
"""


def scenario_file(folder: Path, name: str, dispersions: str = "", member_indices: str = "table",
                  member_orbits: str = "map") -> Path:
    """gto-ariane with ``dispersions`` appended, ``atmosphere.member_indices`` and ``propagation.member_orbits``."""
    text = resources.files("gtoattitude.scenarios.builtin").joinpath("gto-ariane.toml").read_text()
    for line, key, value in (("version = 2.1\n", "member_indices", member_indices),
                             ("j2 = true\n", "member_orbits", member_orbits)):
        head, found, tail = text.partition(line)
        if not found:
            raise SystemExit(f"gto-ariane.toml: its {line.strip()!r} line changed; update scenario_file")
        text = head + found + f'{key} = "{value}"\n' + tail
    path = folder / f"{name}.toml"
    path.write_text(text + dispersions)
    return path


def _run(scenario: Path, samples: int, revolutions: int) -> tuple[float, float]:
    """Wall and CPU seconds of one in-process run (the problem's set-up excluded)."""
    problem, _ = problem_from_scenario(scenario, n_samples=samples, seed=1, chunk_size=max(samples, 4096),
                                       block_size=4096, n_revolutions=revolutions)
    start, cpu = time.perf_counter(), time.process_time()
    run_in_memory(problem)
    return time.perf_counter() - start, time.process_time() - cpu


def _child(queue, scenario: Path, samples: int, revolutions: int) -> None:
    seconds, cpu = _run(scenario, samples, revolutions)
    queue.put((seconds, cpu, resident_mb()))


def measure(scenario: Path, samples: int, revolutions: int) -> tuple[float, float, float]:
    """(wall s, CPU s, peak resident MB) of one run in a forked child (which inherits the warmed-up kernels)."""
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_child, args=(queue, scenario, samples, revolutions))
    child.start()
    result = queue.get()
    child.join()
    return result


def resident_mb() -> float:
    """Peak resident set of this process, MB (ru_maxrss: kB on Linux, bytes on macOS)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=4096, help="members per case (one chunk)")
    parser.add_argument("--revolutions", type=int, default=10, help="perigee passes per member")
    args = parser.parse_args(argv)
    n, revs = args.samples, args.revolutions
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cases = {
            "clean": scenario_file(folder, "clean"),
            "realistic, shared orbit, table": scenario_file(folder, "table", MEMBERS),
            "realistic, shared orbit, direct": scenario_file(folder, "direct", MEMBERS, "direct"),
            "realistic + injection orbit": scenario_file(folder, "orbit", MEMBERS + ORBIT),
            "realistic + orbit, exact orbits": scenario_file(folder, "orbit-exact", MEMBERS + ORBIT,
                                                             member_orbits="exact"),
            "realistic + orbit, direct": scenario_file(folder, "orbit-direct", MEMBERS + ORBIT, "direct"),
            "orbit, scenario's indices": scenario_file(folder, "orbit-only", BODY + ORBIT),
            "orbit, scenario's, direct": scenario_file(folder, "orbit-only-direct", BODY + ORBIT, "direct"),
        }
        # imports, pymsis, IGRF and the numba kernels (loaded from numba's cache, or compiled once:
        # ~15 s each after an install) out of the timings
        for kernel in KERNELS:
            kernel.compile_all()
        for label in ("clean", "realistic + injection orbit"):
            _run(cases[label], 4096, 2)
        base = resident_mb()
        print(f"resident after the warm-up: {base:.0f} MB (each case runs in a fork of this process); "
              f"load average {os.getloadavg()[0]:.1f}")
        rates = {}
        for label, path in cases.items():
            seconds, cpu, peak = measure(path, n, revs)
            rates[label] = n * revs / seconds
            ratio = "baseline" if label == "clean" else f"{rates[label] / rates['clean']:.3f} x clean"
            print(f"{label:31s}: {n} x {revs} in {seconds:6.2f} s = {rates[label]:9.4g} member-passes/s "
                  f"({1e6 / rates[label]:6.1f} us each; {ratio}); {n * revs / cpu:9.4g} per CPU second; "
                  f"peak resident {peak:6.0f} MB")
    table, direct = rates["realistic, shared orbit, table"], rates["realistic, shared orbit, direct"]
    print(f"index table vs direct MSIS calls: {table / direct:.2f} x the member-passes per second")
    print("realistic + injection orbit: the orbit map vs every member's orbit stepped exactly: "
          f"{rates['realistic + injection orbit'] / rates['realistic + orbit, exact orbits']:.2f} x the member-passes "
          "per second")
    for table, direct in (("realistic + injection orbit", "realistic + orbit, direct"),
                          ("orbit, scenario's indices", "orbit, scenario's, direct")):
        print(f"{table}: perigee tables vs direct MSIS calls: {rates[table] / rates[direct]:.2f} x the member-passes "
              "per second")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
