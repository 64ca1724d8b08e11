//! Helpers shared by the integration tests.
#![allow(dead_code)]

use fem::config::{FemConfig, Scenario};
use fem::mesh::hexsplit::hexes_to_tets;
use fem::{Mesh, Model};

/// Parses a scenario text and returns its `[fem]` table.
pub fn fem_config(text: &str) -> FemConfig {
    Scenario::parse(text)
        .expect("test scenario parses")
        .fem
        .expect("test scenario has [fem]")
}

/// Model from a scenario text (mesh from the config).
pub fn model(text: &str) -> Model {
    Model::from_config(&fem_config(text), std::path::Path::new(".")).expect("model builds")
}

/// Model on a given mesh with the rest of the config from the text.
pub fn model_on(mesh: Mesh, text: &str) -> Model {
    Model::new(mesh, &fem_config(text)).expect("model builds")
}

/// Runs `f` on a local rayon pool of `threads` threads.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
        .install(f)
}

/// The unit cube cut into 7 distorted hexahedra (the inner one spanned by the 8 interior nodes of
/// MacNeal & Harder), each split into 24 tets.
pub fn patch_mesh() -> fem::Mesh {
    let outer = [
        [0., 0., 0.],
        [1., 0., 0.],
        [1., 1., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
        [1., 0., 1.],
        [1., 1., 1.],
        [0., 1., 1.],
    ];
    let inner = [
        [0.249, 0.342, 0.192],
        [0.826, 0.288, 0.288],
        [0.850, 0.649, 0.263],
        [0.273, 0.750, 0.230],
        [0.320, 0.186, 0.643],
        [0.677, 0.305, 0.683],
        [0.788, 0.693, 0.644],
        [0.165, 0.745, 0.702],
    ];
    let mut nodes: Vec<[f64; 3]> = outer.to_vec();
    nodes.extend(inner);
    let i = |k: u32| k + 8;
    let faces: [[u32; 4]; 6] = [
        [0, 1, 2, 3],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    let mut hexes = vec![[i(0), i(1), i(2), i(3), i(4), i(5), i(6), i(7)]];
    for f in faces {
        hexes.push([f[0], f[1], f[2], f[3], i(f[0]), i(f[1]), i(f[2]), i(f[3])]);
    }
    let mut mesh = hexes_to_tets(&nodes, &hexes);
    let boundary = mesh.boundary_faces();
    mesh.add_part_where("outer", &boundary, |p| {
        p.iter()
            .any(|&c| c.abs() < 1e-12 || (c - 1.0).abs() < 1e-12)
    });
    mesh
}

/// Volume enclosed by triangles (divergence theorem: sum over faces of (c . n) A / 3, with c the
/// face centroid and n A = ((v1 - v0) x (v2 - v0)) / 2 the area vector). Exact for flat faces, so
/// it equals the body's volume to round-off only if every face is oriented outward.
pub fn enclosed_volume(coords: &[[f64; 3]], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| coords[i as usize]);
            let e1 = [0, 1, 2].map(|k| p[1][k] - p[0][k]);
            let e2 = [0, 1, 2].map(|k| p[2][k] - p[0][k]);
            let n = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let c = [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0);
            (c[0] * n[0] + c[1] * n[1] + c[2] * n[2]) / 6.0
        })
        .sum()
}
