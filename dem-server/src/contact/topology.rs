//! Warm start of a persistent stone–stone contact from the combinatorial structure of its last overlap.
//!
//! In general position every vertex of the overlap A ∩ B of two convex polyhedra is one of four features:
//! a vertex of A strictly inside B, a vertex of B strictly inside A, an edge of A crossing a face of B inside
//! that face, or an edge of B crossing a face of A. After a full clip a pair keeps these features and the face
//! loops over them ([`Topology::extract`]). At the next step [`Topology::rebuild`] recomputes every vertex from
//! its feature (a vertex as stored, a crossing as edge ∩ plane) and certifies it, with the margin
//! `MARGIN_REL`·r_A: a vertex of one body strictly inside every plane of the other; a crossing strictly inside
//! its edge and strictly inside its face polygon (the planes of that face's edge neighbours).
//!
//! Why that suffices: each certified point lies on ∂A ∩ B or A ∩ ∂B with exactly the incident faces it had, so
//! it is a vertex of A ∩ B with the same incident edges. Along each edge, the stored neighbour is a certified
//! vertex on the same line; the points of A ∩ B on that line form one segment whose only vertices are its ends,
//! so the stored neighbour is the true one. The stored graph is thus closed under adjacency, and the graph of a
//! polytope is connected: it is the whole graph of A ∩ B. The rebuilt polyhedron is exact, and differs from a
//! fresh clip by round-off only. When a certificate fails (the structure changed), the caller clips afresh.
//!
//! Everything is computed in A's local frame, as by the clipper: B's local point x_B is at r_ab·x_B + rel_l.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::geom::Polyhedron;
use crate::geom::clip::{B_BIT, CFace, ClipPoly, Corner, is_b};

/// Certificates fail closer than this to a plane or an edge end, relative to A's circumscribed radius: a
/// thousand times the clipper's snapping width, so that a certified vertex is never one the clipper would snap.
pub const MARGIN_REL: f64 = 1e-9;

/// What defines one vertex of the overlap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Feature {
    /// Vertex i of A, inside B.
    AVertex(u32),
    /// Vertex j of B, inside A.
    BVertex(u32),
    /// A's edge from vertex p to vertex q, crossing B's face `face`.
    AEdge { p: u32, q: u32, face: u32 },
    /// B's edge from vertex p to vertex q, crossing A's face `face`.
    BEdge { p: u32, q: u32, face: u32 },
}

/// The combinatorial structure of an overlap polyhedron: its vertices as features, its faces as loops over
/// them with the clipper's labels ([`crate::geom::clip::label_a`], [`crate::geom::clip::label_b`]). Held in
/// one flat allocation, read in one piece each step: 4 words per feature (kind, p, q, face), then 3 per face
/// (label, first corner, corner count), then 2 per corner (feature index, label of the face across the edge to
/// the next corner).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Topology {
    n_features: u32,
    n_faces: u32,
    words: Vec<u32>,
}

impl Feature {
    fn encode(self) -> [u32; 4] {
        match self {
            Feature::AVertex(i) => [0, i, 0, 0],
            Feature::BVertex(j) => [1, j, 0, 0],
            Feature::AEdge { p, q, face } => [2, p, q, face],
            Feature::BEdge { p, q, face } => [3, p, q, face],
        }
    }

    fn decode(w: &[u32]) -> Feature {
        match w[0] {
            0 => Feature::AVertex(w[1]),
            1 => Feature::BVertex(w[1]),
            2 => Feature::AEdge {
                p: w[1],
                q: w[2],
                face: w[3],
            },
            _ => Feature::BEdge {
                p: w[1],
                q: w[2],
                face: w[3],
            },
        }
    }
}

/// Where B sits in A's frame: x_A = r_ab·x_B + rel_l, and x_B = r_abᵀ·x_A − rel_b.
#[derive(Clone, Copy)]
pub struct Relative {
    pub r_ab: Matrix3<f64>,
    pub rel_l: Vector3<f64>,
    pub rel_b: Vector3<f64>,
}

/// What A overlaps.
#[derive(Clone, Copy)]
pub enum Partner<'a> {
    /// A polyhedron placed at `Relative`.
    Polyhedron(&'a Polyhedron, Relative),
    /// The half-space {x : n·x ≤ d} (A's frame, n unit, d from A's centre): a wall, B's face 0.
    HalfSpace(Vector3<f64>, f64),
}

impl Topology {
    /// Replaces `self` by the structure of the clipped overlap `p` of A and B (A's frame; B a polyhedron, or
    /// `None` for a half-space); false (and `self` unusable) when the overlap is not in general position: a
    /// shared coplanar face, a vertex on more planes than its feature has, or one the clipper snapped onto a
    /// plane.
    pub fn extract(&mut self, p: &ClipPoly, a: &Polyhedron, b: Option<&Polyhedron>) -> bool {
        self.words.clear();
        self.n_features = 0;
        self.n_faces = 0;
        if p.faces.iter().any(|f| f.shared) {
            return false;
        }
        // (clipper vertex, incident face label), grouped by vertex.
        let mut incident: Vec<(u32, u32)> = p
            .faces
            .iter()
            .flat_map(|f| p.face_corners(f).iter().map(|c| (c.v, f.label)))
            .collect();
        incident.sort_unstable();
        let mut local = vec![u32::MAX; p.verts.len()];
        for group in incident.chunk_by(|x, y| x.0 == y.0) {
            let v = group[0].0;
            let labels: Vec<u32> = group.iter().map(|x| x.1).collect();
            let Some(f) = classify(v, &labels, a, b) else {
                return false;
            };
            local[v as usize] = self.n_features;
            self.n_features += 1;
            self.words.extend(f.encode());
        }
        let mut start = 0;
        for f in &p.faces {
            self.words.extend([f.label, start, f.len]);
            start += f.len;
        }
        self.n_faces = p.faces.len() as u32;
        for f in &p.faces {
            for c in p.face_corners(f) {
                self.words.extend([local[c.v as usize], c.nbr]);
            }
        }
        true
    }

    /// The overlap's vertices, as features.
    pub fn features(&self) -> impl Iterator<Item = Feature> + '_ {
        self.words[..4 * self.n_features as usize]
            .chunks_exact(4)
            .map(Feature::decode)
    }

    /// (label, first corner, corner count) of each face.
    fn faces(&self) -> impl Iterator<Item = (u32, u32, u32)> + '_ {
        let lo = 4 * self.n_features as usize;
        self.words[lo..lo + 3 * self.n_faces as usize]
            .chunks_exact(3)
            .map(|w| (w[0], w[1], w[2]))
    }

    /// (feature index, label of the face across the edge to the next corner) of each corner.
    fn corners(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        let lo = 4 * self.n_features as usize + 3 * self.n_faces as usize;
        self.words[lo..].chunks_exact(2).map(|w| (w[0], w[1]))
    }

    /// B's faces among the overlap's, in face order.
    pub fn b_faces(&self) -> impl Iterator<Item = u32> + '_ {
        self.faces().filter(|f| is_b(f.0)).map(|f| f.0 & !B_BIT)
    }

    /// Rebuilds the overlap of A and `partner` in `p` from this structure, in A's frame; false when a
    /// certificate fails (see the module documentation), and then `p` holds nothing usable.
    pub fn rebuild(
        &self,
        a: &Polyhedron,
        partner: &Partner,
        p: &mut ClipPoly,
        placed: &mut Placed,
    ) -> bool {
        match *partner {
            Partner::Polyhedron(b, rel) => self.rebuild_with(a, b, &rel, p, placed),
            Partner::HalfSpace(n, d) => self.rebuild_in(a, &n, d, p),
        }
    }

    /// [`Topology::rebuild`] for a half-space: every vertex is one of A's inside it or an edge of A crossing
    /// its plane.
    fn rebuild_in(&self, a: &Polyhedron, n: &Vector3<f64>, d: f64, p: &mut ClipPoly) -> bool {
        let margin = MARGIN_REL * a.radius;
        p.verts.clear();
        for f in self.features() {
            let x = match f {
                Feature::AVertex(i) => {
                    let x = a.vertices[i as usize];
                    if n.dot(&x) - d > -margin {
                        return false;
                    }
                    x
                }
                Feature::AEdge { p, q, .. } => {
                    let (pa, qa) = (a.vertices[p as usize], a.vertices[q as usize]);
                    match crossing(&pa, &qa, n.dot(&pa) - d, n.dot(&qa) - d, margin) {
                        Some(x) => x,
                        None => return false,
                    }
                }
                Feature::BVertex(_) | Feature::BEdge { .. } => return false,
            };
            p.verts.push(x);
        }
        self.faces_into(a, |_| *n, p);
        true
    }

    fn rebuild_with(
        &self,
        a: &Polyhedron,
        b: &Polyhedron,
        rel: &Relative,
        p: &mut ClipPoly,
        placed: &mut Placed,
    ) -> bool {
        let margin = MARGIN_REL * a.radius;
        let dist_a = |f: usize, x: &Vector3<f64>| a.normals[f].dot(x) - a.offsets[f];
        placed.clear(b);
        p.verts.clear();
        for f in self.features() {
            let x = match f {
                Feature::AVertex(i) => {
                    let x = a.vertices[i as usize];
                    // In B's frame, against B's planes as stored.
                    let xb = rel.r_ab.tr_mul(&x) - rel.rel_b;
                    if below_all(&b.normals, &b.offsets, &xb, -margin) {
                        x
                    } else {
                        return false;
                    }
                }
                Feature::BVertex(j) => {
                    let x = placed.point(b, rel, j);
                    if below_all(&a.normals, &a.offsets, &x, -margin) {
                        x
                    } else {
                        return false;
                    }
                }
                Feature::AEdge { p, q, face } => {
                    let (pa, qa) = (a.vertices[p as usize], a.vertices[q as usize]);
                    let (n, d) = placed.plane(b, rel, face);
                    let Some(x) = crossing(&pa, &qa, n.dot(&pa) - d, n.dot(&qa) - d, margin) else {
                        return false;
                    };
                    for &g in &b.face_nbr[b.face_range(face as usize)] {
                        let (n, d) = placed.plane(b, rel, g);
                        if n.dot(&x) - d > -margin {
                            return false;
                        }
                    }
                    x
                }
                Feature::BEdge { p, q, face } => {
                    let f = face as usize;
                    let (pa, qa) = (placed.point(b, rel, p), placed.point(b, rel, q));
                    let Some(x) = crossing(&pa, &qa, dist_a(f, &pa), dist_a(f, &qa), margin) else {
                        return false;
                    };
                    if a.face_nbr[a.face_range(f)]
                        .iter()
                        .any(|&g| dist_a(g as usize, &x) > -margin)
                    {
                        return false;
                    }
                    x
                }
            };
            p.verts.push(x);
        }
        self.faces_into(a, |j| placed.plane(b, rel, j as u32).0, p);
        true
    }

    /// The faces and corners into `p`, with A's face normals and `b_normal(j)` for B's face j (A's frame).
    fn faces_into(
        &self,
        a: &Polyhedron,
        mut b_normal: impl FnMut(usize) -> Vector3<f64>,
        p: &mut ClipPoly,
    ) {
        p.faces.clear();
        p.corners.clear();
        for (label, start, len) in self.faces() {
            let normal = if is_b(label) {
                b_normal((label & !B_BIT) as usize)
            } else {
                a.normals[label as usize]
            };
            p.faces.push(CFace {
                start,
                len,
                label,
                normal,
                shared: false,
            });
        }
        p.corners
            .extend(self.corners().map(|(v, nbr)| Corner { v, nbr }));
    }
}

/// B's planes and vertices placed in A's frame during one rebuild, each computed once: the crossings of a
/// contact share their faces and end points. Slots indexed by B's face or vertex, valid when their stamp is
/// the rebuild's (a linear search over the ones placed so far took a sixth of the rebuild on the B70 bay).
#[derive(Default, Clone, Debug)]
pub struct Placed {
    /// The current rebuild's stamp (never 0, the stamp of a slot never written).
    stamp: u32,
    /// Per B face: (stamp, unit normal, offset from A's centre).
    planes: Vec<(u32, Vector3<f64>, f64)>,
    /// Per B vertex: (stamp, position).
    points: Vec<(u32, Vector3<f64>)>,
}

impl Placed {
    /// Forgets what was placed, with room for B's faces and vertices.
    fn clear(&mut self, b: &Polyhedron) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.planes.iter_mut().for_each(|e| e.0 = 0);
            self.points.iter_mut().for_each(|e| e.0 = 0);
            self.stamp = 1;
        }
        if self.planes.len() < b.normals.len() {
            self.planes
                .resize(b.normals.len(), (0, Vector3::zeros(), 0.0));
        }
        if self.points.len() < b.vertices.len() {
            self.points.resize(b.vertices.len(), (0, Vector3::zeros()));
        }
    }

    /// B's face k as the plane n·x = d of A's frame.
    #[inline(always)]
    fn plane(&mut self, b: &Polyhedron, rel: &Relative, k: u32) -> (Vector3<f64>, f64) {
        let e = &mut self.planes[k as usize];
        if e.0 != self.stamp {
            let (nb, db) = (b.normals[k as usize], b.offsets[k as usize]);
            *e = (self.stamp, rel.r_ab * nb, db + nb.dot(&rel.rel_b));
        }
        (e.1, e.2)
    }

    /// B's vertex j in A's frame.
    #[inline(always)]
    fn point(&mut self, b: &Polyhedron, rel: &Relative, j: u32) -> Vector3<f64> {
        let e = &mut self.points[j as usize];
        if e.0 != self.stamp {
            *e = (self.stamp, rel.r_ab * b.vertices[j as usize] + rel.rel_l);
        }
        e.1
    }
}

/// Whether x lies below every plane nᵢ·x = dᵢ by more than −`below` (a negative bound): the largest signed
/// distance, taken branch-free so that the loop vectorises.
fn below_all(normals: &[Vector3<f64>], offsets: &[f64], x: &Vector3<f64>, below: f64) -> bool {
    let mut worst = f64::NEG_INFINITY;
    for (n, d) in normals.iter().zip(offsets) {
        let s = n.dot(x) - d;
        worst = if s > worst { s } else { worst };
    }
    worst <= below
}

/// The point where segment p–q (signed distances sp, sq to a plane) crosses the plane, interpolated from its
/// inside end (negative distance) as the clipper does; `None` unless one end is inside and the other outside,
/// each by more than `margin`.
fn crossing(
    p: &Vector3<f64>,
    q: &Vector3<f64>,
    sp: f64,
    sq: f64,
    margin: f64,
) -> Option<Vector3<f64>> {
    let (i, o, di, dout) = if sp < 0.0 {
        (p, q, sp, sq)
    } else {
        (q, p, sq, sp)
    };
    if !(di < -margin && dout > margin) {
        return None;
    }
    let t = di / (di - dout);
    Some(i + (o - i) * t)
}

/// The feature of clipper vertex `v` from the labels of its incident faces; `None` outside general position.
fn classify(v: u32, labels: &[u32], a: &Polyhedron, b: Option<&Polyhedron>) -> Option<Feature> {
    let (bs, as_): (Vec<u32>, Vec<u32>) = labels.iter().partition(|&&l| is_b(l));
    let bs: Vec<u32> = bs.iter().map(|l| l & !B_BIT).collect();
    match (as_.len(), bs.len()) {
        // The clipper keeps A's vertices at their indices; one inside B has all its faces.
        (n, 0) => {
            ((v as usize) < a.vertices.len() && n == degree(a, v)).then_some(Feature::AVertex(v))
        }
        (0, n) if n >= 3 => {
            let b = b?;
            let j = common_vertex(b, &bs)?;
            (n == degree(b, j)).then_some(Feature::BVertex(j))
        }
        (2, 1) => {
            let (p, q) = edge_between(a, as_[0], as_[1])?;
            Some(Feature::AEdge { p, q, face: bs[0] })
        }
        (1, 2) => {
            let (p, q) = edge_between(b?, bs[0], bs[1])?;
            Some(Feature::BEdge { p, q, face: as_[0] })
        }
        _ => None,
    }
}

/// Number of faces of `s` that contain vertex v.
fn degree(s: &Polyhedron, v: u32) -> usize {
    s.face_verts.iter().filter(|&&w| w == v).count()
}

/// The vertex shared by faces `faces` of `s` (at least three).
fn common_vertex(s: &Polyhedron, faces: &[u32]) -> Option<u32> {
    let loop_of = |f: u32| &s.face_verts[s.face_range(f as usize)];
    loop_of(faces[0])
        .iter()
        .copied()
        .find(|v| faces[1..].iter().all(|&f| loop_of(f).contains(v)))
}

/// The edge (vertex, next vertex of f's loop) between faces f and g of `s`.
fn edge_between(s: &Polyhedron, f: u32, g: u32) -> Option<(u32, u32)> {
    let r = s.face_range(f as usize);
    let k = r.clone().find(|&k| s.face_nbr[k] == g)?;
    let next = if k + 1 == r.end { r.start } else { k + 1 };
    Some((s.face_verts[k], s.face_verts[next]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ballast::generator::{random_rotation, random_stone, unit_vector};
    use crate::ballast::random_hull::{HullSpec, random_hulls};
    use crate::contact::geometry::{Placed, Scratch, WarmStart, poly_poly, poly_poly_warm};
    use crate::contact::overlap_search::offset_for_overlap;
    use nalgebra::UnitQuaternion;
    use rand::{Rng, SeedableRng};

    /// `n` of our ballast stones and `n` random hulls (stones we did not design).
    fn stones(rng: &mut rand_pcg::Pcg64, n: usize) -> Vec<Polyhedron> {
        let mut shapes: Vec<Polyhedron> = (0..n)
            .map(|_| random_stone(rng, 0.04, 0.7, 0.65).unwrap().0)
            .collect();
        shapes.extend(random_hulls(rng, &HullSpec::default(), n).unwrap());
        shapes
    }

    /// A structure kept from one configuration and certified at a nearby one gives the fresh clip's
    /// contact there, to round-off; where it does not certify, the warm query clips afresh and agrees too.
    /// Pairs: our stones and random hulls, overlaps from 1e-6 to 0.2 of the smaller stone, then moved by
    /// up to 1e-3 of the size and turned by up to 1e-3 rad. Tolerances: the rebuilt vertices differ from
    /// the clipper's by the round-off of one interpolation (≈1e-16·r) where the clipper interpolated along
    /// an already cut edge, so the volume agrees to 1e-12 of itself plus a layer of 1e-13·r over its
    /// projected area, the centroid to 1e-12·r, and the normal (a least-squares fit of the same edges) to
    /// 1e-9 where the overlap is above 1e-4 of the smaller stone (the fit's conditioning, as in
    /// `contact_driver compare`).
    #[test]
    fn certified_structure_rebuilds_the_fresh_clip() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let shapes = stones(&mut rng, 4);
        let mut s = Scratch::default();
        let (mut certified, mut total) = (0, 0);
        for it in 0..400 {
            let a = &shapes[rng.random_range(0..shapes.len())];
            let b = &shapes[rng.random_range(0..shapes.len())];
            let ra = random_rotation(&mut rng).to_rotation_matrix().into_inner();
            let rb = random_rotation(&mut rng).to_rotation_matrix().into_inner();
            let dir = unit_vector(&mut rng);
            let frac = 10f64.powf(rng.random_range(-6.0..-0.7));
            let off = offset_for_overlap(a, b, ra, rb, dir, frac);
            let pa = Placed {
                shape: a,
                pos: Vector3::new(0.3, -0.1, 0.2),
                rot: ra,
            };
            let mut pb = Placed {
                shape: b,
                pos: pa.pos + off,
                rot: rb,
            };
            let mut warm = WarmStart::default();
            if poly_poly_warm(&pa, &pb, &mut warm, &mut s).is_none() {
                continue;
            }
            let scale = 10f64.powf(rng.random_range(-7.0..-3.0));
            pb.pos += unit_vector(&mut rng) * scale * a.radius;
            let turn = UnitQuaternion::from_scaled_axis(unit_vector(&mut rng) * scale);
            pb.rot = turn.to_rotation_matrix().into_inner() * pb.rot;
            let had = warm.topology.is_some();
            let before = warm.clone();
            let gw = poly_poly_warm(&pa, &pb, &mut warm, &mut s);
            let gc = poly_poly(&pa, &pb, &mut s);
            total += 1;
            if had && warm.topology.is_some() && before.topology == warm.topology {
                certified += 1;
            }
            match (gw, gc) {
                (None, None) => {}
                (Some(w), Some(c)) => {
                    let r = a.radius;
                    let dv = (w.volume - c.volume).abs();
                    assert!(
                        dv <= 1e-12 * c.volume + 1e-13 * r * c.area,
                        "it {it}: volume {} vs {} (frac {frac:e})",
                        w.volume,
                        c.volume
                    );
                    assert!(
                        (w.centroid - c.centroid).norm() <= 1e-12 * r,
                        "it {it}: centroid"
                    );
                    if c.volume > 1e-4 * a.volume.min(b.volume) {
                        assert!((w.normal - c.normal).norm() <= 1e-9, "it {it}: normal");
                    }
                }
                (w, c) => panic!("it {it}: warm {w:?} against cold {c:?}"),
            }
        }
        eprintln!("{certified} of {total} moved contacts rebuilt from their structure");
        assert!(certified > total / 2, "{certified} of {total} certified");
    }

    /// The same for a stone against a wall (a half-space): kept from one pose, certified at a nearby one,
    /// the warm query gives the fresh clip's contact to round-off (tolerances as above; the normal is the
    /// wall's, fixed). Depths from 1e-4 to 0.3 of the stone's radius.
    #[test]
    fn certified_structure_rebuilds_the_fresh_cut_by_a_wall() {
        use crate::contact::geometry::{NormalRule, poly_half_space_warm, poly_planes};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(12);
        let shapes = stones(&mut rng, 3);
        let mut s = Scratch::default();
        let (mut certified, mut total) = (0, 0);
        for it in 0..300 {
            let a = &shapes[rng.random_range(0..shapes.len())];
            let mut pa = Placed {
                shape: a,
                pos: Vector3::new(0.1, 0.2, 0.05),
                rot: random_rotation(&mut rng).to_rotation_matrix().into_inner(),
            };
            // The floor z ≤ 0 as {x : n·x ≤ d} with n = −z; the stone's lowest vertex below it by `depth`.
            let (n, d) = (-Vector3::z(), 0.0);
            let lowest = a
                .vertices
                .iter()
                .map(|v| (pa.rot * v).z)
                .fold(f64::INFINITY, f64::min);
            let depth = 10f64.powf(rng.random_range(-4.0..-0.5)) * a.radius;
            pa.pos.z = -lowest - depth;
            let inside = Vector3::new(0.0, 0.0, -1.0);
            let mut warm = WarmStart::default();
            if poly_half_space_warm(&pa, (n, d), inside, -n, &mut warm, &mut s).is_none() {
                continue;
            }
            let scale = 10f64.powf(rng.random_range(-7.0..-3.0));
            pa.pos += unit_vector(&mut rng) * scale * a.radius;
            let turn = UnitQuaternion::from_scaled_axis(unit_vector(&mut rng) * scale);
            pa.rot = turn.to_rotation_matrix().into_inner() * pa.rot;
            let before = warm.topology.clone();
            let gw = poly_half_space_warm(&pa, (n, d), inside, -n, &mut warm, &mut s);
            let gc = poly_planes(&pa, &[(n, d)], inside, NormalRule::Fixed, -n, &mut s);
            total += 1;
            if before.is_some() && before == warm.topology {
                certified += 1;
            }
            match (gw, gc) {
                (None, None) => {}
                (Some(w), Some(c)) => {
                    let r = a.radius;
                    assert!(
                        (w.volume - c.volume).abs() <= 1e-12 * c.volume + 1e-13 * r * c.area,
                        "it {it}: volume {} vs {}",
                        w.volume,
                        c.volume
                    );
                    assert!(
                        (w.centroid - c.centroid).norm() <= 1e-12 * r,
                        "it {it}: centroid"
                    );
                    assert_eq!(w.normal, c.normal, "it {it}: normal");
                    assert!((w.area - c.area).abs() <= 1e-12 * c.area, "it {it}: area");
                }
                (w, c) => panic!("it {it}: warm {w:?} against cold {c:?}"),
            }
        }
        eprintln!("{certified} of {total} moved wall contacts rebuilt from their structure");
        assert!(certified > total / 2, "{certified} of {total} certified");
    }
}
