"""The compiled revolution integrals (propagator/torques/integrals_kernel.py) against their numpy reference.

``between_passes.revolution_integrals`` (the kernel: W with the lit- and umbra-cell shortcuts, the IGRF
field evaluated in the loop) against ``revolution_integrals_reference`` (numpy over every node, ppigrf's
operations): the shortcuts change W by < 1e-7 relative (they replace P(d) at a lit cell's nodes by its
value at the centre; the nodes near the shadow edges are those of the reference), the field agrees to
rounding.  Each test runs on both paths of the switch (``jit_path``).
"""

import dataclasses

import numpy as np
import pytest

from gtoattitude.constants import AU, DEG
from gtoattitude.models.solar_pressure import PRESSURE_1AU
from gtoattitude.models.sun import sun_position
from gtoattitude.propagator.orbit import luni_solar
from gtoattitude.propagator.orbit.kepler import KeplerElements, mean_motion
from gtoattitude.propagator.torques import between_passes as bp
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario


@pytest.fixture(scope="module")
def torque_model():
    return dataclasses.replace(build_setup(load_scenario("marecs-a")).torques, eddy_coefficient=1e3)


def _passes(osc: KeplerElements, n: int) -> KeplerElements:
    """Osculating elements at the next n mean perigees of ``osc`` (J2 + Sun + Moon)."""
    mean, _ = luni_solar.perigee_passes(luni_solar.osculating_to_mean(osc), n)
    return luni_solar.mean_to_osculating(mean)


MARECS = KeplerElements(24_363e3, 0.73, 10.565 * DEG, 273.7 * DEG, 174.8 * DEG, 0.0,
                        np.datetime64("1981-12-20T00:00:00", "ns"))
GTO = KeplerElements.from_degrees_km(250.0, 35_786.0, 6.0, 90.0, 178.0, 0.0, np.datetime64("2024-03-01", "ns"))


def _relative(x, ref):
    return np.max(np.abs(x - ref)) / np.max(np.abs(ref))


@pytest.mark.parametrize("orbit, shadow", [(MARECS, "conical"), (GTO, "conical"), (GTO, "cylindrical")],
                         ids=["marecs-a", "gto", "gto-cylindrical"])
def test_kernel_agrees_with_the_reference(orbit, shadow, torque_model, jit_path):
    # 40 passes (10 on the plain path), arcs of one revolution and of less (a member's first pass)
    n = 40 if jit_path == "compiled" else 10
    osc = _passes(orbit, n)
    model = dataclasses.replace(torque_model, shadow=shadow)
    arc = np.where(np.arange(n) % 5 == 0, 0.37, 1.0)
    new, ref = bp.revolution_integrals(model, osc, arc), bp.revolution_integrals_reference(model, osc, arc)
    W = ref.pressure_impulse
    assert (W < 0.98 * W.max()).any() or orbit is GTO  # MARECS-A in December 1981: eclipses every pass
    np.testing.assert_allclose(new.pressure_impulse, W, rtol=1e-7)
    assert _relative(new.field_impulse, ref.field_impulse) < 1e-12
    assert _relative(new.field_gram, ref.field_gram) < 1e-12
    for name in ("gg_matrix", "sun_direction"):
        np.testing.assert_array_equal(getattr(new, name), getattr(ref, name))


def test_shadow_shortcuts_against_every_node_at_eclipse_season(torque_model, jit_path):
    # a GTO at the equinox: eclipses near apogee and through the perigee region; with 16-node cells
    # most cells are lit or in the umbra (the shortcuts), the edges node by node.  The same W from
    # cells of one node (no shortcut: model.n_shadow_nodes not a multiple of the cell) to 1e-7.
    osc = _passes(GTO.with_(epoch=np.datetime64("2024-09-22", "ns"), argp=200 * DEG), 6)
    shortcut = bp.revolution_integrals(torque_model, osc).pressure_impulse
    every = dataclasses.replace(torque_model, n_shadow_nodes=2049)
    ref = bp.revolution_integrals_reference(every, osc).pressure_impulse
    full = bp.revolution_integrals_reference(torque_model, osc).pressure_impulse
    sun = sun_position(osc.epoch)
    lit = 2.0 * np.pi / mean_motion(osc.a) * PRESSURE_1AU * (AU / np.linalg.norm(sun, axis=-1)) ** 2
    assert (full < 0.97 * lit).all()  # each pass spends > 3 % of its revolution in the shadow
    np.testing.assert_allclose(shortcut, full, rtol=1e-7)
    np.testing.assert_allclose(bp.revolution_integrals(every, osc).pressure_impulse, ref, rtol=1e-12)


def test_a_pass_alone_has_the_bits_it_has_among_others(torque_model, jit_path):
    # per-pass loop; the coefficient table starts at the first pass's date but each row is the same
    osc = _passes(MARECS, 6)
    together = bp.revolution_integrals(torque_model, osc)
    alone = bp.revolution_integrals(torque_model, osc[4:5])
    for name in ("pressure_impulse", "field_impulse", "field_gram"):
        np.testing.assert_array_equal(getattr(alone, name)[0], getattr(together, name)[4], err_msg=name)
