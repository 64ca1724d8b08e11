"""A participant's iceoryx2 ports (PROTOCOL.md §2, §4, §5), on the Python binding 0.10.0, for
either role: :class:`FemPorts` and :class:`DemPorts`.

The orchestrator creates every service; this module only opens them (default QoS, which an open
does not check) and creates the ports: subscribers first (control and the role's data), then the
status publisher; data publishers once the node count is known. Every received
data header is checked (run tag, step, count, finiteness) as the Rust side does, and the errors
carry the protocol's failure codes. Waiting is a blocking event wait in 250 ms slices, checking
between slices that the orchestrator is still alive; nothing spins.

Python 0.10.0 limitations handled here: ``payload().len()`` of a slice is in bytes (element
counts come from the iceoryx2 header), and publishers have no backpressure *handler*, so the data
publishers use ``DiscardData``: in lockstep a receive buffer of two never fills unless the peer
stopped reading, and then the peer fails on the missing sample while a retrying send would hang.
"""

import collections
import ctypes
import os
import time

import numpy as np
import iceoryx2 as iox2

from . import wire
from .errors import OrchestratorGone, ParticipantError
from .wire import FailCode

LIVENESS_SLICE_S = 0.25


def check_interface(n, triangles):
    """Refuses (code 9) an interface whose triangles ((T, 3) integers) refer to a node >= ``n``,
    with the Rust side's message (protocol/src/receipt.rs::check_interface)."""
    t = np.asarray(triangles).reshape(-1)
    bad = np.flatnonzero(t >= n)
    if len(bad):
        raise ParticipantError(code=FailCode.PROTOCOL,
                               message=f"protocol violation: interface triangle refers to node {int(t[bad[0]])}, "
                                       f"but the interface has only {n} nodes")


def _name(s):
    return iox2.ServiceName.new(s)


class Ports:
    """Control and status ports of one participant role (``wire.ROLE_DEM`` or ``wire.ROLE_FEM``)
    of run ``run_id``, and the run's data services. A subclass creates the role's data ports."""

    def __init__(self, run_id, role):
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.run_id = run_id
        self.role = role
        rname = "fem" if role == wire.ROLE_FEM else "dem"
        peer = "dem" if role == wire.ROLE_FEM else "fem"
        self.pending = collections.deque()  # commands taken while waiting for the peer's data
        self.tag = wire.run_tag(run_id)
        self.parent_pid = os.getppid()
        self.node = (iox2.NodeBuilder.new()
                     .name(iox2.NodeName.new(f"{rname}-{run_id}"))
                     .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                     .create(iox2.ServiceType.Ipc))
        pre = f"cosim/{run_id}/"
        sb = self.node.service_builder
        try:
            self.control_svc = sb(_name(pre + f"{rname}/control")).publish_subscribe(wire.Command).open()
            self.control_ev = sb(_name(pre + f"{rname}/control")).event().open()
            self.status_svc = sb(_name(pre + f"{rname}/status")).publish_subscribe(wire.Status).open()
            self.status_ev = sb(_name(pre + "status")).event().open()
            self.peer_ev = sb(_name(pre + f"{peer}/control")).event().open()
            self.nodes_svc = (sb(_name(pre + "interface/nodes")).publish_subscribe(iox2.Slice[wire.Vec3])
                              .user_header(wire.DataHeader).open())
            self.tris_svc = (sb(_name(pre + "interface/triangles")).publish_subscribe(iox2.Slice[wire.Triangle])
                             .user_header(wire.DataHeader).open())
            self.forces_svc = (sb(_name(pre + "forces")).publish_subscribe(iox2.Slice[wire.Vec3])
                               .user_header(wire.DataHeader).open())
            self.kin_svc = (sb(_name(pre + "kinematics")).publish_subscribe(iox2.Slice[wire.Kinematics])
                            .user_header(wire.DataHeader).open())
        except Exception as e:  # iceoryx2 raises its own exception classes
            raise RuntimeError(f"opening the services of run {run_id}: {type(e).__name__}: {e}") from e
        # Subscribers first, so that nothing published to us can be dropped.
        self.control = self.control_svc.subscriber_builder().create()
        self.control_listener = self.control_ev.listener_builder().create()
        self._data_subscribers()
        self.status = self.status_svc.publisher_builder().max_loaned_samples(1).create()
        self.status_notifier = self.status_ev.notifier_builder().create()
        self.peer_notifier = self.peer_ev.notifier_builder().create()
        self.n_nodes = 0

    def _data_subscribers(self):
        raise NotImplementedError

    # ---- status -------------------------------------------------------------------------

    def send_status(self, kind, step=0, code=0, critical_dt=0.0, monitors=(), message="",
                    name="", version="", protocol_version=0, n_names=None, capabilities=0,
                    notify=True):
        """Publishes one Status and notifies the orchestrator (event id = the role code) unless
        ``notify`` is false (the Done of a window granted ahead without FLAG_REPORT).
        ``n_names`` (Ready) is the number of monitor names in ``message``."""
        s = wire.Status()
        s.kind, s.role, s.code, s.step = kind, self.role, code, step
        s.protocol_version = protocol_version
        s.critical_dt = critical_dt
        s.capabilities = capabilities
        s.pid = os.getpid()
        m = list(monitors)[: wire.MAX_MONITORS]
        for i, v in enumerate(m):
            s.monitors[i] = v
        s.n_monitors = len(m) if n_names is None else min(n_names, wire.MAX_MONITORS)
        s.message_len = wire.put_text(s.message, message)
        s.name_len = wire.put_text(s.name, name)
        s.version_len = wire.put_text(s.version, version)
        self.status.send_copy(s)
        if notify:
            self.status_notifier.notify_with_custom_event_id(iox2.EventId.new(self.role))

    # ---- commands -----------------------------------------------------------------------

    def next_command(self):
        """Blocks until the next command (a copy); raises OrchestratorGone or ParticipantError.
        Commands taken while waiting for the peer's data (``wait_for_peer``) come first."""
        if self.pending:
            return self.pending.popleft()
        last_check = time.monotonic()
        while True:
            c = self._take_command()
            if c is not None:
                return c
            self.control_listener.timed_wait(iox2.Duration.from_secs_f64(LIVENESS_SLICE_S))
            if time.monotonic() - last_check >= LIVENESS_SLICE_S:
                last_check = time.monotonic()
                self.check_orchestrator()

    def wait_for_peer(self, take):
        """A window granted ahead (PROTOCOL.md §4): blocks until ``take()`` returns the peer's
        data (not None) and returns it, or returns None when a Stop arrives first (it is kept
        for ``next_command``; the Steps granted before it are dropped). The peer wakes this
        participant's control listener once it has published; commands arriving meanwhile are
        kept in order. No timeout of its own: the orchestrator watches the peer."""
        last_check = time.monotonic()
        while True:
            x = take()
            if x is not None:
                return x
            while True:
                c = self._take_command()
                if c is None:
                    break
                if c.kind == wire.STOP:
                    self.pending.clear()
                    self.pending.append(c)
                    return None
                self.pending.append(c)
            self.control_listener.timed_wait(iox2.Duration.from_secs_f64(LIVENESS_SLICE_S))
            if time.monotonic() - last_check >= LIVENESS_SLICE_S:
                last_check = time.monotonic()
                self.check_orchestrator()

    def wake_peer(self):
        """Notifies the peer's control event (event id = our role code): our data of a window
        granted ahead is published."""
        self.peer_notifier.notify_with_custom_event_id(iox2.EventId.new(self.role))

    def _take_command(self):
        """The next command of the control topic (a copy, checked), or None; no waiting."""
        sample = self.control.receive()
        if sample is None:
            return None
        c = wire.Command()
        ctypes.memmove(ctypes.byref(c), sample.payload_ptr, ctypes.sizeof(c))
        sample.delete()
        if c.kind not in wire.COMMAND_NAMES:
            raise ParticipantError(code=FailCode.PROTOCOL, message=f"protocol violation: unknown command kind {c.kind}")
        if c.run_tag != self.tag:
            raise ParticipantError(
                code=FailCode.PROTOCOL,
                message=f"protocol violation: command for another run (tag {c.run_tag:#x}, expected {self.tag:#x})")
        return c

    def check_orchestrator(self):
        """Raises OrchestratorGone if the orchestrator's process or iceoryx2 node is gone.

        The Python binding cannot list a service's publishers with their node ids, so the node is
        found among the nodes attached to the control service: some node other than ours must be
        alive there, and the control service must still have its publisher. The orchestrator
        started us, so a changed parent pid means it died too."""
        if os.getppid() != self.parent_pid:
            raise OrchestratorGone("the orchestrator process exited (parent changed)")
        if self.control_svc.dynamic_config.number_of_publishers == 0:
            raise OrchestratorGone("the control service has no publisher")
        me = self.node.id
        alive_other = False
        for state in self.control_svc.nodes:
            if isinstance(state, iox2.NodeState.Alive):
                try:
                    if state[0].id != me:
                        alive_other = True
                except (TypeError, IndexError, AttributeError):
                    alive_other = True
        if not alive_other:
            raise OrchestratorGone("its iceoryx2 node is dead")

    # ---- data helpers -------------------------------------------------------------------

    def _publisher(self, svc, n):
        return (svc.publisher_builder()
                .initial_max_slice_len(max(1, n))
                .max_loaned_samples(1)
                .backpressure_strategy(iox2.BackpressureStrategy.DiscardData)
                .create())

    def _publish(self, pub, step, t, array, ctype):
        """Sends ``array`` (len(array) elements of ``ctype``) tagged ``step`` at time ``t`` (s)."""
        n = len(array)
        s = pub.loan_slice_uninit(n)
        h = s.user_header().contents
        h.run_tag, h.step, h.time, h.count = self.tag, step, t, n
        data = np.ascontiguousarray(array)
        if data.nbytes != n * ctypes.sizeof(ctype):
            raise ParticipantError(code=FailCode.INTERNAL,
                                   message=f"{n} elements of {ctype.type_name()} expected, got an array of "
                                           f"{data.nbytes} bytes of shape {data.shape}")
        ctypes.memmove(s.payload_ptr, data.ctypes.data, data.nbytes)
        s.assume_init().send()

    def _take(self, sub, topic, sender, step, width, expected, required=True, dtype=ctypes.c_double):
        """The next sample of ``sub`` (elements of ``width`` values of ``dtype``) as an
        (n, width) numpy copy, checked as the Rust side checks it (protocol/src/receipt.rs):
        present, this run's tag, tagged ``step``, header count = slice length, = ``expected``
        unless that is None, every value finite (floating point only). Raises
        ParticipantError with the matching code. Without ``required`` (waiting for a window
        granted ahead), no sample yet is None."""
        sample = sub.receive()
        if sample is None and not required:
            return None
        if sample is None:
            raise ParticipantError(code=FailCode.MISSING_DATA,
                                   message=f"no {topic} sample from {sender} for step {step} "
                                           f"(the protocol guarantees it is there)")
        try:
            h = sample.user_header().contents
            n_sent = sample.header.number_of_elements  # not payload().len(): bytes in 0.10.0
            if h.run_tag != self.tag:
                raise ParticipantError(code=FailCode.WRONG_STEP,
                                       message=f"{topic} sample from {sender} belongs to another run "
                                               f"(run tag {h.run_tag:#x}, expected {self.tag:#x})")
            if h.step != step:
                raise ParticipantError(code=FailCode.WRONG_STEP,
                                       message=f"{topic} sample from {sender} is tagged step {h.step}, "
                                               f"expected step {step}")
            what = "" if expected is None else f"; {expected} expected (one per interface node)"
            if h.count != n_sent:
                raise ParticipantError(code=FailCode.WRONG_STEP,
                                       message=f"{topic} sample from {sender} for step {step}: the header's "
                                               f"count is {h.count}, but the payload holds {n_sent} elements{what}")
            if expected is not None and n_sent != expected:
                raise ParticipantError(code=FailCode.WRONG_STEP,
                                       message=f"{topic} sample from {sender} for step {step}: "
                                               f"{n_sent} elements, expected {expected} (one per interface node)")
            buf = (dtype * (width * n_sent)).from_address(sample.payload_ptr)
            a = np.ctypeslib.as_array(buf).reshape(n_sent, width).copy()
        finally:
            sample.delete()
        if dtype is ctypes.c_double:
            bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
            if len(bad):
                i = int(bad[0])
                v = float(a[i][~np.isfinite(a[i])][0])
                text = "NaN" if v != v else str(v)  # as Rust prints it: NaN, inf, -inf
                raise ParticipantError(code=FailCode.NON_FINITE,
                                       message=f"{topic} from {sender} for step {step}: element {i} is not finite ({text})")
        return a

    def close(self):
        """Releases every port, then the node."""
        for name in ("kin_pub", "tris_pub", "nodes_pub", "forces_pub", "peer_notifier", "status_notifier", "status",
                     "forces", "kin", "tris", "nodes", "control_listener", "control"):
            p = getattr(self, name, None)
            if p is not None:
                p.delete()
                setattr(self, name, None)
        for name in ("kin_svc", "forces_svc", "tris_svc", "nodes_svc", "peer_ev", "status_ev", "status_svc",
                     "control_ev", "control_svc"):
            setattr(self, name, None)
        self.node = None


class FemPorts(Ports):
    """The FEM role: subscribes to the forces, publishes the interface and the kinematics."""

    def __init__(self, run_id):
        self.nodes_pub = self.tris_pub = self.kin_pub = None
        super().__init__(run_id, wire.ROLE_FEM)

    def _data_subscribers(self):
        self.forces = self.forces_svc.subscriber_builder().create()

    def publish_interface(self, coords, triangles):
        """Interface nodes (m, (n, 3)) and triangles ((T, 3) uint32), both tagged step 0, time 0."""
        n = len(coords)
        check_interface(n, triangles)
        self.nodes_pub = self._publisher(self.nodes_svc, n)
        self.tris_pub = self._publisher(self.tris_svc, len(triangles))
        self._publish(self.nodes_pub, 0, 0.0, np.asarray(coords, dtype=np.float64), wire.Vec3)
        self._publish(self.tris_pub, 0, 0.0, np.asarray(triangles, dtype=np.uint32), wire.Triangle)
        self.kin_pub = self._publisher(self.kin_svc, n)
        self.n_nodes = n

    def publish_kinematics(self, step, t, positions, velocities):
        """Kinematics x_k (m) and v_k (m/s), each (n, 3), tagged ``step`` = k at time t_k (s)."""
        data = np.concatenate([positions, velocities], axis=1).astype(np.float64)
        self._publish(self.kin_pub, step, t, data, wire.Kinematics)

    def receive_forces(self, step, required=True):
        """The forces (N, (n, 3), a copy) tagged ``step``; None if not ``required`` and not
        published yet."""
        return self._take(self.forces, "forces", "dem", step, 3, self.n_nodes, required)


class DemPorts(Ports):
    """The DEM role: subscribes to the interface and the kinematics, publishes the forces."""

    def __init__(self, run_id):
        self.forces_pub = None
        super().__init__(run_id, wire.ROLE_DEM)

    def _data_subscribers(self):
        self.nodes = self.nodes_svc.subscriber_builder().create()
        self.tris = self.tris_svc.subscriber_builder().create()
        self.kin = self.kin_svc.subscriber_builder().create()

    def receive_interface(self):
        """The interface the FEM published at its Setup: reference node coordinates (m, (N, 3))
        and triangles ((T, 3) uint32, every index < N, else code 9), both tagged step 0."""
        coords = self._take(self.nodes, "interface/nodes", "fem", 0, 3, None)
        tris = self._take(self.tris, "interface/triangles", "fem", 0, 3, None, dtype=ctypes.c_uint32)
        n = len(coords)
        check_interface(n, tris)
        self.n_nodes = n
        self.forces_pub = self._publisher(self.forces_svc, n)
        return coords, tris.astype(np.uint32)

    def receive_kinematics(self, step, required=True):
        """(positions (m), velocities (m/s)), each (N, 3), of the kinematics tagged ``step``;
        None if not ``required`` and not published yet."""
        a = self._take(self.kin, "kinematics", "fem", step, 6, self.n_nodes, required)
        if a is None:
            return None
        return a[:, :3].copy(), a[:, 3:].copy()

    def publish_forces(self, step, t, forces):
        """The nodal forces on the FEM (N, (N, 3)) tagged ``step`` = n at time t_n (s)."""
        self._publish(self.forces_pub, step, t, np.asarray(forces, dtype=np.float64), wire.Vec3)
