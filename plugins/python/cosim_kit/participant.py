"""The participant state machine of PROTOCOL.md §4 for either role: Hello, Setup, Steps (granted
in turn or ahead, with sub-steps), Checkpoint, Stop, and failure reporting (§6).

A solver subclasses :class:`FemParticipant` or :class:`DemParticipant` and implements ``setup``
and ``step``; everything between the solver and the wire is here:

- the window rules of §4 "Coupling windows": the FEM applies the window's forces unchanged
  through its ``substeps`` sub-steps; the DEM sees its FEM surface move on the straight line
  x_n + v_n (i h) and publishes the mean of its sub-steps' forces;
- the scheme rules (which forces the FEM applies, the load held over a parallel checkpoint);
- every check the Rust participant makes of commands and data, with the same failure codes;
- windows granted ahead (wait for the peer's data, wake the peer, quiet Done);
- checkpoints: a participant without ``checkpoint`` announces that it cannot checkpoint and
  refuses a Checkpoint (code 10) without stopping; one without ``restore`` refuses a resume.

Units: m, s, N, kg; global frame.
"""

import logging
import math
import os
from dataclasses import dataclass, field

import numpy as np

from . import table, wire
from .errors import ParticipantError, UnsupportedError
from .wire import FailCode

log = logging.getLogger("cosim_kit")

HELD_FILE = "cosim_kit_held_forces.npy"  # the kit's own part of a FEM checkpoint (parallel scheme)


@dataclass
class SetupInfo:
    """What a participant gets at Setup."""

    run_id: str
    config: str  #: absolute path of the scenario file
    out: str  #: absolute path of the participant's output folder (exists)
    first_step: int  #: the run's first window (0, or the checkpoint's on resume)
    time: float  #: t of the first window (s)
    scheme: int  #: wire.SERIAL or wire.PARALLEL
    restore: str = None  #: checkpoint folder to restore from, or None on a fresh start

    def table(self, root):
        """``(table, ctx, doc)`` of the scenario's ``[root]`` table (see :mod:`cosim_kit.table`)."""
        return table.load(self.config, root)


@dataclass
class Window:
    """Coupling window n = [time, time + dt] (s), taken in ``substeps`` equal sub-steps."""

    step: int
    time: float
    dt: float
    substeps: int
    output: bool  #: write output files for the state after this window

    @property
    def end(self):
        """t_{n+1} = time + dt (s)."""
        return self.time + self.dt


@dataclass
class Interface:
    """The FEM's coupling surface: reference node coordinates (m, (N, 3)) and triangles
    ((T, 3) node indices, counter-clockwise seen from outside the FEM body)."""

    coords: np.ndarray
    triangles: np.ndarray


@dataclass
class FemReady:
    """What a FEM's ``setup`` returns."""

    interface: Interface
    critical_dt: float  #: largest stable step (s), own safety factor included; math.inf if none
    monitors: list = field(default_factory=list)  #: names of the values ``monitors`` returns
    #: interface positions (m) and velocities (m/s) at the first window; default: coords, 0
    positions: np.ndarray = None
    velocities: np.ndarray = None


@dataclass
class DemReady:
    """What a DEM's ``setup`` returns."""

    critical_dt: float  #: largest stable step (s), own safety factor included; math.inf if none
    monitors: list = field(default_factory=list)


class Participant:
    """What both roles share. Override ``name``, ``version`` and the hooks you need."""

    role = None
    name = "python-participant"  #: solver name for the orchestrator's log (Hello)
    version = ""  #: solver version (Hello)
    #: the window being taken (a :class:`Window`), set by the kit before its first sub-step
    window = None

    def monitors(self, window):
        """Values after ``window``, in the order of the names returned by ``setup`` (at most 16)."""
        return ()

    def output(self, window):
        """Writes output files for the state after ``window`` (its output flag is set)."""

    def checkpoint(self, path, step):
        """Writes the complete state after ``step`` windows into folder ``path``. Not overriding
        it announces at Ready that this participant cannot checkpoint."""
        raise UnsupportedError(f"checkpoints are not supported by {self.name}")

    def finish(self):
        """Closes the outputs (at Stop, and before exiting after a failure)."""

    @classmethod
    def check(cls, config):
        """``--check``: validates the role's table of scenario file ``config``; raises ConfigError.
        By default only reads the file and finds the table."""
        table.load(config, "fem" if cls.role == wire.ROLE_FEM else "dem")

    def can_checkpoint(self):
        """True when the subclass implements ``checkpoint``."""
        return type(self).checkpoint is not Participant.checkpoint


class FemParticipant(Participant):
    """The FEM seat. Implement ``setup`` and ``step``; ``restore`` for resumed runs."""

    role = wire.ROLE_FEM

    def setup(self, info):
        """Builds the model from ``info`` (a :class:`SetupInfo`); returns a :class:`FemReady`."""
        raise NotImplementedError

    def step(self, time, h, forces):
        """Advances from ``time`` to ``time + h`` (s) under the coupling forces ``forces``
        (N, (N, 3), on the interface nodes, constant over the window); returns the interface
        (positions (m), velocities (m/s)) at ``time + h``, each (N, 3)."""
        raise NotImplementedError

    def restore(self, path, step):
        """Takes the state of ``step`` from checkpoint folder ``path`` (after ``setup``); returns
        the interface (positions, velocities) there."""
        raise UnsupportedError(f"restoring from a checkpoint is not supported by {self.name}")


class DemParticipant(Participant):
    """The DEM seat. Implement ``setup`` and ``step``; ``restore`` for resumed runs."""

    role = wire.ROLE_DEM

    def setup(self, info, interface):
        """Builds the scene from ``info`` with the FEM's ``interface`` (an :class:`Interface`);
        returns a :class:`DemReady`."""
        raise NotImplementedError

    def step(self, time, h, positions, velocities):
        """Advances from ``time`` to ``time + h`` (s) with the FEM surface's nodes at
        ``positions`` (m) moving at ``velocities`` (m/s), each (N, 3); returns the nodal forces on
        the FEM (N, (N, 3)) of this step."""
        raise NotImplementedError

    def restore(self, path, step):
        """Takes the state of ``step`` from checkpoint folder ``path`` (after ``setup``)."""
        raise UnsupportedError(f"restoring from a checkpoint is not supported by {self.name}")


def _array(a, n, what, code=FailCode.NON_FINITE):
    """``a`` as an (n, 3) float array; a wrong shape is Internal, a non-finite value ``code``."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape != (n, 3):
        raise ParticipantError(code=FailCode.INTERNAL, message=f"{what}: shape {a.shape}, expected ({n}, 3)")
    bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
    if len(bad):
        raise ParticipantError(code=code, message=f"{what} is not finite at interface node {int(bad[0])}: the step diverged")
    return a


class Runner:
    """Runs one participant over its ports until Stop (``run``); ``step`` is the step a failure
    report names (PROTOCOL.md §3: the last Step's n, first_step during setup)."""

    def __init__(self, part, ports, run_id, config, out):
        self.part = part
        self.ports = ports
        self.run_id = run_id
        self.config = config
        self.out = out
        self.info = None
        self.n = 0  # interface nodes
        self.next_step = None
        self.step = 0
        self.held = None  # FEM: the coupling load held (zero at a fresh start)
        self.held_for = None  # FEM: the window whose forces were taken in at a checkpoint
        self.finished = False

    def run(self):
        """Hello, then commands until Stop. Returns the exit status (0)."""
        p = self.ports
        p.send_status(wire.HELLO, protocol_version=wire.PROTOCOL_VERSION, name=self.part.name,
                      version=self.part.version)
        while True:
            c = p.next_command()
            if c.kind == wire.SETUP:
                self._setup(c)
            elif c.kind == wire.STEP:
                self._window(c)
            elif c.kind == wire.CHECKPOINT:
                self._checkpoint(c)
            elif c.kind == wire.STOP:
                self.finish()
                p.send_status(wire.STOPPED, step=self.step)
                return 0

    def finish(self):
        """Calls the participant's ``finish`` once (at Stop, or as the process ends after a failure)."""
        if not self.finished:
            self.finished = True
            self.part.finish()

    # ---- setup --------------------------------------------------------------------------

    def _setup(self, c):
        if self.info is not None:
            raise ParticipantError(code=FailCode.PROTOCOL, message="protocol violation: a second Setup")
        self.step = c.step
        if c.protocol_version != wire.PROTOCOL_VERSION:
            raise ParticipantError(code=FailCode.VERSION_MISMATCH,
                                   message=f"protocol version mismatch: the orchestrator speaks version "
                                           f"{c.protocol_version}, {self.part.name} version {wire.PROTOCOL_VERSION}")
        if c.scheme not in (wire.SERIAL, wire.PARALLEL):
            raise ParticipantError(code=FailCode.PROTOCOL, message=f"protocol violation: unknown scheme code {c.scheme}")
        restore = c.path_text() if c.path_len > 0 else None
        info = SetupInfo(self.run_id, self.config, self.out, c.step, c.time, c.scheme, restore)
        self.next_step = c.step
        if self.part.role == wire.ROLE_FEM:
            crit, names = self._setup_fem(c, info)
        else:
            crit, names = self._setup_dem(info)
        if not (crit > 0.0) or math.isnan(crit):
            raise ParticipantError(code=FailCode.SETUP, message=f"the critical time step came out as {crit} s")
        names = list(names)
        caps = wire.CAP_AHEAD | (0 if self.part.can_checkpoint() else wire.CAP_NO_CHECKPOINT)
        self.info = info
        log.info("ready: %d interface nodes, critical dt %.6e s, monitors %s%s", self.n, crit, ",".join(names),
                 "" if self.part.can_checkpoint() else "; cannot checkpoint")
        self.ports.send_status(wire.READY, critical_dt=float(crit), message=",".join(names),
                               n_names=len(names), capabilities=caps)

    def _setup_fem(self, c, info):
        ready = self.part.setup(info)
        iface = ready.interface
        coords = np.asarray(iface.coords, dtype=np.float64)
        tris = np.asarray(iface.triangles)
        if coords.ndim != 2 or coords.shape[1] != 3 or tris.ndim != 2 or tris.shape[1] != 3:
            raise ParticipantError(code=FailCode.INTERNAL,
                                   message=f"setup returned an interface of coordinates {coords.shape} and "
                                           f"triangles {tris.shape}; (N, 3) and (T, 3) expected")
        self.n = n = len(coords)
        coords = _array(coords, n, "the interface's coordinates", FailCode.SETUP)
        self.held = np.zeros((n, 3))
        if info.restore:
            x, v = self.part.restore(info.restore, c.step)
            held = os.path.join(info.restore, HELD_FILE)
            if os.path.exists(held):
                try:
                    self.held = _array(np.load(held), n, f"the held forces of {held}", FailCode.SETUP)
                except (OSError, ValueError) as e:
                    raise ParticipantError(code=FailCode.SETUP, message=f"reading {held}: {e}") from e
        else:
            x = coords if ready.positions is None else ready.positions
            v = np.zeros_like(coords) if ready.velocities is None else ready.velocities
        x = _array(x, n, "the interface positions at setup", FailCode.SETUP)
        v = _array(v, n, "the interface velocities at setup", FailCode.SETUP)
        self.ports.publish_interface(coords, tris.astype(np.uint32))
        self.ports.publish_kinematics(c.step, c.time, x, v)
        return ready.critical_dt, ready.monitors

    def _setup_dem(self, info):
        coords, tris = self.ports.receive_interface()
        self.n = len(coords)
        ready = self.part.setup(info, Interface(coords, tris))
        if info.restore:
            self.part.restore(info.restore, info.first_step)
        return ready.critical_dt, ready.monitors

    # ---- windows ------------------------------------------------------------------------

    def _window(self, c):
        n = c.step
        if self.info is None:
            raise ParticipantError(code=FailCode.PROTOCOL, message=f"protocol violation: Step {n} before Setup")
        last, self.step = self.step, n
        if n != self.next_step:
            raise ParticipantError(code=FailCode.PROTOCOL,
                                   message=f"protocol violation: Step {n} arrived, expected Step {self.next_step}")
        if not (math.isfinite(c.dt) and c.dt > 0.0):
            raise ParticipantError(code=FailCode.PROTOCOL, message=f"protocol violation: Step {n} has dt = {c.dt}")
        if c.substeps < 1:
            raise ParticipantError(code=FailCode.PROTOCOL,
                                   message=f"protocol violation: Step {n} has {c.substeps} sub-steps (at least 1)")
        w = Window(n, c.time, c.dt, c.substeps, bool(c.flags & wire.FLAG_OUTPUT))
        self.part.window = w
        ahead = bool(c.flags & wire.FLAG_AHEAD)
        done = self._fem_window(w, ahead) if self.part.role == wire.ROLE_FEM else self._dem_window(w, ahead)
        if not done:
            self.step = last  # a Stop came while waiting for the peer: the window is not taken
            return
        if w.output:
            self.part.output(w)
        values = [float(x) for x in self.part.monitors(w)][: wire.MAX_MONITORS]
        self.next_step = n + 1
        self.ports.send_status(wire.DONE, step=n, monitors=values,
                               notify=not ahead or bool(c.flags & wire.FLAG_REPORT))

    def _fem_window(self, w, ahead):
        p = self.ports
        source = wire.fem_forces_step(self.info.scheme, w.step, self.info.first_step)
        if self.held_for == w.step or source is None:
            forces = self.held  # taken in at the checkpoint, or the first parallel window
        elif ahead:
            forces = p.wait_for_peer(lambda: p.receive_forces(source, required=False))
            if forces is None:
                return False
        else:
            forces = p.receive_forces(source)
        self.held, self.held_for = forces, None
        x = v = None
        for i in range(w.substeps):
            t, h = wire.substep(w.time, w.dt, w.substeps, i)
            x, v = self.part.step(t, h, forces)
        x = _array(x, self.n, f"the interface positions after window {w.step}")
        v = _array(v, self.n, f"the interface velocities after window {w.step}")
        p.publish_kinematics(w.step + 1, w.end, x, v)
        if ahead:
            p.wake_peer()
        return True

    def _dem_window(self, w, ahead):
        p = self.ports
        if ahead:
            kin = p.wait_for_peer(lambda: p.receive_kinematics(w.step, required=False))
            if kin is None:
                return False
        else:
            kin = p.receive_kinematics(w.step)
        x, v = kin
        total = np.zeros((self.n, 3))
        for i in range(w.substeps):
            t, h = wire.substep(w.time, w.dt, w.substeps, i)
            f = self.part.step(t, h, x + v * (i * h), v)
            total += _array(f, self.n, f"the forces on the FEM in window {w.step}")
        # The FEM receives the mean, so that the impulse over the window, mean * dt, is the one
        # the sub-steps gave, sum F_i h.
        p.publish_forces(w.step, w.time, total / w.substeps)
        if ahead:
            p.wake_peer()
        return True

    # ---- checkpoint ---------------------------------------------------------------------

    def _checkpoint(self, c):
        path = c.path_text()
        if not self.part.can_checkpoint():
            # Refused, and the run goes on: the orchestrator decides whether it can do without.
            self.ports.send_status(wire.FAILED, step=self.step, code=FailCode.UNSUPPORTED,
                                   message=f"checkpoints are not supported by {self.part.name} "
                                           f"(asked for a checkpoint of {c.step} steps in {path})")
            return
        if self.info is None:
            raise ParticipantError(code=FailCode.PROTOCOL, message="protocol violation: Checkpoint before Setup")
        if self.part.role == wire.ROLE_FEM:
            source = wire.fem_forces_at_checkpoint(self.info.scheme, c.step, self.info.first_step)
            if source is not None and self.held_for != c.step:
                self.held, self.held_for = self.ports.receive_forces(source), c.step
            try:
                np.save(os.path.join(path, HELD_FILE), self.held)
            except OSError as e:
                raise ParticipantError(code=FailCode.IO, message=f"writing the checkpoint in {path}: {e}") from e
        try:
            self.part.checkpoint(path, c.step)
        except OSError as e:
            raise ParticipantError(code=FailCode.IO, message=f"writing the checkpoint in {path}: {e}") from e
        self.ports.send_status(wire.DONE, step=c.step)
