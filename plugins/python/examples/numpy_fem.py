"""A FEM participant in pure numpy, on cosim_kit: the worked example of plugins/python/README.md.

Linear elastic tetrahedra (four-node, constant strain) on a generated box, lumped masses, damping
C = alpha M, central differences: the scheme of our FEM (fem-server/src/model/mod.rs), so that on
the same mesh and dt the two give the same results to round-off. Its ``[fem]`` table:

    mesh = { kind = "box", min = [0, 0, 0], max = [0.2, 0.2, 0.2], divisions = [4, 4, 4] }
    material = { young = 30e9, poisson = 0.2, density = 2400 }   # Pa, -, kg/m^3
    damping = 100.0                  # alpha (1/s), default 0
    gravity = [0, 0, -9.81]          # m/s^2, default none
    safety = 0.9                     # factor on the stability limit, default 0.9
    fixed = [{ set = "zmin" }]       # a box face (xmin ... zmax) held in place
    interface = { surfaces = ["zmax"] }   # box faces coupled to the DEM; default all

Monitors: fext_x, fext_y, fext_z (total external force at t_{n+1}, N) and kinetic (J).
"""

import math
import os

import numpy as np

import cosim_kit as ck
from cosim_kit import table as tb

FACES = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")
KUHN = ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))


def box_mesh(lo, hi, n):
    """Nodes (x fastest) and tets of an n[0] x n[1] x n[2] grid of cubes, six Kuhn tets each."""
    axes = [np.linspace(lo[a], hi[a], n[a] + 1) for a in range(3)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    index = lambda c: c[0] + (n[0] + 1) * (c[1] + (n[1] + 1) * c[2])  # noqa: E731
    tets = []
    for k in range(n[2]):
        for j in range(n[1]):
            for i in range(n[0]):
                for perm in KUHN:
                    c = [i, j, k]
                    t = [index(c)]
                    for axis in perm:
                        c[axis] += 1
                        t.append(index(c))
                    tets.append(t)
    tets = np.array(tets)
    flip = tet_volumes(nodes, tets) < 0.0
    tets[flip, 2], tets[flip, 3] = tets[flip, 3].copy(), tets[flip, 2].copy()
    return nodes, tets


def tet_volumes(nodes, tets):
    """Signed volumes (m^3): (p1 - p0) . ((p2 - p0) x (p3 - p0)) / 6."""
    p = nodes[tets]
    return np.einsum("ei,ei->e", p[:, 1] - p[:, 0], np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])) / 6.0


def boundary_faces(tets):
    """Outward boundary triangles: faces that belong to one tet only, in tet order."""
    faces = np.concatenate([tets[:, [0, 2, 1]], tets[:, [0, 1, 3]], tets[:, [1, 2, 3]], tets[:, [0, 3, 2]]], axis=1)
    faces = faces.reshape(-1, 3)
    _, inverse, counts = np.unique(np.sort(faces, axis=1), axis=0, return_inverse=True, return_counts=True)
    return faces[counts[inverse.ravel()] == 1]


class NumpyFem(ck.FemParticipant):
    name = "numpy-fem"
    version = "example"

    def setup(self, info):
        t, ctx, _ = info.table("fem")
        tb.check_keys(ctx, t, {"command", "solver", "mesh", "material", "damping", "gravity", "safety", "fixed",
                               "interface"}, "fem")
        mesh, mat = tb.table(ctx, t.get("mesh", {}), "fem.mesh"), tb.table(ctx, t.get("material", {}), "fem.material")
        if mesh.get("kind") != "box":
            raise ctx.error("fem.mesh.kind", "this example meshes only boxes: kind = \"box\"")
        tb.check_keys(ctx, mesh, {"kind", "min", "max", "divisions"}, "fem.mesh")
        lo, hi = tb.vec3(ctx, mesh.get("min"), "fem.mesh.min"), tb.vec3(ctx, mesh.get("max"), "fem.mesh.max")
        n = [tb.integer(ctx, d, f"fem.mesh.divisions[{i}]", 1) for i, d in enumerate(mesh.get("divisions", []))]
        if len(n) != 3 or any(hi[a] <= lo[a] for a in range(3)):
            raise ctx.error("fem.mesh", "needs max > min on every axis and three divisions")
        tb.check_keys(ctx, mat, {"young", "poisson", "density"}, "fem.material")
        young = tb.number(ctx, mat.get("young"), "fem.material.young", lo=0.0, lo_open=True)
        nu = tb.number(ctx, mat.get("poisson"), "fem.material.poisson", lo=-1.0, hi=0.5, lo_open=True, hi_open=True)
        rho = tb.number(ctx, mat.get("density"), "fem.material.density", lo=0.0, lo_open=True)
        self.alpha = tb.number(ctx, t.get("damping", 0.0), "fem.damping", lo=0.0)
        safety = tb.number(ctx, t.get("safety", 0.9), "fem.safety", lo=0.0, hi=1.0, lo_open=True)

        self.X, self.tets = box_mesh(lo, hi, n)
        self.vol = tet_volumes(self.X, self.tets)
        d = self.X[self.tets[:, :3]] - self.X[self.tets[:, 3:4]]  # rows p_a - p_3
        self.grad = np.linalg.inv(d).transpose(0, 2, 1)  # rows g_a = dN_a/dX, a = 0..2 (g_a . d_b = delta_ab)
        self.rho = rho
        self.lam, self.mu = young * nu / ((1 + nu) * (1 - 2 * nu)), young / (2 * (1 + nu))
        self.mass = np.zeros(len(self.X))
        np.add.at(self.mass, self.tets.ravel(), np.repeat(rho * self.vol / 4.0, 4))
        self.inv_m = np.repeat((1.0 / self.mass)[:, None], 3, axis=1)
        on_face = {f: np.abs(self.X[:, a // 2] - (hi if a % 2 else lo)[a // 2]) <= 1e-9 * (hi[a // 2] - lo[a // 2])
                   for a, f in enumerate(FACES)}
        for i, f in enumerate(tb.list_of_tables(ctx, t.get("fixed", []), "fem.fixed")):
            tb.check_keys(ctx, f, {"set"}, f"fem.fixed[{i}]")
            if f.get("set") not in on_face:
                raise ctx.error(f"fem.fixed[{i}].set", f"must be one of {', '.join(FACES)}, got {f.get('set')!r}")
            self.inv_m[on_face[f["set"]]] = 0.0
        self.gravity = self.mass[:, None] * np.array(tb.vec3(ctx, t.get("gravity", [0.0, 0.0, 0.0]), "fem.gravity"))
        iface = tb.table(ctx, t.get("interface", {}), "fem.interface")
        tb.check_keys(ctx, iface, {"surfaces"}, "fem.interface")
        names = iface.get("surfaces", list(FACES))
        for i, s in enumerate(names):
            if s not in on_face:
                raise ctx.error(f"fem.interface.surfaces[{i}]", f"must be one of {', '.join(FACES)}, got {s!r}")
        faces = boundary_faces(self.tets)
        wanted = np.any([on_face[s][faces].all(axis=1) for s in names], axis=0)
        faces = faces[wanted]
        self.iface = np.unique(faces)  # interface node i is mesh node iface[i]
        triangles = np.searchsorted(self.iface, faces)

        self.u = np.zeros_like(self.X)
        self.v = np.zeros_like(self.X)
        self.f_ext = self.gravity.copy()
        self.h_prev = 0.0  # the first step is a half kick
        return ck.FemReady(ck.Interface(self.X[self.iface], triangles), safety * self.stability_limit(),
                           ["fext_x", "fext_y", "fext_z", "kinetic"])

    def stability_limit(self):
        """2 / omega_max (s), omega_max^2 bounded by the largest eigenvalue of any element's
        stiffness over its lumped mass (Irons' element bound: never below the global one)."""
        ident = np.eye(3)
        b = np.zeros((len(self.tets), 6, 12))  # strain-displacement, Voigt (xx yy zz yz xz xy)
        g = np.concatenate([self.grad, -self.grad.sum(axis=1, keepdims=True)], axis=1)  # (E, 4, 3)
        for a in range(4):
            for i in range(3):
                b[:, i, 3 * a + i] = g[:, a, i]
            b[:, 3, 3 * a + 1], b[:, 3, 3 * a + 2] = g[:, a, 2], g[:, a, 1]
            b[:, 4, 3 * a + 0], b[:, 4, 3 * a + 2] = g[:, a, 2], g[:, a, 0]
            b[:, 5, 3 * a + 0], b[:, 5, 3 * a + 1] = g[:, a, 1], g[:, a, 0]
        dmat = np.zeros((6, 6))
        dmat[:3, :3] = self.lam * np.ones((3, 3)) + 2 * self.mu * ident
        dmat[3:, 3:] = self.mu * ident
        k = np.einsum("eia,ij,ejb->eab", b, dmat, b) * self.vol[:, None, None]
        # Each element's lumped mass is rho V / 4 on every dof, so lambda(K_e, M_e) = lambda(K_e) / (rho V / 4).
        lam_max = (np.linalg.eigvalsh(k)[:, -1] / (self.rho * self.vol / 4.0)).max()
        return 2.0 / math.sqrt(lam_max)

    def internal_force(self):
        """Nodal internal forces f_a = V sigma g_a (N) of the displacement u."""
        e = self.tets
        du = self.u[e[:, :3]] - self.u[e[:, 3:4]]
        hgrad = np.einsum("eai,eaj->eij", du, self.grad)
        eps = 0.5 * (hgrad + hgrad.transpose(0, 2, 1))
        sigma = 2 * self.mu * eps + self.lam * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(3)
        fa = self.vol[:, None, None] * np.einsum("eij,eaj->eai", sigma, self.grad)
        f = np.zeros_like(self.u)
        for a in range(3):
            np.add.at(f, e[:, a], fa[:, a])
        np.add.at(f, e[:, 3], -fa.sum(axis=1))
        return f

    def step(self, time, h, forces):
        self.f_ext = self.gravity.copy()
        self.f_ext[self.iface] += forces
        hh = 0.5 * (self.h_prev + h)  # the first step, from rest, is a half kick
        a = 0.5 * self.alpha * hh
        c1, c2 = (1.0 - a) / (1.0 + a), hh / (1.0 + a)
        self.v = c1 * self.v + c2 * (self.f_ext - self.internal_force()) * self.inv_m
        self.u += h * self.v
        self.h_prev = h
        return self.X[self.iface] + self.u[self.iface], self.v[self.iface]

    def monitors(self, window):
        return [*self.f_ext.sum(axis=0), 0.5 * float((self.mass[:, None] * self.v**2).sum())]

    def checkpoint(self, path, step):
        np.savez(os.path.join(path, "numpy_fem.npz"), step=step, u=self.u, v=self.v, h_prev=self.h_prev)

    def restore(self, path, step):
        try:
            with np.load(os.path.join(path, "numpy_fem.npz")) as s:
                if int(s["step"]) != step or s["u"].shape != self.u.shape:
                    raise ck.SetupError(f"{path}/numpy_fem.npz holds step {int(s['step'])} of "
                                        f"{len(s['u'])} nodes, not step {step} of {len(self.u)}")
                self.u, self.v, self.h_prev = s["u"], s["v"], float(s["h_prev"])
        except (OSError, KeyError, ValueError) as e:
            raise ck.SetupError(f"reading {path}/numpy_fem.npz: {e}") from e
        return self.X[self.iface] + self.u[self.iface], self.v[self.iface]


if __name__ == "__main__":
    raise SystemExit(ck.run(NumpyFem))
