"""Benchmark of the transfer campaign (firing/campaign.py) on spinner-leop; prints figures, target and ratio.

Run: python scripts/bench_campaign.py [--members N] [--repeat R] [--mc-members M]

A. The nominal three-burn campaign (``plan_campaign``: the loop to each burn, each target solved
   by least squares on the DOP853 finite burn, the arc loss): target <= 5 s (issue 19).
B. An ensemble of --members through the commanded burns (``fly_campaign``, the scenario's 10
   passes) against the same ensemble over the same passes without burns, same invocation.

C. The campaign Monte Carlo of ``plan`` and ``montecarlo`` (``plan_campaign_montecarlo``: --mc-members,
   default 10^4, flown open loop through the three burns with their execution errors, given the
   nominal plan; the closed loop is ``scripts/bench_retarget.py``'s) against the no-burn run of the
   same invocation: the same members, model (with the scenario's
   density variability) and member streams over the same passes (to the last burn's), without the
   burns (issue 19 scope 8).

A and B: the best CPU time of --repeat runs after a warm-up call.  C: one run each (wall and CPU
time; the process's peak resident memory after it).
"""

from __future__ import annotations

import argparse
import resource
import time

from gtoattitude.firing.campaign import fly_campaign, parse_campaign, plan_campaign
from gtoattitude.scenarios.build import build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario

from _timing import best_cpu_time  # scripts/, first on sys.path when a script runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--mc-members", type=int, default=10_000, help="C's members (0: skip C)")
    args = parser.parse_args()
    scenario = load_scenario("spinner-leop")
    setup, campaign = build_setup(scenario), parse_campaign(scenario)
    plan = plan_campaign(campaign, setup)
    seconds = best_cpu_time(lambda: plan_campaign(campaign, setup), args.repeat)
    print(f"A. nominal campaign, {len(plan.records)} burns solved: {seconds:.2f} s CPU (target <= 5 s: "
          f"{'met' if seconds <= 5.0 else 'NOT met'})")
    burns = best_cpu_time(lambda: fly_campaign(campaign, setup, n_members=args.members, seed=1, plan=plan), args.repeat)
    plain = best_cpu_time(lambda: run_scenario(setup, n_members=args.members, seed=1), args.repeat)
    print(f"B. {args.members} members x {setup.n_revolutions} passes through the burns: {burns:.2f} s CPU; "
          f"without burns {plain:.2f} s; ratio {burns / plain:.2f}")
    if args.mc_members:
        _campaign_montecarlo(scenario, setup, campaign, plan, args.mc_members)


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _no_burns(setup, model, n_members: int, n_passes: int, seed: int) -> None:
    """The members of C over the same passes without the burns (the blocks and streams of the campaign's loop)."""
    from gtoattitude.propagator.loop.revolutions import propagate_ensemble
    from gtoattitude.scenarios.build import BLOCK_MEMBERS, block_generators

    generators = block_generators(seed, n_members)
    for b, start in enumerate(range(0, n_members, BLOCK_MEMBERS)):
        n = min(BLOCK_MEMBERS, n_members - start)
        propagate_ensemble(setup.initial_state(n), model, n_revolutions=n_passes, rng=generators[b:b + 1],
                           end_epoch=setup.end_epoch, record=("status",), rng_block=BLOCK_MEMBERS)


def _campaign_montecarlo(scenario, setup, campaign, plan, n_members: int, seed: int = 1) -> None:
    from gtoattitude.firing.campaign_plan import burn_statistics, plan_campaign_montecarlo
    from gtoattitude.firing.retarget import Retargeting

    mc, wall, cpu = _timed(lambda: plan_campaign_montecarlo(campaign, setup, scenario, n_members=n_members,
                                                            seed=seed, nominal=plan,
                                                            retargeting=Retargeting(closed_loop=False)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # Linux: kB
    n_passes = plan.records[-1].passes_before
    _, wall0, cpu0 = _timed(lambda: _no_burns(setup, setup.model, n_members, n_passes, seed))
    final = burn_statistics(mc)[-1]["orbit"]["perigee_altitude_km"]
    print(f"C. campaign Monte Carlo (open loop), {n_members} members through {len(plan.records)} burns "
          f"({n_passes} passes): "
          f"{wall:.1f} s wall, {cpu:.1f} s CPU, peak RSS {peak:.2f} GiB; the no-burn run of the same members and "
          f"passes: {wall0:.2f} s wall, {cpu0:.2f} s CPU; ratio {wall / wall0:.1f} (wall), {cpu / cpu0:.1f} (CPU); "
          f"final hp 1 sigma {final['sigma']:.1f} km")


if __name__ == "__main__":
    main()
