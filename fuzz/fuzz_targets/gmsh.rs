//! Fuzzes the Gmsh reader (ASCII 2.2 and 4.1, binary 4.1) with arbitrary bytes, then the mesh
//! validation: any input must give a mesh or an error naming the line or element, never a panic,
//! hang or abort.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = fem::mesh::gmsh::parse_msh_bytes(data) {
        let _ = mesh.validate();
    }
});
