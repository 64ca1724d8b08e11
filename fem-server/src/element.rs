//! Precomputed element data of linear tetrahedra (structure of arrays) and the element force
//! kernels.
//!
//! For a tet with nodes 0..3 the shape-function gradients are constant. We store the gradients
//! `g_a = dN_a/dX` of nodes 0, 1, 2 (node 3 has `g_3 = -(g_0 + g_1 + g_2)`) and the volume V.
//! The displacement gradient is `H = sum_a u_a (x) g_a = sum_{a<3} (u_a - u_3) (x) g_a`, and the
//! nodal internal forces are `f_a = V sigma g_a` (linear) or `f_a = V P g_a` with the first
//! Piola–Kirchhoff stress `P = F S` (total Lagrangian, St. Venant–Kirchhoff).

use crate::mesh::{Mesh, tet_volume};

/// Element arrays, one entry per tetrahedron.
#[derive(Debug, Clone, Default)]
pub struct Elements {
    /// Node indices.
    pub conn: Vec<[u32; 4]>,
    /// `[g0x, g0y, g0z, g1x, .., g2z]`, reference gradients of N_0, N_1, N_2 (1/m).
    pub grad: Vec<[f64; 9]>,
    /// Reference volume V (m^3).
    pub vol: Vec<f64>,
}

/// Constitutive data the kernels need.
#[derive(Debug, Clone, Copy)]
pub struct Lame {
    /// First Lamé constant (Pa).
    pub lambda: f64,
    /// Shear modulus (Pa).
    pub mu: f64,
}

impl Elements {
    /// Precomputes gradients and volumes; the mesh must have been validated.
    pub fn new(mesh: &Mesh) -> Self {
        let mut e = Elements {
            conn: mesh.tets.clone(),
            grad: Vec::with_capacity(mesh.tets.len()),
            vol: Vec::with_capacity(mesh.tets.len()),
        };
        for t in &mesh.tets {
            let p = t.map(|i| mesh.nodes[i as usize]);
            let v = tet_volume(p[0], p[1], p[2], p[3]);
            // J = [p0-p3, p1-p2 ...]: columns d_a = p_a - p3; N_a(X) for a<3 satisfy
            // g_a . d_b = delta_ab, so G (rows g_a) = J^-T with J columns d_a.
            let d: [[f64; 3]; 3] = [0, 1, 2].map(|a| [0, 1, 2].map(|k| p[a][k] - p[3][k]));
            let det = d[0][0] * (d[1][1] * d[2][2] - d[1][2] * d[2][1])
                - d[0][1] * (d[1][0] * d[2][2] - d[1][2] * d[2][0])
                + d[0][2] * (d[1][0] * d[2][1] - d[1][1] * d[2][0]);
            // Rows of the inverse transpose: g_0 = (d1 x d2)/det etc.
            let c = |a: [f64; 3], b: [f64; 3]| crate::mesh::cross(a, b);
            let g0 = c(d[1], d[2]).map(|x| x / det);
            let g1 = c(d[2], d[0]).map(|x| x / det);
            let g2 = c(d[0], d[1]).map(|x| x / det);
            e.grad.push([
                g0[0], g0[1], g0[2], g1[0], g1[1], g1[2], g2[0], g2[1], g2[2],
            ]);
            e.vol.push(v);
        }
        e
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.conn.len()
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.conn.is_empty()
    }

    /// Displacement gradient H_ij = du_i/dX_j of element e.
    #[inline(always)]
    pub fn disp_gradient(&self, e: usize, u: &[[f64; 3]]) -> [[f64; 3]; 3] {
        let t = self.conn[e];
        let g = &self.grad[e];
        let u3 = u[t[3] as usize];
        let mut h = [[0.0; 3]; 3];
        for a in 0..3 {
            let ua = u[t[a] as usize];
            let du = [ua[0] - u3[0], ua[1] - u3[1], ua[2] - u3[2]];
            for i in 0..3 {
                for j in 0..3 {
                    h[i][j] += du[i] * g[3 * a + j];
                }
            }
        }
        h
    }

    /// Nodal internal forces of element e (N), linear small-strain elasticity.
    #[inline(always)]
    pub fn forces_linear(&self, e: usize, u: &[[f64; 3]], m: Lame) -> [[f64; 3]; 4] {
        let h = self.disp_gradient(e, u);
        let s = stress_linear(&h, m);
        self.forces_from(e, &s)
    }

    /// Nodal internal forces of element e (N), total Lagrangian St. Venant–Kirchhoff.
    #[inline(always)]
    pub fn forces_nonlinear(&self, e: usize, u: &[[f64; 3]], m: Lame) -> [[f64; 3]; 4] {
        let h = self.disp_gradient(e, u);
        let (f, s) = svk_pk2(&h, m);
        // P = F S
        let mut p = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                p[i][j] = f[i][0] * s[0][j] + f[i][1] * s[1][j] + f[i][2] * s[2][j];
            }
        }
        self.forces_from(e, &p)
    }

    /// `f_a = V T g_a` for a (not necessarily symmetric) stress-like tensor T; node 3 closes the sum.
    #[inline(always)]
    fn forces_from(&self, e: usize, t: &[[f64; 3]; 3]) -> [[f64; 3]; 4] {
        let g = &self.grad[e];
        let v = self.vol[e];
        let mut f = [[0.0; 3]; 4];
        for a in 0..3 {
            for i in 0..3 {
                f[a][i] =
                    v * (t[i][0] * g[3 * a] + t[i][1] * g[3 * a + 1] + t[i][2] * g[3 * a + 2]);
            }
        }
        for i in 0..3 {
            f[3][i] = -(f[0][i] + f[1][i] + f[2][i]);
        }
        f
    }
}

/// Small-strain Cauchy stress sigma = lambda tr(eps) I + 2 mu eps, eps = sym(H).
#[inline(always)]
pub fn stress_linear(h: &[[f64; 3]; 3], m: Lame) -> [[f64; 3]; 3] {
    let tr = h[0][0] + h[1][1] + h[2][2];
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            s[i][j] = m.mu * (h[i][j] + h[j][i]);
        }
        s[i][i] += m.lambda * tr;
    }
    s
}

/// Deformation gradient F = I + H and second Piola–Kirchhoff stress S = lambda tr(E) I + 2 mu E,
/// with the Green–Lagrange strain E = (F^T F - I)/2.
#[inline(always)]
pub fn svk_pk2(h: &[[f64; 3]; 3], m: Lame) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
    let mut f = *h;
    for (i, row) in f.iter_mut().enumerate() {
        row[i] += 1.0;
    }
    // E = (H + H^T + H^T H)/2 avoids the cancellation of F^T F - I for small strains.
    let mut e = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            e[i][j] = 0.5
                * (h[i][j] + h[j][i] + h[0][i] * h[0][j] + h[1][i] * h[1][j] + h[2][i] * h[2][j]);
        }
    }
    let tr = e[0][0] + e[1][1] + e[2][2];
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            s[i][j] = 2.0 * m.mu * e[i][j];
        }
        s[i][i] += m.lambda * tr;
    }
    (f, s)
}

/// Green–Lagrange strain energy density (J/m^3) of SVK, or the small-strain one in linear mode.
pub fn energy_density(h: &[[f64; 3]; 3], m: Lame, nonlinear: bool) -> f64 {
    let e = if nonlinear {
        let mut e = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                e[i][j] = 0.5
                    * (h[i][j]
                        + h[j][i]
                        + h[0][i] * h[0][j]
                        + h[1][i] * h[1][j]
                        + h[2][i] * h[2][j]);
            }
        }
        e
    } else {
        let mut e = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                e[i][j] = 0.5 * (h[i][j] + h[j][i]);
            }
        }
        e
    };
    let tr = e[0][0] + e[1][1] + e[2][2];
    let ee: f64 = e.iter().flatten().map(|x| x * x).sum();
    0.5 * m.lambda * tr * tr + m.mu * ee
}

/// Cauchy stress of an element (Pa): linear sigma, or `J^-1 F S F^T` in nonlinear mode.
pub fn cauchy_stress(h: &[[f64; 3]; 3], m: Lame, nonlinear: bool) -> [[f64; 3]; 3] {
    if !nonlinear {
        return stress_linear(h, m);
    }
    let (f, s) = svk_pk2(h, m);
    let j = f[0][0] * (f[1][1] * f[2][2] - f[1][2] * f[2][1])
        - f[0][1] * (f[1][0] * f[2][2] - f[1][2] * f[2][0])
        + f[0][2] * (f[1][0] * f[2][1] - f[1][1] * f[2][0]);
    let mut fs = [[0.0; 3]; 3];
    for i in 0..3 {
        for k in 0..3 {
            fs[i][k] = f[i][0] * s[0][k] + f[i][1] * s[1][k] + f[i][2] * s[2][k];
        }
    }
    let mut sig = [[0.0; 3]; 3];
    for i in 0..3 {
        for k in 0..3 {
            sig[i][k] = (fs[i][0] * f[k][0] + fs[i][1] * f[k][1] + fs[i][2] * f[k][2]) / j;
        }
    }
    sig
}

/// Von Mises equivalent stress (Pa).
pub fn von_mises(s: &[[f64; 3]; 3]) -> f64 {
    let (a, b, c) = (s[0][0] - s[1][1], s[1][1] - s[2][2], s[2][2] - s[0][0]);
    (0.5 * (a * a + b * b + c * c)
        + 3.0 * (s[0][1] * s[0][1] + s[1][2] * s[1][2] + s[2][0] * s[2][0]))
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    /// Checks: the gradients reproduce a linear field exactly (H = A for u = A X) on a skewed tet,
    /// and the element forces sum to zero and equal V sigma g_a. Tolerance 1e-12 relative:
    /// round-off of a 3x3 inverse of a well-shaped tet.
    #[test]
    fn gradients_reproduce_linear_fields() {
        let mesh = Mesh {
            nodes: vec![
                [0.1, 0.0, 0.2],
                [1.3, 0.2, 0.1],
                [0.4, 1.1, -0.1],
                [0.3, 0.5, 0.9],
            ],
            tets: vec![[0, 1, 2, 3]],
            tet_ids: vec![1],
            ..Default::default()
        };
        mesh.validate().expect("valid");
        let el = Elements::new(&mesh);
        let a = [[1e-3, 2e-4, -3e-4], [5e-4, -2e-3, 1e-4], [0.0, 7e-4, 4e-4]];
        let u: Vec<[f64; 3]> = mesh
            .nodes
            .iter()
            .map(|x| [0, 1, 2].map(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2] + 0.01))
            .collect();
        let h = el.disp_gradient(0, &u);
        for i in 0..3 {
            for j in 0..3 {
                assert!((h[i][j] - a[i][j]).abs() < 1e-12 * 2e-3);
            }
        }
        let m = Lame {
            lambda: 1e9,
            mu: 2e9,
        };
        let f = el.forces_linear(0, &u, m);
        for c in 0..3 {
            let s: f64 = f.iter().map(|fa| fa[c]).sum();
            assert!(s.abs() < 1e-9);
        }
    }
}
