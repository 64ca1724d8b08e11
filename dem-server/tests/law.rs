//! Shear law: growth by ks·v·dt per step under constant sliding, the Coulomb cap, rotation of the history with
//! the normal, and independence of the histories of two contacts (the YADE ≤ 2023 shared-variable bug).
//! The law is a few multiply-adds per step: tolerances are round-off, 1e-12 relative.

use dem::contact::geometry::ContactGeom;
use dem::contact::law::{RelKin, ShearState, twist_cap, twist_stiffness, volumetric};
use dem::contact::material::{Material, combine};
use nalgebra::{UnitQuaternion, Vector3};

fn geom(n: Vector3<f64>) -> ContactGeom {
    ContactGeom {
        volume: 1e-7,
        centroid: Vector3::zeros(),
        normal: n,
        area: 1e-2,
    }
}

#[test]
fn shear_grows_by_ks_v_dt_until_the_cap() {
    let m = combine(
        &Material::new("a", 1e8, 0.25, 0.5, 1000.0),
        &Material::new("b", 1e8, 0.25, 0.5, 1000.0),
    );
    let (v, dt) = (1e-3, 1e-5);
    let g = geom(Vector3::z());
    let kin = RelKin {
        v_rel: Vector3::new(v, 0.0, 0.0),
        omega_sum: Vector3::zeros(),
        omega_rel: Vector3::zeros(),
    };
    let mut st = ShearState::default();
    let fn_ = m.kn * g.volume;
    let cap = m.tan_phi * fn_;
    let inc = m.ks * v * dt;
    let mut capped_at = None;
    for k in 1..=4000 {
        let f = volumetric(&g, &m, &kin, 1.0, dt, &mut st);
        assert!((f.normal.z - fn_).abs() < 1e-12 * fn_);
        let expect = (k as f64 * inc).min(cap);
        assert!(
            (f.shear.norm() - expect).abs() < 1e-12 * expect.max(inc),
            "step {k}: {} vs {expect}",
            f.shear.norm()
        );
        assert!(f.shear.x < 0.0, "shear opposes the relative motion of B");
        if k as f64 * inc >= cap && capped_at.is_none() {
            capped_at = Some(k);
        }
    }
    assert!(
        capped_at.is_some(),
        "the cap must be reached in the test window"
    );
}

#[test]
fn shear_history_rotates_with_the_normal_and_is_per_contact() {
    let m = combine(
        &Material::new("a", 1e8, 0.25, 1.2, 1000.0),
        &Material::new("b", 1e8, 0.25, 1.2, 1000.0),
    );
    let dt = 1e-5;
    let mut st1 = ShearState::default();
    let mut st2 = ShearState::default();
    let kin = RelKin {
        v_rel: Vector3::new(1e-3, 0.0, 0.0),
        omega_sum: Vector3::zeros(),
        omega_rel: Vector3::zeros(),
    };
    let f1 = volumetric(&geom(Vector3::z()), &m, &kin, 1.0, dt, &mut st1);
    // A second, static contact is untouched by the first one's history.
    let still = RelKin {
        v_rel: Vector3::zeros(),
        omega_sum: Vector3::zeros(),
        omega_rel: Vector3::zeros(),
    };
    let f2 = volumetric(&geom(Vector3::z()), &m, &still, 1.0, dt, &mut st2);
    assert_eq!(f2.shear, Vector3::zeros());
    // Tilt the normal by 1e-3 rad about y with no further sliding: the history follows the rotation (first
    // order, error O(θ²) = 1e-6 relative) and stays tangential to round-off.
    let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 1e-3);
    let n2 = q * Vector3::z();
    let f = volumetric(&geom(n2), &m, &still, 1.0, dt, &mut st1);
    let expect = q * f1.shear;
    assert!(
        (f.shear - expect).norm() < 2e-6 * f1.shear.norm(),
        "{:?} vs {:?}",
        f.shear,
        expect
    );
    assert!(f.shear.dot(&n2).abs() < 1e-12 * f1.shear.norm());
}

/// Twisting moment: grows by k_t·ω·dt per step against a relative spin about the normal, with
/// k_t = ks·A/(2π), until the full-slip cap (2/3)·tanφ·Fn·√(A/π); a relative rotation about an axis in the
/// contact plane (rolling, which the overlap's geometry resists) leaves it untouched.
#[test]
fn twisting_moment_grows_by_kt_omega_dt_until_the_cap() {
    let m = combine(
        &Material::new("a", 1e8, 0.25, 0.5, 1000.0),
        &Material::new("b", 1e8, 0.25, 0.5, 1000.0),
    );
    let (w, dt) = (0.01, 1e-5);
    let g = geom(Vector3::z());
    let spin = RelKin {
        v_rel: Vector3::zeros(),
        omega_sum: Vector3::zeros(),
        omega_rel: Vector3::new(0.3, -0.2, w),
    };
    let fn_ = m.kn * g.volume;
    let cap = twist_cap(m.tan_phi, fn_, g.area);
    let inc = twist_stiffness(m.ks, g.area) * w * dt;
    assert!(
        cap > 10.0 * inc,
        "the test must take several steps to the cap"
    );
    let mut st = ShearState::default();
    for k in 1..=(2.0 * cap / inc) as usize {
        let f = volumetric(&g, &m, &spin, 1.0, dt, &mut st);
        let expect = (k as f64 * inc).min(cap);
        assert!((f.torque.norm() - expect).abs() < 1e-12 * expect);
        assert!(
            f.torque.z < 0.0,
            "the moment opposes B's spin relative to A"
        );
        assert_eq!(f.torque.x, 0.0);
        assert_eq!(f.torque.y, 0.0);
    }
    let roll = RelKin {
        v_rel: Vector3::zeros(),
        omega_sum: Vector3::zeros(),
        omega_rel: Vector3::new(1.0, 0.5, 0.0),
    };
    let mut st = ShearState::default();
    let f = volumetric(&g, &m, &roll, 1.0, dt, &mut st);
    assert_eq!(f.torque, Vector3::zeros());
}
