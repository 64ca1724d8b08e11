//! Grading curves (percentage passing by mass against sieve size) and sampling of stone sizes from them.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{DemError, Result};

/// A grading curve: (sieve size in m, fraction passing by mass in 0..1), increasing in both.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grading {
    pub points: Vec<(f64, f64)>,
}

impl Grading {
    /// EN 13450 31.5/50 mm, category A: the middle of each band (22.4: 0–3 → 0 is used so that the curve starts
    /// at zero; 31.5: 1–25 → 13 %; 40: 30–65 → 47.5 %; 50: 70–99 → 84.5 %; 63: 100 %).
    pub fn en13450_31_5_50() -> Grading {
        Grading {
            points: vec![
                (0.0224, 0.0),
                (0.0315, 0.13),
                (0.040, 0.475),
                (0.050, 0.845),
                (0.063, 1.0),
            ],
        }
    }

    /// Checks that the curve is usable; `what` names it in the message.
    pub fn validate(&self, what: &str) -> Result<()> {
        let p = &self.points;
        if p.len() < 2 {
            return Err(DemError::Config(format!(
                "{what}: a grading needs at least 2 points"
            )));
        }
        for w in p.windows(2) {
            if !(w[1].0 > w[0].0 && w[1].1 >= w[0].1) {
                return Err(DemError::Config(format!(
                    "{what}: sizes must increase and passing must not decrease"
                )));
            }
        }
        if p[0].0 <= 0.0 || p[0].1 != 0.0 || (p[p.len() - 1].1 - 1.0).abs() > 1e-12 {
            return Err(DemError::Config(format!(
                "{what}: passing must go from 0 to 1 (100 %) and sizes be > 0"
            )));
        }
        Ok(())
    }

    /// Sieve size with mass-weighted probability (inverse transform of the piecewise-linear curve).
    fn sample_by_mass(&self, u: f64) -> f64 {
        let p = &self.points;
        for w in p.windows(2) {
            if u <= w[1].1 && w[1].1 > w[0].1 {
                let t = (u - w[0].1) / (w[1].1 - w[0].1);
                return w[0].0 + t * (w[1].0 - w[0].0);
            }
        }
        p[p.len() - 1].0
    }

    /// Sieve size of one stone such that a large sample has this mass grading: sizes drawn by mass are accepted
    /// with probability (d_min/d)³, since the number of stones per unit mass scales as 1/d³.
    pub fn sample<R: Rng>(&self, rng: &mut R) -> f64 {
        let dmin = self.points[0].0;
        loop {
            let d = self.sample_by_mass(rng.random::<f64>());
            if rng.random::<f64>() <= (dmin / d).powi(3) {
                return d;
            }
        }
    }
}
