//! Leap-frog integration with Cundall local damping and angular-momentum based rotation of aspherical bodies.
//!
//! Translation: v(t+dt/2) = v(t−dt/2) + dt·a, x(t+dt) = x(t) + dt·v(t+dt/2), with a = F/m + g damped as
//! aᵢ ← aᵢ(1 − λ·sign(aᵢ·vᵢ)) using the velocity extrapolated to t (second-order Cundall damping).
//! Rotation (Fincham's leap-frog in the principal frame): L(t) = L(t−dt/2) + dt/2·T gives ω_b(t) and q̇(t),
//! q(t+dt/2) = q + dt/2·q̇(t); L(t+dt/2) = L(t−dt/2) + dt·T gives ω_b(t+dt/2) and q̇(t+dt/2) at q(t+dt/2);
//! q(t+dt) = q + dt·q̇(t+dt/2), normalised. Torques are damped as Tᵢ ← Tᵢ(1 − λ·sign(Tᵢ ωᵢ)).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::body::{Body, Motion};

#[inline]
fn damp(f: Vector3<f64>, v: Vector3<f64>, lambda: f64) -> Vector3<f64> {
    if lambda == 0.0 {
        return f;
    }
    Vector3::from_fn(|i, _| {
        f[i] * (1.0 - lambda * (f[i] * v[i]).signum() * ((f[i] * v[i]) != 0.0) as u8 as f64)
    })
}

/// dq/dt for body angular velocity w_b: ½ q ⊗ (0, w_b).
#[inline]
fn qdot(q: &Quaternion<f64>, wb: &Vector3<f64>) -> Quaternion<f64> {
    q * Quaternion::new(0.0, wb.x, wb.y, wb.z) * 0.5
}

/// Advances a translation by dt (the first line of the scheme above): position `pos` (m) at t to t+dt and
/// velocity `vel` (m/s) at t−dt/2 to t+dt/2, under force `f` (N) on mass `mass` (kg), gravity `g` (m/s²) and
/// Cundall damping λ.
#[inline]
pub fn translate(
    pos: &mut Vector3<f64>,
    vel: &mut Vector3<f64>,
    f: Vector3<f64>,
    mass: f64,
    g: Vector3<f64>,
    lambda: f64,
    dt: f64,
) {
    let acc = f / mass + g;
    let acc = damp(acc, *vel + 0.5 * dt * acc, lambda);
    *vel += dt * acc;
    *pos += dt * *vel;
}

/// Advances one body by dt under force `f` and torque `t` (world), gravity `g`, damping λ.
pub fn advance(
    b: &mut Body,
    f: Vector3<f64>,
    t: Vector3<f64>,
    g: Vector3<f64>,
    lambda: f64,
    dt: f64,
) {
    match b.motion {
        Motion::Fixed => {
            b.vel = Vector3::zeros();
            b.angvel = Vector3::zeros();
            b.angmom = Vector3::zeros();
            return;
        }
        Motion::Driven {
            velocity,
            angular_velocity,
        } => {
            b.vel = velocity;
            b.angvel = angular_velocity;
            b.pos += dt * velocity;
            b.ori = UnitQuaternion::from_scaled_axis(dt * angular_velocity) * b.ori;
            return;
        }
        Motion::Free => {}
    }
    translate(&mut b.pos, &mut b.vel, f, b.mass, g, lambda, dt);

    let t = damp(t, b.angvel, lambda);
    let q = *b.ori.quaternion();
    let r_inv = b.ori.inverse();
    let l_now = b.angmom + 0.5 * dt * t;
    let wb_now = (r_inv * l_now).component_div(&b.inertia);
    let q_half = q + qdot(&q, &wb_now) * (0.5 * dt);
    b.angmom += dt * t;
    let q_half_unit = UnitQuaternion::from_quaternion(q_half);
    let wb_half = (q_half_unit.inverse() * b.angmom).component_div(&b.inertia);
    let q_new = q + qdot(&q_half, &wb_half) * dt;
    b.ori = UnitQuaternion::from_quaternion(q_new);
    b.angvel = q_half_unit * wb_half;
}
