"""The FEM participant's state machine (PROTOCOL.md §1, §4, §6): command line, Hello, Setup,
Step, Checkpoint (refused, the run goes on), Stop, and failure reporting.

Kinematics tagged k hold x_k = X + u_k (m) and the velocity (m/s) at that level; the velocity
after a step is the central-difference half-step velocity v_{k-1/2} = (u_k - u_{k-1}) / dt, the
same quantity the Rust FEM reports. At setup the body is at rest in its reference state.
"""

import argparse
import importlib.metadata
import math
import os
import sys
import tempfile
import traceback

import numpy as np

from . import config as config_mod
from . import wire
from .model import Model
from .monitors import Monitors
from .wire import FailCode

SOLVER_NAME = "oofem-participant"


def _version():
    try:
        return f"oofem {importlib.metadata.version('oofem')}"
    except importlib.metadata.PackageNotFoundError:
        return "oofem (not installed)"


def parse_args(argv):
    """The command line of PROTOCOL.md §1."""
    p = argparse.ArgumentParser(prog="oofem-participant", description="OOFEM as the FEM participant of a coupled run")
    p.add_argument("--run", help="run id (1-64 characters from [A-Za-z0-9_-])")
    p.add_argument("--role", required=True, help="must be fem")
    p.add_argument("--config", required=True, help="scenario file (TOML); its [fem] table is read")
    p.add_argument("--out", help="output folder (exists already)")
    p.add_argument("--check", action="store_true", help="validate the [fem] table only, touch no shared memory")
    return p.parse_args(argv)


class FemParticipant:
    """Runs one coupled run: owns the ports, the model and the OOFEM solver."""

    def __init__(self, run_id, cfg, out):
        from .transport import FemPorts  # noqa: PLC0415 (--check must not load iceoryx2)

        self.cfg = cfg
        self.out = out
        self.ports = FemPorts(run_id)
        self.model = None
        self.solver = None
        self.monitors = None
        self.scheme = wire.SERIAL
        self.first_step = 0
        self.next_step = None  # the step the next Step command must carry
        self.steps_done = 0
        self.step = 0  # step concerned by a failure report

    # ---- commands -----------------------------------------------------------------------

    def run(self):
        """Hello, then commands until Stop. Returns the exit status."""
        p = self.ports
        p.send_status(wire.HELLO, protocol_version=wire.PROTOCOL_VERSION, name=SOLVER_NAME, version=_version())
        while True:
            c = p.next_command()
            if c.kind == wire.SETUP:
                self.setup(c)
            elif c.kind == wire.STEP:
                # A window granted ahead that met a Stop while waiting for the forces is not
                # taken; the Stop comes next.
                self.do_step(c)
            elif c.kind == wire.CHECKPOINT:
                # Refused, and the run goes on: the orchestrator decides whether it can do without
                # (PROTOCOL.md §4, Checkpoint).
                p.send_status(wire.FAILED, step=c.step, code=FailCode.UNSUPPORTED,
                              message=f"checkpoints are not supported by the OOFEM participant "
                                      f"(asked for a checkpoint of {c.step} steps in {c.path_text()})")
            elif c.kind == wire.STOP:
                self.finish()
                p.send_status(wire.STOPPED, step=c.step)
                return 0

    def setup(self, c):
        """Builds the model and OOFEM, publishes the interface and kinematics tagged first_step, Ready."""
        from .solver import OofemSolver, SolverError  # noqa: PLC0415

        self.step = c.step
        if self.model is not None:
            raise FailureReport(FailCode.PROTOCOL, "protocol violation: a second Setup")
        if c.protocol_version != wire.PROTOCOL_VERSION:
            raise FailureReport(FailCode.VERSION_MISMATCH,
                                f"protocol version mismatch: the orchestrator speaks version {c.protocol_version}, "
                                f"the OOFEM participant version {wire.PROTOCOL_VERSION}")
        if c.path_len > 0:
            raise FailureReport(FailCode.UNSUPPORTED,
                                f"restoring from a checkpoint ({c.path_text()}) is not supported by the OOFEM participant")
        if c.scheme not in (wire.SERIAL, wire.PARALLEL):
            raise FailureReport(FailCode.PROTOCOL, f"protocol violation: unknown scheme code {c.scheme}")
        self.scheme = c.scheme
        self.first_step = self.next_step = c.step
        try:
            self.model = Model(self.cfg, self.out)
        except config_mod.ConfigError as e:
            raise FailureReport(FailCode.CONFIG, str(e)) from e
        try:
            if self.cfg.critical_dt is not None:
                crit = self.cfg.critical_dt
                self.solver = OofemSolver(self.model, crit, self.out)
            elif self.cfg.reduct is not None:
                # OOFEM's own estimate: a large deltat, capped by reduct * 2/sqrt(max K_ii/M_ii).
                probe = OofemSolver(self.model, 1.0, self.out, reduct=self.cfg.reduct)
                crit = probe.oofem_dt
                del probe
                self.solver = OofemSolver(self.model, crit, self.out)
            else:
                crit = self.cfg.safety * self.model.stability_limit()
                self.solver = OofemSolver(self.model, crit, self.out)
        except SolverError as e:
            raise FailureReport(FailCode.SETUP, str(e)) from e
        if not (math.isfinite(crit) and crit > 0.0):
            raise FailureReport(FailCode.SETUP, f"the critical time step came out as {crit} s")
        if abs(self.solver.oofem_dt - crit) > 1e-12 * crit:
            raise FailureReport(FailCode.SETUP,
                                f"fem.critical_dt = {crit!r} s is above OOFEM's own cap of "
                                f"{self.solver.oofem_dt!r} s (2/sqrt(max K_ii/M_ii)), which it would use instead: "
                                f"give at most that")
        iface = self.model.interface
        self.ports.publish_interface(iface.coords, iface.triangles)
        self.ports.publish_kinematics(c.step, c.time, iface.coords, np.zeros_like(iface.coords))
        self.monitors = Monitors(self.model, os.path.join(self.out, "monitors.csv"))
        print(f"oofem-participant: {len(self.model.nodes)} nodes, {len(self.model.tets)} tets, "
              f"{len(iface.mesh_nodes)} interface nodes, critical dt {crit:.6e} s", file=sys.stderr, flush=True)
        self.ports.send_status(wire.READY, step=c.step, critical_dt=crit, message=",".join(self.monitors.names),
                               n_names=len(self.monitors.names),
                               capabilities=wire.CAP_AHEAD | wire.CAP_NO_CHECKPOINT)

    def do_step(self, c):
        """One coupling window n: forces, ``c.substeps`` OOFEM steps of dt / substeps under those
        forces (PROTOCOL.md §4, "Coupling windows"), kinematics tagged n+1, Done{n}. A window
        granted ahead (``wire.FLAG_AHEAD``) waits for the forces, wakes the DEM once the
        kinematics are published, and notifies the orchestrator of its Done only when asked
        (``wire.FLAG_REPORT``); if a Stop comes while it waits, the window is not taken."""
        from .solver import OofemSolver, SolverError  # noqa: PLC0415

        n = c.step
        self.step = n
        if self.model is None:
            raise FailureReport(FailCode.PROTOCOL, f"protocol violation: Step {n} before Setup")
        if n != self.next_step:
            raise FailureReport(FailCode.PROTOCOL, f"protocol violation: Step {n} arrived, expected Step {self.next_step}")
        if not (math.isfinite(c.dt) and c.dt > 0.0):
            raise FailureReport(FailCode.PROTOCOL, f"protocol violation: Step {n} has dt = {c.dt}")
        if c.substeps < 1:
            raise FailureReport(FailCode.PROTOCOL, f"protocol violation: Step {n} has {c.substeps} sub-steps (at least 1)")
        k = c.substeps
        h = c.dt / k
        if h != self.solver.dt:
            if self.steps_done > 0:
                raise FailureReport(FailCode.UNSUPPORTED,
                                    f"the time step changed from {self.solver.dt!r} s to {h!r} s at step {n}; "
                                    f"OOFEM's explicit step is fixed once the run has started")
            try:
                self.solver = OofemSolver(self.model, h, self.out)
            except SolverError as e:
                raise FailureReport(FailCode.SETUP, str(e)) from e
        if abs(self.solver.oofem_dt - h) > 1e-12 * h:
            raise FailureReport(FailCode.SOLVER,
                                f"OOFEM chose the time step {self.solver.oofem_dt!r} s instead of {h!r} s")
        source = wire.fem_forces_step(self.scheme, n, self.first_step)
        ahead = bool(c.flags & wire.FLAG_AHEAD)
        if source is None:
            forces = None
        elif ahead:
            forces = self.ports.wait_for_peer(lambda: self.ports.receive_forces(source, required=False))
            if forces is None:
                return
        else:
            forces = self.ports.receive_forces(source)
        try:
            # The window's forces (the DEM's mean over its sub-steps) act through every sub-step.
            for i in range(k):
                self.solver.advance(forces, n, c.time + i * h)
        except SolverError as e:
            raise FailureReport(FailCode.SOLVER, str(e)) from e
        u, v = self.solver.interface_state()
        bad = np.flatnonzero(~(np.isfinite(u).all(axis=1) & np.isfinite(v).all(axis=1)))
        if len(bad):
            raise FailureReport(FailCode.NON_FINITE,
                                f"OOFEM's state after step {n} is not finite at interface node {int(bad[0])} "
                                f"(mesh node {int(self.model.interface.mesh_nodes[bad[0]])}): the step diverged")
        t1 = c.time + c.dt
        self.ports.publish_kinematics(n + 1, t1, self.model.interface.coords + u, v)
        if ahead:
            self.ports.wake_peer()
        values = self.monitors.values(self.solver, t1)
        try:
            self.monitors.record(n, t1, values)
        except OSError as e:
            raise FailureReport(FailCode.IO, f"writing {self.out}/monitors.csv: {e}") from e
        self.steps_done += 1
        self.next_step = n + 1
        self.ports.send_status(wire.DONE, step=n, monitors=values,
                               notify=not ahead or bool(c.flags & wire.FLAG_REPORT))

    def finish(self):
        """Closes the outputs."""
        if self.monitors is not None:
            self.monitors.close()

    def fail(self, code, message):
        """Reports Failed{code, step, message}; best effort (the ports may be broken)."""
        try:
            self.ports.send_status(wire.FAILED, step=self.step, code=code, message=message)
        except Exception as e:  # noqa: BLE001 (reporting must not mask the original error)
            print(f"oofem-participant: could not report the failure: {e}", file=sys.stderr)

    def close(self):
        """Releases the ports and the node."""
        self.finish()
        self.ports.close()


class FailureReport(Exception):
    """Stop the run with Failed{code, step, message}."""

    def __init__(self, code, message):
        super().__init__(message)
        self.code = code



def _redirect_stdout(out):
    """OOFEM prints a line per step on stdout: send it to ``oofem.log`` in the output folder,
    keeping our own messages on stderr (the run's logs/fem.log)."""
    sys.stdout.flush()
    fd = os.open(os.path.join(out, "oofem.log"), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.close(fd)


def main(argv):
    """Runs the participant; returns the process exit status (0 after Stop)."""
    args = parse_args(argv)
    if args.role != "fem":
        print(f"oofem-participant: --role {args.role}: OOFEM can only take the fem role", file=sys.stderr)
        return 2
    try:
        cfg = config_mod.load(args.config)
        if args.check:
            with tempfile.TemporaryDirectory(prefix="cosim-oofem-check-") as tmp:
                Model(cfg, tmp)  # reads (or generates) the mesh and resolves every set name
            return 0
    except config_mod.ConfigError as e:
        print(f"oofem-participant: {e}", file=sys.stderr)
        return 1
    if not args.run or not args.out:
        print("oofem-participant: --run and --out are required (or give --check)", file=sys.stderr)
        return 2
    if not (1 <= len(args.run) <= 64 and all(ch.isascii() and (ch.isalnum() or ch in "_-") for ch in args.run)):
        print(f"oofem-participant: invalid run id '{args.run}': use 1 to 64 characters from [A-Za-z0-9_-]",
              file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "pid"), "w", encoding="utf-8") as f:
        f.write(str(os.getpid()))
    _redirect_stdout(args.out)
    from .transport import OrchestratorGone, ProtocolFailure  # noqa: PLC0415

    try:
        part = FemParticipant(args.run, cfg, os.path.abspath(args.out))
    except Exception as e:  # noqa: BLE001 (no status publisher yet: all we can do is say why)
        print(f"oofem-participant: cannot connect to run {args.run}: {e}", file=sys.stderr)
        return 1
    status = 1
    try:
        status = part.run()
    except FailureReport as e:
        print(f"oofem-participant: failed at step {part.step}: {e}", file=sys.stderr)
        part.fail(e.code, str(e))
    except ProtocolFailure as e:
        print(f"oofem-participant: failed at step {part.step}: {e}", file=sys.stderr)
        part.fail(e.code, str(e))
    except OrchestratorGone as e:
        print(f"oofem-participant: the orchestrator is gone ({e}); exiting", file=sys.stderr)
    except Exception as e:  # noqa: BLE001 (any other error is reported as Internal)
        traceback.print_exc()
        part.fail(FailCode.INTERNAL, f"internal error at step {part.step}: {type(e).__name__}: {e}")
    try:
        part.close()
    except Exception as e:  # noqa: BLE001
        print(f"oofem-participant: releasing the ports failed: {e}", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    # OOFEM's objects hold Python functions also owned by Python: skip interpreter teardown
    # (the double free at exit of the OOFEM notes); everything of ours is closed above.
    os._exit(status)
