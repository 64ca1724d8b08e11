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
    out_mask: Vec<bool>,
}

impl ClipPoly {
    /// Loads polyhedron A: vertices already transformed, faces as loops with neighbour faces and unit normals.
    /// With `cull = Some((n, d, eps))`, faces lying entirely outside the plane n·x = d (every vertex farther than
    /// eps) are left out: the next clip, which must be by that plane, would drop them anyway.
    pub fn load(
        &mut self,
        verts: impl Iterator<Item = Vector3<f64>>,
        face_start: &[u32],
        face_verts: &[u32],
        face_nbr: &[u32],
        normals: impl Iterator<Item = Vector3<f64>>,
        cull: Option<(&Vector3<f64>, f64, f64)>,
    ) {
        self.verts.clear();
        self.verts.extend(verts);
        self.live.clear();
        self.live.extend(0..self.verts.len() as u32);
        self.update_bound();
        self.faces.clear();
        self.corners.clear();
        if let Some((cn, cd, eps)) = cull {
            // Side of each vertex, computed once (the clip recomputes exact distances).
            self.out_mask.clear();
            self.out_mask
                .extend(self.verts.iter().map(|v| cn.dot(v) - cd > eps));
        }
        for (f, n) in normals.enumerate() {
            let lo = face_start[f];
            let hi = face_start[f + 1];
            if cull.is_some()
                && face_verts[lo as usize..hi as usize]
                    .iter()
                    .all(|&v| self.out_mask[v as usize])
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
        self.load((0..8).map(v), &fs, &fv, &nbr, normals.into_iter(), None);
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
        if self.dist.len() < self.verts.len() {
            self.dist.resize(self.verts.len(), 0.0);
        }
        let (mut any_in, mut any_out, mut any_on) = (false, false, false);
        for &v in &self.live {
            let s = n.dot(&self.verts[v as usize]) - d;
            let s = if s.abs() <= eps { 0.0 } else { s };
            self.dist[v as usize] = s;
            any_in |= s < 0.0;
            any_out |= s > 0.0;
            any_on |= s == 0.0;
        }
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
            let f = self.faces[fi];
            let lo = f.start as usize;
            let len = f.len as usize;
            let has_out = self.corners[lo..lo + len]
                .iter()
                .any(|c| self.dist[c.v as usize] > 0.0);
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
                self.faces[w] = f;
                w += 1;
                continue;
            }
            let start = self.corners.len();
            let mut exit: Option<u32> = None;
            let mut entry: Option<u32> = None;
            let mut orig_edge_nbr: Option<u32> = None;
            for k in 0..len {
                let c = self.corners[lo + k];
                let nx = self.corners[if k + 1 == len { lo } else { lo + k + 1 }];
                let dc = self.dist[c.v as usize];
                let dn = self.dist[nx.v as usize];
                if dc <= 0.0 {
                    if dn > 0.0 {
                        if dc < 0.0 {
                            self.corners.push(Corner { v: c.v, nbr: c.nbr });
                            let x = self.intersection(c.v, nx.v);
                            self.corners.push(Corner { v: x, nbr: label });
                            exit = Some(x);
                        } else {
                            self.corners.push(Corner { v: c.v, nbr: label });
                            exit = Some(c.v);
                        }
                    } else {
                        if dc == 0.0 && dn == 0.0 {
                            orig_edge_nbr = Some(c.nbr);
                        }
                        self.corners.push(c);
                    }
                } else if dn < 0.0 {
                    let e = self.intersection(c.v, nx.v);
                    self.corners.push(Corner { v: e, nbr: c.nbr });
                    entry = Some(e);
                } else if dn == 0.0 {
                    entry = Some(nx.v);
                }
            }
            let out_len = self.corners.len() - start;
            if let (Some(x), Some(e)) = (exit, entry) {
                let nbr = if out_len >= 3 {
                    f.label
                } else {
                    orig_edge_nbr.unwrap_or(f.label)
                };
                if x != e {
                    self.cap.push((e, x, nbr));
                }
            }
            if out_len >= 3 {
                self.faces[w] = CFace {
                    start: start as u32,
                    len: out_len as u32,
                    ..f
                };
                w += 1;
            } else {
                self.corners.truncate(start);
            }
        }
        self.faces.truncate(w);
        self.close_cap(n, label);
        // Live vertices: those not outside, plus the new intersection points.
        let dist = &self.dist;
        self.live.retain(|&v| dist[v as usize] <= 0.0);
        self.live.extend(self.edge_map.iter().map(|e| e.1));
        self.update_bound();
        ClipOutcome::Clipped
    }

    /// Recomputes the bounding box of the live vertices (centre, half extents).
    fn update_bound(&mut self) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &v in &self.live {
            let p = &self.verts[v as usize];
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let (lo, hi) = (Vector3::from(lo), Vector3::from(hi));
        self.bound = (0.5 * (lo + hi), 0.5 * (hi - lo));
    }

    fn label_is_out(&self, label: u32) -> bool {
        self.out_labels.contains(&label)
    }

    /// Vertex where edge (a, b) crosses the plane, created once per edge so both faces share it exactly.
    fn intersection(&mut self, a: u32, b: u32) -> u32 {
        let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
        if let Some(&(_, v)) = self.edge_map.iter().find(|e| e.0 == key) {
            return v;
        }
        // Interpolate from the inside end point so the result does not depend on the traversal direction.
        let (i, o) = if self.dist[a as usize] < 0.0 {
            (a, b)
        } else {
            (b, a)
        };
        let di = self.dist[i as usize];
        let dout = self.dist[o as usize];
        let t = di / (di - dout);
        let p = self.verts[i as usize] + (self.verts[o as usize] - self.verts[i as usize]) * t;
        let idx = self.verts.len() as u32;
        // No distance is stored for it: the point lies on this plane, and the next clip computes its own.
        self.verts.push(p);
        self.edge_map.push((key, idx));
        idx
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
            for k in 1..l.len() - 1 {
                let b = self.verts[l[k].v as usize] - r;
                let c = self.verts[l[k + 1].v as usize] - r;
                let cr = (b - a).cross(&(c - a));
                area += cr;
                let det = a.dot(&cr);
                v6 += det;
                m += det * (a + b + c);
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
