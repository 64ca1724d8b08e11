"""The ``[dem]`` table of a scenario file, as the YADE participant reads it.

Key names and meanings are those of our DEM's ``[dem]`` table (dem-server/src/config.rs,
scenarios/README.md) where YADE can honour them; the others are refused by name. Units: m, s,
kg/m^3, N/m^3 (kn), rad.

    gravity = [0, 0, -9.81]        # m/s^2
    damping = 0.2                  # Cundall local damping -> NewtonIntegrator.damping
    stones_file = "stones.json"    # dem-server/FORMATS.md "Stones file"
    fem_thickness_factor = 0.5     # FEM prism thickness / sqrt(2 * triangle area)
    fem_material = "name"          # default: the first material
    [[dem.materials]]              # name, kn, ks_ratio (0.25), friction_angle (0.5), density (2700),
                                   # restitution (optional; law = "per-contact" only)
    [dem.container]                # lo, hi, open_top (true), material, floor_material
    [[dem.walls]]                  # point, normal (into the domain), material

Key of this participant only::

    law = "per-contact"            # or "yade": YADE's Law2_PolyhedraGeom_PolyhedraPhys_Volumetric
                                   # as shipped, whose shear history leaks between contacts
    crash_at = 7                   # testing aid: the process aborts (SIGABRT) in this window
"""

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from cosim_kit.errors import ConfigError
from cosim_kit import table as tb

KEYS = {"command", "solver", "gravity", "damping", "stones_file", "fem_thickness_factor", "fem_material",
        "materials", "container", "walls", "law", "crash_at",
        # ours, refused by name below
        "margin", "threads", "ballast", "deposition"}

REFUSED = {
    "margin": "a broad-phase margin (YADE's collider is refreshed every step here, verletDist = 0)",
    "threads": "more than one thread (the YADE participant runs YADE on one thread)",
    "ballast": "our random stone generator ([dem.ballast]; give the stones in stones_file, e.g. from "
               "`dem-server simulate`)",
    "deposition": "our deposition and bed cache ([dem.deposition]; settle the bed with our DEM and pass "
                  "its stones file)",
}


@dataclass
class Material:
    """A DEM material (our keys): kn (N/m^3), ks_ratio, friction_angle (rad), density (kg/m^3),
    restitution (or None)."""

    name: str
    kn: float
    ks_ratio: float = 0.25
    friction_angle: float = 0.5
    density: float = 2700.0
    restitution: float = None


@dataclass
class Stone:
    """One stone of the stones file: world vertices (m), centroid velocity (m/s), angular
    velocity (rad/s), material name, fixed or free."""

    vertices: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    material: str
    fixed: bool
    key: str


@dataclass
class Slab:
    """A fixed half-space wall: through ``point`` with unit ``normal`` into the domain."""

    point: np.ndarray
    normal: np.ndarray
    material: str
    key: str


@dataclass
class DemConfig:
    path: str
    materials: dict
    stones: list
    gravity: list = field(default_factory=lambda: [0.0, 0.0, -9.81])
    damping: float = 0.2
    fem_thickness_factor: float = 0.5
    fem_material: str = None
    walls: list = field(default_factory=list)
    law: str = "per-contact"
    crash_at: int = None


def _material(ctx, m, key):
    tb.check_keys(ctx, m, {"name", "kn", "ks_ratio", "friction_angle", "density", "restitution"}, key)
    for k in ("name", "kn"):
        if k not in m:
            raise ctx.error(f"{key}.{k}", "missing required key")
    mat = Material(tb.string(ctx, m["name"], f"{key}.name"),
                   tb.number(ctx, m["kn"], f"{key}.kn", lo=0.0, lo_open=True))
    mat.ks_ratio = tb.number(ctx, m.get("ks_ratio", 0.25), f"{key}.ks_ratio", lo=0.0)
    mat.friction_angle = tb.number(ctx, m.get("friction_angle", 0.5), f"{key}.friction_angle", lo=0.0,
                                   hi=math.pi / 2, hi_open=True)
    mat.density = tb.number(ctx, m.get("density", 2700.0), f"{key}.density", lo=0.0, lo_open=True)
    if "restitution" in m:
        mat.restitution = tb.number(ctx, m["restitution"], f"{key}.restitution", lo=0.0, hi=1.0, lo_open=True)
    return mat


def _stones(ctx, path, materials):
    """The stones of a stones file (dem-server/FORMATS.md), in world coordinates."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, ValueError) as e:
        raise ctx.error("dem.stones_file", f"cannot read {path}: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != "dem-stones" or doc.get("version") != 1:
        raise ctx.error("dem.stones_file", f"{path} is not a stones file (format \"dem-stones\", version 1)")
    stones = []
    for k, s in enumerate(doc.get("stones", [])):
        where = f"{path}: stones[{k}]"
        try:
            v = np.array(s["vertices"], dtype=float)
            pos = np.array(s.get("position", [0.0, 0.0, 0.0]), dtype=float)
            q = np.array(s.get("orientation", [1.0, 0.0, 0.0, 0.0]), dtype=float)
            vel = np.array(s.get("velocity", [0.0, 0.0, 0.0]), dtype=float)
            omega = np.array(s.get("angular_velocity", [0.0, 0.0, 0.0]), dtype=float)
            mat = s["material"]
            motion = s.get("motion", "free")
        except (KeyError, TypeError, ValueError) as e:
            raise ConfigError(f"{where}: {type(e).__name__}: {e}") from None
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or pos.shape != (3,) or q.shape != (4,) or \
                vel.shape != (3,) or omega.shape != (3,) or not all(np.isfinite(a).all() for a in (v, pos, q, vel, omega)):
            raise ConfigError(f"{where}: vertices must be 4 or more finite [x, y, z]; position, velocity and "
                              f"angular_velocity finite 3-vectors; orientation a finite [w, x, y, z]")
        if mat not in materials:
            raise ConfigError(f"{where}: material '{mat}' is not one of [[dem.materials]] ({', '.join(materials)})")
        if motion not in ("free", "fixed"):
            raise ConfigError(f"{where}: motion must be \"free\" or \"fixed\", got {motion!r}")
        qn = np.linalg.norm(q)
        if not qn > 0:
            raise ConfigError(f"{where}: orientation is zero")
        w, x, y, z = q / qn
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        world = v @ r.T + pos
        # The file's velocity is that of the frame origin `position`; YADE moves the centroid.
        centroid = _centroid(world)
        stones.append(Stone(world, vel + np.cross(omega, centroid - pos), omega, mat, motion == "fixed", where))
    if not stones:
        raise ctx.error("dem.stones_file", f"{path} holds no stones")
    return stones


def _centroid(points):
    """Volume centroid (m) of the convex hull of ``points``."""
    from scipy.spatial import ConvexHull  # noqa: PLC0415

    hull = ConvexHull(points)
    o = points.mean(axis=0)
    vol, acc = 0.0, np.zeros(3)
    for s in hull.simplices:
        a, b, c = points[s]
        v = abs(np.dot(a - o, np.cross(b - o, c - o))) / 6.0
        vol += v
        acc += v * (o + a + b + c) / 4.0
    return acc / vol


def _slabs(ctx, t, materials):
    """Container faces and walls as half-spaces."""
    slabs = []
    if "container" in t:
        c = tb.table(ctx, t["container"], "dem.container")
        tb.check_keys(ctx, c, {"lo", "hi", "open_top", "material", "floor_material"}, "dem.container")
        for k in ("lo", "hi"):
            if k not in c:
                raise ctx.error(f"dem.container.{k}", "missing required key")
        lo, hi = tb.vec3(ctx, c["lo"], "dem.container.lo"), tb.vec3(ctx, c["hi"], "dem.container.hi")
        if any(hi[a] <= lo[a] for a in range(3)):
            raise ctx.error("dem.container.hi", "must exceed lo on every axis")
        mat = _material_name(ctx, c.get("material"), materials, "dem.container.material")
        floor = _material_name(ctx, c.get("floor_material", mat), materials, "dem.container.floor_material")
        open_top = tb.boolean(ctx, c.get("open_top", True), "dem.container.open_top")
        for a in range(3):
            for side, p in ((1.0, lo), (-1.0, hi)):
                if a == 2 and side < 0 and open_top:
                    continue
                n = np.zeros(3)
                n[a] = side
                point = np.zeros(3)
                point[a] = p[a]
                slabs.append(Slab(point, n, floor if (a == 2 and side > 0) else mat, "dem.container"))
    for i, w in enumerate(tb.list_of_tables(ctx, t.get("walls", []), "dem.walls")):
        key = f"dem.walls[{i}]"
        tb.check_keys(ctx, w, {"point", "normal", "material"}, key)
        for k in ("point", "normal", "material"):
            if k not in w:
                raise ctx.error(f"{key}.{k}", "missing required key")
        n = np.array(tb.vec3(ctx, w["normal"], f"{key}.normal"))
        if not np.linalg.norm(n) > 0:
            raise ctx.error(f"{key}.normal", "must not be zero")
        slabs.append(Slab(np.array(tb.vec3(ctx, w["point"], f"{key}.point")), n / np.linalg.norm(n),
                          _material_name(ctx, w["material"], materials, f"{key}.material"), key))
    return slabs


def _material_name(ctx, v, materials, key):
    if v is None:
        return next(iter(materials))
    name = tb.string(ctx, v, key)
    if name not in materials:
        raise ctx.error(key, f"'{name}' is not one of [[dem.materials]] ({', '.join(materials)})")
    return name


def load(path):
    """Reads and validates the ``[dem]`` table of the scenario file at ``path``."""
    path = os.path.abspath(path)
    t, ctx, _doc = tb.load(path, "dem")
    tb.check_keys(ctx, t, KEYS, "dem")
    for k, what in REFUSED.items():
        if k in t and not (k == "threads" and t[k] == 1):
            raise ctx.error(f"dem.{k}", f"{what} is not supported by the YADE participant")
    mats = {}
    for i, m in enumerate(tb.list_of_tables(ctx, t.get("materials", []), "dem.materials")):
        mat = _material(ctx, m, f"dem.materials[{i}]")
        if mat.name in mats:
            raise ctx.error(f"dem.materials[{i}].name", f"'{mat.name}' is defined twice")
        mats[mat.name] = mat
    if not mats:
        raise ctx.error("dem.materials", "at least one [[dem.materials]] is required")
    law = t.get("law", "per-contact")
    if law not in ("per-contact", "yade"):
        raise ctx.error("dem.law", f"must be \"per-contact\" or \"yade\", got {law!r}")
    if law == "yade":
        for i, m in enumerate(mats.values()):
            if m.restitution is not None:
                raise ctx.error(f"dem.materials[{i}].restitution",
                                "normal damping is not part of YADE's shipped volumetric law (law = \"yade\"); "
                                "remove it, or use law = \"per-contact\"")
    if "stones_file" not in t:
        raise ctx.error("dem.stones_file", "missing required key (the YADE participant takes its stones from a file)")
    stones_path = os.path.join(os.path.dirname(path), tb.string(ctx, t["stones_file"], "dem.stones_file"))
    cfg = DemConfig(path, mats, _stones(ctx, stones_path, mats), law=law)
    cfg.gravity = tb.vec3(ctx, t.get("gravity", [0.0, 0.0, -9.81]), "dem.gravity")
    cfg.damping = tb.number(ctx, t.get("damping", 0.2), "dem.damping", lo=0.0, hi=1.0, hi_open=True)
    cfg.fem_thickness_factor = tb.number(ctx, t.get("fem_thickness_factor", 0.5), "dem.fem_thickness_factor",
                                         lo=0.0, lo_open=True)
    cfg.fem_material = _material_name(ctx, t.get("fem_material"), mats, "dem.fem_material")
    cfg.walls = _slabs(ctx, t, mats)
    if "crash_at" in t:
        cfg.crash_at = tb.integer(ctx, t["crash_at"], "dem.crash_at", 0)
    return cfg
