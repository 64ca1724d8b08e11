//! Fuzzes the DEM's single-contact query (`dem-server contact FILE`: two particles as JSON,
//! vertex lists or an FEM triangle) with arbitrary bytes: any input must give a contact (or
//! none) or an error naming the particle and key, never a panic, hang or abort.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(input) = serde_json::from_slice::<dem::single_contact::ContactIn>(data) {
        let _ = dem::single_contact::evaluate(&input);
    }
});
