"""[body] type = "panels" and "mesh": the box and the cylinder written as panels, a brute-force spin average, STL files.

Independent references: the Table 1 closed forms of ``models/geometry.py`` (Box, Cylinder); for
a cylinder faceted as an inscribed n-sided prism, the prism's own exact coefficients follow
from geometry alone (every flat side face's spin average is independent of its azimuth, so n
faces of area A at distance d act as a box with A1 = A2 = n A / 4 and R_x = R_y = d); and a
brute-force average of the *instantaneous* panel torque over uniformly spaced spin phases
(``PanelBody.instantaneous_torque``, ``solar_pressure.instantaneous_force_and_torque``), with
the model's only exposure rule: a panel feels the flow (the Sun) when u . n > 0, no panel
shadows another.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from gtoattitude.models.fmf import FlowConditions
from gtoattitude.models.generic_torque import generic_torque_magnitude
from gtoattitude.models.geometry import Box, Cylinder
from gtoattitude.models.solar_pressure import instantaneous_force_and_torque
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, load_scenario, parse_scenario
from gtoattitude.scenarios.schema import ScenarioError

FIELDS = ("C0", "C1", "C2", "C3", "C0_below", "C1_below", "C2_below", "C3_below")
# the marecs-a box (Table 3 lever arms) as a solid: 1.618 m square, sides from -0.332 to +0.762 m
W, Z_LOW, Z_HIGH = 1.618, -0.332, 0.762
SIDE_OPTICS, END_OPTICS = [0.8, 0.1, 0.1], [0.2, 0.0, 0.8]


def _marecs_box() -> Box:
    h = Z_HIGH - Z_LOW
    return Box(W * h, W * h, W * W, W / 2, W / 2, (Z_HIGH + Z_LOW) / 2, Z_HIGH, -Z_LOW)


def _with_body(body_toml: str, text: str | None = None) -> str:
    """The marecs-a scenario with ``body_toml`` for its [body] and no [torques] face optics."""
    text = builtin_text("marecs-a") if text is None else text
    start, end = text.index("\n[body]\n"), text.index("\n[flow]\n")
    text = text[:start] + "\n" + body_toml + text[end:]
    return re.sub(r"^(side|top|bottom)_optics.*\n", "", text, flags=re.M)


def _panels_toml(panels, body_optics=None) -> str:
    """[body] type = "panels" from (area, outward normal, centroid, optics or None) tuples."""
    head = '[body]\ntype = "panels"\n' + ("" if body_optics is None else f"optics = {body_optics}\n")
    return head + "".join(
        f"[[body.panel]]\narea_m2 = {float(a)!r}\nnormal = {list(map(float, n))}\ncentroid_m = {list(map(float, c))}\n"
        + ("" if o is None else f"optics = {o}\n") for a, n, c, o in panels)


def _box_faces():
    h = Z_HIGH - Z_LOW
    zc, r = (Z_HIGH + Z_LOW) / 2, W / 2
    sides = [(W * h, n, np.multiply(n, r) + [0, 0, zc], SIDE_OPTICS)
             for n in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))]
    return sides + [(W * W, (0, 0, 1), (0, 0, Z_HIGH), END_OPTICS), (W * W, (0, 0, -1), (0, 0, Z_LOW), END_OPTICS)]


def _setup(text: str, source: str = "mine.toml", base_dir=None):
    return build_setup(parse_scenario(text, source, base_dir))


def _assert_same_coefficients(got, want, rtol=1e-12):
    scale = max(abs(float(getattr(want, f))) for f in FIELDS)
    for f in FIELDS:
        assert abs(float(getattr(got, f)) - float(getattr(want, f))) <= rtol * scale, f


def _box_scenario_text() -> str:
    """marecs-a with its box as the 1.618 m solid of _marecs_box and the same face optics."""
    text = builtin_text("marecs-a")
    box = _marecs_box()
    for key, value in (("A1_m2", box.A1), ("A2_m2", box.A2), ("A0_m2", box.A0), ("R_x_m", box.R_x),
                       ("R_y_m", box.R_y), ("R_z_m", box.R_z), ("R0_m", box.R0), ("R0_bottom_m", box.R0_bottom)):
        text = re.sub(rf"^{key} = .*$", f"{key} = {value!r}", text, flags=re.M)
    return text


def test_box_as_panels_gives_table_1_and_the_same_torques():
    box_setup = _setup(_box_scenario_text())
    panel_setup = _setup(_with_body(_panels_toml(_box_faces())))
    _assert_same_coefficients(panel_setup.model.coefficients, box_setup.model.coefficients)
    # the Table 1 closed form itself (not only through the build)
    _assert_same_coefficients(panel_setup.model.coefficients, _marecs_box().torque_coefficients(box_setup.flow))
    assert panel_setup.warnings == ()
    lam = np.linspace(0.0, np.pi, 181)
    fmf = [generic_torque_magnitude(lam, s.model.coefficients) for s in (box_setup, panel_setup)]
    assert np.max(np.abs(fmf[1] - fmf[0])) <= 1e-12 * np.max(np.abs(fmf[0]))
    # solar pressure: the same spin-averaged table, optics per panel against [torques] *_optics
    tau = [s.torques.solar_pressure.tau for s in (box_setup, panel_setup)]
    assert np.max(np.abs(tau[1] - tau[0])) <= 1e-12 * np.max(np.abs(tau[0]))
    assert panel_setup.torques.enabled == box_setup.torques.enabled


def test_cylinder_strips_as_panels_are_exact():
    """Cylinder.to_panels (midpoint rule in azimuth) written as [[body.panel]] tables: Table 1 to 1e-12."""
    cyl = Cylinder(0.8, 1.1, 0.4)
    panels = cyl.to_panels(12)
    toml = _panels_toml([(a, -n, c, None) for a, n, c in zip(panels.areas, panels.normals, panels.centres)])
    setup = _setup(_with_body(toml))
    _assert_same_coefficients(setup.model.coefficients, cyl.torque_coefficients(setup.flow))


@pytest.mark.parametrize("n", [8, 32, 128, 512])
def test_cylinder_as_a_faceted_prism_converges_like_n_squared(n):
    """An inscribed n-gon prism with n-gon end caps: its own coefficients exactly, and the cylinder's as n grows.

    Face k: width 2 a sin(pi/n), outward normal at azimuth 2 pi k / n, centroid at distance
    d = a cos(pi/n); caps of area (n/2) a^2 sin(2 pi/n).  Relative to the cylinder the side
    area is sin(x)/x (x = pi/n), the sum of area x distance sin(2x)/(2x), both 1 - O(n^-2).
    """
    a, l1, l2 = 0.8, 1.1, 0.4
    x = np.pi / n
    width, d, cap = 2 * a * np.sin(x), a * np.cos(x), 0.5 * n * a**2 * np.sin(2 * x)
    psi = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(psi), np.sin(psi), np.zeros(n)], axis=-1)
    sides = [(width * (l1 + l2), r, d * r + [0, 0, (l1 - l2) / 2], None) for r in ring]
    caps = [(cap, (0, 0, 1), (0, 0, l1), None), (cap, (0, 0, -1), (0, 0, -l2), None)]
    setup = _setup(_with_body(_panels_toml(sides + caps)))
    got = setup.model.coefficients
    prism = Box(n * width * (l1 + l2) / 4, n * width * (l1 + l2) / 4, cap, d, d, (l1 - l2) / 2, l1, l2)
    _assert_same_coefficients(got, prism.torque_coefficients(setup.flow))
    # against the cylinder: C0..C2 scale with the side area, C3 with area x lever arms
    cyl = Cylinder(a, l1, l2).torque_coefficients(setup.flow)
    for f in ("C0", "C1", "C2"):
        assert float(getattr(got, f)) / float(getattr(cyl, f)) == pytest.approx(np.sin(x) / x, rel=1e-12)
    error = max(abs(float(getattr(got, f)) / float(getattr(cyl, f)) - 1.0) for f in FIELDS)
    # leading term of the worst field (C3: caps (n/2) sin(2x) and shell sin(2x)/(2x)): (2 pi)^2 / (6 n^2)
    assert error == pytest.approx((2 * np.pi) ** 2 / (6 * n**2), rel=0.1)


def _rotate_z(vectors, phi):
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    return np.stack([c[:, 0] * x - s[:, 0] * y, s[:, 0] * x + c[:, 0] * y, np.broadcast_to(z, x.shape)], axis=-1)


def _brute_force_fmf(body, lam, flow, n_phase):
    """Mean over n_phase uniform spin phases of the instantaneous FMF torque over q, in (x0, y0, z0)."""
    phi = 2 * np.pi * (np.arange(n_phase) + 0.5) / n_phase
    u = -np.array([np.sin(lam), 0.0, np.cos(lam)])  # flow direction in (x0, y0, z0), Eq. (21)
    u_body = _rotate_z(np.broadcast_to(u, (n_phase, 3)), -phi)  # the body x axis at phase phi from x0
    torque = body.instantaneous_torque(u_body, density=2.0, speed=1.0, flow=flow)  # q = 1
    return _rotate_z(torque, phi).mean(axis=0)


def _brute_force_srp(body, sun_aspect, n_phase):
    phi = 2 * np.pi * (np.arange(n_phase) + 0.5) / n_phase
    s = np.array([np.sin(sun_aspect), 0.0, np.cos(sun_aspect)])
    torque = instantaneous_force_and_torque(body, _rotate_z(np.broadcast_to(s, (n_phase, 3)), -phi), pressure=1.0)[1]
    return _rotate_z(torque, phi).mean(axis=0)


def test_brute_force_spin_average_of_a_panel_body():
    """The propagator's C0..C3 (Eq. 43a) and SRP table against the instantaneous torques averaged over the spin."""
    setup = _setup(_with_body(_panels_toml(_box_faces())))
    body, flow = setup.body, setup.flow
    lams = np.radians([10.0, 40.0, 75.0, 100.0, 140.0, 170.0])
    model = -generic_torque_magnitude(lams, setup.model.coefficients)  # the y0 component over q
    scale = np.max(np.abs(model))
    errors = []
    for n_phase in (4096, 32768):
        brute = np.array([_brute_force_fmf(body, lam, flow, n_phase) for lam in lams])
        errors.append(max(np.max(np.abs(brute[:, 1] - model)), np.max(np.abs(brute[:, [0, 2]]))) / scale)
    # the hyperthermal C_n jumps to c0 at grazing: a uniform phase grid converges like 1/n (measured
    # 1.4e-5 and 1.8e-6 here); the model itself is exact
    assert errors[1] < 1e-5 and errors[1] < errors[0] / 4
    table = setup.torques.solar_pressure
    for theta in np.radians([0.0, 30.0, 89.0, 135.0, 180.0]):
        brute = _brute_force_srp(body, theta, 8192)
        exact = np.interp(theta, table.theta, table.tau[:, 1])
        assert np.allclose(brute, [0.0, exact, 0.0], rtol=0, atol=1e-6 * np.max(np.abs(table.tau)))


def _box_stl(path, ascii=True):
    """The marecs-a solid box as 12 triangles, outward by the right-hand rule, written by hand."""
    x0, x1 = -W / 2, W / 2
    v = np.array([[x, y, z] for z in (Z_LOW, Z_HIGH) for y in (x0, x1) for x in (x0, x1)])
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    triangles = [v[[q[0], q[1], q[2]]] for q in quads] + [v[[q[0], q[2], q[3]]] for q in quads]
    lines = ["solid box"]
    for t in triangles:
        n = np.cross(t[1] - t[0], t[2] - t[0])
        lines += [f"facet normal {n[0]:.17g} {n[1]:.17g} {n[2]:.17g}", "outer loop"]
        lines += [f"vertex {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}" for p in t] + ["endloop", "endfacet"]
    path.write_text("\n".join(lines + ["endsolid box"]) + "\n")
    return len(triangles)


def _mesh_toml(file, extra=""):
    return f'[body]\ntype = "mesh"\nfile = "{file}"\noptics = {SIDE_OPTICS}\n{extra}'


def test_stl_box_of_12_triangles_gives_the_box(tmp_path):
    assert _box_stl(tmp_path / "body.stl") == 12
    path = tmp_path / "mesh.toml"
    path.write_text(_with_body(_mesh_toml("body.stl")))
    setup = build_setup(load_scenario(path))
    assert setup.body.areas.size == 12
    flow = setup.flow
    _assert_same_coefficients(setup.model.coefficients, _marecs_box().torque_coefficients(flow))
    # in millimetres about a centre of mass given in the file's frame
    shifted = tmp_path / "mm.stl"
    shifted.write_text(re.sub(r"vertex (\S+) (\S+) (\S+)", lambda m: "vertex " + " ".join(
        f"{1000 * (float(c) + o):.17g}" for c, o in zip(m.groups(), (0.1, -0.2, 0.3))), (tmp_path / "body.stl").read_text()))
    path.write_text(_with_body(_mesh_toml("mm.stl", "scale_m = 0.001\ncentre_of_mass = [100.0, -200.0, 300.0]\n")))
    _assert_same_coefficients(build_setup(load_scenario(path)).model.coefficients, _marecs_box().torque_coefficients(flow),
                              rtol=1e-10)  # the mm coordinates lose ~3 digits to the offset


def test_obj_file_and_whole_mesh_optics(tmp_path):
    import trimesh

    trimesh.creation.box(extents=(2.0, 1.0, 0.5)).export(tmp_path / "b.obj")
    path = tmp_path / "obj.toml"
    path.write_text(_with_body(_mesh_toml("b.obj")))
    setup = build_setup(load_scenario(path))
    assert setup.body.areas.sum() == pytest.approx(2 * (2.0 + 1.0 + 0.5), rel=1e-12)
    assert np.all(setup.body.specular == SIDE_OPTICS[1]) and "solar_pressure" in setup.torques.enabled
    # a centred box: no lever arm, no torque
    assert np.allclose([float(getattr(setup.model.coefficients, f)) for f in FIELDS], 0.0, atol=1e-14)


@pytest.mark.parametrize("content, name, message", [
    (None, "absent.stl", "does not exist"),
    ("solid x\nfacet normal oops\nendsolid\n", "bad.stl", "holds no triangles (empty, or not a valid STL file)"),
    (b"\x00" * 80 + (5).to_bytes(4, "little") + b"\x01" * 10, "short.stl", "holds no triangles"),  # 5 announced
    ("solid x\nendsolid x\n", "empty.stl", "holds no triangles"),
    ("v 0 0 0\nv 1 0 0\nf 1 2 9\n", "bad.obj", "cannot read"),
    ("v a b c\nf 1 1 1\n", "junk.obj", "cannot read"),
    ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "flat.obj", "holds no triangle of non-zero area"),
    ("v 0 0 0\n", "bad.ply", "must be an STL or OBJ file"),
])
def test_bad_mesh_file_is_one_line_naming_the_file(tmp_path, content, name, message):
    if isinstance(content, bytes):
        (tmp_path / name).write_bytes(content)
    elif content is not None:
        (tmp_path / name).write_text(content)
    path = tmp_path / "s.toml"
    path.write_text(_with_body(_mesh_toml(name)))
    with pytest.raises(ScenarioError) as info:
        build_setup(load_scenario(path))
    text = str(info.value)
    assert "\n" not in text and name in text and "key 'body.file'" in text and message in text, text


@pytest.mark.parametrize("body, message", [
    ('[body]\ntype = "panels"\n', r"key 'body.type': body.type = 'panels' needs at least one \[\[body.panel\]\]"),
    (_panels_toml([(1.0, (0, 0, 0), (0, 0, 1), None)]), r"line \d+, key 'body.panel\[0\].normal': must be a non-zero"),
    (_panels_toml([(1.0, (0, 1), (0, 0, 1), None)]), r"key 'body.panel\[0\].normal': must have 3 components"),
    (_panels_toml([(1.0, (0, 0, 1), (0, 0, 1), [0.5, 0.5, 0.5])]),
     r"key 'body.panel\[0\].optics': .* must sum to 1, got 1.5"),
    (_panels_toml([(0.0, (0, 0, 1), (0, 0, 1), None)]), r"key 'body.panel\[0\].area_m2': must be in \(0, inf\)"),
    ('[body]\ntype = "cylinder"\nradius_m = 1.0\nlength_above_m = 1.0\nlength_below_m = 1.0\n'
     '[[body.panel]]\narea_m2 = 1.0\nnormal = [0.0, 0.0, 1.0]\ncentroid_m = [0.0, 0.0, 1.0]\n',
     r"key 'body.panel': \[\[body.panel\]\] tables need body.type = 'panels', got 'cylinder'"),
])
def test_bad_panel_input_is_one_line_naming_the_key(body, message):
    with pytest.raises(ScenarioError, match=message) as info:
        _setup(_with_body(body))
    assert "\n" not in str(info.value)


def test_face_optics_of_torques_refused_for_panel_bodies():
    text = _with_body(_panels_toml(_box_faces())).replace("[torques]\n", "[torques]\nside_optics = [1.0, 0.0, 0.0]\n")
    with pytest.raises(ScenarioError, match=r"key 'torques.side_optics': applies to a box or cylinder; a panels body"):
        _setup(text)


def test_asymmetric_panel_body_warns_of_what_eq_43_leaves_out():
    """A single tilted plate off the axis: torque off -y0 (windmill) and a misfit of the C0..C3 form."""
    setup = _setup(_with_body(_panels_toml([(1.0, (1, 1, 1), (0.5, 0.0, 0.3), None)])))
    assert any("components off -y0" in w for w in setup.warnings)
    assert any("departs from the C0..C3 form" in w for w in setup.warnings)


def test_flow_exact_model_on_panels_matches_the_box_fit():
    text = _with_body(_panels_toml(_box_faces())).replace('model = "hyperthermal"', 'model = "exact"')
    box = _setup(_box_scenario_text().replace('model = "hyperthermal"', 'model = "exact"'))
    panels = _setup(text)
    _assert_same_coefficients(panels.model.coefficients, box.model.coefficients)
    assert isinstance(panels.flow, FlowConditions) and panels.flow.model == "exact"


def _cli_scenario(tmp_path, kind: str):
    """marecs-a with a panel or mesh body, 2 revolutions, firing at apogee 2."""
    if kind == "mesh":
        _box_stl(tmp_path / "body.stl")
        body = _mesh_toml("body.stl")
    else:
        body = _panels_toml(_box_faces())
    # keeps marecs-a's [dispersions], sigma_d and cm_offset_z_m among them (PanelFlowBasis)
    text = _with_body(body).replace("revolutions = 3", "revolutions = 2").replace("apogee = 3", "apogee = 2")
    path = tmp_path / f"{kind}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("kind", ["panels", "mesh"])
def test_panel_and_mesh_bodies_run_through_propagate(tmp_path, capsys, kind):
    from gtoattitude.cli import main
    from gtoattitude.store.run_file import read_run

    path = _cli_scenario(tmp_path, kind)
    assert main(["propagate", str(path), "-o", str(tmp_path / "run.h5"), "--samples", "2", "--seed", "3", "--quiet"]) == 0
    run = read_run(tmp_path / "run.h5")
    assert run.n_passes == 2 and np.isfinite(run.records["spin_axis_after"]).all()
    # the same run as the Table 1 box (coefficients equal to 1e-12 above): the same axes
    box = tmp_path / "box.toml"
    box_text = _box_scenario_text().replace("revolutions = 3", "revolutions = 2")
    if kind == "mesh":  # one set of optics for the whole mesh
        box_text = re.sub(r"^(top|bottom)_optics = .*$", rf"\1_optics = {SIDE_OPTICS}", box_text, flags=re.M)
    box.write_text(box_text)
    assert main(["propagate", str(box), "-o", str(tmp_path / "box.h5"), "--samples", "2", "--seed", "3", "--quiet"]) == 0
    assert np.allclose(run.records["spin_axis_after"], read_run(tmp_path / "box.h5").records["spin_axis_after"],
                       rtol=0, atol=1e-12)


# a mesh body is read into the PanelBody a panels body is (scenarios/panel_body.py; ScenarioSetup.body), which
# montecarlo and plan then fly alike: the fast loop keeps the panels case (the mesh's reading and its run:
# test_panel_and_mesh_bodies_run_through_propagate[mesh])
@pytest.mark.parametrize("kind", ["panels", pytest.param("mesh", marks=pytest.mark.slow)])
def test_panel_and_mesh_bodies_run_through_plan_and_montecarlo(tmp_path, capsys, kind):
    from gtoattitude.cli import main

    path = _cli_scenario(tmp_path, kind)
    assert main(["montecarlo", str(path), "--samples", "20", "--seed", "1", "--quiet", "-o", str(tmp_path / "mc.h5")]) == 0
    assert main(["plan", str(path), "--samples", "20", "--sensitivity-samples", "0", "--seed", "1", "--quiet",
                 "-o", str(tmp_path / "plan.h5")]) == 0
    capsys.readouterr()
    assert (tmp_path / "mc.h5").is_file() and (tmp_path / "plan.h5").is_file()


def test_dispersed_flow_and_centre_of_mass_of_a_panel_body_match_table_1():
    """PanelFlowBasis (8 fits combined per member) against the Table 1 box of the same flow and
    centre-of-mass shift, member by member: sigma_d, speed ratio, T_w/T_m and dz all dispersed."""
    import dataclasses

    from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel

    model = ScenarioEnsembleModel.from_scenario(parse_scenario(_with_body(_panels_toml(_box_faces())), "p.toml"))
    assert {"sigma_d", "speed_ratio", "temperature_ratio", "cm_offset_z"} <= set(model.nominal_inputs())  # SI names
    assert "area_factor_top" not in model.nominal_inputs()  # a panel body has no top and side faces
    rng = np.random.default_rng(4)
    S, tau, sigma, dz = (rng.uniform(8.0, 13.0, 50), rng.uniform(0.1, 1.0, 50), rng.uniform(0.7, 1.0, 50),
                         rng.uniform(-0.1, 0.1, 50))
    got = model.panel_basis.coefficients(S, tau, sigma, dz)
    box = _marecs_box()
    for k in range(50):
        moved = dataclasses.replace(box, R_z=box.R_z - dz[k], R0=box.R0 - dz[k], R0_bottom=box.R0_bottom + dz[k])
        want = moved.torque_coefficients(FlowConditions(S[k], tau[k], sigma[k], "hyperthermal"))
        _assert_same_coefficients(_member(got, k), want)  # measured 4e-15


def _member(coefficients, k):
    from gtoattitude.models.generic_torque import TorqueCoefficients

    return TorqueCoefficients(*(float(getattr(coefficients, f)[k]) for f in FIELDS))


def test_face_area_dispersions_refused_for_a_panel_body(tmp_path, capsys):
    from gtoattitude.cli import main

    path = tmp_path / "p.toml"
    path.write_text(_with_body(_panels_toml(_box_faces())) + "\n[dispersions.area_factor_top]\n"
                    'distribution = "normal"\nsigma = 0.05\n')
    assert main(["montecarlo", str(path), "--samples", "20", "--quiet", "-o", str(tmp_path / "mc.h5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "dispersions.area_factor_top" in err[0] and "body.type \"box\" or \"cylinder\"" in err[0], err
