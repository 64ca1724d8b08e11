"""The participant's model description: the mesh with its named sets, the fixed dofs, the
prescribed external forces (gravity, nodal and surface loads with their time functions), the
coupling interface and the time-step limit, built from a validated ``[fem]`` table. OOFEM itself
is driven by :mod:`cosim_oofem.solver`. Units: m, kg, s, N, Pa; global frame.
"""

import os

import numpy as np

from . import geometry, msh
from .config import ConfigError
from .mesh_export import export_mesh


class Load:
    """Nodal forces ``force`` (k, 3) (N, at f = 1) on the mesh nodes ``nodes`` (k,), ascending,
    scaled by ``function`` (a :mod:`cosim_oofem.timefn` function of t in s)."""

    def __init__(self, nodes, force, function):
        self.nodes = nodes
        self.force = force
        self.function = function


def surface_load(nodes, boundary, tris, traction, pressure, function):
    """The Rust FEM's lumping of ``traction - pressure n`` (Pa) over triangles: each triangle, in
    the orientation of the boundary face with its nodes (outward; as given if it is no boundary
    face), gives (traction area - pressure area n) / 3 to each vertex, n its unit normal
    (fem-server/src/model/loads.rs, surface_load; same operations in the same order)."""
    oriented = {tuple(sorted(f)): f for f in boundary.tolist()}
    faces = np.array([oriented.get(tuple(sorted(t)), t) for t in tris.tolist()], dtype=np.int64).reshape(-1, 3)
    P = nodes[faces]
    an = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])  # 2 area n per triangle
    area = 0.5 * np.sqrt(an[:, 0] * an[:, 0] + an[:, 1] * an[:, 1] + an[:, 2] * an[:, 2])
    per_vertex = (np.asarray(traction, float)[None, :] * area[:, None] - pressure * 0.5 * an) / 3.0
    force = np.zeros((len(nodes), 3))
    np.add.at(force, faces.ravel(), np.repeat(per_vertex, 3, axis=0))
    used = np.unique(faces.ravel())
    return Load(used, force[used], function)


class Model:
    """Everything OOFEM's input needs, plus the interface and the monitors' node sets.

    nodes (N, 3) reference coordinates (m); tets (E, 4) in solver order; mass (N,) lumped (kg);
    fixed (N, 3) bool; gravity (N, 3) m_i g (N); loads: nodal loads then surface loads, in the
    order of the table (:class:`Load`); interface: the coupling surface; loaded_nodes: ascending
    mesh nodes with a force function (gravity, loads and the interface). ``work_dir`` receives
    the generated mesh (``mesh.msh``) of a box or sleeper.
    """

    def __init__(self, cfg, work_dir):
        self.cfg = cfg
        self.mesh_path = cfg.mesh_path
        if cfg.mesh_source is not None:
            self.mesh_path = export_mesh(cfg, os.path.join(work_dir, "mesh.msh"))
        try:
            mesh = msh.read_msh(self.mesh_path)
        except msh.MshError as e:
            key = "fem.mesh.path" if cfg.mesh_source is None else "fem.mesh"
            raise ConfigError(f"{cfg.path}: {key}: {e}") from e
        self.mesh = mesh
        self.nodes = mesh.nodes
        self.young, self.poisson, self.density = cfg.young, cfg.poisson, cfg.density
        self.damping = cfg.damping
        self.tets = geometry.sort_elements(mesh.tets)
        boundary = geometry.boundary_faces(self.tets)
        for s in cfg.sets:
            lo, hi = np.array(s.min), np.array(s.max)
            tol = 1e-9 * max(1e-12, float(np.max(np.abs(hi - lo))))
            inside = np.all((self.nodes >= lo - tol) & (self.nodes <= hi + tol), axis=1)
            mesh.node_sets[s.name] = np.flatnonzero(inside)
            mesh.surfaces[s.name] = boundary[np.all(inside[boundary], axis=1)]
        self.mass = geometry.lumped_masses(self.nodes, self.tets, self.density)
        n = len(self.nodes)
        self.fixed = np.zeros((n, 3), dtype=bool)
        for f in cfg.fixed:
            nodes = self._set(f.set, f"{f.key}.set")
            for c in f.components:
                self.fixed[nodes, c] = True
        self.gravity = self.mass[:, None] * np.array(cfg.gravity)[None, :]
        self.loads = []
        for ld in cfg.loads:
            nodes = self._set(ld.set, f"{ld.key}.set")
            share = 1.0 / max(1, len(nodes)) if ld.total else 1.0
            force = np.repeat((np.array(ld.force) * share)[None, :], len(nodes), axis=0)
            self.loads.append(Load(nodes, force, ld.function))
        for sl in cfg.surface_loads:
            tris = mesh.surfaces.get(sl.surface)
            if tris is None:
                raise ConfigError(f"{cfg.path}: {sl.key}.surface: no surface named '{sl.surface}' "
                                  f"(known surfaces: {sorted(mesh.surfaces)})")
            self.loads.append(surface_load(self.nodes, boundary, tris, sl.traction, sl.pressure, sl.function))
        try:
            self.interface = geometry.select_interface(mesh, self.tets, cfg.interface_surfaces, cfg.interface_within)
        except KeyError as e:
            raise ConfigError(
                f"{cfg.path}: fem.interface.surfaces: no surface named '{e.args[0]}' (known: {sorted(mesh.surfaces)})"
            ) from None
        if len(self.interface.mesh_nodes) == 0:
            raise ConfigError(f"{cfg.path}: fem.interface: the selection contains no boundary face")
        self.monitor_sets = [(name, self._set(name, f"fem.output.displacement[{i}]"))
                             for i, name in enumerate(cfg.output_displacement)]
        has_force = np.any(self.gravity != 0.0, axis=1)
        for ld in self.loads:
            has_force[ld.nodes[np.any(ld.force != 0.0, axis=1)]] = True
        has_force[self.interface.mesh_nodes] = True
        self.loaded_nodes = np.flatnonzero(has_force)
        self.iface_in_loaded = np.searchsorted(self.loaded_nodes, self.interface.mesh_nodes)
        self._gravity_loaded = self.gravity[self.loaded_nodes]
        # Rows of each load's nodes among the loaded nodes (nodes with a zero force dropped).
        self._load_rows = []
        for ld in self.loads:
            keep = np.any(ld.force != 0.0, axis=1)
            self._load_rows.append((np.searchsorted(self.loaded_nodes, ld.nodes[keep]), ld.force[keep], ld.function))

    def prescribed_forces(self, t):
        """Gravity plus the nodal and surface loads at time ``t`` (s), on the loaded nodes:
        (len(loaded_nodes), 3) (N). Summed in the Rust FEM's order (gravity, then each load)."""
        f = self._gravity_loaded.copy()
        for rows, force, function in self._load_rows:
            f[rows] += function.eval(t) * force
        return f

    def applied_load(self, t):
        """Sum (N) of the nodal and surface loads alone at time ``t`` (s): (3,)."""
        s = np.zeros(3)
        for ld in self.loads:
            s += (ld.function.eval(t) * ld.force).sum(axis=0)
        return s

    def _set(self, name, key):
        nodes = self.mesh.nodes_of(name)
        if nodes is None:
            raise ConfigError(f"{self.cfg.path}: {key}: no node set or surface named '{name}' "
                              f"(known: {self.mesh.part_names()})")
        return nodes

    def fixed_groups(self):
        """Fixed nodes grouped by their fixed components: list of (components, node indices)."""
        groups = {}
        for a in np.flatnonzero(self.fixed.any(axis=1)).tolist():
            comps = tuple(int(c) for c in np.flatnonzero(self.fixed[a]))
            groups.setdefault(comps, []).append(a)
        return [(c, np.array(v, dtype=np.int64)) for c, v in sorted(groups.items())]

    def stability_limit(self):
        """2/omega_max (s) of central differences on this mesh, without safety factor."""
        return geometry.stability_limit(self.nodes, self.tets, self.mass, self.fixed, self.young, self.poisson)
