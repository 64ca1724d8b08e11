"""The monitors of each Done status and their CSV history (``monitors.csv`` in the output
folder), with the names and meanings of the Rust FEM's (fem-server/bin/src/participant.rs, in its order): the
mean displacement (m) of each set named in ``fem.output.displacement`` as ``<set>_ux, _uy, _uz``,
then the total external load (N: gravity, nodal and surface loads at the time t_{n+1} reached,
plus the coupling forces of the step, over all nodes) ``fext_x, fext_y, fext_z``, the kinetic
energy (J) ``kinetic`` = sum of m v^2 / 2 with the half-step velocities, and the applied load
(N: the nodal and surface loads alone at t_{n+1}) ``load_x, load_y, load_z``; at most 16, the
rest dropped (as the Rust FEM does)."""

from cosim_kit.wire import MAX_MONITORS


class Monitors:
    """Computes and records the monitors after every step."""

    def __init__(self, model, path):
        self.model = model
        names = []
        for name, _nodes in model.monitor_sets:
            names += [f"{name}_ux", f"{name}_uy", f"{name}_uz"]
        names += ["fext_x", "fext_y", "fext_z", "kinetic", "load_x", "load_y", "load_z"]
        self.names = names[:MAX_MONITORS]
        self.file = open(path, "w", encoding="utf-8")
        self.file.write("step,time," + ",".join(self.names) + "\n")
        self.file.flush()

    def values(self, solver, time):
        """Monitor values after a step of ``solver`` (a :class:`cosim_oofem.solver.OofemSolver`)
        that reached ``time`` = t_{n+1} (s)."""
        v = []
        for _name, nodes in self.model.monitor_sets:
            v += [float(x) for x in solver.displacements_of(nodes).mean(axis=0)]
        fext = self.model.prescribed_forces(time).sum(axis=0)
        if solver.coupling is not None:
            fext += solver.coupling.sum(axis=0)
        v += [float(x) for x in fext]
        vel = solver.all_half_step_velocities()
        v.append(float(0.5 * (self.model.mass[:, None] * vel * vel).sum()))
        v += [float(x) for x in self.model.applied_load(time)]
        return v[:MAX_MONITORS]

    def record(self, step, time, values):
        """Appends one CSV row: the step index, the time t_{n+1} (s) and the values."""
        self.file.write(f"{step},{time!r}," + ",".join(repr(x) for x in values) + "\n")
        self.file.flush()

    def close(self):
        """Closes the CSV file."""
        if self.file is not None:
            self.file.close()
            self.file = None
