"""Benchmark of the transfer campaign (firing/campaign.py) on spinner-leop; prints figures, target and ratio.

Run: python scripts/bench_campaign.py [--members N] [--repeat R]

A. The nominal three-burn campaign (``plan_campaign``: the loop to each burn, each target solved
   by least squares on the DOP853 finite burn, the arc loss): target <= 5 s (issue 19).
B. An ensemble of --members through the commanded burns (``fly_campaign``, the scenario's 10
   passes) against the same ensemble over the same passes without burns, same invocation.

Each figure is the best CPU time of --repeat runs after a warm-up call.
"""

from __future__ import annotations

import argparse
import time

from gtoattitude.firing.campaign import fly_campaign, parse_campaign, plan_campaign
from gtoattitude.scenarios.build import build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario


def _best(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        start = time.process_time()
        fn()
        times.append(time.process_time() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scenario = load_scenario("spinner-leop")
    setup, campaign = build_setup(scenario), parse_campaign(scenario)
    plan = plan_campaign(campaign, setup)
    seconds = _best(lambda: plan_campaign(campaign, setup), args.repeat)
    print(f"A. nominal campaign, {len(plan.records)} burns solved: {seconds:.2f} s CPU (target <= 5 s: "
          f"{'met' if seconds <= 5.0 else 'NOT met'})")
    burns = _best(lambda: fly_campaign(campaign, setup, n_members=args.members, seed=1, plan=plan), args.repeat)
    plain = _best(lambda: run_scenario(setup, n_members=args.members, seed=1), args.repeat)
    print(f"B. {args.members} members x {setup.n_revolutions} passes through the burns: {burns:.2f} s CPU; "
          f"without burns {plain:.2f} s; ratio {burns / plain:.2f}")


if __name__ == "__main__":
    main()
