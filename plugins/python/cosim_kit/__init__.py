"""cosim_kit: write a participant of the FEM–DEM coupling protocol (PROTOCOL.md) in Python.

Subclass :class:`FemParticipant` or :class:`DemParticipant`, implement ``setup`` and ``step``,
and hand the class to :func:`run`::

    import cosim_kit as ck

    class MyFem(ck.FemParticipant):
        def setup(self, info): ...          # -> ck.FemReady(ck.Interface(coords, tris), critical_dt)
        def step(self, time, h, forces): ... # -> (positions, velocities) of the interface

    if __name__ == "__main__":
        raise SystemExit(ck.run(MyFem))
"""

from .cli import run
from .errors import (ConfigError, NonFiniteError, OrchestratorGone, ParticipantError, SetupError,
                     SolverError, UnsupportedError)
from .participant import (DemParticipant, DemReady, FemParticipant, FemReady, Interface, SetupInfo,
                          Window)
from .wire import PARALLEL, SERIAL, FailCode

__all__ = [
    "run", "FemParticipant", "DemParticipant", "FemReady", "DemReady", "Interface", "SetupInfo", "Window",
    "ParticipantError", "ConfigError", "SetupError", "SolverError", "NonFiniteError", "UnsupportedError",
    "OrchestratorGone", "FailCode", "SERIAL", "PARALLEL",
]
__version__ = "0.1.0"
