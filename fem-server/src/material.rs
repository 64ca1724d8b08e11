//! Isotropic linear elastic material.

use serde::{Deserialize, Serialize};

use crate::error::{FemError, Result};

/// Isotropic elastic constants and density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Young's modulus E (Pa).
    pub young: f64,
    /// Poisson's ratio nu (-), in (-1, 0.5).
    pub poisson: f64,
    /// Mass density rho (kg/m^3).
    pub density: f64,
}

impl Material {
    /// Checks the ranges; the message names the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        if !(self.young > 0.0 && self.young.is_finite()) {
            return Err(FemError::Config(format!(
                "{prefix}.young must be > 0 Pa, got {}",
                self.young
            )));
        }
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(FemError::Config(format!(
                "{prefix}.poisson must lie in (-1, 0.5), got {}",
                self.poisson
            )));
        }
        if !(self.density > 0.0 && self.density.is_finite()) {
            return Err(FemError::Config(format!(
                "{prefix}.density must be > 0 kg/m^3, got {}",
                self.density
            )));
        }
        Ok(())
    }

    /// Lamé constants (lambda, mu) in Pa.
    pub fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.young, self.poisson);
        (
            e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            e / (2.0 * (1.0 + nu)),
        )
    }

    /// Dilatational (P) wave speed sqrt((lambda + 2 mu) / rho) in m/s.
    pub fn p_wave_speed(&self) -> f64 {
        let (l, m) = self.lame();
        ((l + 2.0 * m) / self.density).sqrt()
    }

    /// Bar wave speed sqrt(E / rho) in m/s.
    pub fn bar_wave_speed(&self) -> f64 {
        (self.young / self.density).sqrt()
    }
}
