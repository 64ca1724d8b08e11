"""The participant's model description: the mesh with its named sets, the fixed dofs, the
constant external forces, the coupling interface and the time-step limit, built from a validated
``[fem]`` table. OOFEM itself is driven by :mod:`cosim_oofem.solver`.
Units: m, kg, s, N, Pa; global frame.
"""

import numpy as np

from . import geometry, msh
from .config import ConfigError


class Model:
    """Everything OOFEM's input needs, plus the interface and the monitors' node sets.

    nodes (N, 3) reference coordinates (m); tets (E, 4) in solver order; mass (N,) lumped (kg);
    fixed (N, 3) bool; const_force (N, 3) gravity + nodal loads (N); interface: the coupling
    surface; loaded_nodes: ascending mesh nodes with a force function (interface + loaded nodes).
    """

    def __init__(self, cfg):
        self.cfg = cfg
        try:
            mesh = msh.read_msh(cfg.mesh_path)
        except msh.MshError as e:
            raise ConfigError(f"fem.mesh.path: {e}") from e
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
        self.const_force = self.mass[:, None] * np.array(cfg.gravity)[None, :]
        for ld in cfg.loads:
            nodes = self._set(ld.set, f"{ld.key}.set")
            share = 1.0 / max(1, len(nodes)) if ld.total else 1.0
            self.const_force[nodes] += np.array(ld.force) * share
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
        has_force = np.any(self.const_force != 0.0, axis=1)
        has_force[self.interface.mesh_nodes] = True
        self.loaded_nodes = np.flatnonzero(has_force)
        self.iface_in_loaded = np.searchsorted(self.loaded_nodes, self.interface.mesh_nodes)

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
