"""Mesh quantities the participant needs besides OOFEM itself: element order, volumes, lumped
masses, the boundary surface and the coupling interface, and the stability limit of central
differences. All in SI units (m, kg, s), global frame.

The conventions follow the Rust FEM (fem-server) so that both participants present the same
interface for the same mesh: elements sorted (stably) by their smallest node index, boundary faces
in order of first appearance, interface nodes in ascending mesh order, and the same power
iteration (same start vector) for omega_max.
"""

import numpy as np


def sort_elements(tets):
    """Tets reordered stably by their smallest node index (the Rust FEM's solver order)."""
    order = np.argsort(tets.min(axis=1), kind="stable")
    return tets[order]


def volumes(nodes, tets):
    """Volume of each tetrahedron (m^3)."""
    P = nodes[tets]
    return np.einsum("ij,ij->i", np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), P[:, 3] - P[:, 0]) / 6.0


def lumped_masses(nodes, tets, density):
    """Lumped nodal masses rho V / 4 summed over each node's tets (kg)."""
    m = np.zeros(len(nodes))
    np.add.at(m, tets.ravel(), np.repeat(density * volumes(nodes, tets) / 4.0, 4))
    return m


def oriented_faces(t):
    """The four faces of tet (a, b, c, d), each counter-clockwise seen from outside."""
    a, b, c, d = t
    return ((a, c, b), (a, b, d), (b, c, d), (a, d, c))


def boundary_faces(tets):
    """Faces used by exactly one tet, outward, in order of first appearance: (F, 3) int array."""
    count = {}
    for t in tets.tolist():
        for f in oriented_faces(t):
            key = tuple(sorted(f))
            e = count.get(key)
            if e is None:
                count[key] = [1, f]
            else:
                e[0] += 1
    return np.array([f for n, f in count.values() if n == 1], dtype=np.int64).reshape(-1, 3)


class Interface:
    """The coupling surface.

    mesh_nodes: mesh index of each interface node (ascending).
    coords: (n, 3) reference coordinates of the interface nodes (m).
    triangles: (T, 3) indices into the interface node list, outward (CCW from outside).
    """

    def __init__(self, mesh_nodes, coords, triangles):
        self.mesh_nodes = mesh_nodes
        self.coords = coords
        self.triangles = triangles


def select_interface(mesh, tets, surfaces, within):
    """Boundary faces of ``tets`` restricted to the named ``surfaces`` (all if empty) and to the
    faces whose centroid lies in the box ``within`` = [[xmin, ymin, zmin], [xmax, ymax, zmax]]
    (m, inclusive) if given. Unknown surface names raise KeyError with the known names."""
    faces = boundary_faces(tets)
    if surfaces:
        wanted = set()
        for name in surfaces:
            if name not in mesh.surfaces:
                raise KeyError(name)
            wanted.update(tuple(sorted(f)) for f in mesh.surfaces[name].tolist())
        faces = np.array([f for f in faces.tolist() if tuple(sorted(f)) in wanted], dtype=np.int64).reshape(-1, 3)
    if within is not None:
        lo, hi = np.asarray(within[0], float), np.asarray(within[1], float)
        c = mesh.nodes[faces].mean(axis=1)
        keep = np.all((c >= lo) & (c <= hi), axis=1)
        faces = faces[keep]
    nodes = np.unique(faces.ravel())
    of_mesh = np.full(len(mesh.nodes), -1, dtype=np.int64)
    of_mesh[nodes] = np.arange(len(nodes))
    return Interface(nodes, mesh.nodes[nodes].copy(), of_mesh[faces].astype(np.uint32))


def shape_gradients(nodes, tets):
    """Gradients of the four linear shape functions per tet: (E, 4, 3) (1/m)."""
    P = nodes[tets]
    A = np.concatenate([np.ones((len(tets), 4, 1)), P], axis=2)  # rows [1, x, y, z]
    C = np.linalg.inv(A)  # N_i = C[0,i] + C[1:4,i] . x
    return np.transpose(C[:, 1:4, :], (0, 2, 1))


def internal_force(u, tets, grads, vol, lam, mu):
    """Linear elastic nodal forces K u (N) for displacements u (N, 3) (m)."""
    H = np.einsum("eia,eib->eab", u[tets], grads)  # displacement gradient per tet
    eps = 0.5 * (H + np.transpose(H, (0, 2, 1)))
    tr = np.trace(eps, axis1=1, axis2=2)
    sig = 2.0 * mu * eps + (lam * tr)[:, None, None] * np.eye(3)
    fe = (vol[:, None, None] * np.einsum("eab,eib->eia", sig, grads)).reshape(-1, 3)
    idx = tets.ravel()
    return np.stack([np.bincount(idx, weights=fe[:, c], minlength=len(u)) for c in range(3)], axis=1)


def _start_vector(free):
    """The Rust FEM's deterministic +-1 start vector (xorshift64, seed 0x9E3779B97F4A7C15)."""
    mask = (1 << 64) - 1
    state = 0x9E3779B97F4A7C15
    x = np.zeros(free.shape)
    flat_free = free.ravel()
    out = x.ravel()
    for k in range(out.size):
        state ^= (state << 13) & mask
        state ^= state >> 7
        state ^= (state << 17) & mask
        if flat_free[k]:
            out[k] = 1.0 if state & 1 == 0 else -1.0
    return x


def stability_limit(nodes, tets, mass, fixed, young, poisson):
    """2/omega_max of central differences (s) without safety factor: omega_max^2 of M^-1 K on
    the free dofs by power iteration (Rayleigh quotient, approaching from below), as the Rust FEM
    computes it. ``fixed`` is an (N, 3) bool array of fixed dofs."""
    lam = young * poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson))
    mu = young / (2.0 * (1.0 + poisson))
    grads = shape_gradients(nodes, tets)
    vol = volumes(nodes, tets)
    free = ~fixed
    inv_m = np.where(free, 1.0 / mass[:, None], 0.0)
    x = _start_vector(free)
    history = []
    q = 0.0
    for it in range(300):
        kx = internal_force(x, tets, grads, vol, lam, mu)
        q = float(np.sum(x * kx) / np.sum(x * x * mass[:, None]))
        x = kx * inv_m
        x /= np.sqrt(np.sum(x * x * mass[:, None]))
        if it >= 30 and abs(q - history[it - 10]) <= 1e-5 * q:
            break
        history.append(q)
    return 2.0 / np.sqrt(q)
