//! Volumetric contact law (Eliáš): normal force kn·V (+ optional dashpot), incremental shear spring with rotation
//! of the history and a Coulomb cap, and a twisting spring–slider about the normal. Forces and moments are
//! those acting on B; A gets the opposite.
//!
//! Why a twisting moment: the law acts at one point, the overlap's centroid, while the overlap is a patch.
//! Rolling (rotation about an axis in the patch) is resisted by the geometry itself: it deepens one side of
//! the patch and shallows the other, the centroid moves towards the deeper side, and kn·V there gives the
//! moment kn·I_patch·θ, the same as a distributed spring of kn per unit area and depth would. Rotation about
//! the normal changes neither the volume nor the centroid, so a point law has no stiffness against it, and
//! Cundall's damping, which scales the unbalanced force, cannot stop motion that meets no force: a stone
//! lying on a face would keep twisting for ever. The shear spring ks (N/m), spread evenly over the patch of
//! area A (taken as a disc of radius R = √(A/π)), gives the twisting stiffness ∫ (ks/A)·r² dA = ks·A/(2π) and,
//! at full slip under an even pressure, the Coulomb moment (2/3)·tanφ·Fn·R.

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
    /// Twisting moment on B about `normal` (N·m).
    pub twist: f64,
}

/// Relative motion at the contact point.
#[derive(Clone, Copy, Debug)]
pub struct RelKin {
    /// Velocity of B's material point at c minus A's (m/s).
    pub v_rel: Vector3<f64>,
    /// ω_A + ω_B (rad/s), for the twist of the shear history.
    pub omega_sum: Vector3<f64>,
    /// ω_B − ω_A (rad/s), for the twisting moment.
    pub omega_rel: Vector3<f64>,
}

/// Force on B: normal and shear parts (N), acting at the centroid, and the twisting moment on B (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    pub normal: Vector3<f64>,
    pub shear: Vector3<f64>,
    pub torque: Vector3<f64>,
}

/// Twisting stiffness (N·m/rad) of a patch of area `area` (m²) under the shear spring `ks` (N/m) spread
/// evenly over a disc of that area: ks·A/(2π).
pub fn twist_stiffness(ks: f64, area: f64) -> f64 {
    ks * area / (2.0 * std::f64::consts::PI)
}

/// Largest twisting moment (N·m) of a disc of area `area` (m²) in full slip under the even pressure of the
/// normal force `fn_mag` (N): (2/3)·tanφ·Fn·√(A/π).
pub fn twist_cap(tan_phi: f64, fn_mag: f64, area: f64) -> f64 {
    2.0 / 3.0 * tan_phi * fn_mag * (area / std::f64::consts::PI).sqrt()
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
    // The twisting moment is a scalar about the normal, so a tilting normal carries it along unchanged.
    let mut twist = if st.active { st.twist } else { 0.0 };
    twist -= twist_stiffness(m.ks, g.area) * dt * kin.omega_rel.dot(&n);
    let twist_max = twist_cap(m.tan_phi, fn_mag, g.area);
    twist = twist.clamp(-twist_max, twist_max);
    st.fs = fs;
    st.normal = n;
    st.active = true;
    st.twist = twist;
    ContactForce {
        normal: n * fn_mag,
        shear: fs,
        torque: n * twist,
    }
}
