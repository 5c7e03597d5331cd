"""The ``[body]`` of type "panels" ([[body.panel]] tables) or "mesh" (an STL/OBJ file) as a PanelBody.

Both give flat panels with an area, an *outward* normal and a centroid in the body frame (z the
spin axis, lengths from the centre of mass, m); ``models.panels.PanelBody`` takes the *inward*
normal, so the sign is turned here, once.  A mesh is read with trimesh (``process=False``:
the file's triangles as they are, none merged or dropped); each triangle of non-zero area is a
panel (area, unit normal from the vertex order by the right-hand rule, centroid = mean of its
three vertices), minus the centre of mass, times ``scale_m``.  Optical fractions: per panel
(``[[body.panel]].optics``, default ``body.optics``) or one set for the whole mesh; black
[1, 0, 0] when none is given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models.optics import check_fractions
from ..models.panels import PanelBody
from .loader import Scenario
from .schema import ScenarioError

PANEL_TYPES = ("panels", "mesh")
MESH_FORMATS = ("stl", "obj")
BLACK = [1.0, 0.0, 0.0]


def _vector(where, dotted: str, value) -> list[float]:
    if len(value) != 3:
        raise ScenarioError(f"{where(dotted)}: must have 3 components [x, y, z], got {len(value)}")
    return value


def checked_optics(where, dotted: str, value) -> list[float]:
    """``value`` = [absorbed, specular, diffuse] after checking it (``where(dotted)`` locates errors); None: black."""
    if value is None:
        return BLACK
    if len(value) != 3:
        raise ScenarioError(f"{where(dotted)}: must be [absorbed, specular, diffuse] (3 numbers), got {len(value)}")
    try:
        check_fractions(*value, names=tuple(f"{dotted}[{n}] ({w})" for n, w in
                                            enumerate(("absorbed", "specular", "diffuse"))))
    except ValueError as exc:
        raise ScenarioError(f"{where(dotted)}: {exc}") from None
    return value


def optics_given(scenario: Scenario) -> bool:
    """Whether the panel or mesh body names any optical fractions (solar pressure is then on by default)."""
    body = scenario["body"]
    return body["optics"] is not None or any(p["optics"] is not None for p in body.get("panel", []))


def _table_panels(scenario: Scenario, where):
    body = scenario["body"]
    panels = body.get("panel", [])
    if not panels:
        raise ScenarioError(f"{where('body.type')}: body.type = 'panels' needs at least one "
                            "[[body.panel]] table (area_m2, normal, centroid_m)")
    default = checked_optics(where, "body.optics", body["optics"])
    areas, normals, centres, optics = [], [], [], []
    for n, panel in enumerate(panels):
        path = f"body.panel[{n}]"
        normal = np.array(_vector(where, f"{path}.normal", panel["normal"]), float)
        if not np.linalg.norm(normal) > 0.0:
            raise ScenarioError(f"{where(f'{path}.normal')}: must be a non-zero vector, got "
                                f"{panel['normal']}")
        areas.append(panel["area_m2"])
        normals.append(normal / np.linalg.norm(normal))
        centres.append(_vector(where, f"{path}.centroid_m", panel["centroid_m"]))
        optics.append(default if panel["optics"] is None else checked_optics(where, f"{path}.optics", panel["optics"]))
    return np.array(areas, float), np.array(normals), np.array(centres, float), np.array(optics, float)


def read_mesh(path: Path, *, where: str):
    """Triangles of an STL or OBJ file: areas (file units^2), outward unit normals, centroids (file units).

    Triangles of zero area (no normal) are left out.  ``where`` prefixes the one-line error
    raised for a missing, unreadable or empty file.
    """
    import trimesh

    suffix = path.suffix.lower().lstrip(".")
    if suffix not in MESH_FORMATS:
        raise ScenarioError(f"{where}: {str(path)!r} must be an STL or OBJ file (.stl, .obj), got '.{suffix}'")
    if not path.is_file():
        raise ScenarioError(f"{where}: {str(path)!r} does not exist")
    try:  # trimesh raises many kinds of exception on a malformed file; any of them means "unreadable"
        mesh = trimesh.load(path, file_type=suffix, force="mesh", process=False)
        triangles = np.asarray(mesh.triangles, dtype=float)
    except Exception as exc:  # noqa: BLE001 -- reported in one line naming the file
        raise ScenarioError(f"{where}: cannot read {str(path)!r} as {suffix.upper()}: "
                            f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None
    if triangles.ndim != 3 or triangles.shape[1:] != (3, 3) or not triangles.size:  # trimesh's reading of junk
        raise ScenarioError(f"{where}: {str(path)!r} holds no triangles (empty, or not a valid {suffix.upper()} file)")
    if not np.isfinite(triangles).all():
        raise ScenarioError(f"{where}: {str(path)!r} has non-finite vertex coordinates")
    cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    twice_area = np.linalg.norm(cross, axis=-1)
    keep = twice_area > 0.0
    if not keep.any():
        raise ScenarioError(f"{where}: {str(path)!r} holds no triangle of non-zero area")
    return (0.5 * twice_area[keep], cross[keep] / twice_area[keep, None], triangles[keep].mean(axis=1))


def _mesh_panels(scenario: Scenario, where):
    body = scenario["body"]
    path = Path(body["file"])
    path = path if scenario.base_dir is None else scenario.base_dir / path
    areas, normals, centres = read_mesh(path, where=where("body.file"))
    centre_of_mass = np.array(_vector(where, "body.centre_of_mass", body["centre_of_mass"]), float)
    scale = body["scale_m"]
    optics = np.tile(checked_optics(where, "body.optics", body["optics"]), (areas.size, 1))
    return areas * scale**2, normals, (centres - centre_of_mass) * scale, optics


def panel_body(scenario: Scenario, where) -> PanelBody:
    """The PanelBody (inward normals, optics per panel) of a scenario whose ``body.type`` is in PANEL_TYPES.

    ``where(dotted_key)`` gives the location prefix of error messages (file, line, key).
    """
    read = _table_panels if scenario["body"]["type"] == "panels" else _mesh_panels
    areas, outward, centres, optics = read(scenario, where)
    return PanelBody(areas, -outward, centres, *optics.T)
