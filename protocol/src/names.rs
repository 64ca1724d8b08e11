//! Run ids, run tags and service names. Every service name contains the run id, so concurrent
//! runs (and parallel tests) never share a service.

use crate::{Error, Role};

/// A run id: 1 to 64 characters from `[A-Za-z0-9_-]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunId(String);

impl RunId {
    /// Validates a run id given on a command line.
    pub fn new(s: &str) -> Result<RunId, Error> {
        let ok = !s.is_empty()
            && s.len() <= 64
            && s.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if ok {
            Ok(RunId(s.to_string()))
        } else {
            Err(Error::InvalidRunId(s.to_string()))
        }
    }

    /// A fresh id, unique on this machine: wall-clock nanoseconds and the process id, in hex.
    pub fn generate() -> RunId {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        RunId(format!("r{:x}-{:x}", nanos, std::process::id()))
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The run tag carried in every header: FNV-1a (64 bit) of the id's bytes.
    pub fn tag(&self) -> u64 {
        run_tag(&self.0)
    }

    /// Prefix shared by all service names of this run: `cosim/<run>/`.
    pub fn prefix(&self) -> String {
        format!("cosim/{}/", self.0)
    }

    /// `cosim/<run>/<role>/control`: commands to one participant (pub/sub and event).
    pub fn control(&self, role: Role) -> String {
        format!("cosim/{}/{}/control", self.0, role)
    }

    /// `cosim/<run>/<role>/status`: status reports of one participant (pub/sub).
    pub fn status(&self, role: Role) -> String {
        format!("cosim/{}/{}/status", self.0, role)
    }

    /// `cosim/<run>/status`: the event service both participants notify after a status.
    pub fn status_event(&self) -> String {
        format!("cosim/{}/status", self.0)
    }

    /// `cosim/<run>/interface/nodes`: reference coordinates of the interface nodes (fem -> dem, once).
    pub fn interface_nodes(&self) -> String {
        format!("cosim/{}/interface/nodes", self.0)
    }

    /// `cosim/<run>/interface/triangles`: the interface triangles (fem -> dem, once).
    pub fn interface_triangles(&self) -> String {
        format!("cosim/{}/interface/triangles", self.0)
    }

    /// `cosim/<run>/forces`: one force per interface node (dem -> fem, every step).
    pub fn forces(&self) -> String {
        format!("cosim/{}/forces", self.0)
    }

    /// `cosim/<run>/kinematics`: position and velocity per interface node (fem -> dem, every step).
    pub fn kinematics(&self) -> String {
        format!("cosim/{}/kinematics", self.0)
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The run tag of a run id: [`cosim_util::hash::fnv1a`] of its bytes.
pub fn run_tag(run: &str) -> u64 {
    cosim_util::hash::fnv1a(run.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_reference_values() {
        // Published FNV-1a 64 test vectors: "" and "a".
        assert_eq!(run_tag(""), 0xcbf29ce484222325);
        assert_eq!(run_tag("a"), 0xaf63dc4c8601ec8c);
    }

    #[test]
    fn run_ids_are_validated_and_names_contain_them() {
        assert!(RunId::new("abc-1_2").is_ok());
        assert!(RunId::new("").is_err());
        assert!(RunId::new("a/b").is_err());
        assert!(RunId::new(&"x".repeat(65)).is_err());
        let r = RunId::new("t1").unwrap();
        assert_eq!(r.control(Role::Fem), "cosim/t1/fem/control");
        assert_eq!(r.forces(), "cosim/t1/forces");
        let g1 = RunId::generate();
        assert!(RunId::new(g1.as_str()).is_ok());
    }
}
