"""The side effects of the reorientations on the orbit and the propellant of every manoeuvre and burn.

A reorientation's axial pulses also push the satellite: their summed impulse
(``reorientation.net_delta_v``) is applied to the orbit as one impulsive Delta v at the mean of
the pulse centres (``reorientation.impulse_centre``), on the mass left by the manoeuvres before
it (:func:`manoeuvre_impulses`; ``scenarios.build.propagate_chunks`` flies it).  A 20.8-deg slew
of a 2-t spinner pushes by ~3.4 m/s, which moves the next perigee by tens of km.

The propellant of the reorientations (``PulseSequence.propellant``, n F Dt / (Isp g0)) and of
the campaign's apogee-engine burns (``campaign.BurnRecord.propellant``) is summed in one
:class:`PropellantBudget`, against ``[spacecraft] propellant_kg`` when the scenario gives it.
Units: kg, m/s, EME2000, UTC.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .commands import masses_before
from .reorientation import impulse_centre, net_delta_v


def manoeuvre_impulses(plans, mass: float | None) -> tuple:
    """``(epoch, delta_v)`` of every ``ManoeuvrePlan`` of ``plans``, in order (empty without a mass).

    ``epoch`` (numpy.datetime64 ns, UTC) is the plan's epoch plus the mean pulse centre;
    ``delta_v`` (3,) m/s EME2000 the pulses' summed impulse on ``mass`` (kg) less the
    propellant of the reorientations before it (``commands.masses_before``: the OPM's maneuver
    blocks take the same masses).  ``mass`` is ``commands.manoeuvre_mass``.
    """
    if mass is None:
        return ()
    out = []
    for m, left in zip(plans, masses_before(plans, mass), strict=True):
        seq, thrusters = m.sequence, m.event.thrusters
        centre = np.timedelta64(round(impulse_centre(seq, thrusters.spin_rate) * 1e9), "ns")
        out.append((np.datetime64(m.epoch, "ns") + centre, net_delta_v(seq, thrusters, left)))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class PropellantBudget:
    """Propellant of the reorientations and the burns, kg, against what the tanks hold.

    ``reorientations`` and ``burns`` (one entry each, in order), ``available`` the scenario's
    ``[spacecraft] propellant_kg`` (None when not given).
    """

    reorientations: tuple[float, ...]
    burns: tuple[float, ...]
    available: float | None

    @property
    def total(self) -> float:
        """kg of every manoeuvre and burn."""
        return float(sum(self.reorientations) + sum(self.burns))

    @property
    def margin(self) -> float | None:
        """available - total, kg (None without ``available``)."""
        return None if self.available is None else float(self.available - self.total)

    def line(self) -> str:
        """One printed line: each part, the total and the margin."""
        parts = [f"{len(self.reorientations)} reorientation(s) {sum(self.reorientations):.3f} kg"] * bool(
            self.reorientations) + [f"{len(self.burns)} burn(s) {sum(self.burns):.3f} kg"] * bool(self.burns)
        text = f"propellant: {' + '.join(parts) or 'none'} = {self.total:.3f} kg"
        if self.available is not None:
            text += f" of {self.available:.3f} kg ([spacecraft] propellant_kg), margin {self.margin:.3f} kg"
        return text


def propellant_budget(manoeuvre_plans=(), burn_records=(), tables=None) -> PropellantBudget:
    """The budget of the ``ManoeuvrePlan`` sequences and the campaign ``BurnRecord`` burns.

    ``tables``: the scenario's records (``Scenario.records``), for ``[spacecraft] propellant_kg``.
    """
    craft = None if tables is None else tables.spacecraft
    available = None if craft is None else craft.propellant
    return PropellantBudget(tuple(float(m.sequence.propellant) for m in manoeuvre_plans),
                            tuple(float(r.propellant) for r in burn_records),
                            None if available is None else float(available))


def check_budget(budget: PropellantBudget, where: str) -> None:
    """ValueError naming ``where`` (the scenario key) when the budget exceeds the propellant available."""
    if budget.margin is not None and budget.margin < 0.0:
        raise ValueError(f"{where}: the manoeuvres and burns need {budget.total:.3f} kg of propellant "
                         f"({budget.line()}), more than the {budget.available:.3f} kg available")
