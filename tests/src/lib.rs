//! Test-only helpers shared by the end-to-end tests, the benchmark and the test participant:
//! the known array contents the test participants exchange, so that any corruption, any
//! off-by-one step and any mix-up between runs shows.

/// Interface node `i` of the test FEM: exact in f64.
pub fn reference_node(i: usize) -> [f64; 3] {
    [i as f64, 2.0 * i as f64, 0.5]
}

/// Position and velocity of interface node `i` at step `k`, as the test FEM publishes them.
pub fn test_kinematics(k: u64, i: usize) -> ([f64; 3], [f64; 3]) {
    (
        [i as f64, k as f64, 0.25 + i as f64],
        [k as f64 * 0.5, -(i as f64), 1.0],
    )
}

/// Force on interface node `i` from DEM step `n`, as the test DEM publishes it.
pub fn test_force(n: u64, i: usize) -> [f64; 3] {
    [n as f64, i as f64, -(n as f64) - i as f64]
}

/// CLOCK_MONOTONIC in nanoseconds: comparable between processes on one machine.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}
