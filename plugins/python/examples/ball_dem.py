"""A toy DEM participant on cosim_kit (under 50 lines): one rigid ball under gravity, pushed off the
FEM surface by a penalty spring at every interface node inside it. ``[dem]`` keys: radius (m),
density (kg/m^3), stiffness (N/m per node), centre and velocity (m, m/s), gravity (m/s^2)."""

import numpy as np

import cosim_kit as ck
from cosim_kit import table as tb

KEYS = {"command", "solver", "radius", "density", "stiffness", "centre", "velocity", "gravity"}


class BallDem(ck.DemParticipant):
    name = "ball-dem"

    def setup(self, info, interface):
        t, ctx, _ = info.table("dem")
        tb.check_keys(ctx, t, KEYS, "dem")
        self.r = tb.number(ctx, t.get("radius", 0.02), "dem.radius", lo=0.0, lo_open=True)
        self.k = tb.number(ctx, t.get("stiffness", 1e7), "dem.stiffness", lo=0.0, lo_open=True)
        rho = tb.number(ctx, t.get("density", 2600.0), "dem.density", lo=0.0, lo_open=True)
        self.m = rho * 4.0 / 3.0 * np.pi * self.r**3
        self.c = np.array(tb.vec3(ctx, t.get("centre", [0.1, 0.1, 0.3]), "dem.centre"))
        self.v = np.array(tb.vec3(ctx, t.get("velocity", [0.0, 0.0, 0.0]), "dem.velocity"))
        self.g = np.array(tb.vec3(ctx, t.get("gravity", [0.0, 0.0, -9.81]), "dem.gravity"))
        self.f_sum, self.substeps = np.zeros(3), 0  # the window's force on the FEM, summed over sub-steps
        # Leapfrog limit 2/omega with every node pressed at once (omega^2 = N k / m), halved.
        dt = 0.5 * 2.0 / np.sqrt(len(interface.coords) * self.k / self.m)
        return ck.DemReady(dt, ["fem_fz", "momentum_z", "max_speed", "contacts"])

    def step(self, time, h, positions, velocities):
        d = positions - self.c
        dist = np.linalg.norm(d, axis=1)
        inside = dist < self.r
        f = np.zeros_like(positions)  # force on each FEM node: along d, out of the ball
        f[inside] = (self.k * (self.r - dist[inside]) / np.maximum(dist[inside], 1e-300))[:, None] * d[inside]
        self.v += h * (self.g - f.sum(axis=0) / self.m)  # symplectic Euler
        self.c += h * self.v
        self.contacts, self.f_sum, self.substeps = int(inside.sum()), self.f_sum + f.sum(axis=0), self.substeps + 1
        return f

    def monitors(self, window):  # the force as the FEM gets it: the window's mean (PROTOCOL.md §4)
        fz, self.f_sum, self.substeps = self.f_sum[2] / self.substeps, np.zeros(3), 0
        return [fz, self.m * self.v[2], float(np.linalg.norm(self.v)), self.contacts]


if __name__ == "__main__":
    raise SystemExit(ck.run(BallDem))
