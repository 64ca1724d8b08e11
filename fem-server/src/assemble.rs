//! Internal-force assembly over all elements, serial or with rayon threads, without data races
//! and deterministic for a fixed thread count.
//!
//! Parallel scheme: the element list is cut into one contiguous chunk per thread (at most one per
//! [`MIN_ELEMENTS_PER_THREAD`] elements). Each chunk
//! scatters into its own buffer that covers only the node range `[lo, hi]` its elements touch
//! (narrow when nodes and elements are numbered coherently, as the box and sleeper meshers do and
//! as `Model` ensures by sorting elements). The buffers are then summed per node in chunk order,
//! so the floating-point summation order depends only on the number of chunks.

use std::ops::Range;

use rayon::prelude::*;

use crate::element::{Elements, Lame};

/// Which constitutive kernel to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kinematics {
    /// Small strain, linear elasticity.
    Linear,
    /// Total Lagrangian, St. Venant–Kirchhoff.
    Nonlinear,
}

#[derive(Debug, Clone)]
struct Chunk {
    elems: Range<usize>,
    lo: usize,
    buf: Vec<[f64; 3]>,
}

/// Reusable assembly workspace for one thread count.
#[derive(Debug, Clone, Default)]
pub struct Assembler {
    threads: usize,
    chunks: Vec<Chunk>,
}

const NODE_BLOCK: usize = 4096;

/// Fewest elements worth a thread of their own. Below ~10 000 tetrahedra a second thread costs
/// more (waking it, summing the chunk buffers) than it saves: measured on the 2-core machine,
/// `fem-server solve` of 4 860 tets takes 78 µs per step on one thread and 105 µs on two; of
/// 7 200 tets the same on both; of 54 000 tets 1.4× less wall on two.
pub const MIN_ELEMENTS_PER_THREAD: usize = 8192;

impl Assembler {
    /// Workspace for `threads` threads, of which it uses at most one per
    /// [`MIN_ELEMENTS_PER_THREAD`] elements (one = serial scatter, no buffers).
    pub fn new(el: &Elements, threads: usize) -> Self {
        let threads = threads.max(1);
        let parts = threads.min(el.len() / MIN_ELEMENTS_PER_THREAD);
        let mut chunks = Vec::new();
        if parts > 1 {
            let n = el.len();
            for k in 0..parts {
                let elems = (k * n / parts)..((k + 1) * n / parts);
                let (mut lo, mut hi) = (usize::MAX, 0usize);
                for t in &el.conn[elems.clone()] {
                    for &i in t {
                        lo = lo.min(i as usize);
                        hi = hi.max(i as usize);
                    }
                }
                if lo > hi {
                    lo = 0;
                    hi = 0;
                }
                chunks.push(Chunk {
                    elems,
                    lo,
                    buf: vec![[0.0; 3]; hi - lo + 1],
                });
            }
        }
        Assembler { threads, chunks }
    }

    /// Thread count this workspace was built for (it may use fewer).
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// `out = f_int(u)`: the sum of element internal forces (N) at displacement `u` (m).
    pub fn internal_force(
        &mut self,
        el: &Elements,
        u: &[[f64; 3]],
        m: Lame,
        kin: Kinematics,
        out: &mut [[f64; 3]],
    ) {
        if self.chunks.is_empty() {
            out.fill([0.0; 3]);
            scatter(el, 0..el.len(), u, m, kin, out, 0);
            return;
        }
        self.chunks.par_iter_mut().for_each(|c| {
            c.buf.fill([0.0; 3]);
            scatter(el, c.elems.clone(), u, m, kin, &mut c.buf, c.lo);
        });
        let chunks = &self.chunks;
        out.par_chunks_mut(NODE_BLOCK)
            .enumerate()
            .for_each(|(b, block)| {
                let start = b * NODE_BLOCK;
                let end = start + block.len();
                block.fill([0.0; 3]);
                for c in chunks {
                    let (lo, hi) = (c.lo.max(start), (c.lo + c.buf.len()).min(end));
                    for i in lo..hi {
                        let s = c.buf[i - c.lo];
                        let o = &mut block[i - start];
                        o[0] += s[0];
                        o[1] += s[1];
                        o[2] += s[2];
                    }
                }
            });
    }
}

/// Scatters the forces of elements `range` into `out[node - lo]`.
#[inline]
fn scatter(
    el: &Elements,
    range: Range<usize>,
    u: &[[f64; 3]],
    m: Lame,
    kin: Kinematics,
    out: &mut [[f64; 3]],
    lo: usize,
) {
    match kin {
        Kinematics::Linear => {
            for e in range {
                add4(out, el.conn[e], lo, el.forces_linear(e, u, m));
            }
        }
        Kinematics::Nonlinear => {
            for e in range {
                add4(out, el.conn[e], lo, el.forces_nonlinear(e, u, m));
            }
        }
    }
}

#[inline(always)]
fn add4(out: &mut [[f64; 3]], t: [u32; 4], lo: usize, f: [[f64; 3]; 4]) {
    for a in 0..4 {
        let o = &mut out[t[a] as usize - lo];
        o[0] += f[a][0];
        o[1] += f[a][1];
        o[2] += f[a][2];
    }
}
