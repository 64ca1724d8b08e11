"""The ``[fem]`` table of a scenario file, as the OOFEM participant reads it.

Key names and meanings are those of the Rust FEM's ``[fem]`` table (fem-server/src/config.rs)
where they overlap. Keys of that table which this participant cannot honour are refused with an
error naming the key; unknown keys are errors. Units: m, N, Pa, kg/m^3, s, 1/s.

Keys shared with the Rust FEM::

    mesh = { kind = "gmsh", path = "block.msh" }     # relative to the scenario file's folder
    material = { young = 30e9, poisson = 0.2, density = 2400 }
    damping = 0.0                # alpha of C = alpha M (1/s) -> OOFEM dumpcoef
    gravity = [0, 0, -9.81]      # m/s^2
    safety = 0.9                 # factor on 2/omega_max (power iteration, as the Rust FEM)
    sets = [{ name, min, max }]  # box node sets (+ the boundary surface inside the box)
    fixed = [{ set, components = "xyz", value = [0,0,0], function = {type="constant"} }]
    nodal_loads = [{ set, force, total = false, function = {type="constant", value=1} }]
    interface = { surfaces = [...], within = [[x0,y0,z0],[x1,y1,z1]] }
    output = { displacement = ["set", ...] }
    nonlinear = false, initial_velocity = [0,0,0], surface_loads = [], output.reaction = []
                                 # accepted only at these defaults (not supported here)

Keys of this participant only::

    critical_dt = 1e-5           # report this limit (s) instead of the power-iteration estimate
    reduct = 0.5                 # or: OOFEM's own estimate reduct * 2/sqrt(max K_ii/M_ii), reduct <= 0.7
    inject_failure_at = 7        # testing aid: make OOFEM's force assembly raise at this step
"""

import math
import os
import re
import tomllib
from dataclasses import dataclass, field


class ConfigError(Exception):
    """An invalid ``[fem]`` table; the message names the file, the line when known, and the key."""


@dataclass
class FixedSpec:
    """Zero displacement on the ``components`` (subset of 0, 1, 2) of the nodes of ``set``."""

    set: str
    components: list
    key: str


@dataclass
class LoadSpec:
    """Constant force (N, global frame) per node of ``set`` (already divided if ``total``)."""

    set: str
    force: list
    total: bool
    key: str


@dataclass
class BoxSet:
    """Node set of all nodes inside [min, max] (m, inclusive with a 1e-9 relative tolerance)."""

    name: str
    min: list
    max: list


@dataclass
class FemConfig:
    """The validated table; paths absolute."""

    path: str  # scenario file
    mesh_path: str
    young: float
    poisson: float
    density: float
    damping: float = 0.0
    gravity: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    safety: float = 0.9
    sets: list = field(default_factory=list)
    fixed: list = field(default_factory=list)
    loads: list = field(default_factory=list)
    interface_surfaces: list = field(default_factory=list)
    interface_within: list = None
    output_displacement: list = field(default_factory=list)
    critical_dt: float = None
    reduct: float = None
    inject_failure_at: int = None


_TOP_KEYS = {
    "command", "solver", "mesh", "material", "nonlinear", "damping", "gravity", "safety",
    "initial_velocity", "sets", "fixed", "nodal_loads", "surface_loads", "interface", "output",
    "critical_dt", "reduct", "inject_failure_at",
}


class _Ctx:
    """Error helper that knows the file text, to point at the line of a key."""

    def __init__(self, path, text):
        self.path = path
        self.lines = text.splitlines()

    def line_of(self, key):
        """Best-effort line number of the last path component of ``key`` inside [fem]."""
        leaf = re.split(r"[.\[]", key.replace("fem.", "", 1))[-1].rstrip("]")
        if not leaf or leaf.isdigit():
            leaf = key.split(".")[1] if "." in key else key
        in_fem = False
        pat = re.compile(r"(^|[\s{,])" + re.escape(leaf) + r"\s*=")
        for i, s in enumerate(self.lines, 1):
            t = s.strip()
            if t.startswith("["):
                in_fem = bool(re.match(r"\[\[?\s*fem(\s*\]|\.)", t))
                if in_fem and re.match(r"\[\[?\s*fem\." + re.escape(leaf) + r"\s*\]", t):
                    return i
                continue
            if in_fem and pat.search(s):
                return i
        return None

    def error(self, key, what):
        line = self.line_of(key)
        where = f"{self.path}:{line}" if line else self.path
        return ConfigError(f"{where}: {key}: {what}")


def _unsupported(ctx, key, what):
    return ctx.error(key, f"{what} is not supported by the OOFEM participant")


def _table(ctx, v, key):
    if not isinstance(v, dict):
        raise ctx.error(key, f"must be a table, got {type(v).__name__}")
    return v


def _check_keys(ctx, t, allowed, key):
    for k in t:
        if k not in allowed:
            raise ctx.error(f"{key}.{k}", f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _number(ctx, v, key, lo=None, hi=None, lo_open=False, hi_open=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ctx.error(key, f"must be a finite number, got {v!r}")
    v = float(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ctx.error(key, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ctx.error(key, f"must be {'<' if hi_open else '<='} {hi}, got {v}")
    return v


def _vec3(ctx, v, key):
    if not isinstance(v, list) or len(v) != 3:
        raise ctx.error(key, f"must be an array of 3 numbers, got {v!r}")
    return [_number(ctx, x, f"{key}[{i}]") for i, x in enumerate(v)]


def _string(ctx, v, key):
    if not isinstance(v, str) or not v:
        raise ctx.error(key, f"must be a non-empty string, got {v!r}")
    return v


def _list_of_tables(ctx, v, key):
    if not isinstance(v, list):
        raise ctx.error(key, "must be an array of tables")
    return [_table(ctx, x, f"{key}[{i}]") for i, x in enumerate(v)]


def _constant_function(ctx, f, key):
    """The value of a constant time function; any other type is refused."""
    f = _table(ctx, f, key)
    kind = f.get("type")
    if kind != "constant":
        raise _unsupported(ctx, f"{key}.type", f"time function type {kind!r} (only \"constant\")")
    _check_keys(ctx, f, {"type", "value"}, key)
    return _number(ctx, f.get("value", 1.0), f"{key}.value")


def load(path):
    """Reads and validates the ``[fem]`` table of the scenario file at ``path``."""
    path = os.path.abspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e}") from e
    text = raw.decode("utf-8", "replace")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: {e}") from e
    ctx = _Ctx(path, text)
    if "fem" not in doc:
        raise ConfigError(f"{path}: missing [fem] table")
    t = _table(ctx, doc["fem"], "fem")
    _check_keys(ctx, t, _TOP_KEYS, "fem")
    base = os.path.dirname(path)

    for k in ("mesh", "material"):
        if k not in t:
            raise ctx.error(f"fem.{k}", "missing required key")
    mesh = _table(ctx, t["mesh"], "fem.mesh")
    kind = mesh.get("kind")
    if kind != "gmsh":
        if kind in ("box", "sleeper"):
            raise _unsupported(ctx, "fem.mesh.kind", f"mesh kind {kind!r} (give a Gmsh file: kind = \"gmsh\")")
        raise ctx.error("fem.mesh.kind", f"must be \"gmsh\", \"box\" or \"sleeper\", got {kind!r}")
    _check_keys(ctx, mesh, {"kind", "path"}, "fem.mesh")
    if "path" not in mesh:
        raise ctx.error("fem.mesh.path", "missing required key")
    mesh_path = os.path.join(base, _string(ctx, mesh["path"], "fem.mesh.path"))

    mat = _table(ctx, t["material"], "fem.material")
    _check_keys(ctx, mat, {"young", "poisson", "density"}, "fem.material")
    for k in ("young", "poisson", "density"):
        if k not in mat:
            raise ctx.error(f"fem.material.{k}", "missing required key")
    young = _number(ctx, mat["young"], "fem.material.young", lo=0.0, lo_open=True)
    poisson = _number(ctx, mat["poisson"], "fem.material.poisson", lo=-1.0, hi=0.5, lo_open=True, hi_open=True)
    density = _number(ctx, mat["density"], "fem.material.density", lo=0.0, lo_open=True)

    cfg = FemConfig(path=path, mesh_path=mesh_path, young=young, poisson=poisson, density=density)
    if t.get("nonlinear", False) is not False:
        if t["nonlinear"] is True:
            raise _unsupported(ctx, "fem.nonlinear", "the geometrically nonlinear mode (nonlinear = true)")
        raise ctx.error("fem.nonlinear", f"must be true or false, got {t['nonlinear']!r}")
    cfg.damping = _number(ctx, t.get("damping", 0.0), "fem.damping", lo=0.0)
    if "gravity" in t:
        cfg.gravity = _vec3(ctx, t["gravity"], "fem.gravity")
    cfg.safety = _number(ctx, t.get("safety", 0.9), "fem.safety", lo=0.0, hi=1.0, lo_open=True)
    if "initial_velocity" in t and any(_vec3(ctx, t["initial_velocity"], "fem.initial_velocity")):
        raise _unsupported(ctx, "fem.initial_velocity", "a non-zero initial velocity")
    if t.get("surface_loads"):
        raise _unsupported(ctx, "fem.surface_loads", "surface loads (tractions, pressures)")

    for i, s in enumerate(_list_of_tables(ctx, t.get("sets", []), "fem.sets")):
        key = f"fem.sets[{i}]"
        _check_keys(ctx, s, {"name", "min", "max"}, key)
        for k in ("name", "min", "max"):
            if k not in s:
                raise ctx.error(f"{key}.{k}", "missing required key")
        cfg.sets.append(BoxSet(_string(ctx, s["name"], f"{key}.name"), _vec3(ctx, s["min"], f"{key}.min"),
                               _vec3(ctx, s["max"], f"{key}.max")))

    for i, f in enumerate(_list_of_tables(ctx, t.get("fixed", []), "fem.fixed")):
        key = f"fem.fixed[{i}]"
        _check_keys(ctx, f, {"set", "components", "value", "function"}, key)
        if "set" not in f:
            raise ctx.error(f"{key}.set", "missing required key")
        comps = f.get("components", "xyz")
        if not isinstance(comps, str) or not comps or any(c not in "xyzXYZ" for c in comps):
            raise ctx.error(f"{key}.components", f"'{comps}' is not a combination of x, y, z")
        if "value" in f and any(_vec3(ctx, f["value"], f"{key}.value")):
            raise _unsupported(ctx, f"{key}.value", "a non-zero prescribed displacement")
        if "function" in f:
            _constant_function(ctx, f["function"], f"{key}.function")
        cfg.fixed.append(FixedSpec(_string(ctx, f["set"], f"{key}.set"),
                                   sorted({"xyz".index(c.lower()) for c in comps}), key))

    for i, ld in enumerate(_list_of_tables(ctx, t.get("nodal_loads", []), "fem.nodal_loads")):
        key = f"fem.nodal_loads[{i}]"
        _check_keys(ctx, ld, {"set", "force", "total", "function"}, key)
        for k in ("set", "force"):
            if k not in ld:
                raise ctx.error(f"{key}.{k}", "missing required key")
        scale = _constant_function(ctx, ld["function"], f"{key}.function") if "function" in ld else 1.0
        total = ld.get("total", False)
        if not isinstance(total, bool):
            raise ctx.error(f"{key}.total", f"must be true or false, got {total!r}")
        force = [scale * x for x in _vec3(ctx, ld["force"], f"{key}.force")]
        cfg.loads.append(LoadSpec(_string(ctx, ld["set"], f"{key}.set"), force, total, key))

    iface = _table(ctx, t.get("interface", {}), "fem.interface")
    _check_keys(ctx, iface, {"surfaces", "within"}, "fem.interface")
    surfaces = iface.get("surfaces", [])
    if not isinstance(surfaces, list):
        raise ctx.error("fem.interface.surfaces", "must be an array of surface names")
    cfg.interface_surfaces = [_string(ctx, s, f"fem.interface.surfaces[{i}]") for i, s in enumerate(surfaces)]
    if "within" in iface:
        w = iface["within"]
        if not isinstance(w, list) or len(w) != 2:
            raise ctx.error("fem.interface.within", "must be [[xmin, ymin, zmin], [xmax, ymax, zmax]]")
        cfg.interface_within = [_vec3(ctx, w[0], "fem.interface.within[0]"), _vec3(ctx, w[1], "fem.interface.within[1]")]

    out = _table(ctx, t.get("output", {}), "fem.output")
    _check_keys(ctx, out, {"displacement", "reaction"}, "fem.output")
    if out.get("reaction"):
        raise _unsupported(ctx, "fem.output.reaction", "reaction-force output")
    disp = out.get("displacement", [])
    if not isinstance(disp, list):
        raise ctx.error("fem.output.displacement", "must be an array of set names")
    cfg.output_displacement = [_string(ctx, s, f"fem.output.displacement[{i}]") for i, s in enumerate(disp)]

    if "critical_dt" in t and "reduct" in t:
        raise ctx.error("fem.reduct", "give either critical_dt or reduct, not both")
    if "critical_dt" in t:
        cfg.critical_dt = _number(ctx, t["critical_dt"], "fem.critical_dt", lo=0.0, lo_open=True)
    if "reduct" in t:
        # OOFEM's estimate uses the diagonal max K_ii/M_ii, which underestimates omega_max:
        # reduct 0.8 and 1.0 were seen to diverge, 0.75 was stable. Refuse anything above 0.7.
        cfg.reduct = _number(ctx, t["reduct"], "fem.reduct", lo=0.0, hi=0.7, lo_open=True)
    if "inject_failure_at" in t:
        v = t["inject_failure_at"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ctx.error("fem.inject_failure_at", f"must be a step number >= 0, got {v!r}")
        cfg.inject_failure_at = v
    return cfg
