"""Benchmark of the perigee-pass kick: asymptotic kicks per second, latency, quadrature and spin-resolved cost.

Prints the measured figures and the ratios, all measured in this run on one core:

* asymptotic kicks/s over an ensemble (default 1e6) for lam_p uniform in [15, 165] deg, in
  [5, 175] deg, at MARECS-A's lam_p = 162.6 deg, and near-axial (lam_p in [176, 179] deg: nearly
  every member takes the split rule), mu_p uniform, beta = 474 (Table 3, 200 km);
* the same cases through ``asymptotic_kick_arrays`` (no validation) writing into reused ``out``
  buffers (``empty_kick_buffers``), as a propagator's inner loop can; the difference to the
  public call is validation and the first touch of ~64 MB of fresh output memory;
* the inner call for lam_p in [15, 165] deg with per-member rho_p, H_p (as the propagator passes
  them), then also per-member coefficients and perigee frames (as a dispersed Monte Carlo):
  every per-member input adds memory traffic;
* with --threads N (default 2), the same inner call split over N threads (the kernel releases the
  GIL; each thread writes its own slice of the buffers): the multi-core figure, reported apart;
* the same ensemble by the baseline: a plain numpy evaluation of the leading term, Eq. (57) with
  the factor 1/2 (docs/errata.md), Delta z = eps (eta_p x z);
* single-member latency of ``kick_from_coefficients`` (validated) and ``asymptotic_kick_arrays``
  (the propagator's entry point, no validation);
* quadrature and spin-resolved (RK4, ~30 s; --skip-spin-resolved) seconds per kick;
* the kick kernel as plain Python (its own source run by CPython, which serves jobs below
  KICK_THRESHOLD members under the switch's "auto"; gtoattitude/_jit.py): microseconds per member
  against the compiled kernel, and the cost of the switch on a one-member call (ratio to calling
  the compiled kernel directly);
* with --compile-time, in fresh processes with an empty and a warm numba cache: import, a first
  one-member call (plain) and the compilation (empty cache) or loading (warm) of the kernel for
  one shared orbit, whose ratios to the plain cost per member are the break-evens behind
  KICK_THRESHOLD.

The other timings are of the compiled kernels (the switch set to "compiled").

Target (issue): >= 2e7 asymptotic kicks/s over an ensemble of 1e6.  Run:
    python scripts/bench_kick.py [--members 1000000] [--skip-spin-resolved] [--compile-time]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import subprocess
import sys
import tempfile
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from gtoattitude.constants import MU_EARTH  # noqa: E402
from gtoattitude.models.fmf import FlowConditions  # noqa: E402
from gtoattitude.propagator.kick.perigee_kick import (  # noqa: E402
    KickBuffers,
    asymptotic_kick_arrays,
    coefficient_arrays,
    empty_kick_buffers,
    kick_from_coefficients,
)
from gtoattitude import _jit  # noqa: E402
from gtoattitude.propagator.kick import laplace  # noqa: E402
from gtoattitude.propagator.orbit.kepler import perigee_frame  # noqa: E402

A, E, H, RHO_P, H_P = 2.4363e7, 0.73, 2412.0, 2.4e-10, 37.5e3  # Table 3 (200 km perigee, low density)
TARGET = 2e7  # kicks/s, issue
MARECS_LAM_P = 162.6  # deg, MARECS-A's cone angle

FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from gtoattitude.models.generic_torque import TorqueCoefficients
from gtoattitude.propagator.kick import laplace
from gtoattitude.propagator.kick.perigee_kick import kick_from_coefficients
t1 = time.perf_counter()
kick_from_coefficients(TorqueCoefficients(C0=0.0, C1=0.0, C2=1.0, C3=0.0), a=2.4363e7, e=0.73, perigee_frame=np.eye(3),
                       rho_p=2.4e-10, H_p=37.5e3, spin_axis=[0.0, 0.6, 0.8], angular_momentum=2412.0)
t2 = time.perf_counter()
laplace.KICK_KERNEL.compiled(tuple)  # e and beta shared
print(t1 - t0, t2 - t1, time.perf_counter() - t2)
"""


def _box():
    from gtoattitude.scenarios.paper import marecs_a_box

    return marecs_a_box()


def _ensemble(rng, n, lam_range_deg):
    from gtoattitude.scenarios.paper import marecs_a_orbit

    lam = np.radians(rng.uniform(*lam_range_deg, n))
    mu = rng.uniform(-np.pi, np.pi, n)
    frame = perigee_frame(marecs_a_orbit(200.0))
    zp = np.stack([np.sin(lam) * np.cos(mu), np.cos(lam), np.sin(lam) * np.sin(mu)], axis=-1)
    return zp @ frame, frame


def _time(fn, repeat=7):
    """Best of ``repeat`` wall-clock runs, s (the machine is shared: the minimum is the repeatable figure)."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def leading_order(coeffs, z, frame):
    """Baseline: Delta z = eps (eta_p x z), eps = rho_p gamma_10 sqrt(2 pi mu a / beta) / (2 H) (Eqs. 56a, 57)."""
    zc = z @ frame.T
    z_eta = zc[:, 1]
    sigma = np.sqrt(1.0 - z_eta * z_eta)
    C0, C1, C2, C3 = coeffs.select(z_eta)  # the perigee side's face set
    gamma10 = (1.0 + E) * (C0 / sigma + C1 + C2 * sigma + C3 * z_eta)
    beta = A * E / H_P
    eps = RHO_P * gamma10 * np.sqrt(2.0 * np.pi * MU_EARTH * A / beta) / (2.0 * H)
    delta_z = eps[:, None] * np.cross(frame[1], z)
    z_new = z + delta_z
    z_new /= np.linalg.norm(z_new, axis=-1, keepdims=True)
    return z_new, np.linalg.norm(delta_z, axis=-1)


def threaded_kicks(pool, threads, z, frame, shared, up, lo, buffers):
    """`asymptotic_kick_arrays` over ``threads`` contiguous member chunks, each into its slice of ``buffers``."""
    edges = np.linspace(0, z.shape[0], threads + 1).astype(int)
    jobs = [pool.submit(asymptotic_kick_arrays, z[i:j], frame, *shared, up, lo,
                        out=KickBuffers(*(b[i:j] for b in buffers))) for i, j in zip(edges[:-1], edges[1:])]
    for job in jobs:
        job.result()


def per_member_kicks(rng, n, coeffs, buffers):
    """Print the inner rate for lam_p in [15, 165] deg with per-member inputs (2 % dispersions)."""
    z, frame = _ensemble(rng, n, (15.0, 165.0))
    up, lo = coefficient_arrays(coeffs)
    rho_p, H_p = RHO_P * rng.lognormal(0.0, 0.2, n), H_P * rng.uniform(0.98, 1.02, n)
    scale = rng.uniform(0.98, 1.02, (n, 1))
    upper, lower = up * scale, lo * scale
    frames = np.ascontiguousarray(np.broadcast_to(frame, (n, 3, 3)))
    orbit = [np.array([A]), np.array([E]), rho_p, H_p, np.array([H])]
    for label, inputs in (("per-member rho_p, H_p", (frame[None], *orbit, up, lo)),
                          ("and coefficients", (frame[None], *orbit, upper, lower)),
                          ("and perigee frames", (frames, *orbit, upper, lower))):
        rate = n / _time(lambda: asymptotic_kick_arrays(z, *inputs, out=buffers))
        print(f"asymptotic_kick_arrays, {n} members, lam_p in [15, 165] deg, {label}: {rate:.3g} kicks/s "
              f"({rate / TARGET:.2f} x target)")


def plain_kernel(rng, coeffs, shared, up, lo, n=200):
    """Print the plain and the compiled kernel's cost per member and the switch's overhead; return plain us/member."""
    z, frame = _ensemble(rng, n, (5.0, 175.0))
    args = [z, frame[None], *shared, up, lo, MU_EARTH, 1e-2]
    outs = [np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n)]
    kernel, shared_orbit = laplace.KICK_KERNEL.compiled(tuple), (E, A * E / H_P)
    plain = _time(lambda: laplace.KICK_KERNEL.plain(*args, *outs, shared_orbit), 3) / n
    compiled = _time(lambda: kernel(*args, *outs, shared_orbit)) / n
    print(f"the kick kernel as plain Python, {n} members, lam_p in [5, 175] deg: {plain * 1e6:.0f} us per member "
          f"(compiled {compiled * 1e6:.3f} us: ratio {plain / compiled:.0f}x)")
    one = [z[:1], *args[1:]]
    outs1 = [np.empty((1, 3)), np.empty((1, 3)), np.empty(1), np.empty(1)]
    calls = 20000
    direct = _time(lambda: [kernel(*one, *outs1, shared_orbit) for _ in range(calls)]) / calls
    dispatched = _time(lambda: [laplace.KICK_KERNEL.pick(1, tuple)(*one, *outs1, shared_orbit)
                                for _ in range(calls)]) / calls
    print(f"one-member call of the compiled kick kernel: through the switch (KICK_KERNEL.pick) {dispatched * 1e6:.2f} us, "
          f"directly {direct * 1e6:.2f} us (ratio {dispatched / direct:.2f})")
    return plain * 1e6


def _first_call_seconds():
    """(import s, first call s, kernel compile s) in fresh processes: numba cache empty, then warm."""
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            run = subprocess.run([sys.executable, "-c", FIRST_CALL], env=env, capture_output=True, text=True, check=True)
            out.append(tuple(float(x) for x in run.stdout.split()))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1_000_000)
    parser.add_argument("--quadrature-kicks", type=int, default=20)
    parser.add_argument("--threads", type=int, default=2, help="threads of the multi-core figure")
    parser.add_argument("--skip-spin-resolved", action="store_true", help="skip the ~30 s spin-resolved kick")
    parser.add_argument("--compile-time", action="store_true", help="measure the numba first-call cost (~10 s)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(7)
    n = args.members
    flow = FlowConditions.from_speeds(10.2e3, 950.0, 0.3, 1.0, model="hyperthermal")
    coeffs = _box().torque_coefficients(flow)
    kw = dict(a=A, e=E, rho_p=RHO_P, H_p=H_P, angular_momentum=H)
    _jit.set_path("compiled")  # the timings are of the compiled kernels (plain_kernel times the plain path)
    for kernel in _jit.KERNELS:  # the kick kernel and the input checks compiled (or loaded from the cache)
        kernel.compile_all()

    z, frame = _ensemble(rng, n, (15.0, 165.0))
    base = n / _time(lambda: leading_order(coeffs, z, frame))
    print(f"baseline, leading term in numpy (Eq. 57 with 1/2), {n} members: {base:.3g} kicks/s")
    rates = {}
    cases = (("lam_p in [15, 165] deg", (15.0, 165.0)), ("lam_p in [5, 175] deg", (5.0, 175.0)),
             (f"lam_p = {MARECS_LAM_P} deg (MARECS-A)", (MARECS_LAM_P, MARECS_LAM_P)),
             ("lam_p in [176, 179] deg (near-axial, split rule)", (176.0, 179.0)))
    shared = [np.array([v]) for v in (A, E, RHO_P, H_P, H)]
    up, lo = coefficient_arrays(coeffs)
    buffers = empty_kick_buffers(n)
    for label, lam_range in cases:
        z, frame = _ensemble(rng, n, lam_range)
        seconds = _time(lambda: kick_from_coefficients(coeffs, perigee_frame=frame, spin_axis=z, **kw))
        rates[label] = n / seconds
        inner = n / _time(lambda: asymptotic_kick_arrays(z, frame[None], *shared, up, lo, out=buffers))
        with concurrent.futures.ThreadPoolExecutor(args.threads) as pool:
            multi = n / _time(lambda: threaded_kicks(pool, args.threads, z, frame[None], shared, up, lo, buffers))
        print(f"asymptotic, {n} members, {label}: {seconds:.3f} s = {rates[label]:.3g} kicks/s "
              f"({rates[label] / base:.2f} x baseline, {rates[label] / TARGET:.2f} x target 2e7); "
              f"asymptotic_kick_arrays into reused out buffers {inner:.3g} kicks/s ({inner / TARGET:.2f} x target); "
              f"{args.threads} threads {multi:.3g} kicks/s ({multi / inner:.2f} x one thread)")
    fast = rates[cases[0][0]]
    per_member_kicks(rng, n, coeffs, buffers)

    z1, frame1 = _ensemble(rng, 1, (15.0, 165.0))
    calls = 2000
    public = _time(lambda: [kick_from_coefficients(coeffs, perigee_frame=frame1, spin_axis=z1[0], **kw)
                            for _ in range(calls)]) / calls
    low = _time(lambda: [asymptotic_kick_arrays(z1, frame1[None], *shared, up, lo) for _ in range(calls)]) / calls
    print(f"single member: kick_from_coefficients {public * 1e6:.1f} us, asymptotic_kick_arrays {low * 1e6:.1f} us")
    plain_us = plain_kernel(rng, coeffs, shared, up, lo)


    z, frame = _ensemble(rng, args.quadrature_kicks, (5.0, 175.0))
    seconds = _time(lambda: kick_from_coefficients(coeffs, perigee_frame=frame, spin_axis=z, method="quadrature", **kw), 1)
    quad_per_kick = seconds / args.quadrature_kicks
    print(f"quadrature: {quad_per_kick * 1e3:.1f} ms per kick; asymptotic ([15, 165] deg) is {quad_per_kick * fast:.3g} x "
          f"faster per member, {quad_per_kick / public:.3g} x faster for one member")
    if args.compile_time:
        (imp0, call0, comp0), (imp1, call1, comp1) = _first_call_seconds()
        print(f"first call in a fresh process: empty numba cache {imp0:.2f} s import + {call0:.3f} s one-member call "
              f"(plain) + {comp0:.2f} s compiling the kernel (one shared orbit); warm cache {imp1:.2f} s import + "
              f"{call1:.3f} s call + {comp1:.3f} s loading the kernel")
        for what, seconds in (("compiling", comp0), ("loading", comp1)):
            members = seconds / (plain_us * 1e-6)
            print(f"break-even of {what}: {members:.3g} members as plain Python (KICK_THRESHOLD = "
                  f"{laplace.KICK_THRESHOLD}: ratio {laplace.KICK_THRESHOLD / members:.2f})")
    if args.skip_spin_resolved:
        return 0
    from gtoattitude.propagator.spin_resolved import spin_resolved_kick
    from gtoattitude.scenarios.paper import MARECS_A, marecs_a_atmosphere, marecs_a_orbit

    orbit = marecs_a_orbit(200.0)
    inertia = np.diag([MARECS_A["I_x"], MARECS_A["I_x"], MARECS_A["I_z"]])
    axis = perigee_frame(orbit) @ np.array([0.0, 0.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seconds = _time(lambda: spin_resolved_kick(_box().to_panels(), inertia, orbit, axis, H,
                                                   marecs_a_atmosphere(200.0, "mean"), flow), 1)
    print(f"spin-resolved (rk4): {seconds:.2f} s per kick; asymptotic is {seconds * fast:.3g} x faster per member, "
          f"quadrature {seconds / quad_per_kick:.3g} x faster")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
