"""R filter runs of one configuration and their consistency (NEES, NIS; ``consistency.py``).

Each run is ``filter_runs.run_one`` on the Sun-sensor data of one truth, or, with the scenario's
Earth sensors, ``sensor_arcs.filter_simulated`` on every sensor's data (module notes of both).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import FilterConfig, FilterScenario
from .consistency import ConsistencySummary, nodes_at, summarize, take_nodes
from .filter_runs import TruthArc, run_one, simulate_truth
from .sensor_arcs import filter_simulated


@dataclass(frozen=True, slots=True)
class MonteCarloOutput:
    """R runs of one configuration and their consistency per method ("ekf", "ukf", "ekf-smoothed" ...)."""

    truth: TruthArc
    runs: list
    summaries: dict


def monte_carlo(scenario, fsc: FilterScenario, *, n_runs: int, seed: int | None, config: FilterConfig | None = None,
                methods=None, truth: TruthArc | None = None, progress=None, earth=None,
                measurement_factor: float = 1.0, manoeuvres=(), burns=()) -> MonteCarloOutput:
    """Run the filters over ``n_runs`` truths and summarise their consistency (``consistency.py``).

    ``progress``, if given, is called with 1 after each run (``tqdm.update``).

    With ``earth`` (a ``sensor_arcs.EarthSetup``) every run is ``sensor_arcs.filter_simulated``'s:
    Sun and Earth-sensor data, the mounting biases as states, each row's assumed sigma times
    ``measurement_factor``.  Those runs have their own nodes (the Earth sensors' rows depend on the
    run's axis and biases), so they are scored on one common grid, the measurement schedule and
    the passes: at each grid time, each run's estimate in force then (its last node at or before
    it) against the truth at that node (``consistency.nodes_at``).  The NEES is over (axis, k, b),
    the mounting biases marginalised.

    ``manoeuvres`` (``KnownManoeuvre``) and ``burns`` (``KnownBurn``) are flown by the truth simulated
    here (not by a given ``truth``).
    """
    truth = truth or simulate_truth(scenario, fsc, n_runs=n_runs, seed=seed, manoeuvres=manoeuvres, burns=burns)
    runs = []
    for j in range(n_runs):
        if earth is None:
            runs.append(run_one(truth, fsc, j, seed=seed, config=config, methods=methods))
        else:
            runs.append(filter_simulated(truth, fsc, earth, j, seed=seed, config=config, methods=methods,
                                         measurement_factor=measurement_factor))
        if progress is not None:
            progress(1)
    summaries: dict[str, ConsistencySummary] = {}
    names = runs[0].results[next(iter(runs[0].results))].state_names
    grid = None if earth is None else np.union1d(truth.times, truth.pass_times)
    for method in runs[0].results:
        res = [r.results[method] for r in runs]
        for label, histories in ((method, [x.posterior for x in res]),
                                 (method + "-smoothed", [r.smoothed.get(method) for r in runs])):
            if histories[0] is None:
                continue
            truths = [(r.truth_nodes, r.k_true, r.b_true) for r in runs]
            if grid is not None:
                picks = [nodes_at(h, grid) for h in histories]
                histories = [take_nodes(h, i) for h, i in zip(histories, picks)]
                truths = [(r.truth_nodes[i], r.k_true, r.b_true) for r, i in zip(runs, picks)]
            summaries[label] = summarize(histories, res, names, truths)
    return MonteCarloOutput(truth, runs, summaries)

