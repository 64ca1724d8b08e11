//! Gmsh `.msh` files: the reader of ASCII 2.2/4.1 ([`parse_msh`]) and binary 4.1, and the
//! writers of ASCII 2.2 and 4.1.
//!
//! Only 4-node tetrahedra (type 4) form the body. Physical groups of points (type 15), lines
//! (type 1), triangles (type 2) and tetrahedra become node sets named after `$PhysicalNames`
//! (or `physical_<dim>_<tag>` when unnamed); physical groups of triangles also become surfaces.
//!
//! Rooms: `raw` (the parsed records and the mesh built from them, shared by both readers),
//! `ascii` and `binary` (the two readers, each using `raw` only), `write` (the writers).

mod ascii;
mod binary;
mod raw;
mod write;

use std::path::Path;

use super::Mesh;
use crate::error::{FemError, Result};

pub use ascii::parse_msh;
pub use raw::PResult;
pub use write::{msh22_text, msh41_text, write_msh22, write_msh41};

/// Reads a Gmsh mesh file (ASCII 2.2 or 4.1, binary 4.1) and validates its tetrahedra.
pub fn read_msh(path: &Path) -> Result<Mesh> {
    let text = std::fs::read(path).map_err(|source| FemError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mesh = parse_msh_bytes(&text).map_err(|(line, msg)| FemError::MeshFormat {
        path: path.to_path_buf(),
        line,
        msg,
    })?;
    mesh.validate()?;
    Ok(mesh)
}

/// Parses the bytes of a `.msh` file, binary 4.1 or ASCII 2.2/4.1 (no validation of the tetrahedra);
/// errors carry the 1-based line (or 0) and a message.
pub fn parse_msh_bytes(bytes: &[u8]) -> PResult<Mesh> {
    if is_binary_41(bytes) {
        binary::parse_msh41_binary(bytes)
    } else {
        parse_msh(&String::from_utf8_lossy(bytes))
    }
}

/// True when the `$MeshFormat` line says version 4.1, file type 1 (binary).
fn is_binary_41(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(256)];
    let text = String::from_utf8_lossy(head);
    let mut lines = text
        .lines()
        .map(str::trim)
        .skip_while(|l| *l != "$MeshFormat");
    lines.next();
    lines
        .next()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f.first() == Some(&"4.1") && f.get(1) == Some(&"1")
        })
        .unwrap_or(false)
}
