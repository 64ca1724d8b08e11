"""Regenerates the Gmsh test meshes (run with a Python that has the `gmsh` package):
    python make_meshes.py
A 0.4 x 0.2 x 0.1 m box, unstructured tets of about 0.05 m, physical groups: volume "body",
surfaces "bottom" (z = 0) and "top" (z = 0.1), point "corner" (origin). Written as ASCII 2.2
and 4.1, and binary 4.1."""
import gmsh

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("box")
v = gmsh.model.occ.addBox(0, 0, 0, 0.4, 0.2, 0.1)
gmsh.model.occ.synchronize()
surfaces = gmsh.model.getBoundary([(3, v)], oriented=False)
bottom, top = [], []
for dim, tag in surfaces:
    z = gmsh.model.occ.getCenterOfMass(dim, tag)[2]
    if abs(z) < 1e-9:
        bottom.append(tag)
    elif abs(z - 0.1) < 1e-9:
        top.append(tag)
gmsh.model.addPhysicalGroup(3, [v], name="body")
gmsh.model.addPhysicalGroup(2, bottom, name="bottom")
gmsh.model.addPhysicalGroup(2, top, name="top")
corner = [t for d, t in gmsh.model.getEntities(0) if max(abs(c) for c in gmsh.model.getValue(0, t, [])) < 1e-9]
gmsh.model.addPhysicalGroup(0, corner, name="corner")
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.05)
gmsh.model.mesh.generate(3)
gmsh.option.setNumber("Mesh.Binary", 0)
for version, name in [(2.2, "box_v22.msh"), (4.1, "box_v41.msh")]:
    gmsh.option.setNumber("Mesh.MshFileVersion", version)
    gmsh.write(name)
gmsh.option.setNumber("Mesh.Binary", 1)
gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
gmsh.write("box_v41_bin.msh")
gmsh.finalize()
