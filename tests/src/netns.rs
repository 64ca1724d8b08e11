//! Two "hosts" on one machine for tests and benchmarks of runs across hosts: network namespaces
//! A and B joined by a veth pair with link-local addresses (169.254.N.1 in A, 169.254.N.2 in B),
//! nothing else on them. Needs root. Dropping the pair kills whatever still runs in either
//! namespace and deletes both (which deletes the veth pair), also when a test panics.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Runs `ip ARGS`; panics with its stderr if it fails.
pub fn ip(args: &[&str]) {
    let o = Command::new("ip")
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run ip {args:?}: {e}"));
    assert!(
        o.status.success(),
        "ip {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Process ids in network namespace `ns`.
pub fn pids_in(ns: &str) -> Vec<i32> {
    Command::new("ip")
        .args(["netns", "pids", ns])
        .output()
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .split_whitespace()
                .filter_map(|p| p.parse().ok())
                .collect()
        })
        .unwrap_or_default()
}

/// The workspace and target folders if they lie under `/tmp` (outermost first, nested ones
/// left out).
fn kept_under_tmp() -> Vec<String> {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    // target/<profile>/deps/<test executable>
    let target = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent()?.parent()?.parent().map(Path::to_path_buf))
        .unwrap_or_default();
    let mut keep: Vec<PathBuf> = [workspace, target]
        .into_iter()
        .filter_map(|p| p.canonicalize().ok())
        .filter(|p| p.starts_with("/tmp") && p != Path::new("/tmp"))
        .collect();
    keep.sort();
    keep.dedup_by(|inner, outer| inner.starts_with(&*outer));
    keep.iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect()
}

/// `s` as one single-quoted shell word.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// A pair of namespaces joined by a veth pair.
pub struct Hosts {
    /// Namespace A's name.
    pub a: String,
    /// Namespace B's name.
    pub b: String,
    /// The address of A (169.254.N.1).
    pub addr_a: String,
    /// B's end of the veth pair.
    pub veth_b: String,
}

impl Hosts {
    /// Pair number `n` (1..=250; one per concurrent user in a process, it picks the subnet
    /// 169.254.N.0/30 and the names).
    pub fn new(n: u8) -> Hosts {
        let id = format!("{}{n}", std::process::id() % 100_000);
        let h = Hosts {
            a: format!("cosA{id}"),
            b: format!("cosB{id}"),
            addr_a: format!("169.254.{n}.1"),
            veth_b: format!("vb{id}"),
        };
        let va = format!("va{id}");
        let made = Command::new("ip")
            .args(["netns", "add", &h.a])
            .output()
            .expect("cannot run ip");
        assert!(
            made.status.success(),
            "the kernel refused a network namespace (root and CAP_SYS_ADMIN are needed): {}",
            String::from_utf8_lossy(&made.stderr)
        );
        ip(&["netns", "add", &h.b]);
        ip(&[
            "link", "add", &va, "netns", &h.a, "type", "veth", "peer", "name", &h.veth_b, "netns",
            &h.b,
        ]);
        ip(&[
            "-n",
            &h.a,
            "addr",
            "add",
            &format!("{}/30", h.addr_a),
            "dev",
            &va,
        ]);
        ip(&[
            "-n",
            &h.b,
            "addr",
            "add",
            &format!("169.254.{n}.2/30"),
            "dev",
            &h.veth_b,
        ]);
        for (ns, dev) in [(&h.a, &va), (&h.b, &h.veth_b)] {
            ip(&["-n", ns, "link", "set", "lo", "up"]);
            ip(&["-n", ns, "link", "set", dev, "up"]);
        }
        h
    }

    /// The command line that runs a program in namespace `ns` with its own private `/dev/shm`
    /// and `/tmp` (namespaces share them otherwise); the program and its arguments follow.
    ///
    /// The private `/tmp` is empty but for the folders the runs need: the workspace and the
    /// target folder, bound back at their own paths when they lie under `/tmp` (a checkout in
    /// `/tmp`, as CI may make), so that programs, scenarios and run folders keep their paths
    /// while nothing else of the host's `/tmp` (iceoryx2's files among it) is seen.
    pub fn exec_in(ns: &str) -> Vec<String> {
        let mut script = String::from(
            "set -e; mount -t tmpfs tmpfs /dev/shm; \
             host=$(mktemp -d /run/cosim-host-tmp.XXXXXX); mount --rbind /tmp \"$host\"; \
             mount -t tmpfs tmpfs /tmp; ",
        );
        for keep in kept_under_tmp() {
            let k = shell_quote(&keep);
            let rel = shell_quote(keep.trim_start_matches("/tmp"));
            script.push_str(&format!("mkdir -p {k}; mount --rbind \"$host\"{rel} {k}; "));
        }
        script.push_str("umount -l \"$host\"; rmdir \"$host\"; exec \"$0\" \"$@\"");
        ["ip", "netns", "exec", ns, "unshare", "--mount", "sh", "-c"]
            .map(String::from)
            .into_iter()
            .chain([script])
            .collect()
    }

    /// A scenario's `command = [...]` line that runs `program` in namespace B.
    pub fn command_in_b(&self, program: &str) -> String {
        let mut c = Hosts::exec_in(&self.b);
        c.push(program.to_string());
        format!("command = {}", toml::Value::from(c))
    }

    /// Asserts that no process is left in either namespace (waiting up to 2 s for processes
    /// killed a moment ago to be reaped).
    pub fn assert_empty(&self) {
        for ns in [&self.a, &self.b] {
            let mut left = pids_in(ns);
            let t = Instant::now();
            while !left.is_empty() && t.elapsed() < Duration::from_secs(2) {
                std::thread::sleep(Duration::from_millis(20));
                left = pids_in(ns);
            }
            assert!(left.is_empty(), "processes left in {ns}: {left:?}");
        }
    }

    /// Moves the calling thread (and the threads it starts from now on) into namespace A's
    /// network: for a benchmark that plays the orchestrator in-process.
    pub fn enter_a(&self) {
        let path = format!("/run/netns/{}", self.a);
        let f = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        // SAFETY: setns on a namespace file descriptor that stays open for the call.
        let r = unsafe { libc::setns(std::os::fd::AsRawFd::as_raw_fd(&f), libc::CLONE_NEWNET) };
        assert_eq!(r, 0, "setns {path}: {}", std::io::Error::last_os_error());
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in [&self.a, &self.b] {
            // This process is there too if it entered A.
            let own = std::process::id() as i32;
            for pid in pids_in(ns).into_iter().filter(|&p| p != own) {
                // SAFETY: plain syscall on a process in this pair's own namespace.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}
