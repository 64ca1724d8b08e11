//! Writer of Gmsh ASCII 2.2 files: the mesh of a generator (box, sleeper) for another FEM code, e.g.
//! the OOFEM participant, so that both solve the same nodes and elements.
//!
//! Nodes are written in mesh order with tags 1..N (every node belongs to a tetrahedron, so a reader
//! that drops unused nodes and renumbers in file order gets the same numbering). Each named surface
//! becomes a physical surface of its triangles; a named node set without a surface of the same name
//! becomes a physical point group (one point element per node); the tetrahedra form the physical
//! volume "volume".

use std::fmt::Write as _;
use std::path::Path;

use super::Mesh;
use crate::error::{FemError, Result};

/// The mesh as the text of a Gmsh 2.2 ASCII file.
pub fn msh22_text(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(64 * (mesh.nodes.len() + mesh.tets.len()));
    s.push_str("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    // Physical tags: surfaces 1.., point groups after them, the volume last.
    let points: Vec<(&String, &Vec<u32>)> = mesh
        .node_sets
        .iter()
        .filter(|(name, _)| !mesh.surfaces.contains_key(*name))
        .collect();
    let volume_tag = mesh.surfaces.len() + points.len() + 1;
    let _ = writeln!(s, "$PhysicalNames\n{volume_tag}");
    for (k, name) in mesh.surfaces.keys().enumerate() {
        let _ = writeln!(s, "2 {} \"{name}\"", k + 1);
    }
    for (k, (name, _)) in points.iter().enumerate() {
        let _ = writeln!(s, "0 {} \"{name}\"", mesh.surfaces.len() + k + 1);
    }
    let _ = writeln!(s, "3 {volume_tag} \"volume\"\n$EndPhysicalNames");
    let _ = writeln!(s, "$Nodes\n{}", mesh.nodes.len());
    for (i, p) in mesh.nodes.iter().enumerate() {
        // `{:e}` of an f64 is its shortest round-trip form: the reader gets the same bits.
        let _ = writeln!(s, "{} {:e} {:e} {:e}", i + 1, p[0], p[1], p[2]);
    }
    s.push_str("$EndNodes\n");
    let n_elements = mesh.surfaces.values().map(Vec::len).sum::<usize>()
        + points.iter().map(|(_, n)| n.len()).sum::<usize>()
        + mesh.tets.len();
    let _ = writeln!(s, "$Elements\n{n_elements}");
    let mut id = 0;
    for (k, tris) in mesh.surfaces.values().enumerate() {
        for t in tris {
            id += 1;
            let tag = k + 1;
            let _ = writeln!(
                s,
                "{id} 2 2 {tag} {tag} {} {} {}",
                t[0] + 1,
                t[1] + 1,
                t[2] + 1
            );
        }
    }
    for (k, (_, nodes)) in points.iter().enumerate() {
        let tag = mesh.surfaces.len() + k + 1;
        for n in nodes.iter() {
            id += 1;
            let _ = writeln!(s, "{id} 15 2 {tag} {tag} {}", n + 1);
        }
    }
    for t in &mesh.tets {
        id += 1;
        let _ = writeln!(
            s,
            "{id} 4 2 {volume_tag} {volume_tag} {} {} {} {}",
            t[0] + 1,
            t[1] + 1,
            t[2] + 1,
            t[3] + 1
        );
    }
    s.push_str("$EndElements\n");
    s
}

/// Writes the mesh as a Gmsh 2.2 ASCII file (atomically: a reader never sees half a file).
pub fn write_msh22(mesh: &Mesh, path: &Path) -> Result<()> {
    cosim_io::write_atomic(path, msh22_text(mesh).as_bytes()).map_err(|source| FemError::Io {
        path: path.into(),
        source,
    })
}
