//! Convex polyhedron stored in its principal frame (centroid at the origin, inertia diagonal).

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion, Vector3};
use parry3d_f64::math::Point;
use serde::{Deserialize, Serialize};

use super::mass::mass_properties;
use crate::error::{DemError, Result};

/// A convex polyhedron in its principal frame.
///
/// Faces are polygons given as counter-clockwise (seen from outside) loops of vertex indices; face f occupies
/// `face_verts[face_start[f]..face_start[f+1]]`. `face_nbr[k]` is the face across the edge that starts at
/// corner k. Face planes are `normals[f]·x = offsets[f]` with unit outward normals. Lengths in m.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Polyhedron {
    pub vertices: Vec<Vector3<f64>>,
    pub face_start: Vec<u32>,
    pub face_verts: Vec<u32>,
    pub face_nbr: Vec<u32>,
    pub normals: Vec<Vector3<f64>>,
    pub offsets: Vec<f64>,
    /// Volume (m³).
    pub volume: f64,
    /// Principal moments of inertia per unit density (m⁵), ascending.
    pub inertia: Vector3<f64>,
    /// Circumscribed radius about the centroid (m).
    pub radius: f64,
}

/// Where a polyhedron built from global data sits: local (principal) coordinates p map to `rotation * p + centroid`.
#[derive(Clone, Copy, Debug)]
pub struct Placement {
    pub centroid: Vector3<f64>,
    pub rotation: UnitQuaternion<f64>,
}

impl Polyhedron {
    /// Number of faces.
    pub fn n_faces(&self) -> usize {
        self.face_start.len() - 1
    }

    /// Vertex index range of face f in `face_verts`.
    pub fn face_range(&self, f: usize) -> std::ops::Range<usize> {
        self.face_start[f] as usize..self.face_start[f + 1] as usize
    }

    /// Builds the convex hull of `points` (global frame), moves it to its principal frame and returns it with the
    /// placement that maps it back onto the input.
    pub fn from_vertices(points: &[Vector3<f64>]) -> Result<(Polyhedron, Placement)> {
        if points.len() < 4 {
            return Err(DemError::InvalidShape(format!(
                "{} vertices given, at least 4 needed",
                points.len()
            )));
        }
        if points.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(DemError::InvalidShape(
                "a vertex coordinate is not finite".into(),
            ));
        }
        let pts: Vec<Point<f64>> = points.iter().map(|p| Point::from(*p)).collect();
        let (hv, tris) = parry3d_f64::transformation::try_convex_hull(&pts)
            .map_err(|e| DemError::InvalidShape(format!("convex hull failed: {e:?}")))?;
        let verts: Vec<Vector3<f64>> = hv.iter().map(|p| p.coords).collect();
        let (face_start, face_verts) = merge_coplanar(&verts, &tris)?;
        let mp = mass_properties(&verts, &face_start, &face_verts);
        let scale = extent(&verts);
        if mp.volume <= 1e-12 * scale * scale * scale {
            return Err(DemError::InvalidShape(
                "the points are (nearly) coplanar: zero volume".into(),
            ));
        }
        let rot = principal_rotation(&mp.inertia);
        let local: Vec<Vector3<f64>> = verts
            .iter()
            .map(|v| rot.transpose() * (v - mp.centroid))
            .collect();
        let poly = Self::assemble(local, face_start, face_verts)?;
        Ok((
            poly,
            Placement {
                centroid: mp.centroid,
                rotation: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                    rot,
                )),
            },
        ))
    }

    /// Builds the polyhedron {x : nᵢ·x ≤ dᵢ} (global frame); `bound` (m) is a size known to enclose it, used
    /// to detect unbounded input.
    pub fn from_half_spaces(
        planes: &[(Vector3<f64>, f64)],
        bound: f64,
    ) -> Result<(Polyhedron, Placement)> {
        let mut clip = super::clip::ClipPoly::default();
        clip.load_box(bound);
        for (k, (n, d)) in planes.iter().enumerate() {
            let len = n.norm();
            if !(len > 0.0 && len.is_finite() && d.is_finite()) {
                return Err(DemError::InvalidShape(format!(
                    "half-space {k}: zero or non-finite normal"
                )));
            }
            let res = clip.clip(
                &(n / len),
                d / len,
                super::clip::label_b(k as u32),
                1e-12 * bound,
            );
            if res == super::clip::ClipOutcome::Empty {
                return Err(DemError::InvalidShape(
                    "the half-spaces have an empty intersection".into(),
                ));
            }
        }
        let pts = clip.used_vertices();
        if pts.iter().any(|p| p.amax() >= bound * (1.0 - 1e-9)) {
            return Err(DemError::InvalidShape(format!(
                "the half-spaces are not bounded within ±{bound} m"
            )));
        }
        Self::from_vertices(&pts)
    }

    /// Builds the derived data (planes, neighbours, mass properties) from local vertices that are already in the
    /// principal frame.
    fn assemble(
        vertices: Vec<Vector3<f64>>,
        face_start: Vec<u32>,
        face_verts: Vec<u32>,
    ) -> Result<Polyhedron> {
        let nf = face_start.len() - 1;
        let mut normals = Vec::with_capacity(nf);
        let mut offsets = Vec::with_capacity(nf);
        for f in 0..nf {
            let r = face_start[f] as usize..face_start[f + 1] as usize;
            let loop_ = &face_verts[r];
            let mut area = Vector3::zeros();
            let a = vertices[loop_[0] as usize];
            for k in 1..loop_.len() - 1 {
                area +=
                    (vertices[loop_[k] as usize] - a).cross(&(vertices[loop_[k + 1] as usize] - a));
            }
            let n = area.normalize();
            let d = loop_
                .iter()
                .map(|&i| n.dot(&vertices[i as usize]))
                .sum::<f64>()
                / loop_.len() as f64;
            normals.push(n);
            offsets.push(d);
        }
        let face_nbr = neighbours(&face_start, &face_verts)?;
        let mp = mass_properties(&vertices, &face_start, &face_verts);
        let inertia = Vector3::new(mp.inertia[(0, 0)], mp.inertia[(1, 1)], mp.inertia[(2, 2)]);
        let radius = vertices.iter().map(|v| v.norm()).fold(0.0, f64::max);
        Ok(Polyhedron {
            vertices,
            face_start,
            face_verts,
            face_nbr,
            normals,
            offsets,
            volume: mp.volume,
            inertia,
            radius,
        })
    }

    /// Same shape scaled by `s` about its centroid (principal axes unchanged).
    pub fn scaled(&self, s: f64) -> Polyhedron {
        let mut p = self.clone();
        p.vertices.iter_mut().for_each(|v| *v *= s);
        p.offsets.iter_mut().for_each(|d| *d *= s);
        p.volume *= s * s * s;
        p.inertia *= s.powi(5);
        p.radius *= s;
        p
    }

    /// Extents (m) along the local (principal) axes.
    pub fn local_extents(&self) -> Vector3<f64> {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        hi - lo
    }

    /// Area of face f (m²).
    pub fn face_area(&self, f: usize) -> f64 {
        let l = &self.face_verts[self.face_range(f)];
        let a = self.vertices[l[0] as usize];
        let mut s = Vector3::zeros();
        for k in 1..l.len() - 1 {
            s += (self.vertices[l[k] as usize] - a).cross(&(self.vertices[l[k + 1] as usize] - a));
        }
        0.5 * s.norm()
    }
}

fn extent(verts: &[Vector3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for v in verts {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    (hi - lo).amax()
}

/// Rotation whose columns are the principal axes (ascending moments), right-handed, with deterministic signs:
/// the largest-magnitude component of the first two columns is positive, the third is their cross product.
pub fn principal_rotation(inertia: &Matrix3<f64>) -> Matrix3<f64> {
    let off = inertia[(0, 1)].abs() + inertia[(0, 2)].abs() + inertia[(1, 2)].abs();
    if off <= 1e-14 * inertia.trace().abs() {
        // Already diagonal: order the axes by moment with a permutation (keeps exact values for symmetric bodies).
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| inertia[(a, a)].total_cmp(&inertia[(b, b)]));
        let mut m = Matrix3::zeros();
        m[(idx[0], 0)] = 1.0;
        m[(idx[1], 1)] = 1.0;
        let c2 = m.column(0).cross(&m.column(1));
        m.set_column(2, &c2);
        return m;
    }
    let eig = SymmetricEigen::new(*inertia);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut m = Matrix3::zeros();
    for (c, &i) in idx.iter().take(2).enumerate() {
        let mut col: Vector3<f64> = eig.eigenvectors.column(i).into();
        let imax = col.iamax();
        if col[imax] < 0.0 {
            col = -col;
        }
        m.set_column(c, &col.normalize());
    }
    let c2 = m.column(0).cross(&m.column(1)).normalize();
    m.set_column(2, &c2);
    // Re-orthogonalise column 1 against 0 for a proper rotation to round-off.
    let c1 = c2.cross(&m.column(0));
    m.set_column(1, &c1);
    Rotation3::from_matrix_unchecked(m).into_inner()
}

/// Groups hull triangles lying in one plane into polygons ordered counter-clockwise about their normal.
fn merge_coplanar(verts: &[Vector3<f64>], tris: &[[u32; 3]]) -> Result<(Vec<u32>, Vec<u32>)> {
    let scale = extent(verts).max(f64::MIN_POSITIVE);
    let mut groups: Vec<(Vector3<f64>, f64, Vec<usize>)> = Vec::new();
    for (t, tri) in tris.iter().enumerate() {
        let [a, b, c] = tri.map(|i| verts[i as usize]);
        let area = (b - a).cross(&(c - a));
        let len = area.norm();
        if len <= 1e-24 * scale * scale {
            continue; // sliver triangle: its vertices belong to neighbouring faces anyway
        }
        let n = area / len;
        let d = n.dot(&a);
        let tol_n = 1e-9;
        let tol_d = 1e-9 * scale;
        match groups
            .iter_mut()
            .find(|(gn, gd, _)| gn.dot(&n) > 1.0 - tol_n && (gd - d).abs() < tol_d)
        {
            Some(g) => g.2.push(t),
            None => groups.push((n, d, vec![t])),
        }
    }
    if groups.len() < 4 {
        return Err(DemError::InvalidShape("hull has fewer than 4 faces".into()));
    }
    let mut face_start = vec![0u32];
    let mut face_verts = Vec::new();
    for (n, _, ts) in &groups {
        let mut ids: Vec<u32> = ts.iter().flat_map(|&t| tris[t]).collect();
        ids.sort_unstable();
        ids.dedup();
        let c = ids.iter().map(|&i| verts[i as usize]).sum::<Vector3<f64>>() / ids.len() as f64;
        let u = (verts[ids[0] as usize] - c).normalize();
        let w = n.cross(&u);
        ids.sort_by(|&i, &j| {
            let pi = verts[i as usize] - c;
            let pj = verts[j as usize] - c;
            pi.dot(&w)
                .atan2(pi.dot(&u))
                .total_cmp(&pj.dot(&w).atan2(pj.dot(&u)))
        });
        face_verts.extend_from_slice(&ids);
        face_start.push(face_verts.len() as u32);
    }
    Ok((face_start, face_verts))
}

/// For every corner k of every face, the face across the edge (k → next corner).
fn neighbours(face_start: &[u32], face_verts: &[u32]) -> Result<Vec<u32>> {
    let mut edges: Vec<(u32, u32, u32, u32)> = Vec::with_capacity(face_verts.len()); // (from, to, face, corner)
    for f in 0..face_start.len() - 1 {
        let lo = face_start[f] as usize;
        let hi = face_start[f + 1] as usize;
        for k in lo..hi {
            let nx = if k + 1 == hi { lo } else { k + 1 };
            edges.push((face_verts[k], face_verts[nx], f as u32, k as u32));
        }
    }
    let mut sorted: Vec<(u32, u32, u32)> = edges.iter().map(|e| (e.0, e.1, e.2)).collect();
    sorted.sort_unstable();
    let mut nbr = vec![u32::MAX; face_verts.len()];
    for &(from, to, _f, corner) in &edges {
        if let Ok(i) = sorted.binary_search_by(|e| (e.0, e.1).cmp(&(to, from))) {
            nbr[corner as usize] = sorted[i].2;
        }
    }
    if nbr.contains(&u32::MAX) {
        // Collinear vertices on a polygon edge can break exact edge matching; fall back to the face that contains
        // both end points.
        for &(from, to, f, corner) in &edges {
            if nbr[corner as usize] != u32::MAX {
                continue;
            }
            let found = (0..face_start.len() - 1).find(|&g| {
                g as u32 != f && {
                    let l = &face_verts[face_start[g] as usize..face_start[g + 1] as usize];
                    l.contains(&from) && l.contains(&to)
                }
            });
            match found {
                Some(g) => nbr[corner as usize] = g as u32,
                None => {
                    return Err(DemError::InvalidShape(
                        "hull is not a closed manifold".into(),
                    ));
                }
            }
        }
    }
    Ok(nbr)
}
