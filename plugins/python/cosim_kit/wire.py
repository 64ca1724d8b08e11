"""ctypes mirrors of the protocol's shared-memory types (PROTOCOL.md §3), the run tag (§2) and
the failure codes (§6).

Every class has a ``type_name()`` equal to the Rust ``#[type_name(..)]``, so iceoryx2 matches it
by name, size and alignment. Sizes and offsets are asserted at import against PROTOCOL.md: a
mismatch is a protocol change and must fail loudly here, not as ``IncompatibleTypes`` later.
Units: forces in N, positions in m, velocities in m/s, times in s; global frame.
"""

import ctypes

PROTOCOL_VERSION = 2
MESSAGE_CAPACITY = 1024
PATH_CAPACITY = 512
NAME_CAPACITY = 64
MAX_MONITORS = 16

# Command kinds
SETUP, STEP, CHECKPOINT, STOP = 1, 2, 3, 4
COMMAND_NAMES = {SETUP: "Setup", STEP: "Step", CHECKPOINT: "Checkpoint", STOP: "Stop"}
# Status kinds
HELLO, READY, DONE, FAILED, STOPPED = 1, 2, 3, 4, 5
# Roles
ROLE_DEM, ROLE_FEM = 1, 2
# Schemes
SERIAL, PARALLEL = 0, 1


def fem_forces_step(scheme, step, first_step):
    """The step whose DEM forces the FEM applies in its step `step`, or None to keep the held load.

    The scheme rule of PROTOCOL.md §4, as protocol/src/scheme.rs::fem_forces_step: serial uses the
    forces of DEM step n; parallel those of step n - 1, none at the run's first step.
    """
    if scheme == SERIAL:
        return step
    return step - 1 if step > first_step else None


def fem_forces_at_checkpoint(scheme, step, first_step):
    """The step whose DEM forces the FEM takes in before it writes Checkpoint{step}, or None.

    As protocol/src/scheme.rs::fem_forces_at_checkpoint: in the parallel scheme the forces of
    step - 1 are in flight and belong to the checkpoint's state; in serial nothing is.
    """
    if scheme == SERIAL:
        return None
    return fem_forces_step(scheme, step, first_step)


def substep(time, window, substeps, i):
    """(start time, length) of sub-step ``i`` of ``substeps`` equal ones of the window
    [time, time + window] (s), as protocol/src/scheme.rs::substep."""
    h = window / substeps
    return time + i * h, h


# Step flags
FLAG_OUTPUT = 1
FLAG_AHEAD = 2   # the window is granted ahead: wait for the peer's data, wake the peer (PROTOCOL.md §4)
FLAG_REPORT = 4  # with FLAG_AHEAD: notify the orchestrator after this window's Done

# Status.capabilities bits (in Ready)
CAP_AHEAD = 1    # takes windows granted ahead
CAP_NO_CHECKPOINT = 2  # cannot write checkpoints: never asked (PROTOCOL.md §4, Checkpoint)


class FailCode:
    """Failure codes of a Failed status (PROTOCOL.md §6)."""

    CONFIG = 1
    SETUP = 2
    WRONG_STEP = 3
    NON_FINITE = 4
    MISSING_DATA = 5
    SOLVER = 6
    VERSION_MISMATCH = 7
    IO = 8
    PROTOCOL = 9
    UNSUPPORTED = 10
    INTERNAL = 11


class Vec3(ctypes.Structure):
    """A 3-vector in the global frame (force in N or position in m)."""

    _fields_ = [("v", ctypes.c_double * 3)]

    @staticmethod
    def type_name():
        return "cosim::Vec3"


class Kinematics(ctypes.Structure):
    """Position x = X + u (m) and velocity (m/s) of one interface node, global frame."""

    _fields_ = [("position", ctypes.c_double * 3), ("velocity", ctypes.c_double * 3)]

    @staticmethod
    def type_name():
        return "cosim::Kinematics"


class Triangle(ctypes.Structure):
    """Three interface-node indices, counter-clockwise seen from outside the body."""

    _fields_ = [("nodes", ctypes.c_uint32 * 3)]

    @staticmethod
    def type_name():
        return "cosim::Triangle"


class DataHeader(ctypes.Structure):
    """User header of every data sample: run tag, step, time (s), element count."""

    _fields_ = [
        ("run_tag", ctypes.c_uint64),
        ("step", ctypes.c_uint64),
        ("time", ctypes.c_double),
        ("count", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name():
        return "cosim::DataHeader"


class Command(ctypes.Structure):
    """A command from the orchestrator (Setup, Step, Checkpoint, Stop)."""

    _fields_ = [
        ("kind", ctypes.c_uint32),
        ("protocol_version", ctypes.c_uint32),
        ("run_tag", ctypes.c_uint64),
        ("step", ctypes.c_uint64),
        ("time", ctypes.c_double),
        ("dt", ctypes.c_double),
        ("scheme", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("path_len", ctypes.c_uint32),
        ("substeps", ctypes.c_uint32),  # Step: equal sub-steps of the window [time, time + dt]
        ("path", ctypes.c_uint8 * PATH_CAPACITY),
    ]

    @staticmethod
    def type_name():
        return "cosim::Command"

    def path_text(self):
        """The path field as text (lossy UTF-8, truncated to path_len)."""
        n = min(self.path_len, PATH_CAPACITY)
        return bytes(self.path[:n]).decode("utf-8", "replace")


class Status(ctypes.Structure):
    """A status report to the orchestrator (Hello, Ready, Done, Failed, Stopped)."""

    _fields_ = [
        ("kind", ctypes.c_uint32),
        ("role", ctypes.c_uint32),
        ("protocol_version", ctypes.c_uint32),
        ("code", ctypes.c_uint32),
        ("step", ctypes.c_uint64),
        ("critical_dt", ctypes.c_double),
        ("pid", ctypes.c_uint32),
        ("n_monitors", ctypes.c_uint32),
        ("monitors", ctypes.c_double * MAX_MONITORS),
        ("name", ctypes.c_uint8 * NAME_CAPACITY),
        ("version", ctypes.c_uint8 * NAME_CAPACITY),
        ("name_len", ctypes.c_uint32),
        ("version_len", ctypes.c_uint32),
        ("message_len", ctypes.c_uint32),
        ("capabilities", ctypes.c_uint32),
        ("message", ctypes.c_uint8 * MESSAGE_CAPACITY),
    ]

    @staticmethod
    def type_name():
        return "cosim::Status"


def put_text(field, text):
    """Writes UTF-8 ``text`` into a fixed u8 array, cut at a character boundary; returns the byte count."""
    data = text.encode("utf-8")
    n = min(len(data), len(field))
    while n > 0 and n < len(data) and (data[n] & 0xC0) == 0x80:
        n -= 1
    ctypes.memset(ctypes.addressof(field), 0, len(field))
    ctypes.memmove(ctypes.addressof(field), data, n)
    return n


def run_tag(run_id):
    """FNV-1a 64-bit hash of the run id's bytes (PROTOCOL.md §2)."""
    h = 0xCBF29CE484222325
    for b in run_id.encode("utf-8"):
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def _check_layout():
    def off(cls, field):
        return getattr(cls, field).offset

    expect = [
        (ctypes.sizeof(Vec3), ctypes.alignment(Vec3), 24, 8),
        (ctypes.sizeof(Kinematics), ctypes.alignment(Kinematics), 48, 8),
        (ctypes.sizeof(Triangle), ctypes.alignment(Triangle), 12, 4),
        (ctypes.sizeof(DataHeader), ctypes.alignment(DataHeader), 32, 8),
        (ctypes.sizeof(Command), ctypes.alignment(Command), 568, 8),
        (ctypes.sizeof(Status), ctypes.alignment(Status), 1336, 8),
    ]
    for size, align, want_size, want_align in expect:
        assert (size, align) == (want_size, want_align), (size, align, want_size, want_align)
    offsets = {
        (DataHeader, "count"): 24,
        (Command, "run_tag"): 8,
        (Command, "step"): 16,
        (Command, "time"): 24,
        (Command, "dt"): 32,
        (Command, "scheme"): 40,
        (Command, "flags"): 44,
        (Command, "path_len"): 48,
        (Command, "path"): 56,
        (Status, "code"): 12,
        (Status, "step"): 16,
        (Status, "critical_dt"): 24,
        (Status, "pid"): 32,
        (Status, "n_monitors"): 36,
        (Status, "monitors"): 40,
        (Status, "name"): 168,
        (Status, "version"): 232,
        (Status, "name_len"): 296,
        (Status, "version_len"): 300,
        (Status, "message_len"): 304,
        (Status, "message"): 312,
    }
    for (cls, field), want in offsets.items():
        assert off(cls, field) == want, f"{cls.__name__}.{field} at {off(cls, field)}, PROTOCOL.md says {want}"
    # Published FNV-1a test vectors.
    assert run_tag("") == 0xCBF29CE484222325
    assert run_tag("a") == 0xAF63DC4C8601EC8C


_check_layout()
