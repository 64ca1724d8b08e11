//! Reader of binary Gmsh `.msh` 4.1 files (little-endian, as Gmsh writes on x86 and ARM).
//!
//! Same model as the ASCII reader: tetrahedra form the body, physical groups become named sets
//! and surfaces. Layout (Gmsh manual, "MSH file format", binary variant): after each section
//! header line the counts and records follow as raw `int` (4 bytes), `size_t` (from the header)
//! and `double` (8 bytes); `$PhysicalNames` stays text.

use std::collections::HashMap;

use super::raw::{PResult, RawElement, build_mesh, check_count};
use crate::mesh::Mesh;

struct Bin<'a> {
    b: &'a [u8],
    pos: usize,
    size_t: usize,
}

impl<'a> Bin<'a> {
    fn err<T>(&self, msg: &str) -> PResult<T> {
        Err((0, format!("at byte {}: {msg}", self.pos)))
    }
    fn take(&mut self, n: usize, what: &str) -> PResult<&'a [u8]> {
        if self.pos + n > self.b.len() {
            return self.err(&format!("file ends inside {what}"));
        }
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn int(&mut self, what: &str) -> PResult<i64> {
        let s = self.take(4, what)?;
        Ok(i32::from_le_bytes([s[0], s[1], s[2], s[3]]) as i64)
    }
    fn size(&mut self, what: &str) -> PResult<u64> {
        let s = self.take(self.size_t, what)?;
        Ok(match self.size_t {
            4 => u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as u64,
            _ => u64::from_le_bytes([s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7]]),
        })
    }
    fn count(&mut self, what: &str) -> PResult<usize> {
        let n = self.size(what)? as usize;
        // Every record is at least 4 bytes: a larger count cannot be right.
        if n > self.b.len() {
            return self.err(&format!("implausible {what} {n}"));
        }
        Ok(n)
    }
    fn double(&mut self, what: &str) -> PResult<f64> {
        let s = self.take(8, what)?;
        Ok(f64::from_le_bytes([
            s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7],
        ]))
    }
    /// The next text line (without the newline), skipping empty ones.
    fn line(&mut self) -> PResult<&'a str> {
        loop {
            let rest = &self.b[self.pos..];
            if rest.is_empty() {
                return self.err("unexpected end of file");
            }
            let end = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            self.pos += (end + 1).min(rest.len());
            let l = std::str::from_utf8(&rest[..end])
                .map_err(|_| (0, format!("at byte {}: expected text", self.pos)))?;
            let l = l.trim();
            if !l.is_empty() {
                return Ok(l);
            }
        }
    }
    fn expect_end(&mut self, section: &str) -> PResult<()> {
        let l = self.line()?;
        if l == format!("$End{section}") {
            Ok(())
        } else {
            self.err(&format!(
                "expected $End{section}, found '{}'",
                l.chars().take(40).collect::<String>()
            ))
        }
    }
}

/// Parses a whole binary 4.1 file.
pub(super) fn parse_msh41_binary(bytes: &[u8]) -> PResult<Mesh> {
    let mut r = Bin {
        b: bytes,
        pos: 0,
        size_t: 8,
    };
    let mut names: HashMap<(i64, i64), String> = HashMap::new();
    let mut entity_phys: HashMap<(i64, i64), Vec<i64>> = HashMap::new();
    let mut node_tags: Vec<u64> = Vec::new();
    let mut coords: Vec<[f64; 3]> = Vec::new();
    let mut elements: Vec<RawElement> = Vec::new();
    while r.pos < bytes.len() {
        if bytes[r.pos..].iter().all(|c| c.is_ascii_whitespace()) {
            break;
        }
        let head = r.line()?;
        match head {
            "$MeshFormat" => {
                let f: Vec<&str> = r.line()?.split_whitespace().collect();
                if f.first() != Some(&"4.1") || f.get(1) != Some(&"1") {
                    return r.err("binary reader expects version 4.1, file type 1");
                }
                r.size_t = match f.get(2).and_then(|s| s.parse::<usize>().ok()) {
                    Some(n @ (4 | 8)) => n,
                    _ => return r.err("data size must be 4 or 8"),
                };
                if r.int("endianness flag")? != 1 {
                    return r.err("big-endian files are not supported");
                }
                r.expect_end("MeshFormat")?;
            }
            "$PhysicalNames" => {
                let n: usize = r
                    .line()?
                    .parse()
                    .map_err(|_| (0, "bad $PhysicalNames count".to_string()))?;
                for _ in 0..n {
                    let l = r.line()?;
                    let mut it = l.splitn(3, char::is_whitespace);
                    let dim = it.next().and_then(|s| s.parse().ok());
                    let tag = it.next().and_then(|s| s.trim().parse().ok());
                    let (Some(dim), Some(tag)) = (dim, tag) else {
                        return r.err(&format!("bad physical name line '{l}'"));
                    };
                    names.insert(
                        (dim, tag),
                        it.next().unwrap_or("").trim().trim_matches('"').to_string(),
                    );
                }
                r.expect_end("PhysicalNames")?;
            }
            "$Entities" => {
                let counts = [0, 1, 2, 3].map(|_| r.size("entity count"));
                for (dim, c) in counts.into_iter().enumerate() {
                    for _ in 0..c? {
                        let tag = r.int("entity tag")?;
                        for _ in 0..(if dim == 0 { 3 } else { 6 }) {
                            r.double("entity box")?;
                        }
                        let np = r.count("number of physical tags")?;
                        let phys: Vec<i64> = (0..np)
                            .map(|_| r.int("physical tag"))
                            .collect::<PResult<_>>()?;
                        if dim > 0 {
                            let nb = r.count("number of bounding entities")?;
                            for _ in 0..nb {
                                r.int("bounding entity")?;
                            }
                        }
                        entity_phys.insert((dim as i64, tag), phys);
                    }
                }
                r.expect_end("Entities")?;
            }
            "$Nodes" => {
                let blocks = r.count("number of node blocks")?;
                r.size("number of nodes")?;
                r.size("min node tag")?;
                r.size("max node tag")?;
                for _ in 0..blocks {
                    r.int("entity dimension")?;
                    r.int("entity tag")?;
                    if r.int("parametric flag")? != 0 {
                        return r.err("parametric node blocks are not supported");
                    }
                    let k = r.count("block size")?;
                    for _ in 0..k {
                        node_tags.push(r.size("node tag")?);
                    }
                    for _ in 0..k {
                        coords.push([r.double("x")?, r.double("y")?, r.double("z")?]);
                    }
                }
                r.expect_end("Nodes")?;
            }
            "$Elements" => {
                let blocks = r.count("number of element blocks")?;
                r.size("number of elements")?;
                r.size("min element tag")?;
                r.size("max element tag")?;
                for _ in 0..blocks {
                    let dim = r.int("entity dimension")?;
                    let ent = r.int("entity tag")?;
                    let ty = r.int("element type")?;
                    let k = r.count("block size")?;
                    let nn = match ty {
                        15 => 1,
                        1 => 2,
                        2 => 3,
                        4 => 4,
                        _ => {
                            check_count(ty, 0, 0)?;
                            return r.err(&format!(
                                "element type {ty} is not supported in binary files"
                            ));
                        }
                    };
                    let phys: Vec<(i64, i64)> = entity_phys
                        .get(&(dim, ent))
                        .map(|p| p.iter().map(|&t| (dim, t.abs())).collect())
                        .unwrap_or_default();
                    for _ in 0..k {
                        let tag = r.size("element tag")?;
                        let nodes = (0..nn)
                            .map(|_| r.size("element node"))
                            .collect::<PResult<Vec<u64>>>()?;
                        elements.push(RawElement {
                            ty,
                            tag,
                            nodes,
                            physicals: phys.clone(),
                        });
                    }
                }
                r.expect_end("Elements")?;
            }
            s if s.starts_with('$') => {
                // Skip an unknown section by searching for its end marker.
                let end = format!("\n$End{}", &s[1..]);
                match bytes[r.pos..]
                    .windows(end.len())
                    .position(|w| w == end.as_bytes())
                {
                    Some(k) => {
                        r.pos += k + 1;
                        r.line()?;
                    }
                    None => return r.err(&format!("no {} for section {s}", &end[1..])),
                }
            }
            other => {
                return r.err(&format!(
                    "expected a section header, found '{}'",
                    other.chars().take(40).collect::<String>()
                ));
            }
        }
    }
    build_mesh(&node_tags, coords, &elements, &names)
}
