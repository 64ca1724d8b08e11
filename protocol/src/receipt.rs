//! The checks on everything a process receives from a peer (PROTOCOL.md §3, §6), as pure
//! functions over the received values, so that the transport's receive paths and the fuzz
//! targets (`fuzz/fuzz_targets/wire.rs`, which decodes them from arbitrary bytes with
//! [`from_bytes`] and [`slice_from_bytes`]) run the same code. A malformed sample or message
//! is refused with an [`Error`] that names the topic, the sender and what is wrong.

use crate::wire::WireType;
use crate::{
    Command, CommandKind, DataHeader, Error, Kinematics, Role, Status, StatusKind, Triangle, Vec3,
};

/// Element types of the array topics, with the check that their floating-point components are
/// finite.
pub trait Pod: WireType {
    /// The first non-finite floating-point component of a slice, as (element index, value).
    fn first_non_finite(s: &[Self]) -> Option<(usize, f64)>;
}

/// Index and value of the first non-finite f64 of `values`, the components of elements of
/// `per_element` f64s each, as (element index, value). A branch-free integer pass first, the
/// search only if that finds one. A value is NaN or infinite iff its 11 exponent bits are all
/// set, and then (and only then) adding one unit of the exponent's lowest bit to them carries
/// into the sign bit: `(bits & EXP) + 2^52` has bit 63 set. OR-ing those over the slice needs
/// only and, add and or on 64-bit lanes, which baseline x86-64 (SSE2) has, so the pass runs at
/// the speed of the loads (a 64-bit compare would not vectorise there; a floating-point fold
/// would not vectorise at all).
fn first_non_finite_f64(values: &[f64], per_element: usize) -> Option<(usize, f64)> {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    const EXP_LSB: u64 = 1 << 52;
    let carried = values
        .iter()
        .fold(0u64, |acc, v| acc | ((v.to_bits() & EXP) + EXP_LSB));
    if carried >> 63 == 0 {
        return None;
    }
    values
        .iter()
        .position(|v| !v.is_finite())
        .map(|i| (i / per_element, values[i]))
}

impl Pod for Vec3 {
    fn first_non_finite(s: &[Self]) -> Option<(usize, f64)> {
        first_non_finite_f64(Vec3::as_arrays(s).as_flattened(), 3)
    }
}

impl Pod for Kinematics {
    fn first_non_finite(s: &[Self]) -> Option<(usize, f64)> {
        first_non_finite_f64(Kinematics::as_pairs(s).as_flattened().as_flattened(), 6)
    }
}

impl Pod for Triangle {
    fn first_non_finite(_: &[Self]) -> Option<(usize, f64)> {
        None
    }
}

/// Checks a received array sample of `topic` from `from`: this run's tag, tagged `step`, the
/// header's count equal to the payload's length and (when given) to `expected`, every value
/// finite.
pub fn check_sample<T: Pod>(
    topic: &'static str,
    from: Role,
    run_tag: u64,
    step: u64,
    expected: Option<usize>,
    h: &DataHeader,
    payload: &[T],
) -> Result<(), Error> {
    if h.run_tag != run_tag {
        return Err(Error::WrongRun {
            topic,
            from,
            expected: run_tag,
            got: h.run_tag,
        });
    }
    if h.step != step {
        return Err(Error::WrongStep {
            topic,
            from,
            expected: step,
            got: h.step,
        });
    }
    if h.count != payload.len() as u64 {
        return Err(Error::CountMismatch {
            topic,
            from,
            step,
            header: h.count,
            payload: payload.len(),
            expected,
        });
    }
    if let Some(expected) = expected
        && payload.len() != expected
    {
        return Err(Error::WrongCount {
            topic,
            from,
            step,
            expected,
            got: payload.len(),
        });
    }
    if let Some((index, value)) = T::first_non_finite(payload) {
        return Err(Error::NonFinite {
            topic,
            from,
            step,
            index,
            value,
        });
    }
    Ok(())
}

/// Checks an interface (as the FEM publishes it, and as the DEM receives it): every triangle's
/// nodes exist.
pub fn check_interface(nodes: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<(), Error> {
    if let Some(bad) = triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= nodes.len())
    {
        return Err(Error::Protocol(format!(
            "interface triangle refers to node {bad}, but the interface has only {} nodes",
            nodes.len()
        )));
    }
    Ok(())
}

/// Checks a command a participant received: a known kind, for this run.
pub fn check_command(run_tag: u64, c: &Command) -> Result<CommandKind, Error> {
    let kind = CommandKind::from_u32(c.kind)
        .ok_or_else(|| Error::Protocol(format!("unknown command kind {}", c.kind)))?;
    if c.run_tag != run_tag {
        return Err(Error::Protocol(format!(
            "command for another run (tag {:#x}, expected {run_tag:#x})",
            c.run_tag
        )));
    }
    Ok(kind)
}

/// Checks a status the orchestrator received on `role`'s topic: it must claim that role.
/// Returns its kind, `None` for an unknown one (which the orchestrator refuses as a status of
/// the wrong kind for what it waits for, naming the phase).
pub fn check_status(role: Role, s: &Status) -> Result<Option<StatusKind>, Error> {
    if s.role != role as u32 {
        return Err(Error::Protocol(format!(
            "status on the {role} topic claims role code {}",
            s.role
        )));
    }
    Ok(StatusKind::from_u32(s.kind))
}

/// A wire value from its bytes as a peer wrote them (PROTOCOL.md §3): exactly
/// `size_of::<T>()` bytes, in this machine's byte order.
pub fn from_bytes<T: WireType>(bytes: &[u8]) -> Result<T, Error> {
    let size = std::mem::size_of::<T>();
    if bytes.len() != size {
        return Err(Error::Protocol(format!(
            "a {} is {size} bytes, got {}",
            T::TYPE_NAME,
            bytes.len()
        )));
    }
    // SAFETY: the length is that of T, the read is unaligned, and WireType guarantees that
    // every bit pattern is a valid T (plain integers, floats and arrays of them).
    Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// The elements of an array payload from its bytes: a whole number of `T`s.
pub fn slice_from_bytes<T: WireType>(bytes: &[u8]) -> Result<Vec<T>, Error> {
    let size = std::mem::size_of::<T>();
    if !bytes.len().is_multiple_of(size) {
        return Err(Error::Protocol(format!(
            "a {} payload of {} bytes is not a whole number of {size}-byte elements",
            T::TYPE_NAME,
            bytes.len()
        )));
    }
    bytes.chunks_exact(size).map(from_bytes).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_are_found_with_their_index() {
        let mut k = vec![Kinematics::default(); 100];
        assert_eq!(Kinematics::first_non_finite(&k), None);
        k[37].velocity[2] = f64::INFINITY;
        k[80].position[0] = f64::NAN;
        assert_eq!(Kinematics::first_non_finite(&k), Some((37, f64::INFINITY)));
        let mut v = vec![
            Vec3 {
                v: [1e300, -1e300, 0.0]
            };
            10
        ];
        // Large finite values must not overflow the probe into a false alarm.
        assert_eq!(Vec3::first_non_finite(&v), None);
        v[9].v[1] = f64::NEG_INFINITY;
        assert_eq!(Vec3::first_non_finite(&v), Some((9, f64::NEG_INFINITY)));
    }

    /// The carry probe at the edges of the exponent range: the largest finite values (exponent
    /// bits 0x7fe, one below all set), subnormals and signed zeros pass; every non-finite bit
    /// pattern (both infinities, quiet and signalling NaNs of either sign, any payload) is found,
    /// whatever finite values come before it.
    #[test]
    fn the_probe_tells_finite_from_non_finite_at_every_edge() {
        let finite = [
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::from_bits(1),
            -0.0,
            0.0,
            f64::from_bits(0x7fef_ffff_ffff_ffff),
        ];
        let v: Vec<Vec3> = finite.iter().map(|&x| Vec3 { v: [x, -x, x] }).collect();
        assert_eq!(Vec3::first_non_finite(&v), None);
        for bits in [
            0x7ff0_0000_0000_0000u64, // +inf
            0xfff0_0000_0000_0000,    // -inf
            0x7ff8_0000_0000_0000,    // quiet NaN
            0xfff8_0000_0000_0001,    // negative quiet NaN with a payload
            0x7ff0_0000_0000_0001,    // signalling NaN
            0x7fff_ffff_ffff_ffff,    // NaN, all payload bits
        ] {
            let mut w = v.clone();
            w[5].v[2] = f64::from_bits(bits);
            let found = Vec3::first_non_finite(&w);
            assert_eq!(
                found.map(|(i, x)| (i, x.to_bits())),
                Some((5, bits)),
                "{bits:#x}"
            );
        }
    }

    /// The count check names the header's count, the payload's length and the expected count
    /// each as what it is (an outside developer was shown the expected count as the header's).
    #[test]
    fn count_mismatch_names_each_count_for_what_it_is() {
        let h = DataHeader {
            run_tag: 7,
            step: 3,
            time: 0.0,
            count: 24,
        };
        let payload = vec![Kinematics::default(); 25];
        let e = check_sample("kinematics", Role::Fem, 7, 3, Some(26), &h, &payload)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "kinematics sample from fem for step 3: the header's count is 24, but the payload holds 25 elements; 26 expected (one per interface node)"
        );
        let h = DataHeader { count: 25, ..h };
        let e = check_sample("kinematics", Role::Fem, 7, 3, Some(26), &h, &payload)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "kinematics sample from fem for step 3: 25 elements, expected 26 (one per interface node)"
        );
        assert!(check_sample("kinematics", Role::Fem, 7, 3, Some(25), &h, &payload).is_ok());
    }

    /// Bytes as a peer writes them decode to the same values (the layout of PROTOCOL.md §3).
    #[test]
    fn wire_values_round_trip_through_their_bytes() {
        let mut s = Status {
            kind: StatusKind::Failed as u32,
            role: Role::Fem as u32,
            code: 8,
            step: 42,
            ..Status::default()
        };
        s.set_message("disk full");
        // SAFETY: Status is a WireType (plain data); its bytes are read as a peer would send them.
        let bytes = unsafe {
            std::slice::from_raw_parts((&s as *const Status).cast::<u8>(), size_of::<Status>())
        };
        let d: Status = from_bytes(bytes).unwrap();
        assert_eq!((d.kind, d.role, d.code, d.step), (4, 2, 8, 42));
        assert_eq!(d.message(), "disk full");
        assert_eq!(
            check_status(Role::Fem, &d).unwrap(),
            Some(StatusKind::Failed)
        );
        assert!(check_status(Role::Dem, &d).is_err());
        assert!(from_bytes::<Status>(&bytes[1..]).is_err());
        let v: Vec<Vec3> = slice_from_bytes(&[0u8; 48]).unwrap();
        assert_eq!(v.len(), 2);
        assert!(slice_from_bytes::<Vec3>(&[0u8; 47]).is_err());
    }
}
