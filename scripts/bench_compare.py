"""Run a bench script in two checkouts alternately and print each figure's ratio, after / before.

Usage: python scripts/bench_compare.py BEFORE_DIR AFTER_DIR bench_kick.py|bench_propagate.py [--runs 3] -- ARGS

Each checkout runs ``scripts/<bench> ARGS`` with its own ``gtoattitude`` (PYTHONPATH), the two
alternating ``--runs`` times so that a change of the machine's load hits both; per figure the
best of the runs is kept (highest rate, lowest time) and the ratio printed as speed after /
before (>= 1: no slowdown).  Both checkouts' numba caches should be warm (run each bench once
first), or the first run's compilation is timed.
"""
import argparse
import os
import re
import subprocess
import sys

# (label, regex, kind): kind "rate" (higher is better) or "time" (lower is better)
FIGURES = {
 "bench_kick.py": [
  ("public [15,165]", r"lam_p in \[15, 165\] deg: [\d.]+ s = ([\d.e+]+) kicks/s", "rate"),
  ("inner [15,165]", r"lam_p in \[15, 165\] deg: .*reused out buffers ([\d.e+]+) kicks/s", "rate"),
  ("public [5,175]", r"lam_p in \[5, 175\] deg: [\d.]+ s = ([\d.e+]+) kicks/s", "rate"),
  ("inner [5,175]", r"lam_p in \[5, 175\] deg: .*reused out buffers ([\d.e+]+) kicks/s", "rate"),
  ("public marecs", r"\(MARECS-A\): [\d.]+ s = ([\d.e+]+) kicks/s", "rate"),
  ("inner marecs", r"\(MARECS-A\): .*reused out buffers ([\d.e+]+) kicks/s", "rate"),
  ("public axial", r"split rule\): [\d.]+ s = ([\d.e+]+) kicks/s", "rate"),
  ("inner axial", r"split rule\): .*reused out buffers ([\d.e+]+) kicks/s", "rate"),
  ("per-member rho,H", r"per-member rho_p, H_p: ([\d.e+]+) kicks/s", "rate"),
  ("and coefficients", r"and coefficients: ([\d.e+]+) kicks/s", "rate"),
  ("and frames", r"and perigee frames: ([\d.e+]+) kicks/s", "rate"),
  ("1 member public us", r"kick_from_coefficients ([\d.]+) us", "time"),
  ("1 member arrays us", r"asymptotic_kick_arrays ([\d.]+) us", "time"),
  ("1 member dispatched us", r"one-member call of the compiled kick kernel: through the [^\d]*([\d.]+) us", "time"),
 ],
 "bench_propagate.py": [
  ("A 1 sat x 1000 ms", r"A\. .*\n\s+propagate_ensemble\s+([\d.]+) ms", "time"),
  ("B us/member-pass", r"B\. .*\n\s+propagate_ensemble\s+[\d.]+ s\s+\(([\d.]+) us per member-pass", "time"),
  ("B co-rotating s", r"co-rotating air\s+([\d.]+) s", "time"),
  ("B still air s", r"still air \(marecs-a: co_rotation = false\)\s+([\d.]+) s", "time"),
  ("B marecs axis s", r"near-axial rule\)\s+([\d.]+) s", "time"),
  ("D FMF only s", r"FMF only\s+([\d.]+) s", "time"),
  ("D all torques s", r"all torques\s+([\d.]+) s", "time"),
  ("C MSIS s", r"1 MSIS call for all passes\)\s+([\d.]+) s", "time"),
  ("D luni-solar on s", r"luni_solar on\s+([\d.]+) s", "time"),
  ("D 1 sat on ms", r"one satellite x 1000 revolutions: on\s+([\d.]+) ms", "time"),
  ("D 1 sat off ms", r"off\s+([\d.]+) ms  ratio", "time"),
 ],
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("bench", choices=sorted(FIGURES))
    parser.add_argument("--runs", type=int, default=3)
    argv = sys.argv[1:] if argv is None else list(argv)
    bench_args = argv[argv.index("--") + 1:] if "--" in argv else []
    opts = parser.parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    opts.args = bench_args
    trees = {"before": os.path.abspath(opts.before), "after": os.path.abspath(opts.after)}
    figures = FIGURES[opts.bench]
    best = {tree: {} for tree in trees}
    for _ in range(opts.runs):
        for tree, root in trees.items():
            env = dict(os.environ, PYTHONPATH=root)
            out = subprocess.run([sys.executable, os.path.join("scripts", opts.bench), *opts.args], cwd=root, env=env,
                                 capture_output=True, text=True, timeout=600, check=True).stdout
            for label, pattern, kind in figures:
                match = re.search(pattern, out)
                if match:
                    value, old = float(match.group(1)), best[tree].get(label)
                    best[tree][label] = value if old is None else (max(old, value) if kind == "rate" else min(old, value))
    print(f"{opts.bench} {' '.join(opts.args)}: best of {opts.runs} alternating runs; ratio = speed after / before "
          "(>= 1: no slowdown)")
    for label, _, kind in figures:
        b, a = best["before"].get(label), best["after"].get(label)
        if b is None or a is None:
            print(f"  {label:24s} not printed by both")
            continue
        ratio = a / b if kind == "rate" else b / a
        print(f"  {label:24s} before {b:10.4g}  after {a:10.4g}  ratio {ratio:5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
