//! Structured box mesher: an `nx x ny x nz` grid of hexahedra, each split into the six Kuhn
//! tetrahedra around its main diagonal. The Kuhn split is the same in every cell, so shared
//! faces are cut along the same diagonal and the mesh is conforming.

use super::{Mesh, tet_volume};
use crate::error::{FemError, Result};

/// Node index of grid point (i, j, k) in an `(nx+1) x (ny+1) x (nz+1)` lattice (x fastest).
fn node_index(n: [usize; 3], i: usize, j: usize, k: usize) -> u32 {
    (i + (n[0] + 1) * (j + (n[1] + 1) * k)) as u32
}

/// Most hexahedra a generated mesh may have (6 tets each): 2e7 cells are 1.2e8 tets, beyond what
/// an explicit run on one machine can step; more is a typo in `size` or `divisions`, refused
/// before anything is allocated.
pub const MAX_CELLS: f64 = 2e7;

/// Refuses a grid of `n` cells per axis with more than [`MAX_CELLS`] cells.
pub fn check_cells(n: [usize; 3]) -> Result<()> {
    let cells = n.iter().map(|&k| k as f64).product::<f64>();
    if cells > MAX_CELLS {
        return Err(FemError::Config(format!(
            "fem.mesh: {n:?} divisions make {cells:.3e} hexahedra (x 6 tets), more than the {MAX_CELLS:e} a generated mesh may have; check size or divisions"
        )));
    }
    Ok(())
}

/// Divisions per axis so that no element edge along an axis exceeds `size` (m).
pub fn divisions_for_size(min: [f64; 3], max: [f64; 3], size: f64) -> Result<[usize; 3]> {
    if !(size > 0.0) || !size.is_finite() {
        return Err(FemError::Config(format!(
            "element size must be positive, got {size}"
        )));
    }
    let mut n = [0usize; 3];
    for a in 0..3 {
        let l = max[a] - min[a];
        if !(l > 0.0) {
            return Err(FemError::Config(format!(
                "box max must exceed min on every axis (axis {a}: {} .. {})",
                min[a], max[a]
            )));
        }
        let k = ((l / size) - 1e-9).ceil().max(1.0);
        if k > MAX_CELLS {
            return Err(FemError::Config(format!(
                "fem.mesh: element size {size} m makes {k:.3e} divisions along axis {a}; check size"
            )));
        }
        n[a] = k as usize;
    }
    check_cells(n)?;
    Ok(n)
}

/// Meshes the box `[min, max]` with `n` hexahedra per axis, six tets each.
///
/// Named parts (node set and boundary surface of the same name): `xmin`, `xmax`, `ymin`, `ymax`,
/// `zmin`, `zmax` (the six faces of the box).
pub fn box_mesh(min: [f64; 3], max: [f64; 3], n: [usize; 3]) -> Result<Mesh> {
    if n.contains(&0) {
        return Err(FemError::Config(format!(
            "box divisions must be >= 1, got {n:?}"
        )));
    }
    check_cells(n)?;
    let axes = [0, 1, 2].map(|a| {
        (0..=n[a])
            .map(|i| {
                if i == n[a] {
                    max[a]
                } else {
                    min[a] + i as f64 * (max[a] - min[a]) / n[a] as f64
                }
            })
            .collect::<Vec<f64>>()
    });
    grid_mesh([&axes[0], &axes[1], &axes[2]])
}

/// Meshes the tensor-product grid with the given strictly increasing coordinates per axis
/// (m), six Kuhn tets per cell. Parts as for [`box_mesh`].
pub fn grid_mesh(axes: [&[f64]; 3]) -> Result<Mesh> {
    for (a, c) in axes.iter().enumerate() {
        if c.len() < 2 || c.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(FemError::Config(format!(
                "grid axis {a} needs at least 2 strictly increasing coordinates"
            )));
        }
    }
    let n = axes.map(|c| c.len() - 1);
    check_cells(n)?;
    let total = (n[0] + 1) * (n[1] + 1) * (n[2] + 1);
    if total > u32::MAX as usize / 2 {
        return Err(FemError::Config(format!(
            "grid mesh with {n:?} cells is too large"
        )));
    }
    let mut nodes = Vec::with_capacity(total);
    for &z in axes[2] {
        for &y in axes[1] {
            for &x in axes[0] {
                nodes.push([x, y, z]);
            }
        }
    }
    // Kuhn simplices: paths from corner (0,0,0) to (1,1,1) along the axes in each of the six orders.
    const PERMS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut tets = Vec::with_capacity(6 * n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                for p in PERMS {
                    let mut c = [i, j, k];
                    let mut t = [node_index(n, c[0], c[1], c[2]); 4];
                    for (s, &axis) in p.iter().enumerate() {
                        c[axis] += 1;
                        t[s + 1] = node_index(n, c[0], c[1], c[2]);
                    }
                    let q = t.map(|v| nodes[v as usize]);
                    if tet_volume(q[0], q[1], q[2], q[3]) < 0.0 {
                        t.swap(2, 3);
                    }
                    tets.push(t);
                }
            }
        }
    }
    let tet_ids = (1..=tets.len() as u64).collect();
    let mut mesh = Mesh {
        nodes,
        tets,
        tet_ids,
        ..Default::default()
    };
    let boundary = mesh.boundary_faces();
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        let c = axes[a];
        let tol = 1e-9
            * c.windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
        let (lo, hi) = (c[0], c[c.len() - 1]);
        mesh.add_part_where(&format!("{axis}min"), &boundary, |p| {
            (p[a] - lo).abs() <= tol
        });
        mesh.add_part_where(&format!("{axis}max"), &boundary, |p| {
            (p[a] - hi).abs() <= tol
        });
    }
    Ok(mesh)
}
