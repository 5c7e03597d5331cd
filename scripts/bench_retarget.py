"""Benchmark of the closed-loop campaign Monte Carlo (firing/retarget.py) on spinner-leop; prints figures.

Run: python scripts/bench_retarget.py [--members N] [--repeat R]

A. The campaign Monte Carlo of ``plan`` (``plan_campaign_montecarlo``: --members members from the
   epoch through the three burns, every member's burns integrated) flown open loop, and closed
   loop (burns 2 and 3 re-targeted for each member from its determined orbit; this run also
   flies the open loop for the comparison), same invocation.
B. The re-targeting alone (``retarget_members`` of burn 3 for the members' orbits after burn 2),
   with the quasi-Newton passes it took.

Each figure is the best CPU time of --repeat runs after a warm-up call.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from gtoattitude.firing.campaign import parse_campaign, plan_campaign
from gtoattitude.firing.campaign_plan import MemberDraws, burn_statistics, fly_members, plan_campaign_montecarlo
from gtoattitude.firing.retarget import Retargeting, determined_elements, retarget_members
from gtoattitude.propagator.ephemeris import advance
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario

from _timing import best_cpu_time  # scripts/, first on sys.path when a script runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    scenario = load_scenario("spinner-leop")
    setup, campaign = build_setup(scenario), parse_campaign(scenario)
    plan = plan_campaign(campaign, setup)
    n = args.members
    runs = {}
    for name, rt in (("open", Retargeting(closed_loop=False)), ("closed", Retargeting.from_scenario(scenario))):
        runs[name] = best_cpu_time(lambda rt=rt: plan_campaign_montecarlo(campaign, setup, scenario, n_members=n, seed=1,
                                                                  nominal=plan, retargeting=rt), args.repeat)
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=n, seed=1, nominal=plan)
    hp = burn_statistics(mc)[-1]["orbit"]["perigee_altitude_km"]["sigma"]
    print(f"A. {n} members, 3 burns: open loop {runs['open']:.2f} s CPU; closed loop (with the open-loop "
          f"comparison) {runs['closed']:.2f} s, ratio {runs['closed'] / runs['open']:.2f}; final hp 1 sigma "
          f"{hp:.1f} km closed loop")
    model = dataclasses.replace(setup.model, variability=None)
    one = MemberDraws.nominal(1, 3, setup.angular_momentum)
    sens = fly_members(campaign, setup, plan, one, model=model, retargeting=Retargeting())[3][2]
    # the members' orbits after burn 2, moved to the nominal perigee before burn 3 and determined with 1 km, 0.1 m/s
    after = mc.burns[1].mean
    el = advance(after, (sens.elements.epoch[0] - after.epoch) / np.timedelta64(1, "s"), model)
    errors = np.repeat([1e3, 0.1], 3) * np.random.default_rng(0).standard_normal((n, 6))
    el = determined_elements(el, model, errors)
    mass = mc.burns[1].mass_after
    cmd = retarget_members(sens, el, model, mass, campaign.engine, mass - campaign.mass.dry_mass)
    seconds = best_cpu_time(lambda: retarget_members(sens, el, model, mass, campaign.engine, mass - campaign.mass.dry_mass),
                    args.repeat)
    print(f"B. re-targeting burn 3 for {n} members: {seconds:.2f} s CPU, {cmd.iterations} quasi-Newton passes, "
          f"largest miss {np.max(cmd.miss):.4f} of the tolerances")


if __name__ == "__main__":
    main()
