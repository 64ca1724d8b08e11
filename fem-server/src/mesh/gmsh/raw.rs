//! The records both readers produce (nodes with their tags, elements with their physical
//! groups) and the [`Mesh`] built from them.

use std::collections::{BTreeMap, HashMap};

use crate::mesh::Mesh;

/// Parse result: errors carry a 1-based line (0 when the position is a byte offset in the message).
pub type PResult<T> = std::result::Result<T, (usize, String)>;

/// One element of interest, before node renumbering.
pub(super) struct RawElement {
    pub(super) ty: i64,
    pub(super) tag: u64,
    pub(super) nodes: Vec<u64>,
    /// Physical groups as (dim, tag).
    pub(super) physicals: Vec<(i64, i64)>,
}

/// Refuses volume elements other than 4-node tets, and a node count that does not fit the type.
pub(super) fn check_count(ty: i64, got: usize, line: usize) -> PResult<()> {
    // Volume elements other than 4-node tets would silently vanish from the body.
    if matches!(
        ty,
        5 | 6 | 7 | 11 | 12 | 13 | 14 | 17 | 18 | 19 | 29 | 30 | 31
    ) {
        return Err((
            line,
            format!(
                "element type {ty} is not a 4-node tetrahedron; mesh with linear tets only (Mesh.ElementOrder = 1, no hexes, prisms or pyramids)"
            ),
        ));
    }
    let want = match ty {
        15 => 1,
        1 => 2,
        2 => 3,
        4 => 4,
        _ => return Ok(()),
    };
    if got == want {
        Ok(())
    } else {
        Err((
            line,
            format!("element of type {ty} needs {want} nodes, found {got}"),
        ))
    }
}

/// The mesh of the parsed nodes and elements: tetrahedra form the body, physical groups become
/// node sets (and surfaces, for triangles); nodes no tetrahedron uses are dropped.
pub(super) fn build_mesh(
    node_tags: &[u64],
    coords: Vec<[f64; 3]>,
    elements: &[RawElement],
    names: &HashMap<(i64, i64), String>,
) -> PResult<Mesh> {
    let index: HashMap<u64, u32> = node_tags
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, i as u32))
        .collect();
    if index.len() != node_tags.len() {
        return Err((0, "duplicate node tags in $Nodes".into()));
    }
    let map = |el: &RawElement| -> PResult<Vec<u32>> {
        el.nodes
            .iter()
            .map(|t| {
                index.get(t).copied().ok_or((
                    0,
                    format!("element {} refers to unknown node tag {t}", el.tag),
                ))
            })
            .collect()
    };
    let mut mesh = Mesh {
        nodes: coords,
        ..Default::default()
    };
    let mut sets: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for el in elements {
        if !matches!(el.ty, 1 | 2 | 4 | 15) {
            continue;
        }
        let nodes = map(el)?;
        if el.ty == 4 {
            mesh.tets.push([nodes[0], nodes[1], nodes[2], nodes[3]]);
            mesh.tet_ids.push(el.tag);
        }
        for &(dim, tag) in &el.physicals {
            let name = names
                .get(&(dim, tag))
                .cloned()
                .unwrap_or_else(|| format!("physical_{dim}_{tag}"));
            sets.entry(name.clone()).or_default().extend(&nodes);
            if el.ty == 2 {
                mesh.surfaces
                    .entry(name)
                    .or_default()
                    .push([nodes[0], nodes[1], nodes[2]]);
            }
        }
    }
    for (name, mut v) in sets {
        v.sort_unstable();
        v.dedup();
        mesh.node_sets.insert(name, v);
    }
    // Drop nodes that no element uses (e.g. geometry points): they would carry zero mass.
    compact_nodes(&mut mesh);
    Ok(mesh)
}

/// Removes nodes not referenced by any tetrahedron and renumbers everything.
fn compact_nodes(mesh: &mut Mesh) {
    let mut new = vec![u32::MAX; mesh.nodes.len()];
    let mut nodes = Vec::new();
    for t in &mesh.tets {
        for &i in t {
            if new[i as usize] == u32::MAX {
                new[i as usize] = nodes.len() as u32;
                nodes.push(mesh.nodes[i as usize]);
            }
        }
    }
    if nodes.len() == mesh.nodes.len() && new.iter().enumerate().all(|(i, &n)| n == i as u32) {
        return;
    }
    // Keep the file's node order where possible: renumber in increasing old index.
    let mut order: Vec<usize> = (0..mesh.nodes.len())
        .filter(|&i| new[i] != u32::MAX)
        .collect();
    order.sort_unstable();
    for (k, &i) in order.iter().enumerate() {
        new[i] = k as u32;
    }
    mesh.nodes = order.iter().map(|&i| mesh.nodes[i]).collect();
    for t in &mut mesh.tets {
        *t = t.map(|i| new[i as usize]);
    }
    for set in mesh.node_sets.values_mut() {
        set.retain(|&i| new[i as usize] != u32::MAX);
        for i in set.iter_mut() {
            *i = new[*i as usize];
        }
    }
    for tris in mesh.surfaces.values_mut() {
        tris.retain(|f| f.iter().all(|&i| new[i as usize] != u32::MAX));
        for f in tris.iter_mut() {
            *f = f.map(|i| new[i as usize]);
        }
    }
}
