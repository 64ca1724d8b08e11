//! Separating-axis test over the face normals of two polyhedra, with a per-pair cache of the last separating
//! face. Face axes are exact separators when they succeed; pairs that are separated only along an edge–edge axis
//! fall through to the clipper, which then finds an empty intersection.

use serde::{Deserialize, Serialize};

use super::geometry::Placed;

/// The face that separated the pair last time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SepAxis {
    #[default]
    None,
    FaceA(u32),
    FaceB(u32),
}

/// Whether face `f` of `p` has every vertex of `q` strictly outside its plane.
fn face_separates(p: &Placed, f: usize, q: &Placed) -> bool {
    let n = p.rot * p.shape.normals[f];
    let d = p.shape.offsets[f] + n.dot(&p.pos);
    // Vertices of q in world: q.rot·v + q.pos; n·x − d > 0 for all.
    let nq = q.rot.transpose() * n;
    let base = n.dot(&q.pos) - d;
    q.shape.vertices.iter().all(|v| nq.dot(v) + base > 0.0)
}

/// True if the pair is separated by a face axis; updates the cache. Tries the cached face first.
pub fn separated(a: &Placed, b: &Placed, cache: &mut SepAxis) -> bool {
    match *cache {
        SepAxis::FaceA(f)
            if (f as usize) < a.shape.n_faces() && face_separates(a, f as usize, b) =>
        {
            return true;
        }
        SepAxis::FaceB(f)
            if (f as usize) < b.shape.n_faces() && face_separates(b, f as usize, a) =>
        {
            return true;
        }
        _ => {}
    }
    for f in 0..a.shape.n_faces() {
        if face_separates(a, f, b) {
            *cache = SepAxis::FaceA(f as u32);
            return true;
        }
    }
    for f in 0..b.shape.n_faces() {
        if face_separates(b, f, a) {
            *cache = SepAxis::FaceB(f as u32);
            return true;
        }
    }
    *cache = SepAxis::None;
    false
}
