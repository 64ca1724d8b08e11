//! Narrow phase: intersection polyhedron of a placed convex polyhedron A with the half-spaces of B, its volume,
//! centroid and contact normal.
//!
//! Computation happens in A's local frame (origin at A's centroid), which keeps coordinates of the size of the
//! particles whatever their position in the scene and saves rotating A's vertices.
//!
//! Normal (A → B), in this order of precedence:
//! 1. no shared coplanar face: the least-squares plane of the visible edges (A face meets B face), Eliáš/YADE;
//! 2. shared coplanar faces present (flush aligned stones): the exact normal of the largest A face if the
//!    largest B face is anti-parallel to it (face-to-face contact); deterministic, no rounding-dependent labels;
//! 3. otherwise, or when the fit is degenerate (collinear or isotropic edges): the area vector
//!    S = Σ_A a·n − Σ_B a·n over the overlap's faces (zero-sum surfaces, e.g. inclusion, fall through);
//! 4. the centre line x_B − x_A, then +z.
//!
//! The sign is chosen so that n·S ≥ 0 (or n·(x_B − x_A) ≥ 0 when S vanishes). Walls and FEM prisms use a fixed
//! normal instead (the wall normal; the triangle's inward normal, since the prism's only real face is the
//! triangle and the visible edges lie in its plane).

use nalgebra::{Matrix3, Vector3};

use super::topology::{self, Partner, Relative, Topology};
use crate::geom::Polyhedron;
use crate::geom::clip::{B_BIT, ClipOutcome, ClipPoly, is_b, label_b};
use crate::geom::normal::SegmentFit;
use serde::{Deserialize, Serialize};

/// A polyhedron placed in the world: local point p is at `rot * p + pos`.
#[derive(Clone, Copy)]
pub struct Placed<'a> {
    pub shape: &'a Polyhedron,
    pub pos: Vector3<f64>,
    pub rot: Matrix3<f64>,
}

/// Geometry of one contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactGeom {
    /// Overlap volume (m³).
    pub volume: f64,
    /// Centroid of the overlap (world, m): the point of action.
    pub centroid: Vector3<f64>,
    /// Unit contact normal, from A to B (world).
    pub normal: Vector3<f64>,
    /// Area (m²) of the overlap projected on the normal plane, = dV/dδ for a rigid approach along n.
    pub area: f64,
}

/// How the normal is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalRule {
    /// Least-squares plane of the visible edges (Eliáš), with deterministic fall-backs.
    VisibleEdges,
    /// A fixed normal (walls, FEM triangles): given in world coordinates, from A to B.
    Fixed,
}

/// Relative tolerance of vertex/plane snapping, times A's circumscribed radius.
pub const SNAP_REL: f64 = 1e-12;

/// Reusable buffers of the narrow phase (one per thread).
#[derive(Default, Clone, Debug)]
pub struct Scratch {
    pub poly: ClipPoly,
    placed: topology::Placed,
    planes: Vec<(Vector3<f64>, f64)>,
    order: Vec<u32>,
    queued: Vec<bool>,
}

impl Scratch {
    fn load_a(&mut self, a: &Placed, cull: Option<(&Vector3<f64>, f64, f64)>) {
        let s = a.shape;
        self.poly.load(
            &s.vertices,
            &s.face_start,
            &s.face_verts,
            &s.face_nbr,
            s.normals.iter().copied(),
            cull,
        );
    }
}

/// B's faces that bounded a pair's overlap at the previous step (up to four, `NO_FACET` for none): a
/// persistent contact clips A by them first ([`poly_poly_warm`]).
pub type Facets = [u32; 4];

/// An empty slot of [`Facets`].
pub const NO_FACET: u32 = u32::MAX;

/// What a persistent stone pair keeps of its last overlap for the next step ([`poly_poly_warm`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WarmStart {
    /// B's faces that bounded the overlap.
    pub facets: Facets,
    /// The overlap's structure, when it was in general position.
    pub topology: Option<Topology>,
}

impl Default for WarmStart {
    fn default() -> Self {
        WarmStart {
            facets: [NO_FACET; 4],
            topology: None,
        }
    }
}

/// Contact of two polyhedra, or `None` when they do not overlap.
pub fn poly_poly(a: &Placed, b: &Placed, scratch: &mut Scratch) -> Option<ContactGeom> {
    poly_poly_with(a, b, None, scratch)
}

/// [`poly_poly`] for a persistent pair, warm-started from what `warm` kept of the last step's overlap, and
/// `warm` updated. When the overlap's structure was kept and still certifies ([`Topology::rebuild`]), the
/// overlap is rebuilt from it without clipping. Otherwise A is clipped by B's faces `warm.facets` first: in a
/// persistent contact these bound the overlap again, so the clips by the other planes find little or nothing
/// to cut and mostly stop at the bounding-box test. Either way the result differs from a cold query by
/// round-off only.
pub fn poly_poly_warm(
    a: &Placed,
    b: &Placed,
    warm: &mut WarmStart,
    scratch: &mut Scratch,
) -> Option<ContactGeom> {
    poly_poly_with(a, b, Some(warm), scratch)
}

fn poly_poly_with(
    a: &Placed,
    b: &Placed,
    mut warm: Option<&mut WarmStart>,
    scratch: &mut Scratch,
) -> Option<ContactGeom> {
    let rel = b.pos - a.pos;
    if rel.norm() > a.shape.radius + b.shape.radius {
        if let Some(w) = warm {
            w.topology = None;
        }
        return None;
    }
    // Work in A's local frame: B's planes are rotated by R_Aᵀ R_B, A's vertices are used as stored.
    let rel_l = a.rot.transpose() * rel;
    let r_ab = a.rot.transpose() * b.rot;
    let rel_b = r_ab.transpose() * rel_l;
    // An overlap larger than the smaller stone is round-off gone wrong, not a contact.
    let bounded = |g: ContactGeom| {
        (g.volume <= a.shape.volume.min(b.shape.volume) * (1.0 + 1e-9)).then_some(g)
    };
    let partner = Partner::Polyhedron(b.shape, Relative { r_ab, rel_l, rel_b });
    if let Some(w) = warm.as_deref_mut()
        && let Some(t) = &w.topology
    {
        if t.rebuild(a.shape, &partner, &mut scratch.poly, &mut scratch.placed)
            && let Some(g) = measure(
                &scratch.poly,
                a,
                rel_l,
                NormalRule::VisibleEdges,
                Vector3::zeros(),
            )
        {
            w.facets = b_facets(t.b_faces());
            return bounded(g);
        }
        w.topology = None;
    }
    // A plane's offset from A's centre is d + (R n)·x_B = d + n·(Rᵀ x_B) in B's frame; only planes that
    // can cut A's bounding sphere need their normal rotated (the others are skipped unread).
    let reach = a.shape.radius + SNAP_REL * a.shape.radius;
    scratch.planes.clear();
    scratch
        .planes
        .extend(b.shape.normals.iter().zip(&b.shape.offsets).map(|(n, d)| {
            let off = d + n.dot(&rel_b);
            if off > reach {
                (Vector3::zeros(), off)
            } else {
                (r_ab * n, off)
            }
        }));
    let planes = std::mem::take(&mut scratch.planes);
    let no_facets = [NO_FACET; 4];
    let facets = warm.as_deref().map_or(&no_facets, |w| &w.facets);
    let g = clip_by_planes(
        a,
        &planes,
        scratch,
        rel_l,
        NormalRule::VisibleEdges,
        Vector3::zeros(),
        Some((b.shape, facets)),
    );
    scratch.planes = planes;
    let Some(w) = warm else {
        return g.and_then(bounded);
    };
    let Some(g) = g else {
        w.topology = None;
        return None;
    };
    w.facets = b_facets(
        scratch
            .poly
            .faces
            .iter()
            .filter(|f| is_b(f.label))
            .map(|f| f.label & !B_BIT),
    );
    keep_structure(w, &scratch.poly, a.shape, Some(b.shape));
    bounded(g)
}

/// Keeps the structure of the overlap `p` of A and B (`None`: a half-space) in `w`, when it is in general
/// position; reuses `w`'s buffers.
fn keep_structure(w: &mut WarmStart, p: &ClipPoly, a: &Polyhedron, b: Option<&Polyhedron>) {
    let mut t = w.topology.take().unwrap_or_default();
    if t.extract(p, a, b) {
        w.topology = Some(t);
    }
}

/// The first four distinct faces of `faces`.
fn b_facets(faces: impl Iterator<Item = u32>) -> Facets {
    let mut facets = [NO_FACET; 4];
    let mut k = 0;
    for j in faces {
        if k < 4 && !facets[..k].contains(&j) {
            facets[k] = j;
            k += 1;
        }
    }
    facets
}

/// Contact of polyhedron A with the convex region {x : nⱼ·x ≤ dⱼ} given by world-frame planes (walls, FEM
/// prisms). `normal` is the fixed A→B normal when `rule` is `Fixed`; `b_point` is a point inside B (world).
pub fn poly_planes(
    a: &Placed,
    planes: &[(Vector3<f64>, f64)],
    b_point: Vector3<f64>,
    rule: NormalRule,
    normal: Vector3<f64>,
    scratch: &mut Scratch,
) -> Option<ContactGeom> {
    let rt = a.rot.transpose();
    scratch.planes.clear();
    scratch
        .planes
        .extend(planes.iter().map(|plane| in_frame_of(a, plane)));
    let planes = std::mem::take(&mut scratch.planes);
    let g = clip_by_planes(
        a,
        &planes,
        scratch,
        rt * (b_point - a.pos),
        rule,
        rt * normal,
        None,
    );
    scratch.planes = planes;
    g
}

/// The world plane n·x = d in A's local frame (A's centre as origin): (Rᵀn, d − n·x_A).
fn in_frame_of(a: &Placed, (n, d): &(Vector3<f64>, f64)) -> (Vector3<f64>, f64) {
    (a.rot.transpose() * n, d - n.dot(&a.pos))
}

/// Contact of polyhedron A with the half-space {x : n·x ≤ d} (`plane` = (n, d), world frame; a wall) for a
/// persistent pair: the fixed A→B `normal`, `b_point` a point inside. Warm-started like [`poly_poly_warm`]:
/// from the structure `warm` kept of the last overlap when it still certifies, else by a clip.
pub fn poly_half_space_warm(
    a: &Placed,
    plane: (Vector3<f64>, f64),
    b_point: Vector3<f64>,
    normal: Vector3<f64>,
    warm: &mut WarmStart,
    scratch: &mut Scratch,
) -> Option<ContactGeom> {
    let rt = a.rot.transpose();
    let (n, d) = in_frame_of(a, &plane);
    let (b_rel, fixed) = (rt * (b_point - a.pos), rt * normal);
    if let Some(t) = &warm.topology {
        if t.rebuild(
            a.shape,
            &Partner::HalfSpace(n, d),
            &mut scratch.poly,
            &mut scratch.placed,
        ) && let Some(g) = measure(&scratch.poly, a, b_rel, NormalRule::Fixed, fixed)
        {
            return Some(g);
        }
        warm.topology = None;
    }
    let g = clip_by_planes(a, &[(n, d)], scratch, b_rel, NormalRule::Fixed, fixed, None);
    if g.is_some() {
        keep_structure(warm, &scratch.poly, a.shape, None);
    }
    g
}

/// Core: clips A (loaded in its local frame) by `planes` (same frame) and evaluates the geometry; the result is
/// returned in the world frame.
fn clip_by_planes(
    a: &Placed,
    planes: &[(Vector3<f64>, f64)],
    scratch: &mut Scratch,
    b_rel: Vector3<f64>,
    rule: NormalRule,
    fixed_normal: Vector3<f64>,
    b_faces: Option<(&Polyhedron, &Facets)>,
) -> Option<ContactGeom> {
    let r = a.shape.radius;
    let eps = SNAP_REL * r;
    // Planes that cannot cut A's bounding sphere are skipped; one that has the whole sphere outside separates.
    // The deepest-cutting plane (smallest offset from A's centre, the first of equal ones in the total order)
    // goes first: it removes most of A, so the later clips work on a small polyhedron. The others follow in
    // index order (deterministic).
    let mut first = 0;
    for (i, p) in planes.iter().enumerate() {
        if -p.1 > r + eps {
            return None;
        }
        if p.1.total_cmp(&planes[first].1).is_lt() {
            first = i;
        }
    }
    let mut loaded = false;
    // For a polyhedron B, the faces that bounded the overlap at the previous step go first, then the
    // deepest and the faces next to it, which bound the overlap around it: the planes after them find
    // little to cut, and the bounding-box test rejects most of them.
    let mut order = std::mem::take(&mut scratch.order);
    let queued = &mut scratch.queued;
    order.clear();
    queued.clear();
    queued.resize(planes.len(), false);
    if let Some((_, facets)) = b_faces {
        for &j in facets.iter().filter(|&&j| (j as usize) < planes.len()) {
            if !std::mem::replace(&mut queued[j as usize], true) {
                order.push(j);
            }
        }
    }
    // Without planes there is nothing to order (A is then loaded whole below).
    if !planes.is_empty() && !std::mem::replace(&mut queued[first], true) {
        order.push(first as u32);
    }
    if let Some((b, _)) = b_faces.filter(|_| !planes.is_empty()) {
        for &g in &b.face_nbr[b.face_range(first)] {
            if !std::mem::replace(&mut queued[g as usize], true) {
                order.push(g);
            }
        }
    }
    order.extend((0..planes.len() as u32).filter(|&j| !queued[j as usize]));
    let mut empty = false;
    for &j in &order {
        let j = j as usize;
        let (n, d) = &planes[j];
        if *d > r + eps {
            continue;
        }
        if !loaded {
            scratch.load_a(a, Some((n, *d, eps)));
            loaded = true;
        }
        if scratch.poly.clip(n, *d, label_b(j as u32), eps) == ClipOutcome::Empty {
            empty = true;
            break;
        }
    }
    scratch.order = order;
    if empty {
        return None;
    }
    if !loaded {
        // A lies strictly inside every plane's sphere test: A is entirely inside B.
        scratch.load_a(a, None);
    }
    measure(&scratch.poly, a, b_rel, rule, fixed_normal)
}

/// Volume, centroid, normal and projected area of the overlap polyhedron `p` (A's frame), returned in the
/// world frame; `None` when it has no volume.
fn measure(
    p: &ClipPoly,
    a: &Placed,
    b_rel: Vector3<f64>,
    rule: NormalRule,
    fixed_normal: Vector3<f64>,
) -> Option<ContactGeom> {
    // Area vector from A to B: A's faces of the overlap face outwards of A (towards B), B's faces towards A.
    let mut s_ab = Vector3::zeros();
    let mut any_shared = false;
    // Σ of the faces' |area vector|₁, an upper bound of their total area that needs no square root.
    let mut area_bound = 0.0;
    let (volume, c_rel) = p.integrals(|f, av| {
        if f.shared {
            any_shared = true;
            return;
        }
        area_bound += av.abs().sum();
        if is_b(f.label) {
            s_ab -= av
        } else {
            s_ab += av
        }
    });
    if !(volume > 0.0) || !volume.is_finite() || !c_rel.iter().all(|x| x.is_finite()) {
        return None;
    }
    // The total area, and the largest non-shared face of each particle (area, unit normal), are needed only
    // for shared coplanar faces and near-inclusion (below): a second pass, rarely taken.
    let mut area_sum = 0.0;
    let mut big_a = (0.0, Vector3::zeros());
    let mut big_b = (0.0, Vector3::zeros());
    if any_shared || s_ab.norm() <= 1e-9 * area_bound {
        p.integrals(|f, av| {
            if f.shared {
                return;
            }
            let ar = av.norm();
            area_sum += ar;
            let big = if is_b(f.label) {
                &mut big_b
            } else {
                &mut big_a
            };
            if ar > big.0 {
                *big = (ar, f.normal);
            }
        });
        // When one particle lies inside the other the overlap is bounded by one particle only and S cancels
        // to round-off: treat it as zero then (relative 1e-9 of the total area), and use the centre line
        // instead.
        if s_ab.norm() <= 1e-9 * area_sum {
            s_ab = Vector3::zeros();
        }
    }
    let dir_hint = if s_ab.norm() > 0.0 { s_ab } else { b_rel };
    let mut n = match rule {
        NormalRule::Fixed => fixed_normal,
        NormalRule::VisibleEdges => {
            // Shared coplanar faces make the visible edges depend on which side they are counted for, so the
            // fit is not used there: if the largest A and B faces are anti-parallel (face-to-face contact) the
            // normal is exactly theirs, otherwise the area vector below decides.
            let ls = if any_shared {
                (big_a.0 > 0.0 && big_b.0 > 0.0 && big_a.1.dot(&big_b.1) < -1.0 + 1e-9)
                    .then_some(big_a.1)
            } else {
                visible_edge_normal(p, c_rel)
            };
            ls.or_else(|| s_ab.try_normalize(0.0))
                .or_else(|| b_rel.try_normalize(0.0))
                .unwrap_or_else(Vector3::z)
        }
    };
    if rule == NormalRule::VisibleEdges && n.dot(&dir_hint) < 0.0 {
        n = -n;
    }
    let area = 0.5 * s_ab.dot(&n).abs();
    Some(ContactGeom {
        volume,
        centroid: a.rot * c_rel + a.pos,
        normal: a.rot * n,
        area,
    })
}

/// Least-squares normal of the edges where a face of A meets a face of B.
fn visible_edge_normal(p: &ClipPoly, c: Vector3<f64>) -> Option<Vector3<f64>> {
    let mut fit = SegmentFit::default();
    for f in &p.faces {
        if is_b(f.label) {
            continue;
        }
        let l = p.face_corners(f);
        for k in 0..l.len() {
            if is_b(l[k].nbr) {
                let q = l[if k + 1 == l.len() { 0 } else { k + 1 }].v;
                fit.add(p.verts[l[k].v as usize] - c, p.verts[q as usize] - c);
            }
        }
    }
    fit.normal(1e-9)
}
