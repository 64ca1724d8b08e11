"""A small reader of Gmsh ``.msh`` ASCII files, format 2.2 and 4.1.

Keeps 4-node tetrahedra (type 4) as the volume mesh and 3-node triangles (type 2), lines (1) and
points (15) only for their physical groups. Physical groups become named node sets (every node of
the group's elements) and, for triangles, named surfaces. Nodes that no tetrahedron uses are
dropped and the rest renumbered in file order (as the Rust FEM does, so both number nodes alike).
Coordinates are taken as metres, in the global frame.
"""

from dataclasses import dataclass, field

import numpy as np


class MshError(Exception):
    """A malformed or unsupported mesh file; the message names the file and line."""


@dataclass
class Mesh:
    """A linear tetrahedral mesh.

    nodes: (N, 3) float array of reference coordinates (m).
    tets: (E, 4) int array of node indices, each with positive volume (others are refused).
    node_sets: name -> sorted int array of node indices.
    surfaces: name -> (T, 3) int array of triangles (node indices) from the file.
    """

    nodes: np.ndarray
    tets: np.ndarray
    node_sets: dict = field(default_factory=dict)
    surfaces: dict = field(default_factory=dict)

    def nodes_of(self, name):
        """Node indices of a physical group or surface, or None if there is none of that name."""
        if name in self.node_sets:
            return self.node_sets[name]
        if name in self.surfaces:
            return np.unique(self.surfaces[name])
        return None

    def part_names(self):
        """All set and surface names, sorted (for error messages)."""
        return sorted(set(self.node_sets) | set(self.surfaces))


_NODES_PER_TYPE = {1: 2, 2: 3, 4: 4, 15: 1}


class _Lines:
    """Line iterator that remembers line numbers for messages."""

    def __init__(self, path, text):
        self.path = path
        self.lines = text.splitlines()
        self.i = 0

    def next(self):
        while self.i < len(self.lines):
            self.i += 1
            s = self.lines[self.i - 1].strip()
            if s:
                return s
        raise self.error("unexpected end of file")

    def error(self, what):
        return MshError(f"{self.path}:{self.i}: {what}")

    def nums(self, conv=int):
        s = self.next()
        try:
            return [conv(x) for x in s.split()]
        except ValueError:
            raise self.error(f"expected numbers, got '{s}'") from None

    def expect(self, tag):
        s = self.next()
        if s != tag:
            raise self.error(f"expected {tag}, got '{s}'")


def read_msh(path):
    """Reads a Gmsh ASCII 2.2 or 4.1 file into a :class:`Mesh`."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise MshError(f"{path}: cannot read the mesh: {e}") from e
    except UnicodeDecodeError:
        raise MshError(f"{path}: not an ASCII .msh file (binary .msh is not supported)") from None
    L = _Lines(path, text)
    version = None
    names = {}  # (dim, tag) -> name
    entities = {}  # (dim, entity tag) -> list of physical tags (4.1)
    node_tags, coords, elements = [], [], []  # elements: (tag, type, node tags, [(dim, phys)])
    while L.i < len(L.lines):
        try:
            s = L.next()
        except MshError:
            break
        if s == "$MeshFormat":
            parts = L.next().split()
            version = parts[0]
            if version not in ("2.2", "4.1"):
                raise L.error(f"unsupported .msh version {version} (2.2 and 4.1 are read)")
            if len(parts) > 1 and parts[1] != "0":
                raise L.error("binary .msh is not supported; save as ASCII")
            L.expect("$EndMeshFormat")
        elif s == "$PhysicalNames":
            (n,) = L.nums()
            for _ in range(n):
                line = L.next()
                dim, tag, rest = line.split(maxsplit=2)
                names[(int(dim), int(tag))] = rest.strip().strip('"')
            L.expect("$EndPhysicalNames")
        elif s == "$Entities":
            _read_entities(L, entities)
        elif s == "$Nodes":
            if version is None:
                raise L.error("$Nodes before $MeshFormat")
            (_read_nodes22 if version == "2.2" else _read_nodes41)(L, node_tags, coords)
        elif s == "$Elements":
            if version is None:
                raise L.error("$Elements before $MeshFormat")
            if version == "2.2":
                _read_elements22(L, elements)
            else:
                _read_elements41(L, elements, entities)
        elif s.startswith("$"):
            end = "$End" + s[1:]
            while L.next() != end:
                pass
    if version is None:
        raise MshError(f"{path}: no $MeshFormat section: not a Gmsh .msh file")
    return _build(path, node_tags, coords, elements, names)


def _read_entities(L, entities):
    counts = L.nums()
    for dim in range(4):
        for _ in range(counts[dim]):
            v = L.nums(float)
            tag = int(v[0])
            k = 4 if dim == 0 else 7
            nphys = int(v[k])
            entities[(dim, tag)] = [int(x) for x in v[k + 1 : k + 1 + nphys]]
    L.expect("$EndEntities")


def _read_nodes22(L, node_tags, coords):
    (n,) = L.nums()
    for _ in range(n):
        v = L.next().split()
        node_tags.append(int(v[0]))
        coords.append([float(v[1]), float(v[2]), float(v[3])])
    L.expect("$EndNodes")


def _read_nodes41(L, node_tags, coords):
    nblocks, _total, _mn, _mx = L.nums()
    for _ in range(nblocks):
        _dim, _tag, parametric, n = L.nums()
        if parametric:
            raise L.error("parametric nodes are not supported")
        tags = [L.nums()[0] for _ in range(n)]
        for t in tags:
            x = L.nums(float)
            node_tags.append(t)
            coords.append(x[:3])
    L.expect("$EndNodes")


def _read_elements22(L, elements):
    (n,) = L.nums()
    for _ in range(n):
        v = L.nums()
        tag, ty, ntags = v[0], v[1], v[2]
        tags = v[3 : 3 + ntags]
        nodes = v[3 + ntags :]
        if ty in _NODES_PER_TYPE:
            if len(nodes) != _NODES_PER_TYPE[ty]:
                raise L.error(f"element {tag} of type {ty} has {len(nodes)} nodes")
            dim = {1: 1, 2: 2, 4: 3, 15: 0}[ty]
            phys = [(dim, tags[0])] if ntags >= 1 and tags[0] != 0 else []
            elements.append((tag, ty, nodes, phys))
    L.expect("$EndElements")


def _read_elements41(L, elements, entities):
    nblocks, _total, _mn, _mx = L.nums()
    for _ in range(nblocks):
        dim, etag, ty, n = L.nums()
        phys = [(dim, p) for p in entities.get((dim, etag), [])]
        for _ in range(n):
            v = L.nums()
            if ty in _NODES_PER_TYPE:
                if len(v) - 1 != _NODES_PER_TYPE[ty]:
                    raise L.error(f"element {v[0]} of type {ty} has {len(v) - 1} nodes")
                elements.append((v[0], ty, v[1:], phys))
    L.expect("$EndElements")


def _build(path, node_tags, coords, elements, names):
    index = {t: i for i, t in enumerate(node_tags)}
    if len(index) != len(node_tags):
        raise MshError(f"{path}: duplicate node tags in $Nodes")
    X = np.array(coords, dtype=float).reshape(-1, 3)
    tets, tet_ids, sets, surfaces = [], [], {}, {}
    for tag, ty, tags, phys in elements:
        try:
            nodes = [index[t] for t in tags]
        except KeyError as e:
            raise MshError(f"{path}: element {tag} refers to unknown node tag {e.args[0]}") from None
        if ty == 4:
            tets.append(nodes)
            tet_ids.append(tag)
        for dim, p in phys:
            name = names.get((dim, p), f"physical_{dim}_{p}")
            sets.setdefault(name, []).extend(nodes)
            if ty == 2:
                surfaces.setdefault(name, []).append(nodes)
    if not tets:
        raise MshError(f"{path}: no 4-node tetrahedra (element type 4) in the mesh")
    T = np.array(tets, dtype=np.int64)
    # Drop nodes no tet uses; keep file order.
    used = np.zeros(len(X), dtype=bool)
    used[T.ravel()] = True
    new = np.full(len(X), -1, dtype=np.int64)
    new[used] = np.arange(used.sum())
    X = X[used]
    T = new[T]
    # Refuse inverted and degenerate tets, as the Rust FEM does (Gmsh writes positive ones).
    P = X[T]
    vol = np.einsum("ij,ij->i", np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), P[:, 3] - P[:, 0]) / 6.0
    lmax2 = np.max([np.sum((P[:, i] - P[:, j]) ** 2, axis=1) for i in range(4) for j in range(i + 1, 4)], axis=0)
    bad = np.flatnonzero(~(np.abs(vol) > 1e-12 * lmax2 * np.sqrt(lmax2)) | (vol < 0))
    if len(bad):
        k = int(bad[0])
        kind = "inverted" if vol[k] < 0 else "degenerate"
        raise MshError(f"{path}: {len(bad)} tetrahedra are degenerate or inverted; the first is the {kind} element {tet_ids[k]}")
    node_sets = {}
    for name, v in sets.items():
        a = new[np.unique(np.array(v, dtype=np.int64))]
        node_sets[name] = a[a >= 0]
    surf = {}
    for name, tris in surfaces.items():
        a = new[np.array(tris, dtype=np.int64)]
        surf[name] = a[np.all(a >= 0, axis=1)]
    return Mesh(nodes=X, tets=T, node_sets=node_sets, surfaces=surf)
