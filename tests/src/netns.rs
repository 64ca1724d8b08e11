//! Two "hosts" on one machine for tests and benchmarks of runs across hosts: network namespaces
//! A and B joined by a veth pair with link-local addresses (169.254.N.1 in A, 169.254.N.2 in B),
//! nothing else on them. Needs root. Dropping the pair kills whatever still runs in either
//! namespace and deletes both (which deletes the veth pair), also when a test panics.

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
    pub fn exec_in(ns: &str) -> Vec<String> {
        [
            "ip",
            "netns",
            "exec",
            ns,
            "unshare",
            "--mount",
            "sh",
            "-c",
            "mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp && exec \"$0\" \"$@\"",
        ]
        .map(String::from)
        .to_vec()
    }

    /// A scenario's `command = [...]` line that runs `program` in namespace B.
    pub fn command_in_b(&self, program: &str) -> String {
        let mut c = Hosts::exec_in(&self.b);
        c.push(program.to_string());
        let quoted: Vec<String> = c
            .iter()
            .map(|a| format!("\"{}\"", a.replace('\\', "\\\\").replace('"', "\\\"")))
            .collect();
        format!("command = [{}]", quoted.join(", "))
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
