//! Fuzzes the checks on everything a process receives from a peer (`protocol::receipt`), with
//! each received payload decoded from arbitrary bytes as a peer may have written them: a data
//! sample (header and array) of each topic, the interface, a command, a status. A malformed one
//! must be refused with a named protocol error, never a panic.
//!
//! The first byte picks what is decoded; the next 32 are the data header.
#![no_main]

use libfuzzer_sys::fuzz_target;
use protocol::receipt::{
    check_command, check_interface, check_sample, check_status, from_bytes, slice_from_bytes,
};
use protocol::{Command, DataHeader, Kinematics, Role, Status, Triangle, Vec3};

const TAG: u64 = 0x5eed;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    // The data header, and the payload's bytes after it.
    let sample = |b: &[u8]| -> Option<(DataHeader, Vec<u8>)> {
        let (h, payload) = b.split_at_checked(32)?;
        Some((from_bytes(h).ok()?, payload.to_vec()))
    };
    match pick % 5 {
        0 => {
            // Forces from the DEM: step and count taken from the header itself half the time,
            // so that the later checks are reached too.
            let Some((h, bytes)) = sample(rest) else {
                return;
            };
            let Ok(v) = slice_from_bytes::<Vec3>(&bytes) else {
                return;
            };
            let step = if pick & 0x80 != 0 { h.step } else { 3 };
            let _ = check_sample("forces", Role::Dem, TAG, step, Some(v.len()), &h, &v);
            let _ = check_sample("forces", Role::Dem, h.run_tag, step, None, &h, &v);
        }
        1 => {
            let Some((h, bytes)) = sample(rest) else {
                return;
            };
            let Ok(v) = slice_from_bytes::<Kinematics>(&bytes) else {
                return;
            };
            let _ = check_sample("kinematics", Role::Fem, h.run_tag, h.step, Some(4), &h, &v);
            let _ = check_sample("kinematics", Role::Fem, TAG, 0, None, &h, &v);
        }
        2 => {
            // The interface: nodes, then triangles, split where a byte says.
            let Some((&split, body)) = rest.split_first() else {
                return;
            };
            let cut = (split as usize * 24).min(body.len());
            let (Ok(nodes), Ok(tris)) = (
                slice_from_bytes::<Vec3>(&body[..cut]),
                slice_from_bytes::<Triangle>(&body[cut..]),
            ) else {
                return;
            };
            let h = DataHeader {
                run_tag: TAG,
                step: 0,
                time: 0.0,
                count: tris.len() as u64,
            };
            let _ = check_sample("interface/nodes", Role::Fem, TAG, 0, None, &h, &nodes);
            let _ = check_sample("interface/triangles", Role::Fem, TAG, 0, None, &h, &tris);
            let nodes: Vec<[f64; 3]> = nodes.iter().map(|n| n.v).collect();
            let tris: Vec<[u32; 3]> = tris.iter().map(|t| t.nodes).collect();
            let _ = check_interface(&nodes, &tris);
        }
        3 => {
            let Ok(c) = from_bytes::<Command>(rest.get(..size_of::<Command>()).unwrap_or(&[]))
            else {
                return;
            };
            let _ = check_command(TAG, &c);
            let _ = check_command(c.run_tag, &c);
            let _ = c.path();
        }
        _ => {
            let Ok(s) = from_bytes::<Status>(rest.get(..size_of::<Status>()).unwrap_or(&[]))
            else {
                return;
            };
            for role in Role::ALL {
                let _ = check_status(role, &s);
            }
            let _ = (s.message(), s.name(), s.version(), s.monitors().len());
        }
    }
});
