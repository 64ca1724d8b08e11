//! The stability limit of central differences on the model's mesh (2/omega_max by power
//! iteration), the critical step with the safety factor, the check of a step size, and the
//! smallest element height (the characteristic length, for comparison).

use super::Model;
use crate::assemble::{Assembler, Kinematics};
use crate::error::{FemError, Result};
use crate::mesh::{cross, sub};

impl Model {
    /// Stability limit 2/omega_max of central differences (s), without safety factor.
    pub fn stability_limit_raw(&self) -> f64 {
        self.dt_stable
    }

    /// Largest step to use (s): `safety * 2 / omega_max`.
    pub fn critical_dt(&self) -> f64 {
        self.safety * self.dt_stable
    }

    /// Refuses a step that is not positive or exceeds [`Model::critical_dt`] (the shared rule of
    /// [`cosim_timestep::choose_dt`]).
    pub fn check_dt(&self, dt: f64) -> Result<()> {
        self.choose_dt(Some(dt), 1.0).map(|_| ())
    }

    /// The step to use (s) by the shared time-step rules: `requested` unless it exceeds
    /// [`Model::critical_dt`] (refused), else `dt_safety` × the critical step.
    pub fn choose_dt(&self, requested: Option<f64>, dt_safety: f64) -> Result<f64> {
        use cosim_timestep::DtError;
        cosim_timestep::choose_dt(requested, self.critical_dt(), dt_safety).map_err(|e| {
            FemError::Config(match e {
                DtError::NotPositive(dt) => format!("time step must be > 0 s, got {dt}"),
                DtError::AboveCritical { dt, critical } => format!(
                    "time step {dt:e} s exceeds the critical step {critical:e} s of this mesh (safety factor {} applied)",
                    self.safety
                ),
                other => other.to_string(),
            })
        })
    }

    /// Smallest element height (node to opposite face, m): the LS-DYNA characteristic length.
    pub fn min_height(&self) -> f64 {
        let mut h = f64::INFINITY;
        for (e, t) in self.el.conn.iter().enumerate() {
            let p = t.map(|i| self.mesh.nodes[i as usize]);
            let v3 = 3.0 * self.el.vol[e];
            for skip in 0..4 {
                let f: Vec<[f64; 3]> = (0..4).filter(|&k| k != skip).map(|k| p[k]).collect();
                let n = cross(sub(f[1], f[0]), sub(f[2], f[0]));
                let area = 0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                h = h.min(v3 / area);
            }
        }
        h
    }

    /// omega_max^2 of `M^-1 K` on the free dofs by power iteration (Rayleigh quotient, which
    /// approaches omega_max^2 from below), and the limit 2/omega_max. The linear stiffness is used
    /// in both modes (the tangent at the reference state).
    pub(super) fn stability_limit(&self) -> f64 {
        let n = self.mesh.n_nodes();
        // Deterministic +-1 start vector with content at all wavelengths.
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut x: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                [0, 1, 2].map(|c| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    if self.inv_m[i][c] == 0.0 {
                        0.0
                    } else if state & 1 == 0 {
                        1.0
                    } else {
                        -1.0
                    }
                })
            })
            .collect();
        let mut kx = vec![[0.0; 3]; n];
        // Serial assembly: the reported step must not depend on the thread count.
        let mut serial = Assembler::new(&self.el, 1);
        let mut history: Vec<f64> = Vec::new();
        let mut lam = 0.0;
        for it in 0..300 {
            serial.internal_force(&self.el, &x, self.lame, Kinematics::Linear, &mut kx);
            let (mut xkx, mut xmx) = (0.0, 0.0);
            for i in 0..n {
                for c in 0..3 {
                    xkx += x[i][c] * kx[i][c];
                    xmx += x[i][c] * x[i][c] * self.mass[i];
                }
            }
            lam = xkx / xmx;
            // x <- M^-1 K x, normalised in the M norm.
            let mut norm = 0.0;
            for i in 0..n {
                for c in 0..3 {
                    x[i][c] = kx[i][c] * self.inv_m[i][c];
                    norm += x[i][c] * x[i][c] * self.mass[i];
                }
            }
            let s = 1.0 / norm.sqrt();
            x.iter_mut().flatten().for_each(|a| *a *= s);
            // Converged when the quotient grew by less than 1e-5 over 10 iterations (a single
            // small step can be a plateau before the top modes take over).
            if it >= 30 && (lam - history[it - 10]).abs() <= 1e-5 * lam {
                break;
            }
            history.push(lam);
        }
        2.0 / lam.sqrt()
    }
}

/// The stable step (s) of central differences with stiffness-proportional damping beta (s) taken on
/// the half-step velocity, from the undamped one `undamped` = 2/omega_max:
/// (2/omega_max)·(√(1 + ζ²) − ζ) with ζ = beta·omega_max/2, the damping ratio of the highest mode
/// (Belytschko, Liu & Moran, Nonlinear Finite Elements, §6.2).
pub(super) fn damped_limit(undamped: f64, beta: f64) -> f64 {
    let zeta = beta / undamped;
    undamped * ((1.0 + zeta * zeta).sqrt() - zeta)
}
