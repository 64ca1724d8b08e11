"""A FEM participant on cosim_kit that computes nothing (bench of the kit's own cost per coupled
step, tests/benches/fem_participants.rs): an interface of ``[fem] nodes`` nodes on a line, held
in place; every step returns the same positions and zero velocities."""

import numpy as np

import cosim_kit as ck


class IdleFem(ck.FemParticipant):
    name = "idle-fem"

    def setup(self, info):
        t, _ctx, _ = info.table("fem")
        n = int(t.get("nodes", 25))
        self.x = np.zeros((n, 3))
        self.x[:, 0] = np.arange(n)
        self.v = np.zeros((n, 3))
        tris = np.array([[i, i + 1, i + 2] for i in range(n - 2)])
        return ck.FemReady(ck.Interface(self.x, tris), float("inf"))

    def step(self, time, h, forces):
        return self.x, self.v


if __name__ == "__main__":
    raise SystemExit(ck.run(IdleFem))
