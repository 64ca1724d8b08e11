//! Least-squares plane of a set of segments (the visible edges of an intersection polyhedron).
//!
//! Each segment p→q of length L is a continuous line of uniform weight: its second moment about the origin is
//! L·(p pᵀ/3 + q qᵀ/3 + (p qᵀ + q pᵀ)/6). With c = Σ L (p+q)/2 / Σ L the covariance is
//! C = Σ(…) − (Σ L) c cᵀ, and the plane normal is the eigenvector of C's smallest eigenvalue.

use nalgebra::{Matrix3, Vector3};

/// Accumulates segments for the least-squares plane fit. Coordinates should be relative to a point near the
/// segments (the contact centroid) to keep the covariance accurate.
#[derive(Default, Clone, Copy, Debug)]
pub struct SegmentFit {
    len: f64,
    first: Vector3<f64>,
    second: Matrix3<f64>,
}

impl SegmentFit {
    /// Adds segment p→q.
    #[inline]
    pub fn add(&mut self, p: Vector3<f64>, q: Vector3<f64>) {
        let l = (q - p).norm();
        if l == 0.0 {
            return;
        }
        self.len += l;
        self.first += (0.5 * l) * (p + q);
        let pq = p * q.transpose();
        self.second +=
            l * ((p * p.transpose() + q * q.transpose()) / 3.0 + (pq + pq.transpose()) / 6.0);
    }

    /// Total length (m).
    pub fn total_length(&self) -> f64 {
        self.len
    }

    /// Unit normal of the best-fit plane, or `None` when the plane is not determined: no segments, or the two
    /// smallest eigenvalues are within `rel_gap` of the largest (collinear or isotropic segment sets).
    pub fn normal(&self, rel_gap: f64) -> Option<Vector3<f64>> {
        if self.len <= 0.0 {
            return None;
        }
        let c = self.first / self.len;
        let cov = self.second - self.len * c * c.transpose();
        smallest_eigenvector(&cov, rel_gap)
    }
}

/// Unit eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix, or `None` if that eigenvalue is not
/// separated from the middle one by more than `rel_gap` times the largest. Eigenvalues in closed form
/// (trigonometric solution of the characteristic cubic); the eigenvector is the largest cross product of two
/// rows of A − λI, which is exact for a simple eigenvalue and needs no iteration.
pub fn smallest_eigenvector(a: &Matrix3<f64>, rel_gap: f64) -> Option<Vector3<f64>> {
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = a.trace() / 3.0;
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if !(p > 0.0) || !p.is_finite() {
        return None;
    }
    let b = (a - Matrix3::identity() * q) / p;
    let r = (0.5 * b.determinant()).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let l_max = q + 2.0 * p * phi.cos();
    let l_min = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l_mid = 3.0 * q - l_max - l_min;
    if !(l_max > 0.0) || l_mid - l_min <= rel_gap * l_max {
        return None;
    }
    let m = a - Matrix3::identity() * l_min;
    let (r0, r1, r2) = (
        m.row(0).transpose(),
        m.row(1).transpose(),
        m.row(2).transpose(),
    );
    let cands = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = cands
        .iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    best.try_normalize(0.0)
}
