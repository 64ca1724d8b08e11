"""Cost of one OOFEM NlDEIDynamic step on the mesh of the criterion bench `explicit_step`
(unit cube, n^3 hexes split into the same 6 Kuhn tets, bottom face fixed, mass damping).

Usage (not part of the Rust build; OOFEM from PyPI in a venv outside the repo):
    python3.11 -m venv /tmp/oofem-venv && /tmp/oofem-venv/bin/pip install oofem numpy
    /tmp/oofem-venv/bin/python fem-server/benches/oofem_step.py 12 200
Prints (to stderr; OOFEM logs every step on stdout) the mean wall time per step and per tet-step. One thread (the wheel has no OpenMP).
"""
import itertools
import os
import sys
import tempfile
import time

import oofem


def kuhn_box(n):
    idx = lambda i, j, k: i + (n + 1) * (j + (n + 1) * k)
    nodes = [(i / n, j / n, k / n) for k in range(n + 1) for j in range(n + 1) for i in range(n + 1)]
    tets = []
    for k in range(n):
        for j in range(n):
            for i in range(n):
                for perm in itertools.permutations(range(3)):
                    c = [i, j, k]
                    t = [idx(*c)]
                    for ax in perm:
                        c[ax] += 1
                        t.append(idx(*c))
                    p = [nodes[v] for v in t]
                    e1, e2, e3 = ([p[m][q] - p[0][q] for q in range(3)] for m in (1, 2, 3))
                    det = (e1[1] * e2[2] - e1[2] * e2[1]) * e3[0] + (e1[2] * e2[0] - e1[0] * e2[2]) * e3[1] + (e1[0] * e2[1] - e1[1] * e2[0]) * e3[2]
                    if det < 0:
                        t[2], t[3] = t[3], t[2]
                    tets.append(t)
    return nodes, tets


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 12
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    nodes, tets = kuhn_box(n)
    bottom = [i + 1 for i, p in enumerate(nodes) if p[2] == 0.0]
    d = tempfile.mkdtemp()
    inp = os.path.join(d, "bench.in")
    with open(inp, "w") as f:
        f.write(os.path.join(d, "bench.out") + "\n")
        f.write("OOFEM step timing\n")
        f.write("NlDEIDynamic nsteps 100000000 dumpcoef 10.0 deltat 5.0e-7 nmodules 0\n")
        f.write("domain 3d\n")
        f.write("OutputManager tstep_all dofman_all element_all\n")
        f.write(f"ndofman {len(nodes)} nelem {len(tets)} ncrosssect 1 nmat 1 nbc 1 nic 0 nltf 1 nset 2\n")
        for i, p in enumerate(nodes):
            f.write(f"node {i + 1} coords 3 {p[0]!r} {p[1]!r} {p[2]!r}\n")
        for e, t in enumerate(tets):
            f.write(f"ltrspace {e + 1} nodes 4 {t[0] + 1} {t[1] + 1} {t[2] + 1} {t[3] + 1}\n")
        f.write(f"Set 1 elements {len(tets)} " + " ".join(str(e + 1) for e in range(len(tets))) + "\n")
        f.write(f"Set 2 nodes {len(bottom)} " + " ".join(map(str, bottom)) + "\n")
        f.write("SimpleCS 1 material 1 set 1\n")
        f.write("IsoLE 1 d 2500.0 E 37.0e9 n 0.2 tAlpha 0.0\n")
        f.write("BoundaryCondition 1 loadTimeFunction 1 dofs 3 1 2 3 values 3 0.0 0.0 0.0 set 2\n")
        f.write("ConstantFunction 1 f(t) 1.0\n")
    dr = oofem.OOFEMTXTDataReader(inp)
    pb = oofem.InstanciateProblem(dr, oofem.problemMode.processor, 0, None, False)
    pb.checkProblemConsistency()
    pb.init()
    pb.postInitialize()
    pb.initMetaStepAttributes(pb.giveMetaStep(1))

    def step():
        pb.preInitializeNextStep()
        ts = pb.giveNextStep()
        pb.initializeYourself(ts)
        pb.solveYourselfAt(ts)
        pb.updateYourself(ts)

    step()  # OOFEM's step 0: mass matrix and set-up only
    for _ in range(5):
        step()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    dt = (time.perf_counter() - t0) / steps
    print(file=sys.stderr)
    print(f"oofem NlDEIDynamic: {len(tets)} tets, {len(nodes)} nodes: {dt * 1e3:.3f} ms/step, "
          f"{dt / len(tets) * 1e9:.1f} ns per tet-step, {len(tets) / dt:.3e} tet-steps/s", file=sys.stderr)
    sys.stderr.flush()
    os._exit(0)  # avoids the double-ownership crash at interpreter exit (oofem-python.md)


if __name__ == "__main__":
    main()
