//! Writers of Gmsh ASCII 2.2 and 4.1 files: the mesh of a generator (box, sleeper) for another FEM
//! code, e.g. the OOFEM participant, so that both solve the same nodes and elements.
//!
//! Nodes are written in mesh order with tags 1..N (every node belongs to a tetrahedron, so a reader
//! that drops unused nodes and renumbers in file order gets the same numbering). Each named surface
//! becomes a physical surface of its triangles; a named node set without a surface of the same name
//! becomes a physical point group (one point element per node); the tetrahedra form the physical
//! volume "volume". Physical tags: the surfaces 1.., the point groups after them, the volume last.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{FemError, Result};
use crate::mesh::Mesh;

/// The node sets written as physical point groups: those without a surface of the same name.
fn point_groups(mesh: &Mesh) -> Vec<(&String, &Vec<u32>)> {
    mesh.node_sets
        .iter()
        .filter(|(name, _)| !mesh.surfaces.contains_key(*name))
        .collect()
}

/// The `$PhysicalNames` section (the same in 2.2 and 4.1); returns the volume's physical tag.
fn physical_names(s: &mut String, mesh: &Mesh, points: &[(&String, &Vec<u32>)]) -> usize {
    let volume_tag = mesh.surfaces.len() + points.len() + 1;
    let _ = writeln!(s, "$PhysicalNames\n{volume_tag}");
    for (k, name) in mesh.surfaces.keys().enumerate() {
        let _ = writeln!(s, "2 {} \"{name}\"", k + 1);
    }
    for (k, (name, _)) in points.iter().enumerate() {
        let _ = writeln!(s, "0 {} \"{name}\"", mesh.surfaces.len() + k + 1);
    }
    let _ = writeln!(s, "3 {volume_tag} \"volume\"\n$EndPhysicalNames");
    volume_tag
}

/// The mesh as the text of a Gmsh 2.2 ASCII file.
pub fn msh22_text(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(64 * (mesh.nodes.len() + mesh.tets.len()));
    s.push_str("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    let points = point_groups(mesh);
    let volume_tag = physical_names(&mut s, mesh, &points);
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

/// Bounding box `min max` (6 numbers) of the nodes `nodes` of the mesh, for a `$Entities` line.
fn bounding_box(mesh: &Mesh, nodes: impl Iterator<Item = u32>) -> String {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for i in nodes {
        let p = mesh.nodes[i as usize];
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    if lo[0] > hi[0] {
        // No node (an empty surface): a degenerate box at the origin.
        (lo, hi) = ([0.0; 3], [0.0; 3]);
    }
    format!(
        "{:e} {:e} {:e} {:e} {:e} {:e}",
        lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
    )
}

/// The mesh as the text of a Gmsh 4.1 ASCII file, with the same physical groups and tags as
/// [`msh22_text`]. Entities: one surface per named surface (tags 1..), one point per node of a
/// point group (tags 1.., group after group), one volume (tag 1) that holds all nodes.
pub fn msh41_text(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(64 * (mesh.nodes.len() + mesh.tets.len()));
    s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    let points = point_groups(mesh);
    let volume_tag = physical_names(&mut s, mesh, &points);
    let n_points: usize = points.iter().map(|(_, n)| n.len()).sum();
    let _ = writeln!(s, "$Entities\n{n_points} 0 {} 1", mesh.surfaces.len());
    let mut point_tag = 0;
    for (k, (_, nodes)) in points.iter().enumerate() {
        let tag = mesh.surfaces.len() + k + 1;
        for &n in nodes.iter() {
            point_tag += 1;
            let p = mesh.nodes[n as usize];
            let _ = writeln!(s, "{point_tag} {:e} {:e} {:e} 1 {tag}", p[0], p[1], p[2]);
        }
    }
    for (k, tris) in mesh.surfaces.values().enumerate() {
        let bbox = bounding_box(mesh, tris.iter().flatten().copied());
        let _ = writeln!(s, "{} {bbox} 1 {} 0", k + 1, k + 1);
    }
    let bbox = bounding_box(mesh, 0..mesh.nodes.len() as u32);
    let _ = writeln!(s, "1 {bbox} 1 {volume_tag} 0\n$EndEntities");
    let n = mesh.nodes.len();
    let _ = writeln!(s, "$Nodes\n1 {n} 1 {n}\n3 1 0 {n}");
    for i in 0..n {
        let _ = writeln!(s, "{}", i + 1);
    }
    for p in &mesh.nodes {
        // `{:e}` of an f64 is its shortest round-trip form: the reader gets the same bits.
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    s.push_str("$EndNodes\n");
    let n_elements =
        mesh.surfaces.values().map(Vec::len).sum::<usize>() + n_points + mesh.tets.len();
    let n_blocks = mesh.surfaces.len() + n_points + 1;
    let _ = writeln!(s, "$Elements\n{n_blocks} {n_elements} 1 {n_elements}");
    let mut id = 0;
    for (k, tris) in mesh.surfaces.values().enumerate() {
        let _ = writeln!(s, "2 {} 2 {}", k + 1, tris.len());
        for t in tris {
            id += 1;
            let _ = writeln!(s, "{id} {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
    }
    let mut point_tag = 0;
    for (_, nodes) in &points {
        for n in nodes.iter() {
            point_tag += 1;
            id += 1;
            let _ = writeln!(s, "0 {point_tag} 15 1\n{id} {}", n + 1);
        }
    }
    let _ = writeln!(s, "3 1 4 {}", mesh.tets.len());
    for t in &mesh.tets {
        id += 1;
        let _ = writeln!(
            s,
            "{id} {} {} {} {}",
            t[0] + 1,
            t[1] + 1,
            t[2] + 1,
            t[3] + 1
        );
    }
    s.push_str("$EndElements\n");
    s
}

/// Writes the mesh as a Gmsh 4.1 ASCII file (atomically: a reader never sees half a file).
pub fn write_msh41(mesh: &Mesh, path: &Path) -> Result<()> {
    cosim_io::write_atomic(path, msh41_text(mesh).as_bytes()).map_err(|source| FemError::Io {
        path: path.into(),
        source,
    })
}
