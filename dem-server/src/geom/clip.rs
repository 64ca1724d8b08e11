//! Clipping of a convex polyhedron by half-spaces with face provenance.
//!
//! The polyhedron is held as a vertex pool plus polygon loops; every face carries a label (which particle and
//! which of its faces it came from) and every corner carries the label of the face across the edge that starts
//! there. Clipping by a plane keeps {x : n·x ≤ d}, cuts the faces (Sutherland–Hodgman), and closes the hole with
//! a cap face labelled with the plane. The cap's edges are the chained "exit → entry" segments of the cut faces,
//! so adjacency stays exact and the edges where an A face meets a B face (the visible edges) are known without
//! any geometric matching. Vertices within `eps` of the plane are snapped onto it so that the classification is
//! consistent between the faces that share them. The buffers are reused: after warm-up no call allocates.

use nalgebra::Vector3;

/// Face label of particle A's face i.
pub const fn label_a(i: u32) -> u32 {
    i
}
/// Face label of particle B's face (or plane) j.
pub const fn label_b(j: u32) -> u32 {
    j | B_BIT
}
/// Bit that marks labels of particle B.
pub const B_BIT: u32 = 1 << 31;

/// Whether a label belongs to particle B.
#[inline]
pub fn is_b(label: u32) -> bool {
    label & B_BIT != 0
}

/// Grows the box [lo, hi] to contain p. Plain comparisons instead of `f64::min`/`max`: the coordinates are
/// finite, and the two can differ only in the sign of a zero bound, which no box test can see.
#[inline(always)]
fn grow_box(lo: &mut [f64; 3], hi: &mut [f64; 3], p: &Vector3<f64>) {
    for i in 0..3 {
        if p[i] < lo[i] {
            lo[i] = p[i];
        }
        if p[i] > hi[i] {
            hi[i] = p[i];
        }
    }
}

/// One face of the clipped polyhedron.
#[derive(Clone, Copy, Debug)]
pub struct CFace {
    pub start: u32,
    pub len: u32,
    pub label: u32,
    /// Unit outward normal.
    pub normal: Vector3<f64>,
    /// The face also lies in a plane of B with the same orientation (a shared coplanar face).
    pub shared: bool,
}

/// One corner of a face loop: vertex index, and label of the face across the edge to the next corner.
#[derive(Clone, Copy, Debug)]
pub struct Corner {
    pub v: u32,
    pub nbr: u32,
}

/// What a clip did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClipOutcome {
    /// No vertex was outside: the polyhedron is unchanged.
    Unchanged,
    /// The polyhedron was cut.
    Clipped,
    /// No vertex was strictly inside: nothing is left.
    Empty,
}

/// A convex polyhedron being clipped, with reusable scratch buffers.
#[derive(Default, Clone, Debug)]
pub struct ClipPoly {
    pub verts: Vec<Vector3<f64>>,
    pub faces: Vec<CFace>,
    pub corners: Vec<Corner>,
    dist: Vec<f64>,
    live: Vec<u32>,
    /// Box enclosing the live vertices (centre, half extents), for O(1) rejection of planes that cannot cut.
    bound: (Vector3<f64>, Vector3<f64>),
    /// Cut edges of the current clip: (min vertex << 32 | max vertex, new vertex).
    edge_map: Vec<(u64, u32)>,
    cap: Vec<(u32, u32, u32)>,
    out_labels: Vec<u32>,
    /// Plane (n, d, eps) whose snapped distances `load` already stored in `dist` for every vertex, with the
    /// flags (any inside, any outside, any on) of the distance pass.
    pre: Option<(Vector3<f64>, f64, f64, [bool; 3])>,
    /// Output buffer of a cut face.
    loop_buf: Vec<Corner>,
}

impl ClipPoly {
    /// Loads polyhedron A: vertices already transformed, faces as loops with neighbour faces and unit normals.
    /// With `cull = Some((n, d, eps))`, faces lying entirely outside the plane n·x = d (every vertex farther than
    /// eps) are left out: the next clip, which must be by that plane, would drop them anyway.
    pub fn load(
        &mut self,
        verts: &[Vector3<f64>],
        face_start: &[u32],
        face_verts: &[u32],
        face_nbr: &[u32],
        normals: impl Iterator<Item = Vector3<f64>>,
        cull: Option<(&Vector3<f64>, f64, f64)>,
    ) {
        self.verts.clear();
        self.verts.extend_from_slice(verts);
        self.live.clear();
        self.live.extend(0..self.verts.len() as u32);
        self.faces.clear();
        self.corners.clear();
        self.pre = None;
        // One pass over the vertices: the bounding box of the (all live) vertices and, with
        // `cull`, the snapped distances of every vertex to the culling plane. They are exactly those the next
        // clip (by that plane, over all vertices) would compute, so that clip reuses them. A face is outside
        // when every vertex is farther than eps, i.e. has a positive snapped distance.
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        if let Some((cn, cd, eps)) = cull {
            self.dist.clear();
            self.dist.resize(self.verts.len(), 0.0);
            let (mut any_in, mut any_out, mut any_on) = (false, false, false);
            for (v, dv) in self.verts.iter().zip(self.dist.iter_mut()) {
                grow_box(&mut lo, &mut hi, v);
                let s = cn.dot(v) - cd;
                let on = s.abs() <= eps;
                let s = if on { 0.0 } else { s };
                any_in |= s < 0.0;
                any_out |= s > 0.0;
                any_on |= on;
                *dv = s;
            }
            self.pre = Some((*cn, cd, eps, [any_in, any_out, any_on]));
        } else {
            for v in &self.verts {
                grow_box(&mut lo, &mut hi, v);
            }
        }
        let (lo, hi) = (Vector3::from(lo), Vector3::from(hi));
        self.bound = (0.5 * (lo + hi), 0.5 * (hi - lo));
        let dist = &self.dist;
        for (f, n) in normals.enumerate() {
            let lo = face_start[f];
            let hi = face_start[f + 1];
            if cull.is_some()
                && face_verts[lo as usize..hi as usize]
                    .iter()
                    .all(|&v| dist[v as usize] > 0.0)
            {
                continue;
            }
            self.faces.push(CFace {
                start: lo,
                len: hi - lo,
                label: label_a(f as u32),
                normal: n,
                shared: false,
            });
        }
        self.corners
            .extend(face_verts.iter().zip(face_nbr).map(|(&v, &nb)| Corner {
                v,
                nbr: label_a(nb),
            }));
    }

    /// Loads the axis-aligned cube [−h, h]³ (labels A 0..6).
    pub fn load_box(&mut self, h: f64) {
        let v = |i: u32| {
            Vector3::new(
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
            )
        };
        // faces: -x, +x, -y, +y, -z, +z ; loops CCW seen from outside.
        let loops: [[u32; 4]; 6] = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let normals = [
            -Vector3::x(),
            Vector3::x(),
            -Vector3::y(),
            Vector3::y(),
            -Vector3::z(),
            Vector3::z(),
        ];
        let mut fs = vec![0u32];
        let mut fv = Vec::new();
        for l in &loops {
            fv.extend_from_slice(l);
            fs.push(fv.len() as u32);
        }
        // neighbour of edge (a→b): the other face containing b→a.
        let mut nbr = Vec::new();
        for (f, l) in loops.iter().enumerate() {
            for k in 0..4 {
                let (a, b) = (l[k], l[(k + 1) % 4]);
                let g = loops
                    .iter()
                    .enumerate()
                    .find(|(g, m)| *g != f && (0..4).any(|j| m[j] == b && m[(j + 1) % 4] == a))
                    .map_or(f, |(g, _)| g);
                nbr.push(g as u32);
            }
        }
        let verts: Vec<Vector3<f64>> = (0..8).map(v).collect();
        self.load(&verts, &fs, &fv, &nbr, normals.into_iter(), None);
    }

    /// Vertices referenced by the faces (each once).
    pub fn used_vertices(&self) -> Vec<Vector3<f64>> {
        let mut ids: Vec<u32> = self.corners_of_faces().map(|c| c.v).collect();
        ids.sort_unstable();
        ids.dedup();
        ids.iter().map(|&i| self.verts[i as usize]).collect()
    }

    fn corners_of_faces(&self) -> impl Iterator<Item = &Corner> {
        self.faces
            .iter()
            .flat_map(|f| &self.corners[f.start as usize..(f.start + f.len) as usize])
    }

    /// Corners of face f.
    #[inline]
    pub fn face_corners(&self, f: &CFace) -> &[Corner] {
        &self.corners[f.start as usize..(f.start + f.len) as usize]
    }

    /// Largest signed distance of a used vertex to the plane n·x = d (for separation tests).
    pub fn max_distance(&self, n: &Vector3<f64>, d: f64) -> f64 {
        self.corners_of_faces()
            .map(|c| n.dot(&self.verts[c.v as usize]) - d)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Keeps {x : n·x ≤ d}; `n` must be a unit vector, `label` names the plane, `eps` (m) is the snapping
    /// tolerance.
    #[inline]
    pub fn clip(&mut self, n: &Vector3<f64>, d: f64, label: u32, eps: f64) -> ClipOutcome {
        // Support of the bounding box along n: |n|·h summed per axis (grown by a relative 1e-12 against
        // round-off).
        let sc = n.dot(&self.bound.0) - d;
        let h = &self.bound.1;
        let ext = (n.x.abs() * h.x + n.y.abs() * h.y + n.z.abs() * h.z) * (1.0 + 1e-12);
        if sc + ext < -eps {
            return ClipOutcome::Unchanged;
        }
        if sc - ext > eps {
            return ClipOutcome::Empty;
        }
        self.clip_vertices(n, d, label, eps)
    }

    /// `clip` once the bounding box test was inconclusive.
    #[inline(never)]
    fn clip_vertices(&mut self, n: &Vector3<f64>, d: f64, label: u32, eps: f64) -> ClipOutcome {
        let pre = match &self.pre {
            Some((pn, pd, pe, flags)) if pn == n && *pd == d && *pe == eps => Some(*flags),
            _ => None,
        };
        self.pre = None;
        let (any_in, any_out, any_on) = match pre {
            Some([i, o, z]) => (i, o, z),
            None => {
                if self.dist.len() < self.verts.len() {
                    self.dist.resize(self.verts.len(), 0.0);
                }
                // Flags as bits: 1 inside, 2 outside, 4 on the plane.
                let mut flags = 0u8;
                let verts = &self.verts;
                let dist = &mut self.dist;
                for &v in &self.live {
                    let s = n.dot(&verts[v as usize]) - d;
                    let s = if s.abs() <= eps { 0.0 } else { s };
                    dist[v as usize] = s;
                    flags |= (s < 0.0) as u8 | ((s > 0.0) as u8) << 1 | ((s == 0.0) as u8) << 2;
                }
                (flags & 1 != 0, flags & 2 != 0, flags & 4 != 0)
            }
        };
        if !any_in {
            return ClipOutcome::Empty;
        }
        if !any_out {
            if any_on {
                // Faces lying in the plane with the same orientation are shared by both particles.
                for f in self.faces.iter_mut() {
                    let on = self.corners[f.start as usize..(f.start + f.len) as usize]
                        .iter()
                        .all(|c| self.dist[c.v as usize] == 0.0);
                    if on && f.normal.dot(n) > 0.0 {
                        f.shared = true;
                    }
                }
            }
            return ClipOutcome::Unchanged;
        }
        self.out_labels.clear();
        if any_on {
            // Needed only to re-label edges lying in the plane (see below).
            for f in &self.faces {
                if self.corners[f.start as usize..(f.start + f.len) as usize]
                    .iter()
                    .any(|c| self.dist[c.v as usize] > 0.0)
                {
                    self.out_labels.push(f.label);
                }
            }
        }
        self.edge_map.clear();
        self.cap.clear();
        // Faces are updated in place: untouched faces keep their corner range, cut faces get a new range appended
        // to `corners` (the old one is garbage until the next load), faces entirely outside are dropped.
        let mut w = 0usize;
        for fi in 0..self.faces.len() {
            let (lo, len) = {
                let f = &self.faces[fi];
                (f.start as usize, f.len as usize)
            };
            let dist = &self.dist;
            let has_out = self.corners[lo..lo + len]
                .iter()
                .any(|c| dist[c.v as usize] > 0.0);
            if !has_out {
                if any_on {
                    for k in 0..len {
                        let c = self.corners[lo + k];
                        let nx = self.corners[if k + 1 == len { lo } else { lo + k + 1 }];
                        // An edge lying in the plane whose other face is cut away now borders the cap.
                        if self.dist[c.v as usize] == 0.0
                            && self.dist[nx.v as usize] == 0.0
                            && self.label_is_out(c.nbr)
                        {
                            self.corners[lo + k].nbr = label;
                        }
                    }
                }
                if w != fi {
                    self.faces[w] = self.faces[fi];
                }
                w += 1;
                continue;
            }
            let f_label = self.faces[fi].label;
            // The cut polygon is built in a buffer and appended to `corners` in one go if it
            // survives.
            let Self {
                verts,
                corners,
                dist,
                edge_map,
                loop_buf,
                ..
            } = self;
            let face = &corners[lo..lo + len];
            // A convex polygon cut by a plane keeps at most one corner more than it had, but a
            // face with nearly collinear corners (a hull of a very flat or elongated stone) can
            // be classified in and out alternately by round-off; each corner emits at most two,
            // so the buffer holds that too (found by fuzzing, `fuzz/seeds/contact/`).
            if loop_buf.len() < 2 * len {
                loop_buf.resize(2 * len, Corner { v: 0, nbr: 0 });
            }
            let out = &mut loop_buf[..];
            let mut o = 0usize;
            let mut exit: Option<u32> = None;
            let mut entry: Option<u32> = None;
            let mut orig_edge_nbr: Option<u32> = None;
            let first = face[0];
            let mut c = first;
            let mut dc = dist[c.v as usize];
            for &nx in face[1..].iter().chain(std::iter::once(&first)) {
                let dn = dist[nx.v as usize];
                if dc < 0.0 {
                    if dn > 0.0 {
                        out[o] = c;
                        let x = intersection(verts, edge_map, c.v, nx.v, dc, dn);
                        out[o + 1] = Corner { v: x, nbr: label };
                        o += 2;
                        exit = Some(x);
                    } else {
                        out[o] = c;
                        o += 1;
                    }
                } else if dc == 0.0 {
                    if dn > 0.0 {
                        out[o] = Corner { v: c.v, nbr: label };
                        o += 1;
                        exit = Some(c.v);
                    } else {
                        if dn == 0.0 {
                            orig_edge_nbr = Some(c.nbr);
                        }
                        out[o] = c;
                        o += 1;
                    }
                } else if dn < 0.0 {
                    let e = intersection(verts, edge_map, nx.v, c.v, dn, dc);
                    out[o] = Corner { v: e, nbr: c.nbr };
                    o += 1;
                    entry = Some(e);
                } else if dn == 0.0 {
                    entry = Some(nx.v);
                }
                c = nx;
                dc = dn;
            }
            let out_len = o;
            if let (Some(x), Some(e)) = (exit, entry) {
                let nbr = if out_len >= 3 {
                    f_label
                } else {
                    orig_edge_nbr.unwrap_or(f_label)
                };
                if x != e {
                    self.cap.push((e, x, nbr));
                }
            }
            if out_len >= 3 {
                let start = corners.len();
                corners.extend_from_slice(&out[..out_len]);
                let mut f = self.faces[fi];
                f.start = start as u32;
                f.len = out_len as u32;
                self.faces[w] = f;
                w += 1;
            }
        }
        self.faces.truncate(w);
        self.close_cap(n, label);
        // Live vertices: those not outside, plus the new intersection points; their bounding box is gathered in
        // the same pass.
        let Self {
            verts,
            dist,
            live,
            edge_map,
            ..
        } = self;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut k = 0;
        for idx in 0..live.len() {
            let v = live[idx];
            if dist[v as usize] <= 0.0 {
                live[k] = v;
                k += 1;
                grow_box(&mut lo, &mut hi, &verts[v as usize]);
            }
        }
        live.truncate(k);
        // The new points are the last vertices, created in `edge_map` order.
        let first_new = verts.len() - edge_map.len();
        debug_assert!(
            edge_map
                .iter()
                .enumerate()
                .all(|(i, e)| e.1 as usize == first_new + i)
        );
        live.extend(first_new as u32..verts.len() as u32);
        for p in &verts[first_new..] {
            grow_box(&mut lo, &mut hi, p);
        }
        let (lo, hi) = (Vector3::from(lo), Vector3::from(hi));
        self.bound = (0.5 * (lo + hi), 0.5 * (hi - lo));
        ClipOutcome::Clipped
    }

    fn label_is_out(&self, label: u32) -> bool {
        self.out_labels.contains(&label)
    }

    /// Chains the cap segments (entry → exit) into the cap polygon; falls back to an angular sort (without
    /// adjacency) if round-off broke the chain.
    fn close_cap(&mut self, n: &Vector3<f64>, label: u32) {
        let m = self.cap.len();
        if m < 3 {
            return;
        }
        let start = self.corners.len();
        let mut cur = 0usize;
        let mut ok = true;
        for _ in 0..m {
            let (from, to, nbr) = self.cap[cur];
            self.corners.push(Corner { v: from, nbr });
            match self.cap.iter().position(|e| e.0 == to) {
                Some(next) => cur = next,
                None => {
                    ok = false;
                    break;
                }
            }
            if cur == 0 {
                break;
            }
        }
        ok &= cur == 0 && self.corners.len() - start == m;
        if !ok {
            self.corners.truncate(start);
            let mut ids: Vec<u32> = self.cap.iter().flat_map(|e| [e.0, e.1]).collect();
            ids.sort_unstable();
            ids.dedup();
            let c = ids
                .iter()
                .map(|&i| self.verts[i as usize])
                .sum::<Vector3<f64>>()
                / ids.len() as f64;
            let u = (self.verts[ids[0] as usize] - c)
                .try_normalize(0.0)
                .unwrap_or_else(|| n.cross(&Vector3::x()));
            let w = n.cross(&u);
            let verts = &self.verts;
            ids.sort_by(|&i, &j| {
                let (pi, pj) = (verts[i as usize] - c, verts[j as usize] - c);
                pi.dot(&w)
                    .atan2(pi.dot(&u))
                    .total_cmp(&pj.dot(&w).atan2(pj.dot(&u)))
            });
            self.corners
                .extend(ids.iter().map(|&v| Corner { v, nbr: label }));
        }
        let len = (self.corners.len() - start) as u32;
        if len >= 3 {
            self.faces.push(CFace {
                start: start as u32,
                len,
                label,
                normal: *n,
                shared: false,
            });
        } else {
            self.corners.truncate(start);
        }
    }

    /// Volume (m³) and centroid of the polyhedron by signed tetrahedra against its first vertex; `per_face` receives
    /// each face with its area vector (m², area × outward normal). One cross product per fan triangle serves
    /// both: with a, b, c relative to the reference, det = a·((b−a)×(c−a)) = a·(b×c).
    pub fn integrals(&self, mut per_face: impl FnMut(&CFace, Vector3<f64>)) -> (f64, Vector3<f64>) {
        let Some(r) = self
            .faces
            .first()
            .map(|f| self.verts[self.corners[f.start as usize].v as usize])
        else {
            return (0.0, Vector3::zeros());
        };
        let mut v6 = 0.0;
        let mut m = Vector3::zeros();
        for f in &self.faces {
            let l = self.face_corners(f);
            let a = self.verts[l[0].v as usize] - r;
            let mut area = Vector3::zeros();
            // Each fan triangle's third corner is the next one's second.
            let mut b = self.verts[l[1].v as usize] - r;
            for cn in &l[2..] {
                let c = self.verts[cn.v as usize] - r;
                let cr = (b - a).cross(&(c - a));
                area += cr;
                let det = a.dot(&cr);
                v6 += det;
                m += det * (a + b + c);
                b = c;
            }
            per_face(f, 0.5 * area);
        }
        if v6 <= 0.0 {
            return (0.0, r);
        }
        (v6 / 6.0, r + m / (4.0 * v6))
    }

    /// Volume (m³) and centroid (see [`ClipPoly::integrals`]).
    pub fn volume_centroid(&self) -> (f64, Vector3<f64>) {
        self.integrals(|_, _| {})
    }

    /// Area vector (m², area × outward normal) of face f.
    pub fn face_area_vector(&self, f: &CFace) -> Vector3<f64> {
        let l = self.face_corners(f);
        let a = self.verts[l[0].v as usize];
        let mut s = Vector3::zeros();
        for k in 1..l.len() - 1 {
            s += (self.verts[l[k].v as usize] - a).cross(&(self.verts[l[k + 1].v as usize] - a));
        }
        0.5 * s
    }
}

/// Vertex where edge (i, o) crosses the plane (i strictly inside at distance di, o strictly outside at
/// distance dout), created once per edge so both faces share it exactly.
#[inline(always)]
fn intersection(
    verts: &mut Vec<Vector3<f64>>,
    edge_map: &mut Vec<(u64, u32)>,
    i: u32,
    o: u32,
    di: f64,
    dout: f64,
) -> u32 {
    let key = ((i.min(o) as u64) << 32) | i.max(o) as u64;
    if let Some(&(_, v)) = edge_map.iter().find(|e| e.0 == key) {
        return v;
    }
    // Interpolate from the inside end point so the result does not depend on the traversal direction.
    let t = di / (di - dout);
    let pi = verts[i as usize];
    let p = pi + (verts[o as usize] - pi) * t;
    let idx = verts.len() as u32;
    // No distance is stored for it: the point lies on this plane, and the next clip computes its own.
    verts.push(p);
    edge_map.push((key, idx));
    idx
}
