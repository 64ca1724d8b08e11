//! Volumetric contact law (Eliáš): normal force kn·V (+ optional dashpot), incremental shear spring with rotation
//! of the history and a Coulomb cap. Forces are those acting on B; A gets the opposite.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::geometry::ContactGeom;
use super::material::PairMaterial;

/// History of one contact (it belongs to the contact, not to the law).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShearState {
    /// Shear force on B (N), world frame, tangential to `normal`.
    pub fs: Vector3<f64>,
    /// Normal of the previous step.
    pub normal: Vector3<f64>,
    /// Whether the contact was in overlap at the previous step.
    pub active: bool,
}

/// Relative motion at the contact point.
#[derive(Clone, Copy, Debug)]
pub struct RelKin {
    /// Velocity of B's material point at c minus A's (m/s).
    pub v_rel: Vector3<f64>,
    /// ω_A + ω_B (rad/s), for the twist of the shear history.
    pub omega_sum: Vector3<f64>,
}

/// Force on B: normal and shear parts (N).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    pub normal: Vector3<f64>,
    pub shear: Vector3<f64>,
}

/// Evaluates the law and updates the shear history. `m_eff` (kg) is the reduced mass for the dashpot.
pub fn volumetric(
    g: &ContactGeom,
    m: &PairMaterial,
    kin: &RelKin,
    m_eff: f64,
    dt: f64,
    st: &mut ShearState,
) -> ContactForce {
    let n = g.normal;
    let vn = kin.v_rel.dot(&n);
    let mut fn_mag = m.kn * g.volume;
    if m.zeta > 0.0 {
        // Dashpot c = 2ζ√(m k) on the tangent stiffness k = kn·A of the volumetric spring.
        let c = 2.0 * m.zeta * (m_eff * m.kn * g.area).sqrt();
        fn_mag = (fn_mag - c * vn).max(0.0);
    }
    let mut fs = if st.active {
        // Rotate the history with the normal (n_old × n_new) and the mean twist about it, then re-project.
        let mut f = st.fs;
        let tilt = st.normal.cross(&n);
        f -= f.cross(&tilt);
        let twist = (0.5 * dt * st.normal.dot(&kin.omega_sum)) * st.normal;
        f -= f.cross(&twist);
        f - n * n.dot(&f)
    } else {
        Vector3::zeros()
    };
    let vt = kin.v_rel - n * vn;
    fs -= m.ks * dt * vt;
    let cap = m.tan_phi * fn_mag;
    let fs_len = fs.norm();
    if fs_len > cap {
        fs = if fs_len > 0.0 && cap > 0.0 {
            fs * (cap / fs_len)
        } else {
            Vector3::zeros()
        };
    }
    st.fs = fs;
    st.normal = n;
    st.active = true;
    ContactForce {
        normal: n * fn_mag,
        shear: fs,
    }
}
