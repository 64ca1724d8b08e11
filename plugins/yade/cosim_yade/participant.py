"""YADE in the DEM seat, on cosim_kit: the kit owns the protocol; this class builds the YADE
scene from the ``[dem]`` table and the FEM's interface, moves the FEM prisms, steps YADE once per
sub-step and hands over the nodal forces.

Monitors, with our DEM's names: fem_fx, fem_fy, fem_fz (force of the stones on the FEM, N, the
window's mean), contacts, kinetic (J), max_speed (m/s), momentum_x, momentum_y, momentum_z
(kg m/s, of the free stones).
"""

import os
import sys

import numpy as np

import cosim_kit as ck

from . import config as config_mod

SOLVER_NAME = "yade-participant"
MONITORS = ["fem_fx", "fem_fy", "fem_fz", "contacts", "kinetic", "max_speed", "momentum_x", "momentum_y",
            "momentum_z"]


def _version():
    try:
        import yade.config  # noqa: PLC0415

        return f"yade {yade.config.version}"
    except Exception:  # noqa: BLE001 (any failure only loses the version string)
        return "yade"


class YadeDem(ck.DemParticipant):
    """One coupled run of YADE."""

    name = SOLVER_NAME

    def __init__(self):
        self.version = _version()  # for Hello; YADE is loaded here, not at --check

    @classmethod
    def check(cls, config):
        """Validates the table and reads the stones file (YADE is not loaded)."""
        config_mod.load(config)

    def setup(self, info, interface):
        from .scene import YadeScene  # noqa: PLC0415

        cfg = config_mod.load(info.config)
        self.crash_at = cfg.crash_at
        try:
            self.scene = YadeScene(cfg, interface.coords, interface.triangles)
        except (ValueError, RuntimeError) as e:
            raise ck.SetupError(f"building the YADE scene: {e}") from e
        crit = self.scene.critical_dt()
        self.f_sum, self.substeps = np.zeros(3), 0
        print(f"yade-participant: {len(cfg.stones)} stones, {len(interface.triangles)} FEM prisms, "
              f"law {cfg.law}, critical dt {crit:.6e} s", file=sys.stderr, flush=True)
        return ck.DemReady(crit, MONITORS)

    def step(self, time, h, positions, velocities):
        if self.window.step == self.crash_at:
            os.abort()  # dem.crash_at: a crash of the process, as a segfault in YADE would be
        s = self.scene
        s.set_surface(positions, velocities)
        try:
            s.step(h)
        except RuntimeError as e:
            raise ck.SolverError(f"YADE's step at t = {time!r} s raised: {e}") from e
        f = s.nodal_forces()
        self.f_sum += f.sum(axis=0)
        self.substeps += 1
        return f

    def monitors(self, window):
        ke, vmax, p = self.scene.stone_measures()
        fem = self.f_sum / max(1, self.substeps)
        self.f_sum, self.substeps = np.zeros(3), 0
        return [*fem, self.scene.n_contacts, ke, vmax, *p]


def main(argv):
    """Runs the participant; returns the exit status. YADE's own prints go to ``yade.log`` in the
    output folder, ours to stderr (the run's logs/dem.log)."""
    return ck.run(YadeDem, argv, prog=SOLVER_NAME, stdout_to="yade.log")
