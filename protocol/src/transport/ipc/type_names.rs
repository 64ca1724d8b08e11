//! The wire types as iceoryx2 payloads. iceoryx2 matches a service's types by name, size and
//! alignment when it is opened; the names must be the protocol's ([`WireType::TYPE_NAME`],
//! e.g. `"cosim::Vec3"`, which Python and C++ peers use too), not iceoryx2's default (the Rust
//! path, which differs between crates).

use iceoryx2::prelude::ZeroCopySend;

use crate::{Command, DataHeader, Kinematics, Status, Triangle, Vec3, WireType};

/// A wire type this transport can carry.
pub trait Payload: WireType + ZeroCopySend {}

impl<T: WireType + ZeroCopySend> Payload for T {}

/// `ZeroCopySend` under the type's protocol name, as `#[derive(ZeroCopySend)]` with
/// `#[type_name(..)]` would implement it.
macro_rules! zero_copy_send {
    ($($t:ty),* $(,)?) => {$(
        // SAFETY: a WireType is self-contained plain data with a fixed layout (its own safety
        // contract), which is what ZeroCopySend requires.
        unsafe impl ZeroCopySend for $t {
            unsafe fn type_name() -> &'static str {
                <$t as WireType>::TYPE_NAME
            }
        }
    )*};
}

zero_copy_send!(Vec3, Kinematics, Triangle, DataHeader, Command, Status);

#[cfg(test)]
mod tests {
    use iceoryx2::service::static_config::message_type_details::{TypeDetail, TypeVariant};

    use super::*;

    /// What iceoryx2 compares when a service is opened: name, size, alignment.
    fn seen<T: ZeroCopySend>() -> (String, usize, usize) {
        let d = TypeDetail::new::<T>(TypeVariant::FixedSize);
        (d.type_name().to_string(), d.size(), d.alignment())
    }

    #[test]
    fn iceoryx2_sees_the_protocol_names_and_layouts() {
        let t = |n: &str, size, align| (n.to_string(), size, align);
        assert_eq!(seen::<Vec3>(), t("cosim::Vec3", 24, 8));
        assert_eq!(seen::<Kinematics>(), t("cosim::Kinematics", 48, 8));
        assert_eq!(seen::<Triangle>(), t("cosim::Triangle", 12, 4));
        assert_eq!(seen::<DataHeader>(), t("cosim::DataHeader", 32, 8));
        assert_eq!(seen::<Command>(), t("cosim::Command", 568, 8));
        assert_eq!(seen::<Status>(), t("cosim::Status", 1336, 8));
    }
}
