//! Material parameters of particle groups and their combination for a contact (YADE PolyhedraMat convention).

use serde::{Deserialize, Serialize};

/// Parameters of one particle group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name used in the configuration to refer to this group.
    pub name: String,
    /// Volumetric normal stiffness kn (N/m³): the normal force is kn·V. YADE calls it `young`.
    pub kn: f64,
    /// Ratio ks/kn (numerically; ks is a plain shear spring in N/m). YADE calls it `poisson`.
    #[serde(default = "default_ks_ratio")]
    pub ks_ratio: f64,
    /// Friction angle (rad).
    #[serde(default = "default_friction")]
    pub friction_angle: f64,
    /// Density (kg/m³); unused for walls and FEM particles.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Coefficient of restitution of the normal viscous damping (0 < e ≤ 1); absent = no viscous damping.
    #[serde(default)]
    pub restitution: Option<f64>,
}

fn default_ks_ratio() -> f64 {
    0.25
}
fn default_friction() -> f64 {
    0.5
}
fn default_density() -> f64 {
    2700.0
}

impl Material {
    /// A material with the given stiffness, ratio, friction angle and density, no viscous damping.
    pub fn new(name: &str, kn: f64, ks_ratio: f64, friction_angle: f64, density: f64) -> Self {
        Material {
            name: name.into(),
            kn,
            ks_ratio,
            friction_angle,
            density,
            restitution: None,
        }
    }

    /// Checks the ranges; `what` names the place in the configuration.
    pub fn validate(&self, what: &str) -> Result<(), String> {
        let bad = |k: &str, v: f64| {
            Err(format!(
                "{what}: material '{}': {k} = {v} is out of range",
                self.name
            ))
        };
        if !(self.kn > 0.0 && self.kn.is_finite()) {
            return bad("kn", self.kn);
        }
        if !(self.ks_ratio >= 0.0 && self.ks_ratio.is_finite()) {
            return bad("ks_ratio", self.ks_ratio);
        }
        if !(0.0..std::f64::consts::FRAC_PI_2).contains(&self.friction_angle) {
            return bad("friction_angle", self.friction_angle);
        }
        if !(self.density > 0.0 && self.density.is_finite()) {
            return bad("density", self.density);
        }
        if let Some(e) = self.restitution
            && !(e > 0.0 && e <= 1.0)
        {
            return bad("restitution", e);
        }
        Ok(())
    }
}

/// Parameters of one contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairMaterial {
    /// kn = k₁k₂/(k₁+k₂) (N/m³).
    pub kn: f64,
    /// ks = s₁s₂/(s₁+s₂) with sᵢ = knᵢ·ratioᵢ (N/m).
    pub ks: f64,
    /// tan(min(φ₁, φ₂)).
    pub tan_phi: f64,
    /// Damping ratio ζ of the normal dashpot, from the smaller restitution coefficient; 0 = none.
    pub zeta: f64,
}

fn series(a: f64, b: f64) -> f64 {
    if a + b > 0.0 { a * b / (a + b) } else { 0.0 }
}

/// Damping ratio giving restitution e for a linear spring–dashpot: ζ = −ln e / √(π² + ln² e).
pub fn zeta_from_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

/// Combines two materials in series (stiffnesses), by minimum (friction angle, restitution).
pub fn combine(a: &Material, b: &Material) -> PairMaterial {
    let e = match (a.restitution, b.restitution) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    };
    PairMaterial {
        kn: series(a.kn, b.kn),
        ks: series(a.kn * a.ks_ratio, b.kn * b.ks_ratio),
        tan_phi: a.friction_angle.min(b.friction_angle).tan(),
        zeta: e.map_or(0.0, zeta_from_restitution),
    }
}
