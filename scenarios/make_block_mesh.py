#!/usr/bin/env python3
# Regenerate with: python3 scenarios/make_block_mesh.py scenarios/drop-on-block-block.msh
# Writes a Gmsh 2.2 ASCII mesh of the 0.2 m block of drop-on-block: 4x4x4 cubes, each split into
# 6 Kuhn tets (positive orientation), physical groups: volume "block", surfaces "zmin", "zmax".
import itertools, sys
L = 0.2; n = 4
def idx(i, j, k): return i + (n + 1) * (j + (n + 1) * k)
nodes = [(L * i / n, L * j / n, L * k / n) for k in range(n + 1) for j in range(n + 1) for i in range(n + 1)]
def vol(t):
    a, b, c, d = (nodes[x] for x in t)
    u = [b[m] - a[m] for m in range(3)]; v = [c[m] - a[m] for m in range(3)]; w = [d[m] - a[m] for m in range(3)]
    return (u[0]*(v[1]*w[2]-v[2]*w[1]) - u[1]*(v[0]*w[2]-v[2]*w[0]) + u[2]*(v[0]*w[1]-v[1]*w[0])) / 6
tets = []
for k in range(n):
    for j in range(n):
        for i in range(n):
            c = [idx(i + (m & 1), j + ((m >> 1) & 1), k + ((m >> 2) & 1)) for m in range(8)]
            for p, q in [(1, 3), (3, 2), (2, 6), (6, 4), (4, 5), (5, 1)]:
                t = [c[0], c[p], c[q], c[7]]
                if vol(t) < 0: t[2], t[3] = t[3], t[2]
                assert vol(t) > 0
                tets.append(t)
def side(z):
    tris = []
    for a, b, c_, d in tets:
        for f in ([a, c_, b], [a, b, d], [b, c_, d], [a, d, c_]):
            if all(abs(nodes[x][2] - z) < 1e-12 for x in f): tris.append(f)
    return tris
zmin, zmax = side(0.0), side(L)
assert len(zmin) == len(zmax) == 2 * n * n
out = ["$MeshFormat", "2.2 0 8", "$EndMeshFormat", "$PhysicalNames", "3",
       '2 2 "zmin"', '2 3 "zmax"', '3 1 "block"', "$EndPhysicalNames", "$Nodes", str(len(nodes))]
out += [f"{i+1} {x!r} {y!r} {z!r}" for i, (x, y, z) in enumerate(nodes)]
out += ["$EndNodes", "$Elements", str(len(tets) + len(zmin) + len(zmax))]
e = 1
for tag, tris in ((2, zmin), (3, zmax)):
    for t in tris:
        out.append(f"{e} 2 2 {tag} {tag} " + " ".join(str(x + 1) for x in t)); e += 1
for t in tets:
    out.append(f"{e} 4 2 1 1 " + " ".join(str(x + 1) for x in t)); e += 1
out.append("$EndElements")
open(sys.argv[1], "w").write("\n".join(out) + "\n")
