"""Writes the OOFEM input file of the model: an explicit ``NlDEIDynamic`` problem with ``LTRSpace``
linear tetrahedra of an ``IsoLE`` material, zero-displacement boundary conditions on the fixed
dofs, and one ``NodalLoad`` per loaded (node, dof) whose load-time function is a placeholder
``ConstantFunction`` that the solver replaces by a Python function after loading (forces cannot
be set through the bindings otherwise; see the OOFEM notes).

Numbering (1-based, as OOFEM wants): node k+1 is mesh node k, element e+1 is tet e. Function 1 is
the constant 1 of the boundary conditions; the force of loaded dof j (0-based, flat over the
loaded nodes' x, y, z) is NodalLoad ``n_bc + 1 + j`` with function ``2 + j``.
Units: SI (m, kg, s, N, Pa).
"""

import numpy as np


def _f(x):
    """A float as OOFEM reads it (full precision, no numpy repr)."""
    return repr(float(x))


def write_input(path, model, dt, reduct=None):
    """Writes the input file for ``model`` (a :class:`cosim_oofem.model.Model`) with time step
    ``dt`` (s) to ``path``. OOFEM caps dt at reduct * 2/sqrt(max K_ii/M_ii); that estimate is
    never below 2/omega_max, so with reduct 1.0 (the default here) a dt within the
    power-iteration limit is used as given (the solver checks the step it gets anyway). Give
    ``reduct`` < 1 and a large dt to obtain OOFEM's own reduced estimate instead."""
    X, T = model.nodes, model.tets
    n, ne = len(X), len(T)
    bc_groups = model.fixed_groups()  # list of (components tuple, node array)
    n_bc = len(bc_groups)
    loaded = model.loaded_nodes  # mesh node indices carrying a force function, ascending
    load_of = {int(a): i for i, a in enumerate(loaded)}
    n_loads = 3 * len(loaded)
    fixed_of = {}
    for g, (_comps, nodes) in enumerate(bc_groups):
        for a in nodes.tolist():
            fixed_of[a] = g + 1
    lines = [
        "oofem.out",
        "cosim OOFEM participant: explicit linear elastic tetrahedra",
        f"NlDEIDynamic nsteps 100000000 dumpcoef {_f(model.damping)} deltat {_f(dt)} reduct {_f(1.0 if reduct is None else reduct)} nmodules 0",
        "domain 3d",
        "OutputManager",
        f"ndofman {n} nelem {ne} ncrosssect 1 nmat 1 nbc {n_bc + n_loads} nic 0 nltf {1 + n_loads} nset {1 + n_bc}",
    ]
    for a in range(n):
        x, y, z = X[a]
        s = f"node {a + 1} coords 3 {_f(x)} {_f(y)} {_f(z)}"
        i = load_of.get(a)
        if i is not None:
            k = n_bc + 1 + 3 * i
            s += f" load 3 {k} {k + 1} {k + 2}"
        lines.append(s)
    for e in range(ne):
        a, b, c, d = (T[e] + 1).tolist()
        lines.append(f"LTRSpace {e + 1} nodes 4 {a} {b} {c} {d}")
    lines.append("SimpleCS 1 material 1 set 1")
    lines.append(f"IsoLE 1 d {_f(model.density)} E {_f(model.young)} n {_f(model.poisson)} tAlpha 0.0")
    for g, (comps, _nodes) in enumerate(bc_groups):
        dofs = " ".join(str(c + 1) for c in comps)
        zeros = " ".join("0.0" for _ in comps)
        lines.append(
            f"BoundaryCondition {g + 1} loadTimeFunction 1 dofs {len(comps)} {dofs} values {len(comps)} {zeros} set {g + 2}"
        )
    for j in range(n_loads):
        lines.append(f"NodalLoad {n_bc + 1 + j} loadTimeFunction {2 + j} dofs 1 {j % 3 + 1} components 1 1.0")
    lines.append("ConstantFunction 1 f(t) 1.0")
    for j in range(n_loads):
        lines.append(f"ConstantFunction {2 + j} f(t) 0.0")
    lines.append(f"Set 1 elementranges {{(1 {ne})}}")
    for g, (_comps, nodes) in enumerate(bc_groups):
        ids = " ".join(str(a + 1) for a in nodes.tolist())
        lines.append(f"Set {g + 2} nodes {len(nodes)} {ids}")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    return n_bc
