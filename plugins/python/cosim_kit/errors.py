"""The errors a participant raises to end its run with Failed{code, step, message}
(PROTOCOL.md §6), and the one it raises when the orchestrator is gone.

Raise :class:`ParticipantError` (or one of the named subclasses) from ``setup``, ``step``,
``checkpoint`` or ``restore``: the kit reports it with its code and exits non-zero. Any other
exception is reported as code 11 (Internal) with its type and text, its traceback on stderr.
"""

from .wire import FailCode


class ParticipantError(Exception):
    """Stop the run with Failed{code, step, message}; ``code`` is a :class:`FailCode`."""

    code = FailCode.INTERNAL

    def __init__(self, message, code=None):
        super().__init__(message)
        if code is not None:
            self.code = code


class ConfigError(ParticipantError):
    """An invalid table: the message names the file, the line when known, and the key."""

    code = FailCode.CONFIG


class SetupError(ParticipantError):
    """The model or scene could not be built, or a checkpoint not restored."""

    code = FailCode.SETUP


class SolverError(ParticipantError):
    """The solver failed during a step."""

    code = FailCode.SOLVER


class NonFiniteError(ParticipantError):
    """The participant's own state (or received data) is not finite."""

    code = FailCode.NON_FINITE


class UnsupportedError(ParticipantError):
    """Something the protocol allows that this participant does not implement."""

    code = FailCode.UNSUPPORTED


class OrchestratorGone(Exception):
    """The orchestrator's process or iceoryx2 node is gone: exit without reporting (§5)."""
