//! The iceoryx2 node of this process: creation, peer liveness, dead-node cleanup, and the
//! listing of a run's services and nodes (for leak checks).

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::Error;
use crate::transport::Failure;

pub(super) type IpcNode = iceoryx2::node::Node<ipc::Service>;

/// This process's endpoint of a run.
pub(crate) struct Node {
    pub(super) inner: IpcNode,
}

/// The node of a peer (the publisher of a service), for liveness checks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PeerId(pub(super) UniqueNodeId);

/// Why a peer counts as died when its node is dead or gone (the text of the protocol's errors).
pub(crate) const DEAD_PEER: &str = "its iceoryx2 node is dead";

/// Silences iceoryx2's own logging (its "no config file" warning on every start) unless
/// `IOX2_LOG_LEVEL` asks for more.
fn init_logging() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

impl Node {
    /// Creates the node of this process; `label` names it in listings (not unique, not matched).
    pub(crate) fn create(label: &str) -> Result<Node, Error> {
        init_logging();
        let name = NodeName::new(label)
            .map_err(|e| Failure::new(e).context(format!("node name '{label}'")))?;
        // iceoryx2 would remove dead nodes' resources silently as the node is created; this
        // does it right after, to say so.
        let mut config = Config::global_config().clone();
        config.global.node.cleanup_dead_nodes_on_creation = false;
        let inner = NodeBuilder::new()
            .name(&name)
            .config(&config)
            // The participants never get SIGINT from the terminal (own process group) and the
            // orchestrator handles it itself; iceoryx2 must not swallow it.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| Failure::new(e).context("creating node"))?;
        let node = Node { inner };
        let (cleaned, failed) = node.cleanup_dead_nodes();
        if cleaned > 0 || failed > 0 {
            tracing::info!(
                cleaned,
                failed,
                "removed the iceoryx2 resources of {cleaned} dead processes of earlier runs{}",
                if failed > 0 {
                    format!(" ({failed} could not be removed)")
                } else {
                    String::new()
                }
            );
        }
        Ok(node)
    }

    /// Whether the peer's node is alive (`None` from iceoryx2 means it is gone: cleaned up).
    pub(crate) fn is_alive(&self, peer: PeerId) -> bool {
        matches!(
            IpcNode::state_of(self.inner.config(), peer.0),
            Ok(Some(NodeState::Alive(_)))
        )
    }

    /// Removes the resources of dead nodes (crashed processes) from shared memory; returns the
    /// number of nodes cleaned up and of those that could not be.
    pub(crate) fn cleanup_dead_nodes(&self) -> (u64, u64) {
        let s = self.inner.try_cleanup_dead_nodes();
        (s.cleanups, s.failed_cleanups)
    }
}

/// Names of all services whose name starts with `prefix`.
pub(crate) fn services_with_prefix(prefix: &str) -> Result<Vec<String>, Failure> {
    init_logging();
    let mut names = Vec::new();
    ipc::Service::list(Config::global_config(), |s| {
        let n = s.static_details.name().to_string();
        if n.starts_with(prefix) {
            names.push(n);
        }
        CallbackProgression::Continue
    })
    .map_err(Failure::new)?;
    Ok(names)
}

/// Process ids of all nodes (alive: `true`, or dead) whose name contains `part`.
pub(crate) fn nodes_named(part: &str) -> Result<Vec<(u32, bool)>, Failure> {
    init_logging();
    let mut out = Vec::new();
    IpcNode::list(Config::global_config(), |state| {
        match &state {
            NodeState::Alive(v) => {
                if let Some(d) = v.details()
                    && d.name().as_str().contains(part)
                {
                    out.push((d.process_id().value() as u32, true));
                }
            }
            NodeState::Dead(v) => {
                if let Some(d) = v.details()
                    && d.name().as_str().contains(part)
                {
                    out.push((d.process_id().value() as u32, false));
                }
            }
            _ => {}
        }
        CallbackProgression::Continue
    })
    .map_err(Failure::new)?;
    Ok(out)
}
