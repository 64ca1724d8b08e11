//! The wire types: payloads and headers exchanged between the processes of a run.
//!
//! Every type is plain data with a fixed layout (`#[repr(C)]`, or `#[repr(transparent)]` over
//! one array) and a [`WireType::TYPE_NAME`], so that peers written in other languages (Python
//! ctypes, C++) match it by name, size and alignment. The byte layout of each is specified in
//! `PROTOCOL.md`; the `layout` tests below pin sizes and field offsets to it. How the types
//! travel is the transport's business (`transport/`), not this module's.

use std::fmt::Debug;

/// Length of the fixed text field of a [`Status`] (bytes, UTF-8, not NUL-terminated; see `message_len`).
pub const MESSAGE_CAPACITY: usize = 1024;
/// Length of the fixed path field of a [`Command`] (bytes, UTF-8).
pub const PATH_CAPACITY: usize = 512;
/// Length of the solver-name field of a [`Status`].
pub const NAME_CAPACITY: usize = 64;
/// Number of scalar monitor values a [`Status`] can carry.
pub const MAX_MONITORS: usize = 16;

/// A wire type: plain data with a fixed layout that every peer shares, and the name by which
/// peers match it (PROTOCOL.md §3).
///
/// # Safety
/// Implement only for `#[repr(C)]` (or `#[repr(transparent)]`) types made of integers, floats
/// and arrays of them: no pointers, references or handles, and every bit pattern a valid value
/// (a receiver views shared memory written by another process as this type). `TYPE_NAME` must
/// be the name PROTOCOL.md gives the type.
pub unsafe trait WireType: Copy + Debug + 'static {
    /// The language-neutral name peers match by, e.g. `"cosim::Vec3"`.
    const TYPE_NAME: &'static str;
}

/// A 3-vector in the global frame (a nodal force in N, or a position in m). Laid out exactly as
/// `[f64; 3]`, so slices convert both ways without copying ([`Vec3::as_arrays`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(transparent)]
pub struct Vec3 {
    pub v: [f64; 3],
}

impl Vec3 {
    /// The same memory seen as plain `[x, y, z]` arrays (no copy).
    pub fn as_arrays(s: &[Vec3]) -> &[[f64; 3]] {
        // SAFETY: Vec3 is repr(transparent) over [f64; 3]: same size, alignment and layout, so a
        // slice of one is a valid slice of the other with the same length and lifetime.
        unsafe { std::slice::from_raw_parts(s.as_ptr().cast::<[f64; 3]>(), s.len()) }
    }

    /// The same memory seen as plain `[x, y, z]` arrays, writable (no copy).
    pub fn as_arrays_mut(s: &mut [Vec3]) -> &mut [[f64; 3]] {
        // SAFETY: as in `as_arrays`; the exclusive borrow of `s` moves to the result.
        unsafe { std::slice::from_raw_parts_mut(s.as_mut_ptr().cast::<[f64; 3]>(), s.len()) }
    }
}

/// Position (m) and velocity (m/s) of one interface node, global frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
pub struct Kinematics {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
}

impl Kinematics {
    /// The same memory seen as `[position, velocity]` pairs of `[x, y, z]` arrays (no copy).
    pub fn as_pairs(s: &[Kinematics]) -> &[[[f64; 3]; 2]] {
        // SAFETY: Kinematics is repr(C) with two [f64; 3] fields: position at offset 0, velocity
        // at 24, no padding (size 48, align 8; pinned by the layout tests), which is exactly the
        // layout of [[f64; 3]; 2] with position first.
        unsafe { std::slice::from_raw_parts(s.as_ptr().cast::<[[f64; 3]; 2]>(), s.len()) }
    }

    /// [`Kinematics::as_pairs`] for writing.
    pub fn as_pairs_mut(s: &mut [Kinematics]) -> &mut [[[f64; 3]; 2]] {
        // SAFETY: as in `as_pairs`; the exclusive borrow of `s` moves to the result.
        unsafe { std::slice::from_raw_parts_mut(s.as_mut_ptr().cast::<[[f64; 3]; 2]>(), s.len()) }
    }
}

/// A surface triangle as three indices into the interface node list, counter-clockwise seen from
/// outside the FEM body: `(x1 - x0) x (x2 - x0)` is the outward normal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[repr(C)]
pub struct Triangle {
    pub nodes: [u32; 3],
}

/// The user header of every data sample (interface, forces, kinematics).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
pub struct DataHeader {
    /// [`crate::names::run_tag`] of the run id; a sample from another run is refused.
    pub run_tag: u64,
    /// Step index the data belongs to (see PROTOCOL.md for each topic's convention).
    pub step: u64,
    /// Simulated time of that data (s).
    pub time: f64,
    /// Number of elements in the payload slice (the Python binding's `len()` is wrong in 0.10.0).
    pub count: u64,
}

/// Command codes of [`Command::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandKind {
    Setup = 1,
    Step = 2,
    Checkpoint = 3,
    Stop = 4,
}

impl CommandKind {
    /// Decodes a wire value.
    pub fn from_u32(v: u32) -> Option<Self> {
        Some(match v {
            1 => Self::Setup,
            2 => Self::Step,
            3 => Self::Checkpoint,
            4 => Self::Stop,
            _ => return None,
        })
    }
}

/// Coupling scheme codes of [`Command::scheme`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum Scheme {
    /// DEM step n, then FEM step n with the forces of DEM step n.
    #[default]
    Serial = 0,
    /// DEM step n and FEM step n at once; the FEM uses the forces of DEM step n-1.
    Parallel = 1,
}

impl Scheme {
    /// Decodes a wire value.
    pub fn from_u32(v: u32) -> Option<Self> {
        match v {
            0 => Some(Self::Serial),
            1 => Some(Self::Parallel),
            _ => None,
        }
    }
}

/// Bit of [`Command::flags`] in a `Step`: write output files for the state after this step.
pub const FLAG_OUTPUT: u32 = 1;

/// Bit of [`Command::flags`] in a `Step`: the window was granted ahead (PROTOCOL.md §4,
/// "Windows granted ahead"): the peer's data for it may not be published yet, so the participant
/// waits for it, and wakes the peer once its own data of the window is published. Only sent to
/// participants that announced [`CAP_AHEAD`].
pub const FLAG_AHEAD: u32 = 2;

/// Bit of [`Command::flags`] in a `Step` granted ahead: notify the orchestrator after this
/// window's Done. The Done of a window granted ahead without it is published without a
/// notification: the orchestrator takes it when it next wakes, so that it is woken once every
/// few windows, not twice in each.
pub const FLAG_REPORT: u32 = 4;

/// Bit of [`Status::capabilities`] in `Ready`: the participant takes Steps granted ahead
/// ([`FLAG_AHEAD`]): it waits for the peer's data itself and wakes the peer directly.
pub const CAP_AHEAD: u32 = 1;

/// Bit of [`Status::capabilities`] in `Ready`: the participant cannot write checkpoints. The
/// orchestrator then never sends it Checkpoint: a scenario with `checkpoint_interval` is refused
/// before the first step, and the run goes without periodic and interrupt checkpoints (PROTOCOL.md
/// §4, Checkpoint). A participant that does not set it and cannot checkpoint still refuses each
/// Checkpoint with Failed{Unsupported}.
pub const CAP_NO_CHECKPOINT: u32 = 2;

/// A command from the orchestrator to one participant (topic `control`).
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub struct Command {
    /// A [`CommandKind`] code.
    pub kind: u32,
    /// Setup: the orchestrator's protocol version. Other commands: 0.
    pub protocol_version: u32,
    /// Run tag of the run (see [`crate::names::run_tag`]).
    pub run_tag: u64,
    /// Step: the step index n. Setup: the first step of the run (0, or the step of the checkpoint
    /// resumed from). Checkpoint: the number of completed steps the checkpoint holds.
    pub step: u64,
    /// Step: t_n (s). Setup: time of the first step.
    pub time: f64,
    /// Step: the length of the coupling window [t_n, t_n + dt] (s). Setup: 0.
    pub dt: f64,
    /// Setup: a [`Scheme`] code.
    pub scheme: u32,
    /// Step: [`FLAG_OUTPUT`] and future bits.
    pub flags: u32,
    /// Number of valid bytes in `path`.
    pub path_len: u32,
    /// Step: the number of equal sub-steps (at least 1) this participant takes in the window
    /// (protocol version 2; PROTOCOL.md §4, "Coupling windows"). Other commands: 0.
    pub substeps: u32,
    /// Checkpoint: folder to write into. Setup: checkpoint folder to restore from, or empty.
    pub path: [u8; PATH_CAPACITY],
}

impl Default for Command {
    fn default() -> Self {
        Command {
            kind: 0,
            protocol_version: 0,
            run_tag: 0,
            step: 0,
            time: 0.0,
            dt: 0.0,
            scheme: 0,
            flags: 0,
            path_len: 0,
            substeps: 0,
            path: [0; PATH_CAPACITY],
        }
    }
}

impl Command {
    /// The path field as text (lossy for invalid UTF-8; truncated to `path_len`).
    pub fn path(&self) -> String {
        text_field(&self.path, self.path_len)
    }

    /// Sets the path field; fails if it does not fit.
    pub fn set_path(&mut self, p: &str) -> Result<(), crate::Error> {
        if p.len() > PATH_CAPACITY {
            return Err(crate::Error::TooLong {
                what: "command path",
                len: p.len(),
                max: PATH_CAPACITY,
            });
        }
        self.path = [0; PATH_CAPACITY];
        self.path[..p.len()].copy_from_slice(p.as_bytes());
        self.path_len = p.len() as u32;
        Ok(())
    }
}

/// Status codes of [`Status::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum StatusKind {
    /// Connected; announces role, protocol version, solver name and version.
    Hello = 1,
    /// Setup finished; carries the critical time step and the monitor names.
    Ready = 2,
    /// Step (or checkpoint) `step` finished; carries monitor values.
    Done = 3,
    /// The participant failed; `code` and `message` say why. It exits afterwards.
    Failed = 4,
    /// Stop acknowledged; the participant exits.
    Stopped = 5,
}

impl StatusKind {
    /// Decodes a wire value.
    pub fn from_u32(v: u32) -> Option<Self> {
        Some(match v {
            1 => Self::Hello,
            2 => Self::Ready,
            3 => Self::Done,
            4 => Self::Failed,
            5 => Self::Stopped,
            _ => return None,
        })
    }
}

/// A status report from a participant to the orchestrator (topic `status`).
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub struct Status {
    /// A [`StatusKind`] code.
    pub kind: u32,
    /// The participant's role ([`crate::Role`] code: 1 dem, 2 fem).
    pub role: u32,
    /// Hello: the participant's protocol version.
    pub protocol_version: u32,
    /// Failed: a [`crate::FailCode`].
    pub code: u32,
    /// Done/Failed: the step concerned.
    pub step: u64,
    /// Ready: largest stable time step (s), own safety included; +inf if unlimited.
    pub critical_dt: f64,
    /// Hello: the participant's process id.
    pub pid: u32,
    /// Done: number of valid entries in `monitors`.
    pub n_monitors: u32,
    /// Done: monitor values, in the order of the names announced in Ready.
    pub monitors: [f64; MAX_MONITORS],
    /// Hello: solver name (UTF-8, `name_len` bytes).
    pub name: [u8; NAME_CAPACITY],
    /// Hello: solver version (UTF-8, `version_len` bytes).
    pub version: [u8; NAME_CAPACITY],
    pub name_len: u32,
    pub version_len: u32,
    /// Number of valid bytes in `message`.
    pub message_len: u32,
    /// Ready: the participant's capabilities ([`CAP_AHEAD`]). Other statuses: 0.
    pub capabilities: u32,
    /// Failed: the error text. Ready: comma-separated monitor names.
    pub message: [u8; MESSAGE_CAPACITY],
}

impl Default for Status {
    fn default() -> Self {
        Status {
            kind: 0,
            role: 0,
            protocol_version: 0,
            code: 0,
            step: 0,
            critical_dt: 0.0,
            pid: 0,
            n_monitors: 0,
            monitors: [0.0; MAX_MONITORS],
            name: [0; NAME_CAPACITY],
            version: [0; NAME_CAPACITY],
            name_len: 0,
            version_len: 0,
            message_len: 0,
            capabilities: 0,
            message: [0; MESSAGE_CAPACITY],
        }
    }
}

impl Status {
    /// The message text.
    pub fn message(&self) -> String {
        text_field(&self.message, self.message_len)
    }
    /// The solver name.
    pub fn name(&self) -> String {
        text_field(&self.name, self.name_len)
    }
    /// The solver version.
    pub fn version(&self) -> String {
        text_field(&self.version, self.version_len)
    }
    /// Sets the message, truncating at a character boundary if it is too long.
    pub fn set_message(&mut self, m: &str) {
        self.message_len = copy_truncated(&mut self.message, m);
    }
    /// Sets the solver name and version, truncating if needed.
    pub fn set_solver(&mut self, name: &str, version: &str) {
        self.name_len = copy_truncated(&mut self.name, name);
        self.version_len = copy_truncated(&mut self.version, version);
    }
    /// The valid monitor values.
    pub fn monitors(&self) -> &[f64] {
        &self.monitors[..(self.n_monitors as usize).min(MAX_MONITORS)]
    }
}

fn text_field(bytes: &[u8], len: u32) -> String {
    let n = (len as usize).min(bytes.len());
    String::from_utf8_lossy(&bytes[..n]).into_owned()
}

/// Copies as much of `s` as fits (cut at a UTF-8 boundary); returns the byte count.
fn copy_truncated(dst: &mut [u8], s: &str) -> u32 {
    let mut n = s.len().min(dst.len());
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    dst.fill(0);
    dst[..n].copy_from_slice(&s.as_bytes()[..n]);
    n as u32
}

// SAFETY (all six): repr(C)/repr(transparent) aggregates of integers, floats and arrays of them,
// every bit pattern valid; the names are those of PROTOCOL.md §3.
unsafe impl WireType for Vec3 {
    const TYPE_NAME: &'static str = "cosim::Vec3";
}
unsafe impl WireType for Kinematics {
    const TYPE_NAME: &'static str = "cosim::Kinematics";
}
unsafe impl WireType for Triangle {
    const TYPE_NAME: &'static str = "cosim::Triangle";
}
unsafe impl WireType for DataHeader {
    const TYPE_NAME: &'static str = "cosim::DataHeader";
}
unsafe impl WireType for Command {
    const TYPE_NAME: &'static str = "cosim::Command";
}
unsafe impl WireType for Status {
    const TYPE_NAME: &'static str = "cosim::Status";
}

#[cfg(test)]
mod layout {
    //! Pins the wire layout to the byte tables of PROTOCOL.md: a change here is a protocol change.
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn sizes_and_offsets_match_protocol_md() {
        assert_eq!((size_of::<Vec3>(), align_of::<Vec3>()), (24, 8));
        assert_eq!((size_of::<Kinematics>(), align_of::<Kinematics>()), (48, 8));
        assert_eq!((size_of::<Triangle>(), align_of::<Triangle>()), (12, 4));
        assert_eq!((size_of::<DataHeader>(), align_of::<DataHeader>()), (32, 8));
        assert_eq!(offset_of!(DataHeader, count), 24);
        assert_eq!(size_of::<Command>(), 56 + PATH_CAPACITY);
        assert_eq!(offset_of!(Command, run_tag), 8);
        assert_eq!(offset_of!(Command, step), 16);
        assert_eq!(offset_of!(Command, time), 24);
        assert_eq!(offset_of!(Command, dt), 32);
        assert_eq!(offset_of!(Command, scheme), 40);
        assert_eq!(offset_of!(Command, flags), 44);
        assert_eq!(offset_of!(Command, path_len), 48);
        assert_eq!(offset_of!(Command, path), 56);
        assert_eq!(offset_of!(Status, step), 16);
        assert_eq!(offset_of!(Status, critical_dt), 24);
        assert_eq!(offset_of!(Status, pid), 32);
        assert_eq!(offset_of!(Status, n_monitors), 36);
        assert_eq!(offset_of!(Status, monitors), 40);
        assert_eq!(offset_of!(Status, name), 168);
        assert_eq!(offset_of!(Status, version), 232);
        assert_eq!(offset_of!(Status, name_len), 296);
        assert_eq!(offset_of!(Status, message_len), 304);
        assert_eq!(offset_of!(Status, message), 312);
        assert_eq!(size_of::<Status>(), 312 + MESSAGE_CAPACITY);
    }

    #[test]
    fn slice_views_share_the_layout_of_plain_arrays() {
        assert_eq!(offset_of!(Vec3, v), 0);
        assert_eq!(
            (size_of::<Vec3>(), align_of::<Vec3>()),
            (size_of::<[f64; 3]>(), align_of::<[f64; 3]>())
        );
        assert_eq!(offset_of!(Kinematics, position), 0);
        assert_eq!(offset_of!(Kinematics, velocity), 24);
        assert_eq!(
            (size_of::<Kinematics>(), align_of::<Kinematics>()),
            (size_of::<[[f64; 3]; 2]>(), align_of::<[[f64; 3]; 2]>())
        );

        let mut v = vec![Vec3 { v: [1.0, 2.0, 3.0] }, Vec3 { v: [4.0, 5.0, 6.0] }];
        assert_eq!(Vec3::as_arrays(&v), &[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        Vec3::as_arrays_mut(&mut v)[1] = [7.0, 8.0, 9.0];
        assert_eq!(v[1].v, [7.0, 8.0, 9.0]);
        assert!(Vec3::as_arrays(&[]).is_empty());

        let k = [Kinematics {
            position: [1.0, 2.0, 3.0],
            velocity: [-1.0, -2.0, -3.0],
        }];
        assert_eq!(
            Kinematics::as_pairs(&k),
            &[[[1.0, 2.0, 3.0], [-1.0, -2.0, -3.0]]]
        );
    }

    #[test]
    fn type_names_are_those_of_protocol_md() {
        assert_eq!(Vec3::TYPE_NAME, "cosim::Vec3");
        assert_eq!(Kinematics::TYPE_NAME, "cosim::Kinematics");
        assert_eq!(Triangle::TYPE_NAME, "cosim::Triangle");
        assert_eq!(DataHeader::TYPE_NAME, "cosim::DataHeader");
        assert_eq!(Command::TYPE_NAME, "cosim::Command");
        assert_eq!(Status::TYPE_NAME, "cosim::Status");
    }

    #[test]
    fn text_fields_truncate_at_char_boundaries() {
        let mut s = Status::default();
        s.set_message(&"é".repeat(600)); // 1200 bytes, 2 per char
        assert_eq!(s.message_len as usize, MESSAGE_CAPACITY);
        assert_eq!(s.message().chars().count(), MESSAGE_CAPACITY / 2);
        let mut c = Command::default();
        assert!(c.set_path(&"x".repeat(PATH_CAPACITY + 1)).is_err());
        c.set_path("/tmp/ck").unwrap();
        assert_eq!(c.path(), "/tmp/ck");
    }
}
