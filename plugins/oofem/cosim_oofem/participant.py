"""OOFEM in the FEM seat, on cosim_kit (plugins/python): the kit owns the protocol (command line,
Hello, Setup, windows granted in turn or ahead, sub-steps, checkpoint refusal, Stop, failures);
this class builds the model and OOFEM's solver and advances it.

Kinematics tagged k hold x_k = X + u_k (m) and the velocity (m/s) at that level; the velocity
after a step is the central-difference half-step velocity v_{k-1/2} = (u_k - u_{k-1}) / dt, the
same quantity the Rust FEM reports. At setup the body is at rest in its reference state.
OOFEM cannot checkpoint, and the kit says so in Ready.
"""

import importlib.metadata
import math
import os
import sys
import tempfile

import numpy as np

import cosim_kit as ck

from . import config as config_mod
from .model import Model
from .monitors import Monitors

SOLVER_NAME = "oofem-participant"


def _version():
    try:
        return f"oofem {importlib.metadata.version('oofem')}"
    except importlib.metadata.PackageNotFoundError:
        return "oofem (not installed)"


class OofemFem(ck.FemParticipant):
    """One coupled run: the model (mesh, loads, interface), OOFEM's solver and the monitors."""

    name = SOLVER_NAME
    version = _version()

    def __init__(self):
        self.model = None
        self.solver = None
        self.monitors_log = None
        self.out = None
        self.steps_done = 0

    @classmethod
    def check(cls, config):
        """Validates the table and reads (or generates) the mesh, resolving every set name."""
        cfg = config_mod.load(config)
        with tempfile.TemporaryDirectory(prefix="cosim-oofem-check-") as tmp:
            Model(cfg, tmp)

    def setup(self, info):
        """Builds the model and OOFEM (PROTOCOL.md §4 Setup); the critical step is the power
        iteration's (safety included), or the table's ``critical_dt`` or ``reduct``."""
        from .solver import OofemSolver, SolverError  # noqa: PLC0415

        self.out = info.out
        cfg = config_mod.load(info.config)
        self.model = Model(cfg, info.out)
        try:
            if cfg.critical_dt is not None:
                crit = cfg.critical_dt
            elif cfg.reduct is not None:
                # OOFEM's own estimate: a large deltat, capped by reduct * 2/sqrt(max K_ii/M_ii).
                probe = OofemSolver(self.model, 1.0, info.out, reduct=cfg.reduct)
                crit = probe.oofem_dt
                del probe
            else:
                crit = cfg.safety * self.model.stability_limit()
            if not (math.isfinite(crit) and crit > 0.0):
                raise ck.SetupError(f"the critical time step came out as {crit} s")
            self.solver = OofemSolver(self.model, crit, info.out)
        except SolverError as e:
            raise ck.SetupError(str(e)) from e
        if abs(self.solver.oofem_dt - crit) > 1e-12 * crit:
            raise ck.SetupError(f"fem.critical_dt = {crit!r} s is above OOFEM's own cap of "
                                f"{self.solver.oofem_dt!r} s (2/sqrt(max K_ii/M_ii)), which it would use instead: "
                                f"give at most that")
        iface = self.model.interface
        self.monitors_log = Monitors(self.model, os.path.join(info.out, "monitors.csv"))
        print(f"oofem-participant: {len(self.model.nodes)} nodes, {len(self.model.tets)} tets, "
              f"{len(iface.mesh_nodes)} interface nodes, critical dt {crit:.6e} s", file=sys.stderr, flush=True)
        return ck.FemReady(ck.Interface(iface.coords, iface.triangles), crit, self.monitors_log.names)

    def step(self, time, h, forces):
        """One OOFEM step of ``h`` from ``time`` under the prescribed loads at ``time`` plus the
        window's coupling ``forces``. OOFEM's explicit step is fixed once the run has started,
        so the first step's ``h`` replaces the critical step chosen at setup, and a later change
        is refused."""
        from .solver import OofemSolver, SolverError  # noqa: PLC0415

        if h != self.solver.dt:
            if self.steps_done > 0:
                raise ck.UnsupportedError(f"the time step changed from {self.solver.dt!r} s to {h!r} s at t = "
                                          f"{time!r} s; OOFEM's explicit step is fixed once the run has started")
            try:
                self.solver = OofemSolver(self.model, h, self.out)
            except SolverError as e:
                raise ck.SetupError(str(e)) from e
        if abs(self.solver.oofem_dt - h) > 1e-12 * h:
            raise ck.SolverError(f"OOFEM chose the time step {self.solver.oofem_dt!r} s instead of {h!r} s")
        try:
            self.solver.advance(forces, self.window.step, time)
        except SolverError as e:
            raise ck.SolverError(str(e)) from e
        self.steps_done += 1
        u, v = self.solver.interface_state()
        bad = np.flatnonzero(~(np.isfinite(u).all(axis=1) & np.isfinite(v).all(axis=1)))
        if len(bad):
            raise ck.NonFiniteError(
                f"OOFEM's state at t = {time + h!r} s is not finite at interface node {int(bad[0])} "
                f"(mesh node {int(self.model.interface.mesh_nodes[bad[0]])}): the step diverged")
        return self.model.interface.coords + u, v

    def monitors(self, window):
        """The Rust FEM's monitors after the window (cosim_oofem.monitors), also appended to
        the plugin's own ``monitors.csv``."""
        values = self.monitors_log.values(self.solver, window.end)
        try:
            self.monitors_log.record(window.step, window.end, values)
        except OSError as e:
            raise ck.ParticipantError(f"writing {self.out}/monitors.csv: {e}", ck.FailCode.IO) from e
        return values

    def finish(self):
        """Closes the plugin's monitors.csv."""
        if self.monitors_log is not None:
            self.monitors_log.close()


def main(argv):
    """Runs the participant; does not return (``os._exit``: OOFEM's objects hold Python functions
    also owned by Python, and the interpreter's teardown double-frees them; everything of ours is
    closed before). OOFEM prints a line per step on stdout: it goes to ``oofem.log`` in the output
    folder, our own messages to stderr (the run's logs/fem.log)."""
    return ck.run(OofemFem, argv, prog=SOLVER_NAME, stdout_to="oofem.log", hard_exit=True)
