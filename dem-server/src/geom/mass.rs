//! Exact mass properties of a closed polyhedron by tetrahedral decomposition.
//!
//! Each face is fanned into triangles (a, b, c); with the origin o they form signed tetrahedra of volume
//! det/6, det = a·(b×c). The second moment of a tetrahedron with one vertex at the origin is
//! ∫ x xᵀ dV = det/120 · (a aᵀ + b bᵀ + c cᵀ + s sᵀ), s = a + b + c (the canonical simplex formula).
//! Everything is per unit density.

use nalgebra::{Matrix3, Vector3};

/// Volume (m³), centroid (m) and inertia tensor about the centroid (m⁵, per unit density).
#[derive(Clone, Copy, Debug)]
pub struct MassProps {
    pub volume: f64,
    pub centroid: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

/// Mass properties of the polyhedron whose faces are the counter-clockwise (seen from outside) index loops
/// `face_verts[face_start[f]..face_start[f+1]]` into `verts`.
pub fn mass_properties(
    verts: &[Vector3<f64>],
    face_start: &[u32],
    face_verts: &[u32],
) -> MassProps {
    // Shift to a point inside (vertex mean) so that the decomposition does not lose digits far from the origin.
    let n = verts.len().max(1) as f64;
    let shift = verts.iter().fold(Vector3::zeros(), |s, v| s + v) / n;
    let mut vol6 = 0.0;
    let mut first = Vector3::zeros();
    let mut second = Matrix3::zeros();
    for f in 0..face_start.len().saturating_sub(1) {
        let lo = face_start[f] as usize;
        let hi = face_start[f + 1] as usize;
        if hi < lo + 3 {
            continue;
        }
        let a = verts[face_verts[lo] as usize] - shift;
        for k in lo + 1..hi - 1 {
            let b = verts[face_verts[k] as usize] - shift;
            let c = verts[face_verts[k + 1] as usize] - shift;
            let det = a.dot(&b.cross(&c));
            vol6 += det;
            let s = a + b + c;
            first += det * s;
            second += (det / 120.0)
                * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
        }
    }
    let volume = vol6 / 6.0;
    if volume.abs() < f64::MIN_POSITIVE {
        return MassProps {
            volume: 0.0,
            centroid: shift,
            inertia: Matrix3::zeros(),
        };
    }
    let c_local = first / (24.0 * volume);
    // Second moment about the centroid, then inertia I = tr(C)·1 − C.
    let cov = second - volume * c_local * c_local.transpose();
    let inertia = Matrix3::identity() * cov.trace() - cov;
    MassProps {
        volume,
        centroid: c_local + shift,
        inertia,
    }
}
