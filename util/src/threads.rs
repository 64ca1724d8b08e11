//! Where a coupled run's threads compute: the solvers' rayon pools and, on request, thread
//! placement.
//!
//! Pools. A solver runs its whole loop inside its own pool (`install`), so that each parallel
//! section of a step starts on the calling worker; called from a thread outside the pool, every
//! section would wake a sleeping worker and sleep until it is done — two wake-ups per section,
//! 20–80 µs each on a VM.
//!
//! Placement (`[simulation] pin_threads = true`; the orchestrator passes it to its participants as
//! [`PIN_ENV`]). In a serial step the orchestrator, the DEM and the FEM wake each other four times
//! (PROTOCOL.md). When the woken thread's core is idle, waking it costs an inter-processor
//! interrupt, which on a VM whose idle cores halt at once is 25–40 µs: a protocol round of the test
//! participants takes ~110 µs across cores and ~28 µs with all three processes on one core
//! (`cargo bench -p e2e-tests --bench lockstep -- round/1`, plain and under `taskset -c 0`).
//! Placed, the threads that drive the protocol (the orchestrator's, and the participants' loop
//! threads) share the first core the process may use, and the solvers' other workers use the
//! remaining cores, so that the handshake's wake-ups stay on one core while the steps still
//! compute on all of them. Linux only; elsewhere placement is refused with an error.

use std::io;

/// Environment variable that asks a participant to place its threads (value `1`).
pub const PIN_ENV: &str = "COSIM_PIN_THREADS";

/// True when the environment asks for thread placement ([`PIN_ENV`] = `1`).
pub fn pin_requested() -> bool {
    std::env::var_os(PIN_ENV).is_some_and(|v| v == "1")
}

/// The cores of a placement: one for the protocol threads, the others for the solvers' workers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Placement {
    /// The core the protocol-driving threads share.
    pub protocol: usize,
    /// The cores the other workers may run on (all allowed cores when there is only one).
    pub workers: Vec<usize>,
}

impl Placement {
    /// The placement within the cores the calling thread may run on: the first for the protocol,
    /// the rest for the workers.
    pub fn of_current_thread() -> io::Result<Placement> {
        let allowed = allowed_cpus()?;
        let (&protocol, rest) = allowed
            .split_first()
            .ok_or_else(|| io::Error::other("no CPU allowed"))?;
        let workers = if rest.is_empty() {
            allowed.clone()
        } else {
            rest.to_vec()
        };
        Ok(Placement { protocol, workers })
    }
}

/// The cores the calling thread may run on, ascending.
#[cfg(target_os = "linux")]
pub fn allowed_cpus() -> io::Result<Vec<usize>> {
    // SAFETY: cpu_set_t is plain data; sched_getaffinity writes at most its size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(io::Error::last_os_error());
        }
        Ok((0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect())
    }
}

/// Restricts the calling thread to `cpus`.
#[cfg(target_os = "linux")]
pub fn pin_current_thread(cpus: &[usize]) -> io::Result<()> {
    // SAFETY: as above; pid 0 is the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &c in cpus {
            if c >= libc::CPU_SETSIZE as usize {
                return Err(io::Error::other(format!("CPU {c} out of range")));
            }
            libc::CPU_SET(c, &mut set);
        }
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(io::Error::last_os_error());
        }
    }
    Ok(())
}

#[cfg(not(target_os = "linux"))]
pub fn allowed_cpus() -> io::Result<Vec<usize>> {
    Err(io::Error::other("thread placement needs Linux"))
}

#[cfg(not(target_os = "linux"))]
pub fn pin_current_thread(_: &[usize]) -> io::Result<()> {
    Err(io::Error::other("thread placement needs Linux"))
}

/// A solver's rayon pool: `threads` workers, or rayon's default (RAYON_NUM_THREADS, else one per
/// allowed core); with a placement, its workers start on the placement's worker cores.
pub fn worker_pool(
    threads: Option<usize>,
    placement: Option<&Placement>,
) -> Result<rayon::ThreadPool, String> {
    let mut b = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0));
    if let Some(p) = placement {
        let workers = p.workers.clone();
        b = b.start_handler(move |_| {
            if let Err(e) = pin_current_thread(&workers) {
                tracing::warn!("cannot place a worker thread: {e}");
            }
        });
    }
    b.build()
        .map_err(|e| format!("cannot start the threads: {e}"))
}

/// The placement of this process's threads, or None (with a warning) when it cannot be found: a
/// placement only changes speed, so a run goes on without one.
pub fn placement() -> Option<Placement> {
    Placement::of_current_thread()
        .map_err(|e| tracing::warn!("cannot place the threads: {e}"))
        .ok()
}

/// Moves the calling thread, one that drives the protocol, to the placement's protocol core;
/// logs "threads placed", or warns when it cannot.
pub fn pin_protocol_thread(p: &Placement) {
    match pin_current_thread(&[p.protocol]) {
        Ok(()) => tracing::info!(protocol = p.protocol, workers = ?p.workers, "threads placed"),
        Err(e) => tracing::warn!("cannot place the protocol thread: {e}"),
    }
}

/// Runs a participant's loop `f` on a worker of a fresh pool of `threads` workers. When the
/// environment asks for placement ([`PIN_ENV`]), the workers go to the placement's worker cores and
/// the thread running `f` to its protocol core.
pub fn run_participant<R: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> R + Send,
) -> Result<R, String> {
    let placement = pin_requested().then(placement).flatten();
    let pool = worker_pool(threads, placement.as_ref())?;
    Ok(pool.install(|| {
        if let Some(p) = &placement {
            pin_protocol_thread(p);
        }
        f()
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks: the placement splits the allowed cores into the first (protocol) and the rest
    /// (workers); pinning a thread restricts exactly it, and is undone by pinning it back.
    #[test]
    fn placement_and_pinning() {
        let allowed = allowed_cpus().expect("affinity");
        assert!(!allowed.is_empty());
        let p = Placement::of_current_thread().expect("placement");
        assert_eq!(p.protocol, allowed[0]);
        if allowed.len() > 1 {
            assert_eq!(p.workers, allowed[1..]);
        } else {
            assert_eq!(p.workers, allowed);
        }
        let all = allowed.clone();
        std::thread::spawn(move || {
            pin_current_thread(&[p.protocol]).expect("pin");
            assert_eq!(allowed_cpus().expect("affinity"), vec![p.protocol]);
            pin_current_thread(&allowed).expect("unpin");
            assert_eq!(allowed_cpus().expect("affinity"), allowed);
        })
        .join()
        .expect("thread");
        // Placement of a spawned thread does not leak into this one.
        assert_eq!(allowed_cpus().expect("affinity"), all);
    }

    /// Checks: a pool with a placement starts its workers on the worker cores, and
    /// `run_participant` without the environment variable leaves the loop thread unpinned.
    #[test]
    fn pool_workers_are_placed() {
        let p = Placement::of_current_thread().expect("placement");
        let pool = worker_pool(Some(2), Some(&p)).expect("pool");
        let seen = pool.broadcast(|_| allowed_cpus().expect("affinity"));
        assert!(seen.iter().all(|s| *s == p.workers), "{seen:?} vs {p:?}");
        let all = allowed_cpus().expect("affinity");
        if !pin_requested() {
            let inside =
                run_participant(Some(1), || allowed_cpus().expect("affinity")).expect("pool");
            assert_eq!(inside, all);
        }
    }
}
