"""Benchmark of the revolution loop (propagator/loop/revolutions.py and its per-pass step); prints figures, targets and ratios.

Run: python scripts/bench_propagate.py [--members N] [--quick] [--compile-time] [--write-time] [--one-satellite]

Targets (issue): A. one satellite x 1000 revolutions <= 50 ms (exponential density);
B. an ensemble of 1e5 x 100 revolutions <= 5 s on one core (exponential density with
variability); C. the NRLMSIS ensemble: its cost is stated.  Every ratio is to a baseline
measured in the same run:

A. MARECS-A; baseline: a plain pass-by-pass Python loop over the public, validating physics
   functions (J2 step, mean -> osculating, geodetic perigee, density, kick, Sun, eclipse),
   timed on 100 passes and scaled.
B. MARECS-A orbit and body with density variability (sigma_ln = 0.55, AR(1) 0.5), spin axis
   along the orbit normal (lambda_p = 90 deg), and with the MARECS-A axis itself
   (lambda_p = 162.6 deg: every member takes the kick's near-axial rule); baseline: the
   loop run member by member on a subset, scaled to N.  With the atmosphere co-rotating (the
   default of the other scenarios: the kick through the equivalent flow pass, the drag decay
   with F; propagator/kick/co_rotation.py) against co_rotation = False (marecs-a, the paper's still
   air): target <= 2x.
D. Environmental torques (issue 11): ensemble B (lambda_p = 90 deg) with all four torques on
   -- gravity gradient, solar pressure, a residual dipole (marecs-a's inputs) and eddy currents
   (k_e = 1e3 N m s/T^2), IGRF-14 field -- against the FMF-only run B of the same invocation;
   target <= 3x.
C. The same ensemble with NRLMSIS 2.1 (gto-ariane orbit and body): with one shared orbit the
   atmosphere is called once for all passes (fly-through over the passes); baseline: one MSIS
   evaluation per member and pass.  For dispersed orbits, density_sampling="member" (one MSIS
   point per member and pass) against "reference" (one call per pass and exponential scaling).
   With the CelesTrak space-weather file (observed indices, 3-hourly ap in MSIS's storm-time
   mode) against constant indices: target <= 1.5x.
D. The Sun and Moon perturbations (propagator/orbit/luni_solar.py, on by default in the scenarios):
   ensemble B with luni_solar on against off (target: on within 2x of off, issue 10), the
   single satellite of A, and dispersed orbits (every member its own Sun/Moon step per pass).
B and C run the scenarios as built, i.e. with the Sun and Moon on; A with J2 alone
(luni_solar off), as its target and its plain-loop baseline (a J2 step) are defined; D gives the
Sun and Moon's cost for the same satellite.

Only the fields an ensemble study needs are recorded (spin_axis_after, delta_z_norm, status,
density_factor): recording all 24 fields of 1e5 x 100 would need ~3.5 GB.

With --write-time (alone: the other figures are skipped): ``propagate density-storm --samples
10000 --revolutions 20`` as the command runs it (chunks of whole blocks, the partial file of a
two-chunk run, the run file), its physics and its writing timed apart: before -- every field
recorded and gzip level 4 -- and after -- the ensemble's default fields (``records.ENSEMBLE_RECORD``)
and ``store.run_file.RUN_COMPRESSION`` -- with gzip level 1, LZF and no compression beside;
target: writing <= 20 % of the run time.

With --one-satellite (alone): E. one MARECS-A satellite x 1000 revolutions with all four torques
(as D; target: <= 1 s), against the same run with the numpy references of its two loops (the
baseline "before": the shared orbit stepped pass by pass by ``luni_solar.next_perigee_arrays``, the
revolution integrals by ``between_passes.revolution_integrals_reference``), with only the orbit
stepping compiled, with the first version (also the field by ``ppigrf.igrf_gc``, which reads and
interpolates its coefficient file at every call; the pressure impulses of all passes at once), and
against the FMF alone;
and ``kick_from_coefficients`` for one member, co-rotating air and still air, against the flow
pass of the array path (``co_rotation._flow_pass_arrays``, the path every call took before).

With --compile-time: the first ``gtoattitude propagate marecs-a`` in a fresh process with an
empty numba cache (a fresh NUMBA_CACHE_DIR in a temporary folder: what a user sees after
installing; target <= 10 s wall on a quiet 2-core machine), then with that cache as the first
run left it; wall and CPU seconds and their ratios to the target (the CPU figure is what a
quiet machine's wall time would be: the run is single-threaded), and the numba functions each
run compiled (small runs compile none: the switch's "auto" runs the kernels as plain Python for
them, gtoattitude/_jit.py).  Each other timing is the best of --repeat runs after warm-up calls,
with the switch set to "compiled" and every kernel compiled (or loaded from the cache) first.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from gtoattitude.models.atmosphere import NRLMSISAtmosphere
from gtoattitude.models.earth import geodetic_from_eci
from gtoattitude.models.space_weather import read_celestrak
from gtoattitude.models.sun import in_eclipse, sun_direction
from gtoattitude.models.variability import DensityVariability
from gtoattitude.propagator.orbit import j2, luni_solar
from gtoattitude.propagator.kick.co_rotation import EARTH_ROTATION
from gtoattitude.propagator.kick.perigee_kick import kick_from_coefficients
from gtoattitude.propagator.orbit.kepler import KeplerElements, perigee_frame, perigee_position
from gtoattitude import _jit
from gtoattitude.propagator.loop import perigee_step
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.propagator.loop.state import EnsembleState
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECORD = ("spin_axis_after", "delta_z_norm", "status", "density_factor")


def _timed(fn, repeat=1):
    """(best, first) wall time of ``repeat`` calls; outputs are dropped before the next call.

    The first large run of a process also pays for its first touch of fresh memory (on this
    virtual machine up to ~1.5 s for the ~0.5 GB of a 1e5 x 100 run); later runs reuse it.
    """
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), times[0]


class _KickClock:
    """Times the kick calls made inside propagate_ensemble (wraps perigee_step.kick_arrays_and_flags)."""

    def __enter__(self):
        self.seconds = 0.0
        self._original = perigee_step.kick_arrays_and_flags

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return self._original(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        perigee_step.kick_arrays_and_flags = timed
        return self

    def __exit__(self, *exc):
        perigee_step.kick_arrays_and_flags = self._original


def _plain_loop(setup, n_passes):
    """The reference: one pass at a time, one call per physics function."""
    el, z, model = setup.elements, setup.spin_axis, setup.model
    for _ in range(n_passes):
        m_dot = j2.mean_anomaly_rate(el)
        el = j2.propagate_mean_elements(el, (2 * np.pi - el.mean_anomaly) / m_dot).with_(mean_anomaly=0.0)
        osc = j2.mean_to_osculating(el)
        r_p = perigee_position(osc)
        lat, lon, alt = geodetic_from_eci(r_p, el.epoch)
        rho, H = model.atmosphere.density_and_scale_height(alt, latitude=lat, longitude=lon, epoch=el.epoch)
        z = kick_from_coefficients(model.coefficients, a=osc.a, e=osc.e, perigee_frame=perigee_frame(osc),
                                   rho_p=rho, H_p=H, spin_axis=z, angular_momentum=setup.angular_momentum,
                                   air_angular_velocity=EARTH_ROTATION if model.co_rotation else None).spin_axis_new
        sun_direction(el.epoch), in_eclipse(r_p, el.epoch)
    return z


def _passes(step, el, n):
    for _ in range(n):
        el = step(el)[0]
    return el


def _with_axis(setup, n, axis):
    base = setup.initial_state(n)
    return EnsembleState(base.elements, np.broadcast_to(axis, (n, 3)), base.angular_momentum)


def _dispersed(setup, n, rng):
    """n members whose perigee altitudes spread by +-5 km (dispersed orbits, drag-free)."""
    el = setup.elements
    rp = el.a * (1 - el.e) + rng.uniform(-5e3, 5e3, n)
    ra = el.a * (1 + el.e)
    members = KeplerElements(0.5 * (rp + ra), (ra - rp) / (ra + rp), np.full(n, el.i), np.full(n, el.raan),
                             np.full(n, el.argp), np.full(n, el.mean_anomaly), np.full(n, el.epoch), "mean")
    return EnsembleState(members, np.broadcast_to(setup.spin_axis, (n, 3)), np.full(n, setup.angular_momentum))


#: run in the child: the CLI's main with a listener counting the numba functions it compiles
_CLI_COUNTING_COMPILES = """
import sys
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Listener())
from gtoattitude.cli import main
code = main(sys.argv[1:])
sys.stderr.write("compiled: " + ",".join(compiled) + "\\n")
raise SystemExit(code)
"""


def _first_propagate_seconds():
    """[(wall s, CPU s, numba functions compiled)] of ``gtoattitude propagate marecs-a`` in fresh processes:
    empty numba cache, then as the first run left it."""
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            run = subprocess.run([sys.executable, "-c", _CLI_COUNTING_COMPILES, "propagate", "marecs-a", "-o",
                                  os.path.join(cache, "run.h5"), "--overwrite", "--quiet"], env=env, check=True,
                                 capture_output=True, text=True)
            wall = time.perf_counter() - t0
            cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            compiled = [line for line in run.stderr.splitlines() if line.startswith("compiled: ")][-1][10:]
            out.append((wall, cpu1.ru_utime - cpu0.ru_utime + cpu1.ru_stime - cpu0.ru_stime, compiled))
    return out


def _npz_compressed(chunk) -> bytes:
    """A partial-file chunk as written before: ``np.savez_compressed`` (zlib level 6)."""
    import io

    buffer = io.BytesIO()
    groups = {"perigee": chunk.records, "initial": chunk.initial, "final": chunk.final}
    np.savez_compressed(buffer, **{f"{g}/{name}": np.asarray(v) for g, arrays in groups.items()
                                   for name, v in arrays.items()})
    return buffer.getvalue()


def _write_time(samples: int = 10_000, revolutions: int = 20) -> None:
    """Physics and writing of ``propagate density-storm`` timed apart, before and after (module docstring)."""
    from gtoattitude.propagator.loop.records import record_fields
    from gtoattitude.scenarios.build import BLOCK_MEMBERS, propagate_chunks
    from gtoattitude.store import run_file
    from gtoattitude.store.run_resume import chunk_members

    scenario = load_scenario("density-storm")
    setup = build_setup(scenario, n_revolutions=revolutions)
    chunk = chunk_members(revolutions, BLOCK_MEMBERS)
    every = record_fields(["all"], n_members=samples, torques=setup.model.torques is not None)
    default = record_fields(None, n_members=samples, torques=setup.model.torques is not None)
    gzip4 = dict(compression="gzip", compression_opts=4, shuffle=True)
    cases = [("before: every field, gzip 4, zlib partial", every, gzip4, _npz_compressed),
             ("every field, RUN_COMPRESSION", every, run_file.RUN_COMPRESSION, run_file._npz_bytes),
             ("default fields, gzip 1", default, dict(compression="gzip", compression_opts=1, shuffle=True),
              run_file._npz_bytes),
             ("default fields, no compression", default, {}, run_file._npz_bytes),
             ("after: default fields, RUN_COMPRESSION", default, run_file.RUN_COMPRESSION, run_file._npz_bytes)]
    print(f"W. propagate density-storm --samples {samples} --revolutions {revolutions} ({chunk}-member chunks, "
          f"a partial file; RUN_COMPRESSION = {run_file.RUN_COMPRESSION})")
    list(propagate_chunks(setup, n_members=BLOCK_MEMBERS, seed=1, record=default))  # warm-up
    before, npz_bytes = None, run_file._npz_bytes
    with tempfile.TemporaryDirectory() as folder:
        for label, names, compression, chunk_bytes in cases:
            physics = writing = 0.0
            partial_path = os.path.join(folder, "run.h5.partial")
            run_file._npz_bytes = chunk_bytes
            try:
                start = time.perf_counter()
                partial = run_file.create_partial(partial_path, {"seed": 1})
                writing += time.perf_counter() - start
                parts = []
                start = time.perf_counter()
                for history in propagate_chunks(setup, n_members=samples, seed=1, chunk_members=chunk, record=names):
                    parts.append(run_file.RunArrays.from_history(history))
                    mid = time.perf_counter()
                    physics += mid - start
                    partial = run_file.append_chunk(partial, parts[-1])
                    start = time.perf_counter()
                    writing += start - mid
            finally:
                run_file._npz_bytes = npz_bytes
            start = time.perf_counter()
            arrays = run_file.RunArrays.concatenate(parts)
            path = run_file.write_run(os.path.join(folder, "run.h5"), arrays, scenario_text=scenario.text,
                                      scenario_name=scenario.name, scenario_source=scenario.source, seed=1,
                                      overwrite=True, compression=compression)
            writing += time.perf_counter() - start
            os.unlink(partial_path)
            before = before or (physics, writing)
            print(f"   {label:42s} physics {physics:5.2f} s, writing {writing:5.2f} s ({writing / before[1]:.2f}x "
                  f"the before-baseline, {writing / physics:.2f}x the physics); {len(names)} fields, "
                  f"{os.path.getsize(path) / 1e6:5.1f} MB")
        walls = {}
        for label, extra in (("every field", ["--record", "all"]), ("default fields", [])):
            out = os.path.join(folder, "cli.h5")
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "gtoattitude", "propagate", "density-storm", "--samples",
                            str(samples), "--revolutions", str(revolutions), "--seed", "1", "-o", out, "--quiet",
                            "--overwrite", *extra], check=True, env=dict(os.environ, PYTHONPATH=_ROOT))
            walls[label] = time.perf_counter() - start
    share = writing / walls["default fields"]
    print(f"   the command (a fresh process, imports included): every field {walls['every field']:.2f} s, default "
          f"{walls['default fields']:.2f} s; writing (after) = {share:.1%} of its run time "
          f"(target <= 20 %: {'met' if share <= 0.2 else 'MISSED'})")


def _one_satellite(repeat: int) -> None:
    """E: one satellite with all torques, and one member's kick, before and after (module docstring)."""
    import ppigrf

    from gtoattitude.models import magnetic
    from gtoattitude.models.generic_torque import TorqueCoefficients
    from gtoattitude.propagator.kick import co_rotation
    from gtoattitude.propagator.loop import pass_geometry
    from gtoattitude.propagator.torques import between_passes

    full = build_setup(load_scenario("marecs-a"))
    torqued = dataclasses.replace(full.model, torques=dataclasses.replace(full.torques, eddy_coefficient=1e3))
    fmf = dataclasses.replace(full.model, torques=None)
    _jit.set_path("compiled")
    for kernel in _jit.KERNELS:
        kernel.compile_all()
    rng = np.random.default_rng(1)
    for model in (torqued, fmf):
        propagate_ensemble(full.initial_state(1), model, n_revolutions=3, rng=rng)  # warm-up

    def run(model):
        return propagate_ensemble(full.initial_state(1), model, n_revolutions=1000, rng=np.random.default_rng(1))

    def ppigrf_gc(r_km, theta, phi, date):  # the field as evaluated first: the file read at every call
        return tuple(c[0] for c in ppigrf.igrf_gc(r_km, theta, phi, date))

    def arrays_passes(elements, n_passes, *, mu, path=None):  # the shared orbit stepped by numpy calls
        passes, dts = [], []
        for _ in range(n_passes):
            elements, dt = luni_solar.next_perigee_arrays(elements, mu=mu)
            passes.append(elements)
            dts.append(dt)
        fields = ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch")
        return KeplerElements(*(np.stack([getattr(p, f) for p in passes]) for f in fields), "mean"), np.stack(dts)

    def timed_as(label, patches):
        saved = [(module, name, getattr(module, name)) for module, name, _ in patches]
        for module, name, value in patches:
            setattr(module, name, value)
        try:
            cpu = []

            def one():
                start = time.process_time()
                run(torqued)
                cpu.append(time.process_time() - start)

            seconds, _ = _timed(one, repeat)
            return label, seconds, run(torqued), min(cpu)
        finally:
            for module, name, value in saved:
                setattr(module, name, value)

    numpy_integrals = [(perigee_step, "revolution_integrals", between_passes.revolution_integrals_reference)]
    numpy_orbit = [(luni_solar, "perigee_passes", arrays_passes),
                   (pass_geometry, "geometry_at", pass_geometry.geometry_at_reference)]
    cases = [timed_as("first (ppigrf.igrf_gc per date, numpy steps and integrals) ",
                      numpy_integrals + numpy_orbit + [(magnetic, "_igrf_gc", ppigrf_gc),
                                                       (between_passes, "PRESSURE_CHUNK_PASSES", 10**9)]),
             timed_as("before (numpy orbit steps, numpy integrals)              ", numpy_integrals + numpy_orbit),
             timed_as("compiled orbit steps, numpy integrals                    ", numpy_integrals),
             timed_as("after (compiled orbit steps and integrals)               ", [])]
    t_fmf, _ = _timed(lambda: run(fmf), repeat)
    print("E. one satellite x 1000 revolutions, marecs-a, all four torques (IGRF-14), Sun and Moon on; "
          f"load average {os.getloadavg()[0]:.1f}")
    t_before, before = cases[1][1], cases[1][2]
    after = cases[-1][2]
    for label, seconds, result, cpu in cases:
        print(f"   {label}{seconds:6.2f} s wall ({cpu:6.2f} s CPU)  ratio {t_before / seconds:5.2f}x the before-baseline")
    t_after = cases[-1][1]
    axis = np.abs(np.asarray(after.records["spin_axis_after"]) - np.asarray(before.records["spin_axis_after"])).max()
    print(f"   after: target <= 1 s: {'met' if t_after <= 1.0 else 'MISSED'} (wall; CPU: "
          f"{'met' if cases[-1][3] <= 1.0 else 'MISSED'}); spin axis after 1000 passes within "
          f"{axis:.1e} of before's (the kernels agree with their numpy references to rounding, W to 1e-7)")
    print(f"   FMF alone (torques off)                                   {t_fmf:6.2f} s  torques add {t_after - t_fmf:.2f} s "
          f"(before: {t_before - t_fmf:.2f} s)")

    coeffs = TorqueCoefficients(C0=0.1, C1=0.2, C2=1.0, C3=0.05)
    kw = dict(a=2.4363e7, e=0.73, perigee_frame=perigee_frame(full.elements), rho_p=2.4e-10, H_p=37.5e3,
              spin_axis=[0.0, np.sin(1.0), np.cos(1.0)], angular_momentum=2412.0)
    n = 3000

    def per_call(omega):
        for _ in range(100):
            kick_from_coefficients(coeffs, air_angular_velocity=omega, **kw)
        best = np.inf
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(n):
                kick_from_coefficients(coeffs, air_angular_velocity=omega, **kw)
            best = min(best, (time.perf_counter() - start) / n)
        return best

    one = co_rotation._flow_pass_one
    co_rotation._flow_pass_one = lambda a, e, frame, H_p, omega, mu: co_rotation._flow_pass_arrays(a, e, frame, H_p,
                                                                                                    omega, mu)
    try:
        k_before = per_call(EARTH_ROTATION)
    finally:
        co_rotation._flow_pass_one = one
    k_after, k_still = per_call(EARTH_ROTATION), per_call(None)
    print(f"   kick_from_coefficients, one member, co-rotating air: before (array flow pass) {k_before * 1e6:6.1f} us, "
          f"after {k_after * 1e6:6.1f} us  ratio {k_before / k_after:.2f}x; still air {k_still * 1e6:6.1f} us "
          f"(best of 5 x {n} calls, validation included)")


def _verdict(seconds: float, target: float) -> str:
    return f"target <= {target:g} s: {'met' if seconds <= target else 'MISSED'}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=100_000)
    parser.add_argument("--quick", action="store_true", help="10 passes instead of 100 for the ensembles (scaled)")
    parser.add_argument("--repeat", type=int, default=2, help="timed runs per figure (the best is printed)")
    parser.add_argument("--compile-time", action="store_true",
                        help="first `gtoattitude propagate marecs-a` with an empty numba cache, then warm (~15 s)")
    parser.add_argument("--write-time", action="store_true",
                        help="only the writing of `propagate density-storm --samples 10000 --revolutions 20`, before "
                             "and after (~20 s)")
    parser.add_argument("--one-satellite", action="store_true",
                        help="only E: one satellite with all torques x 1000 revolutions and one member's kick, "
                             "before and after (~30 s)")
    args = parser.parse_args()
    if args.one_satellite:
        _one_satellite(args.repeat)
        return
    if args.write_time:
        _write_time()
        return
    if args.compile_time:
        (wall0, cpu0, comp0), (wall1, cpu1, comp1) = _first_propagate_seconds()
        print(f"first `gtoattitude propagate marecs-a`, empty numba cache: {wall0:.2f} s wall ({wall0 / 10.0:.2f} x "
              f"the 10 s target), {cpu0:.2f} s CPU ({cpu0 / 10.0:.2f} x; {_verdict(cpu0, 10.0)} as CPU time); "
              f"numba compiled: {comp0 or 'nothing'}")
        print(f"second run: {wall1:.2f} s wall, {cpu1:.2f} s CPU; numba compiled: {comp1 or 'nothing'}\n")
    n, passes, rep = args.members, (10 if args.quick else 100), args.repeat
    scale = 100 / passes * 1e5 / n  # to the target's 1e5 x 100
    rng = np.random.default_rng(1)
    var = DensityVariability(0.55, 0.5)
    full = build_setup(load_scenario("marecs-a"))
    # A, B, C time the FMF loop as before issue 11 (torques off); D adds the torques
    marecs = dataclasses.replace(full, model=dataclasses.replace(full.model, torques=None))
    _jit.set_path("compiled")  # the timings are of the compiled kernels (a small first run runs them plain)
    for kernel in _jit.KERNELS:
        kernel.compile_all()
    propagate_ensemble(marecs.initial_state(1), marecs.model, n_revolutions=2, rng=rng)  # warm-up
    propagate_ensemble(full.initial_state(1), full.model, n_revolutions=2, rng=rng)  # compiles the torque kernel

    print("A. one satellite x 1000 revolutions, marecs-a, exponential density (FMF only, J2 alone)")
    j2_only = dataclasses.replace(marecs.model, luni_solar=False)
    with _KickClock() as clock:
        t_loop, _ = _timed(lambda: propagate_ensemble(marecs.initial_state(1), j2_only, n_revolutions=1000,
                                                      rng=rng), rep)
    kick_one = clock.seconds / rep
    t_plain, _ = _timed(lambda: _plain_loop(marecs, 100))
    print(f"   propagate_ensemble      {t_loop * 1e3:8.1f} ms  ({_verdict(t_loop, 0.05)})")
    print(f"   plain pass-by-pass loop {t_plain * 10 * 1e3:8.1f} ms  (100 passes x 10)  ratio {t_plain * 10 / t_loop:.1f}x")
    print(f"   of which in the kick    {kick_one * 1e3:8.1f} ms  (kick.kick_arrays_and_flags, mean of the runs)")
    print(f"   loop per pass           {t_loop * 1e3:8.1f} us  ({(t_loop - kick_one) * 1e3:.1f} us without the kick; the plain "
          f"loop {t_plain * 1e4:.0f} us a pass, ratio {t_plain * 10 / t_loop:.1f}x)")

    print(f"\nB. ensemble {n} x {passes} revolutions, exponential density with variability (FMF only)")
    model = dataclasses.replace(marecs.model, variability=var)
    normal = perigee_frame(marecs.elements)[2]  # lambda_p = 90 deg
    state = _with_axis(marecs, n, normal)
    with _KickClock() as clock:
        t_ens, t_first = _timed(lambda: propagate_ensemble(state, model, n_revolutions=passes, rng=rng, record=RECORD),
                                rep)
    kick_ens = clock.seconds / rep
    sub = 10
    t_sub, _ = _timed(lambda: [propagate_ensemble(state[m], model, n_revolutions=passes, rng=rng, record=RECORD)
                               for m in range(sub)])
    print(f"   propagate_ensemble      {t_ens:8.2f} s   ({t_ens / (n * passes) * 1e6:.2f} us per member-pass; "
          f"1e5 x 100: {t_ens * scale:.2f} s, {_verdict(t_ens * scale, 5.0)})")
    print(f"   of which in the kick    {kick_ens:8.2f} s   (mean of the runs); the rest {t_ens - kick_ens:.2f} s; "
          f"first run {t_first:.2f} s (fresh memory)")
    print(f"   member-by-member loop   {t_sub / sub * n:8.2f} s   ({sub} members, scaled)  "
          f"ratio {t_sub / sub * n / t_ens:.0f}x")
    rotating, still = (dataclasses.replace(model, co_rotation=flag) for flag in (True, False))
    t_rot, _ = _timed(lambda: propagate_ensemble(state, rotating, n_revolutions=passes, rng=rng, record=RECORD), rep)
    t_still, _ = _timed(lambda: propagate_ensemble(state, still, n_revolutions=passes, rng=rng, record=RECORD), rep)
    print(f"   co-rotating air {t_rot:8.2f} s, still air (marecs-a: co_rotation = false) {t_still:8.2f} s  "
          f"(1e5 x 100: {t_rot * scale:.2f} s / {t_still * scale:.2f} s)  ratio {t_rot / t_still:.2f}x (target <= 2x)")
    axial = _with_axis(marecs, n, marecs.spin_axis)
    t_ax, _ = _timed(lambda: propagate_ensemble(axial, model, n_revolutions=passes, rng=rng, record=RECORD), rep)
    print(f"   marecs-a axis (lambda_p = 162.6 deg, near-axial rule) {t_ax:8.2f} s  "
          f"(1e5 x 100: {t_ax * scale:.2f} s, {_verdict(t_ax * scale, 5.0)})")

    print(f"\nD. ensemble {n} x {passes} revolutions with all environmental torques (gravity gradient, SRP, dipole, "
          "eddy currents; IGRF-14)")
    every = dataclasses.replace(full.torques, eddy_coefficient=1e3)
    torqued = dataclasses.replace(model, torques=every)
    t_fmf, _ = _timed(lambda: propagate_ensemble(state, model, n_revolutions=passes, rng=rng, record=RECORD), rep)
    t_all, _ = _timed(lambda: propagate_ensemble(state, torqued, n_revolutions=passes, rng=rng, record=RECORD), rep)
    print(f"   FMF only                {t_fmf:8.2f} s   (as B, timed again here)")
    print(f"   all torques             {t_all:8.2f} s   torques {', '.join(every.enabled)}")
    print(f"   ratio                   {t_all / t_fmf:8.2f}x  (target <= 3x: {'met' if t_all <= 3 * t_fmf else 'MISSED'})")

    print(f"\nC. ensemble {n} x {passes} revolutions, NRLMSIS 2.1 with variability (gto-ariane)")
    gto = build_setup(load_scenario("gto-ariane"))
    gmodel = dataclasses.replace(gto.model, variability=var, torques=None)
    gstate = gto.initial_state(n)
    t_msis, _ = _timed(lambda: propagate_ensemble(gstate, gmodel, n_revolutions=passes, rng=rng, record=RECORD), rep)
    m = 10_000
    h = np.full(m, 250e3)
    t_points, _ = _timed(lambda: gto.model.atmosphere.density_and_scale_height(
        h, latitude=np.zeros(m), longitude=np.linspace(0, 6, m), epoch=np.full(m, gto.elements.epoch)))
    per_point = t_points / m
    print(f"   propagate_ensemble (1 MSIS call for all passes) {t_msis:8.2f} s  (1e5 x 100: {t_msis * scale:.2f} s; "
          f"exponential case above: {t_ens:.2f} s)")
    celestrak = dataclasses.replace(gmodel, atmosphere=NRLMSISAtmosphere.from_space_weather(read_celestrak()))
    t_sw, _ = _timed(lambda: propagate_ensemble(gstate, celestrak, n_revolutions=passes, rng=rng, record=RECORD), rep)
    t_read, _ = _timed(read_celestrak)
    print(f"   with the CelesTrak file (storm-time ap)         {t_sw:8.2f} s  (1e5 x 100: {t_sw * scale:.2f} s; "
          f"ratio {t_sw / t_msis:.2f}x to constant indices, target <= 1.5x; reading the file {t_read:.2f} s)")
    print(f"   MSIS per member and pass would add {per_point * n * passes:8.2f} s "
          f"({per_point * 1e6:.1f} us per point, measured on {m})  ratio {(t_msis + per_point * n * passes) / t_msis:.1f}x")
    disp = _dispersed(gto, n, rng)
    k = 2
    t_member, _ = _timed(lambda: propagate_ensemble(disp, gmodel, n_revolutions=k, rng=rng, record=RECORD))
    ref = dataclasses.replace(gmodel, density_sampling="reference")
    t_ref, _ = _timed(lambda: propagate_ensemble(disp, ref, n_revolutions=k, rng=rng, record=RECORD))
    print(f"   dispersed orbits (+-5 km perigee), {k} passes: density_sampling='member' {t_member:6.2f} s, "
          f"'reference' {t_ref:6.2f} s  ratio {t_member / t_ref:.1f}x")

    print(f"\nD. Sun and Moon on vs off (ensemble B: {n} x {passes}, variability, lambda_p = 90 deg)")
    on, off = (dataclasses.replace(model, luni_solar=flag) for flag in (True, False))
    t_on, _ = _timed(lambda: propagate_ensemble(state, on, n_revolutions=passes, rng=rng, record=RECORD), rep)
    t_off, _ = _timed(lambda: propagate_ensemble(state, off, n_revolutions=passes, rng=rng, record=RECORD), rep)
    print(f"   luni_solar on {t_on:8.2f} s, off {t_off:8.2f} s  ratio {t_on / t_off:.2f}x  "
          f"(target <= 2x: {'met' if t_on <= 2 * t_off else 'MISSED'})")
    one_on, one_off = (dataclasses.replace(marecs.model, luni_solar=flag) for flag in (True, False))
    t1_on, _ = _timed(lambda: propagate_ensemble(marecs.initial_state(1), one_on, n_revolutions=1000, rng=rng), rep)
    t1_off, _ = _timed(lambda: propagate_ensemble(marecs.initial_state(1), one_off, n_revolutions=1000, rng=rng), rep)
    print(f"   one satellite x 1000 revolutions: on {t1_on * 1e3:8.1f} ms, off {t1_off * 1e3:8.1f} ms  "
          f"ratio {t1_on / t1_off:.1f}x (the passes of one orbit are stepped one after the other)")
    t_step, _ = _timed(lambda: _passes(luni_solar.next_perigee, marecs.elements, 300), rep)
    t_checked, _ = _timed(lambda: _passes(luni_solar.next_perigee_reference, marecs.elements, 300), rep)
    print(f"   luni_solar.next_perigee {t_step / 300 * 1e3:6.2f} ms per pass; written with the public, checking "
          f"functions (before: every copy checked) {t_checked / 300 * 1e3:6.2f} ms  ratio {t_checked / t_step:.1f}x")
    d_on, d_off = (dataclasses.replace(gmodel, luni_solar=flag, density_sampling="reference") for flag in (True, False))
    t_d_on, _ = _timed(lambda: propagate_ensemble(disp, d_on, n_revolutions=k, rng=rng, record=RECORD))
    t_d_off, _ = _timed(lambda: propagate_ensemble(disp, d_off, n_revolutions=k, rng=rng, record=RECORD))
    print(f"   dispersed orbits, {k} passes ('reference' density): on {t_d_on:6.2f} s, off {t_d_off:6.2f} s  "
          f"ratio {t_d_on / t_d_off:.1f}x")


if __name__ == "__main__":
    main()
