//! Conforming split of arbitrary (star-shaped) hexahedra into tetrahedra.
//!
//! Every quad face gets a centre node shared by the two hexes that use it, every hex a body
//! centre; each face is cut into four triangles around its centre, each triangle joined to the
//! body centre. Neighbours therefore always agree on the face split, whatever the local node
//! order, at the price of 24 tets per hex.

use std::collections::HashMap;

use super::{Mesh, tet_volume};

/// Hexahedron as bottom quad (0..4) and top quad (4..8), each top node above its bottom node.
pub type Hex = [u32; 8];

const FACES: [[usize; 4]; 6] = [
    [0, 1, 2, 3],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [2, 3, 7, 6],
    [3, 0, 4, 7],
];

/// Splits `hexes` over `nodes` into 24 tets each (positively oriented); adds face and body
/// centre nodes after the given ones.
pub fn hexes_to_tets(nodes: &[[f64; 3]], hexes: &[Hex]) -> Mesh {
    let mut pts = nodes.to_vec();
    let mut face_centre: HashMap<[u32; 4], u32> = HashMap::new();
    let mut tets = Vec::with_capacity(24 * hexes.len());
    let mean = |pts: &[[f64; 3]], ids: &[u32]| -> [f64; 3] {
        let mut c = [0.0; 3];
        for &i in ids {
            for k in 0..3 {
                c[k] += pts[i as usize][k] / ids.len() as f64;
            }
        }
        c
    };
    for h in hexes {
        let centre = pts.len() as u32;
        let c = mean(&pts, h);
        pts.push(c);
        for f in FACES {
            let q = f.map(|k| h[k]);
            let mut key = q;
            key.sort_unstable();
            let fc = *face_centre.entry(key).or_insert_with(|| {
                let c = mean(&pts, &q);
                pts.push(c);
                (pts.len() - 1) as u32
            });
            for e in 0..4 {
                let mut t = [q[e], q[(e + 1) % 4], fc, centre];
                let p = t.map(|i| pts[i as usize]);
                if tet_volume(p[0], p[1], p[2], p[3]) < 0.0 {
                    t.swap(0, 1);
                }
                tets.push(t);
            }
        }
    }
    Mesh {
        nodes: pts,
        tet_ids: (1..=tets.len() as u64).collect(),
        tets,
        ..Default::default()
    }
}
