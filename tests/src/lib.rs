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

pub mod netns;

pub mod session {
    //! A coupled run driven in-process through `protocol::coordinator`, for benchmarks: the
    //! caller plays the orchestrator and times the rounds itself.

    use std::path::Path;
    use std::process::{Child, Command, Stdio};
    use std::time::Duration;

    pub use protocol::Scheme;
    use protocol::coordinator::Coordinator;
    use protocol::{CommandKind, PROTOCOL_VERSION, Role, RunId, StatusKind, Transport};

    /// Two participant processes set up and ready for steps.
    pub struct Session {
        coord: Coordinator,
        children: Vec<Child>,
        _dir: tempfile::TempDir,
        step: u64,
        scheme: Scheme,
        /// Both participants announced [`protocol::CAP_AHEAD`].
        pub ahead: bool,
    }

    fn cmd(kind: CommandKind) -> protocol::Command {
        protocol::Command {
            kind: kind as u32,
            protocol_version: PROTOCOL_VERSION,
            ..Default::default()
        }
    }

    impl Session {
        /// Writes `config` as the scenario (with `files` copied beside it), starts `programs`
        /// (DEM, FEM) as participants of a fresh run named after `name`, and sets them up.
        /// Panics on any failure: this is benchmark scaffolding.
        pub fn start(
            name: &str,
            config: &str,
            programs: [&str; 2],
            files: &[(&str, &Path)],
        ) -> Session {
            Self::start_with(name, config, programs, files, Scheme::Serial, &[])
        }

        /// Like [`Session::start`], with a coupling scheme and extra environment variables for the
        /// participants.
        pub fn start_with(
            name: &str,
            config: &str,
            programs: [&str; 2],
            files: &[(&str, &Path)],
            scheme: Scheme,
            env: &[(&str, &Path)],
        ) -> Session {
            Self::start_on(
                name,
                config,
                programs.map(|p| vec![p.to_string()]),
                files,
                scheme,
                env,
                (&Transport::Iceoryx2, &[]),
            )
        }

        /// Like [`Session::start_with`], with each participant's command line (a launcher's,
        /// e.g. `ip netns exec ...`, ending with the program) and the run's transport: the
        /// coordinator's own and the arguments that tell the participants.
        pub fn start_on(
            name: &str,
            config: &str,
            programs: [Vec<String>; 2],
            files: &[(&str, &Path)],
            scheme: Scheme,
            env: &[(&str, &Path)],
            (transport, participant_args): (&Transport, &[String]),
        ) -> Session {
            let dir = tempfile::tempdir().expect("tempdir");
            for (to, from) in files {
                std::fs::copy(from, dir.path().join(to)).expect("copy file");
            }
            let sc = dir.path().join("bench.toml");
            std::fs::write(&sc, config).expect("write scenario");
            let run = RunId::new(&format!("bench-{name}-{}", std::process::id())).expect("run id");
            let mut coord = Coordinator::create_on(&run, transport).expect("create services");
            let children = Role::ALL
                .iter()
                .zip(programs)
                .map(|(role, program)| {
                    let out = dir.path().join(role.as_str());
                    std::fs::create_dir_all(&out).expect("out dir");
                    Command::new(&program[0])
                        .args(&program[1..])
                        .envs(env.iter().copied())
                        .args(["--run", run.as_str(), "--role", role.as_str(), "--config"])
                        .arg(&sc)
                        .arg("--out")
                        .arg(&out)
                        .args(participant_args)
                        .stdin(Stdio::null())
                        .stdout(Stdio::null())
                        .spawn()
                        .expect("start participant")
                })
                .collect();
            // Long enough for a participant that first creates its Python environment.
            let t = Duration::from_secs(600);
            coord.wait(&Role::ALL, t, &mut |_| None).expect("hello");
            let mut setup = cmd(CommandKind::Setup);
            setup.scheme = scheme as u32;
            let mut ahead = true;
            for role in [Role::Fem, Role::Dem] {
                coord.send(role, setup).expect("send setup");
                let r = coord.wait(&[role], t, &mut |_| None).expect("ready");
                assert_eq!(
                    r[0].status.kind,
                    StatusKind::Ready as u32,
                    "{}",
                    r[0].status.message()
                );
                ahead &= r[0].status.capabilities & protocol::CAP_AHEAD != 0;
            }
            Session {
                coord,
                children,
                _dir: dir,
                step: 0,
                scheme,
                ahead,
            }
        }

        /// One coupled step as the orchestrator drives it. Serial: Step to DEM, Done; Step to FEM,
        /// Done. Parallel: Step to both, both Done.
        pub fn round(&mut self, dt: f64) {
            let mut c = cmd(CommandKind::Step);
            c.step = self.step;
            c.time = self.step as f64 * dt;
            c.dt = dt;
            c.substeps = 1;
            let groups: &[&[Role]] = match self.scheme {
                Scheme::Serial => &[&[Role::Dem], &[Role::Fem]],
                Scheme::Parallel => &[&Role::ALL],
            };
            for roles in groups {
                for &role in *roles {
                    self.coord.send(role, c).expect("send step");
                }
                let r = self
                    .coord
                    .wait(roles, Duration::from_secs(30), &mut |_| None)
                    .expect("done");
                for s in &r {
                    assert_eq!(
                        s.status.kind,
                        StatusKind::Done as u32,
                        "{}",
                        s.status.message()
                    );
                    assert_eq!(s.status.step, self.step);
                }
            }
            self.step += 1;
        }

        /// `count` coupled windows as the orchestrator drives them when both participants take
        /// windows granted ahead: the grants of [`protocol::scheme::ahead_grant`], the Dones that
        /// notify of [`protocol::scheme::ahead_reports`], both Done statuses of each window taken
        /// in order.
        pub fn rounds_ahead(&mut self, count: u64, dt: f64) {
            use protocol::scheme::{ahead_grant, ahead_reports};
            assert!(
                self.ahead,
                "the participants do not take windows granted ahead"
            );
            let end = self.step + count;
            let mut granted = self.step;
            while self.step < end {
                let windows = ahead_grant(self.step, granted, end);
                if !windows.is_empty() {
                    let last = windows.end - 1;
                    let cmds: Vec<protocol::Command> = windows
                        .clone()
                        .map(|n| {
                            let mut c = cmd(CommandKind::Step);
                            c.step = n;
                            c.time = n as f64 * dt;
                            c.dt = dt;
                            c.substeps = 1;
                            c.flags = protocol::FLAG_AHEAD;
                            if ahead_reports(n, last) {
                                c.flags |= protocol::FLAG_REPORT;
                            }
                            c
                        })
                        .collect();
                    for role in Role::ALL {
                        self.coord.send_all(role, &cmds).expect("send steps");
                    }
                    granted = windows.end;
                }
                let r = self
                    .coord
                    .wait(&Role::ALL, Duration::from_secs(30), &mut |_| None)
                    .expect("done");
                for s in &r {
                    assert_eq!(
                        (s.status.kind, s.status.step),
                        (StatusKind::Done as u32, self.step),
                        "{}",
                        s.status.message()
                    );
                }
                self.step += 1;
            }
        }
    }

    impl Drop for Session {
        fn drop(&mut self) {
            for role in Role::ALL {
                let _ = self.coord.send(role, cmd(CommandKind::Stop));
            }
            for c in &mut self.children {
                let _ = c.wait();
            }
        }
    }
}
