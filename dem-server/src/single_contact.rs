//! One contact between two particles given in global coordinates (the `dem-server contact` command).
//!
//! Input JSON: `{"a": {"vertices": [[x,y,z],…], "young": kn, "poisson": ks_over_kn, "friction_angle": rad},
//! "b": {…}}`, where b may instead give `"triangle": [[x,y,z]×3]` (a FEM particle with outward normal
//! (v1−v0)×(v2−v0), extruded against it by `thickness` m, default the scene's 0.5·√(2A),
//! [`DEFAULT_THICKNESS_FACTOR`]). The triangle is a free prism (no neighbours to bound it) evaluated by the
//! scene's query, [`stone_prism`]. Names follow YADE's PolyhedraMat.
//! The contact is evaluated as a new one: the shear force of a first contact step with no relative motion is 0.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::contact::geometry::{Placed, Scratch, poly_poly};
use crate::contact::law::{RelKin, ShearState, volumetric};
use crate::contact::material::{Material, combine};
use crate::contact::stone_prism;
use crate::error::{DemError, Result};
use crate::fem_surface::{DEFAULT_THICKNESS_FACTOR, Prism, prism_thickness};
use crate::geom::Polyhedron;

/// One particle of the input.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleIn {
    #[serde(default)]
    pub vertices: Option<Vec<[f64; 3]>>,
    #[serde(default)]
    pub triangle: Option<[[f64; 3]; 3]>,
    #[serde(default)]
    pub thickness: Option<f64>,
    /// Volumetric stiffness kn (N/m³).
    pub young: f64,
    /// ks/kn ratio.
    #[serde(default = "quarter")]
    pub poisson: f64,
    /// Friction angle (rad).
    #[serde(default = "half")]
    pub friction_angle: f64,
}

fn quarter() -> f64 {
    0.25
}
fn half() -> f64 {
    0.5
}

/// The input file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactIn {
    pub a: ParticleIn,
    pub b: ParticleIn,
}

/// The output.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ContactOut {
    pub contact: bool,
    pub volume: f64,
    pub centroid: [f64; 3],
    /// A to B.
    pub normal: [f64; 3],
    /// On B.
    pub normal_force: [f64; 3],
    /// On B.
    pub shear_force: [f64; 3],
}

fn material(p: &ParticleIn, which: &str) -> Result<Material> {
    let m = Material::new(which, p.young, p.poisson, p.friction_angle, 1000.0);
    m.validate(which).map_err(DemError::Config)?;
    Ok(m)
}

fn poly(p: &ParticleIn, which: &str) -> Result<(Polyhedron, crate::geom::Placement)> {
    let v = p
        .vertices
        .as_ref()
        .ok_or_else(|| DemError::Config(format!("{which}: 'vertices' is missing")))?;
    let pts: Vec<Vector3<f64>> = v.iter().map(|x| Vector3::from(*x)).collect();
    Polyhedron::from_vertices(&pts).map_err(|e| DemError::Config(format!("{which}: {e}")))
}

/// Evaluates the contact described by `input`.
pub fn evaluate(input: &ContactIn) -> Result<ContactOut> {
    let ma = material(&input.a, "a")?;
    let mb = material(&input.b, "b")?;
    if input.a.triangle.is_some() {
        return Err(DemError::Config(
            "a: must be a polyhedron ('vertices'); only b may be a triangle".into(),
        ));
    }
    let (pa, la) = poly(&input.a, "a")?;
    let a = Placed {
        shape: &pa,
        pos: la.centroid,
        rot: la.rotation.to_rotation_matrix().into_inner(),
    };
    let mut s = Scratch::default();
    let g = match (&input.b.triangle, &input.b.vertices) {
        (Some(_), Some(_)) => {
            return Err(DemError::Config(
                "b: give either 'vertices' or 'triangle', not both".into(),
            ));
        }
        (Some(t), None) => {
            let c = t.map(Vector3::from);
            let default_thickness = prism_thickness(&c, DEFAULT_THICKNESS_FACTOR)
                .ok_or_else(|| DemError::Config("b: the triangle has zero area".into()))?;
            let th = input.b.thickness.unwrap_or(default_thickness);
            if !(th > 0.0) {
                return Err(DemError::Config("b: thickness must be > 0".into()));
            }
            stone_prism(&a, &Prism::new(c, th), &mut s).map(|c| c.geom)
        }
        _ => {
            let (pb, lb) = poly(&input.b, "b")?;
            let b = Placed {
                shape: &pb,
                pos: lb.centroid,
                rot: lb.rotation.to_rotation_matrix().into_inner(),
            };
            poly_poly(&a, &b, &mut s)
        }
    };
    let Some(g) = g else {
        return Ok(ContactOut {
            contact: false,
            volume: 0.0,
            centroid: [0.0; 3],
            normal: [0.0; 3],
            normal_force: [0.0; 3],
            shear_force: [0.0; 3],
        });
    };
    let pm = combine(&ma, &mb);
    let mut st = ShearState::default();
    let kin = RelKin {
        v_rel: Vector3::zeros(),
        omega_sum: Vector3::zeros(),
        omega_rel: Vector3::zeros(),
    };
    let f = volumetric(&g, &pm, &kin, 1.0, 0.0, &mut st);
    Ok(ContactOut {
        contact: true,
        volume: g.volume,
        centroid: g.centroid.into(),
        normal: g.normal.into(),
        normal_force: f.normal.into(),
        shear_force: f.shear.into(),
    })
}
