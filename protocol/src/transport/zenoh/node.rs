//! The zenoh session of this process, and peer liveness from liveliness tokens.
//!
//! Each publisher of a message topic declares the token `<topic>/publisher`; a node follows
//! every token under its run's prefix. A token disappears when its process ends (its link
//! closes) or when its link stays silent for a lease ([`super::settings::LEASE_MS`]), so a
//! killed participant, a crashed host and a cut link all read as "not alive".

use std::collections::HashSet;
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use zenoh::Wait;
use zenoh::sample::SampleKind;

use super::settings::ZenohSettings;
use crate::Error;
use crate::transport::Failure;

/// This process's session in a run.
pub(crate) struct Node {
    pub(super) session: zenoh::Session,
    pub(super) shared: Arc<Shared>,
    _tokens: zenoh::pubsub::Subscriber<()>,
    /// The orchestrator's watch for processes of other runs on its endpoint.
    _strangers: Option<zenoh::pubsub::Subscriber<()>>,
}

/// What the session's callbacks and this process's ports share.
pub(super) struct Shared {
    /// The run's liveliness tokens alive now.
    alive: Mutex<HashSet<String>>,
    /// Counts every sample that arrived for this process (and every token that went): a
    /// listener sleeps until it changes. So any arrival wakes the process, and an explicit
    /// notification is never needed (which saves a message per wake-up across the network).
    arrivals: Mutex<u64>,
    arrived: Condvar,
}

impl Shared {
    fn lock_alive(&self) -> std::sync::MutexGuard<'_, HashSet<String>> {
        self.alive.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Whether the token `key` is alive.
    pub(super) fn is_alive(&self, key: &str) -> bool {
        self.lock_alive().contains(key)
    }

    /// Something arrived: wake the listeners.
    pub(super) fn arrival(&self) {
        *self.arrivals.lock().unwrap_or_else(|p| p.into_inner()) += 1;
        self.arrived.notify_all();
    }

    /// The arrival count now.
    pub(super) fn arrivals(&self) -> u64 {
        *self.arrivals.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Sleeps until the arrival count differs from `seen` or `timeout` passed; returns the
    /// count then.
    pub(super) fn wait_past(&self, seen: u64, timeout: Duration) -> u64 {
        let guard = self.arrivals.lock().unwrap_or_else(|p| p.into_inner());
        let (guard, _) = self
            .arrived
            .wait_timeout_while(guard, timeout, |n| *n == seen)
            .unwrap_or_else(|p| p.into_inner());
        *guard
    }
}

/// A peer: the liveliness token of the publisher of a topic.
#[derive(Debug, Clone)]
pub(crate) struct PeerId(pub(super) String);

/// Why a peer counts as died when its token is gone (the text of the protocol's errors).
pub(crate) const DEAD_PEER: &str =
    "its zenoh session is gone (its process ended, or its link was silent for a lease)";

/// Longest wait for the list of the run's tokens when a session opens.
const HISTORY_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

fn failure(e: impl std::fmt::Display) -> Failure {
    Failure::zenoh(e.to_string())
}

impl Node {
    /// Opens this process's session on `settings` and follows the liveliness tokens under
    /// `prefix` (the run's, e.g. `cosim/<run>/`).
    pub(crate) fn create(settings: &ZenohSettings, prefix: &str) -> Result<Node, Error> {
        let config = settings
            .config()
            .map_err(|e| failure(e).context("configuring zenoh"))?;
        let session = zenoh::open(config).wait().map_err(|e| {
            failure(e).context(format!(
                "opening the session (listen {:?}, connect {:?})",
                settings.listen, settings.connect
            ))
        })?;
        if settings.listen.is_empty() {
            tracing::info!("zenoh session open, connected to {:?}", settings.connect);
        } else {
            tracing::info!("zenoh session open, listening on {:?}", settings.listen);
        }
        let shared = Arc::new(Shared {
            alive: Mutex::new(HashSet::new()),
            arrivals: Mutex::new(0),
            arrived: Condvar::new(),
        });
        let seen = shared.clone();
        let tokens = session
            .liveliness()
            .declare_subscriber(format!("{prefix}**"))
            .history(true)
            .callback(move |s| {
                let key = s.key_expr().as_str().to_string();
                match s.kind() {
                    SampleKind::Put => seen.lock_alive().insert(key),
                    SampleKind::Delete => seen.lock_alive().remove(&key),
                };
                // A peer gone wakes whoever waits, to notice at once.
                seen.arrival();
            })
            .wait()
            .map_err(|e| failure(e).context("following the run's liveliness tokens"))?;
        // The tokens alive now, before anyone asks: the subscriber's history arrives on its own
        // time, and a participant checks its orchestrator's token right after connecting.
        let replies = session
            .liveliness()
            .get(format!("{prefix}**"))
            .timeout(HISTORY_WAIT)
            .wait()
            .map_err(|e| failure(e).context("listing the run's liveliness tokens"))?;
        while let Ok(reply) = replies.recv() {
            if let Ok(s) = reply.result() {
                shared
                    .lock_alive()
                    .insert(s.key_expr().as_str().to_string());
            }
        }
        // The orchestrator names any process of another run that connects to its endpoint: it
        // cannot take part (nothing of this run is addressed to it, and its own orchestrator is
        // not there, so it gives up), but the user should know that runs meet here.
        let strangers = match settings.listen.is_empty() {
            true => None,
            false => {
                let own = prefix.to_string();
                let s = session
                    .liveliness()
                    .declare_subscriber("cosim/**")
                    .callback(move |s| {
                        let key = s.key_expr().as_str();
                        if s.kind() == SampleKind::Put && !key.starts_with(&own) {
                            tracing::warn!(
                                token = key,
                                "a process of another run connected to this run's endpoint; it is not part of this run, and nothing it sends is taken"
                            );
                        }
                    })
                    .wait()
                    .map_err(|e| failure(e).context("watching for other runs"))?;
                Some(s)
            }
        };
        Ok(Node {
            session,
            shared,
            _tokens: tokens,
            _strangers: strangers,
        })
    }

    /// Whether the peer's token is alive.
    pub(crate) fn is_alive(&self, peer: &PeerId) -> bool {
        self.shared.is_alive(&peer.0)
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        // Closing says goodbye on every link, so peers see this process's tokens go at once
        // instead of after a lease.
        if let Err(e) = self.session.close().wait() {
            tracing::debug!("closing the zenoh session: {e}");
        }
    }
}
