//! Reader of Gmsh `.msh` files, ASCII formats 2.2 and 4.1 (binary 4.1 in `gmsh_binary.rs`).
//!
//! Only 4-node tetrahedra (type 4) form the body. Physical groups of points (type 15), lines
//! (type 1), triangles (type 2) and tetrahedra become node sets named after `$PhysicalNames`
//! (or `physical_<dim>_<tag>` when unnamed); physical groups of triangles also become surfaces.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use super::Mesh;
use crate::error::{FemError, Result};

/// Reads a Gmsh mesh file (format 2.2 or 4.1, ASCII) and validates its tetrahedra.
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
        super::gmsh_binary::parse_msh41_binary(bytes)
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

/// Parse result: errors carry a 1-based line (0 when the position is a byte offset in the message).
pub type PResult<T> = std::result::Result<T, (usize, String)>;

/// Line cursor over the file with 1-based line numbers for error messages.
struct Lines<'a> {
    lines: Vec<&'a str>,
    pos: usize,
}

impl<'a> Lines<'a> {
    fn next(&mut self) -> PResult<(usize, &'a str)> {
        while self.pos < self.lines.len() {
            let l = self.lines[self.pos].trim();
            self.pos += 1;
            if !l.is_empty() {
                return Ok((self.pos, l));
            }
        }
        Err((self.pos, "unexpected end of file".into()))
    }
    fn nums<T: std::str::FromStr>(&mut self, what: &str) -> PResult<(usize, Vec<T>)> {
        let (n, l) = self.next()?;
        let v: std::result::Result<Vec<T>, _> = l.split_whitespace().map(str::parse).collect();
        v.map(|v| (n, v))
            .map_err(|_| (n, format!("expected numbers ({what}), found '{l}'")))
    }
    fn expect_end(&mut self, section: &str) -> PResult<()> {
        let (n, l) = self.next()?;
        if l == format!("$End{section}") {
            Ok(())
        } else {
            Err((n, format!("expected $End{section}, found '{l}'")))
        }
    }
}

fn need<T: Copy>(v: &[T], k: usize, line: usize, what: &str) -> PResult<T> {
    v.get(k)
        .copied()
        .ok_or_else(|| (line, format!("line too short: missing {what}")))
}

/// One element of interest, before node renumbering.
pub(super) struct RawElement {
    pub(super) ty: i64,
    pub(super) tag: u64,
    pub(super) nodes: Vec<u64>,
    /// Physical groups as (dim, tag).
    pub(super) physicals: Vec<(i64, i64)>,
}

/// Parses the text of a `.msh` file. Errors carry the 1-based line.
pub fn parse_msh(text: &str) -> PResult<Mesh> {
    let mut cur = Lines {
        lines: text.lines().collect(),
        pos: 0,
    };
    let mut version = None;
    let mut names: HashMap<(i64, i64), String> = HashMap::new();
    let mut node_tags: Vec<u64> = Vec::new();
    let mut coords: Vec<[f64; 3]> = Vec::new();
    let mut elements: Vec<RawElement> = Vec::new();
    // Entity (dim, tag) -> physical tags, from the 4.1 $Entities section.
    let mut entity_phys: HashMap<(i64, i64), Vec<i64>> = HashMap::new();
    while cur.pos < cur.lines.len() {
        let Ok((ln, head)) = cur.next() else { break };
        match head {
            "$MeshFormat" => {
                let (n, l) = cur.next()?;
                let f: Vec<&str> = l.split_whitespace().collect();
                let v: f64 = f
                    .first()
                    .and_then(|s| s.parse().ok())
                    .ok_or((n, format!("bad $MeshFormat line '{l}'")))?;
                if f.get(1) != Some(&"0") {
                    return Err((
                        n,
                        "binary .msh files are read in format 4.1 only; write 4.1 or ASCII (Mesh.MshFileVersion = 4.1)"
                            .into(),
                    ));
                }
                if !((2.2..2.3).contains(&v) || (4.1..4.2).contains(&v)) {
                    return Err((n, format!("unsupported .msh version {v}; use 2.2 or 4.1")));
                }
                version = Some(v);
                cur.expect_end("MeshFormat")?;
            }
            "$PhysicalNames" => {
                let (n, c) = cur.nums::<usize>("number of names")?;
                let c = need(&c, 0, n, "count")?;
                for _ in 0..c {
                    let (n, l) = cur.next()?;
                    let mut it = l.splitn(3, char::is_whitespace);
                    let dim: i64 = it
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or((n, "bad dimension".to_string()))?;
                    let tag: i64 = it
                        .next()
                        .and_then(|s| s.trim().parse().ok())
                        .ok_or((n, "bad physical tag".to_string()))?;
                    let name = it.next().unwrap_or("").trim().trim_matches('"').to_string();
                    names.insert((dim, tag), name);
                }
                cur.expect_end("PhysicalNames")?;
            }
            "$Entities" => {
                let (n, c) = cur.nums::<usize>("entity counts")?;
                for dim in 0..4 {
                    let count = need(&c, dim, n, "entity count")?;
                    for _ in 0..count {
                        let (n, v) = cur.nums::<f64>("entity")?;
                        // point: tag x y z nphys phys...; others: tag 6 box values nphys phys... nbound ...
                        let first = if dim == 0 { 4 } else { 7 };
                        let tag = need(&v, 0, n, "entity tag")? as i64;
                        let np = need(&v, first, n, "number of physical tags")? as usize;
                        let phys: Vec<i64> = (0..np)
                            .map(|k| need(&v, first + 1 + k, n, "physical tag").map(|x| x as i64))
                            .collect::<PResult<_>>()?;
                        entity_phys.insert((dim as i64, tag), phys);
                    }
                }
                cur.expect_end("Entities")?;
            }
            "$Nodes" => {
                let v = version.ok_or((ln, "$Nodes before $MeshFormat".to_string()))?;
                if v < 3.0 {
                    let (n, c) = cur.nums::<usize>("number of nodes")?;
                    let c = need(&c, 0, n, "count")?;
                    for _ in 0..c {
                        let (n, l) = cur.nums::<f64>("node: tag x y z")?;
                        node_tags.push(need(&l, 0, n, "node tag")? as u64);
                        coords.push([
                            need(&l, 1, n, "x")?,
                            need(&l, 2, n, "y")?,
                            need(&l, 3, n, "z")?,
                        ]);
                    }
                } else {
                    let (n, h) = cur.nums::<usize>("node section header")?;
                    let blocks = need(&h, 0, n, "number of blocks")?;
                    for _ in 0..blocks {
                        let (n, b) = cur.nums::<i64>("node block header")?;
                        if need(&b, 2, n, "parametric flag")? != 0 {
                            return Err((n, "parametric node blocks are not supported".into()));
                        }
                        let k = need(&b, 3, n, "block size")? as usize;
                        let first = node_tags.len();
                        for _ in 0..k {
                            let (n, t) = cur.nums::<u64>("node tag")?;
                            node_tags.push(need(&t, 0, n, "node tag")?);
                        }
                        for i in 0..k {
                            let (n, l) = cur.nums::<f64>("node coordinates")?;
                            let p = [
                                need(&l, 0, n, "x")?,
                                need(&l, 1, n, "y")?,
                                need(&l, 2, n, "z")?,
                            ];
                            debug_assert_eq!(coords.len(), first + i);
                            coords.push(p);
                        }
                    }
                }
                cur.expect_end("Nodes")?;
            }
            "$Elements" => {
                let v = version.ok_or((ln, "$Elements before $MeshFormat".to_string()))?;
                if v < 3.0 {
                    let (n, c) = cur.nums::<usize>("number of elements")?;
                    let c = need(&c, 0, n, "count")?;
                    for _ in 0..c {
                        let (n, l) = cur.nums::<i64>("element")?;
                        let tag = need(&l, 0, n, "element tag")? as u64;
                        let ty = need(&l, 1, n, "element type")?;
                        let nt = need(&l, 2, n, "number of tags")? as usize;
                        let phys = if nt > 0 {
                            need(&l, 3, n, "physical tag")?
                        } else {
                            0
                        };
                        let nodes: Vec<u64> = l.iter().skip(3 + nt).map(|&x| x as u64).collect();
                        let dim = element_dim(ty);
                        check_count(ty, nodes.len(), n)?;
                        elements.push(RawElement {
                            ty,
                            tag,
                            nodes,
                            physicals: if phys > 0 { vec![(dim, phys)] } else { vec![] },
                        });
                    }
                } else {
                    let (n, h) = cur.nums::<usize>("element section header")?;
                    let blocks = need(&h, 0, n, "number of blocks")?;
                    for _ in 0..blocks {
                        let (n, b) = cur.nums::<i64>("element block header")?;
                        let dim = need(&b, 0, n, "entity dimension")?;
                        let ent = need(&b, 1, n, "entity tag")?;
                        let ty = need(&b, 2, n, "element type")?;
                        let k = need(&b, 3, n, "block size")? as usize;
                        let phys: Vec<(i64, i64)> = entity_phys
                            .get(&(dim, ent))
                            .map(|p| p.iter().map(|&t| (dim, t.abs())).collect())
                            .unwrap_or_default();
                        for _ in 0..k {
                            let (n, l) = cur.nums::<u64>("element")?;
                            let tag = need(&l, 0, n, "element tag")?;
                            let nodes = l[1..].to_vec();
                            check_count(ty, nodes.len(), n)?;
                            elements.push(RawElement {
                                ty,
                                tag,
                                nodes,
                                physicals: phys.clone(),
                            });
                        }
                    }
                }
                cur.expect_end("Elements")?;
            }
            s if s.starts_with('$') => {
                // Skip an unknown section ($NodeData, $Periodic, ...).
                let end = format!("$End{}", &s[1..]);
                loop {
                    let (_, l) = cur.next()?;
                    if l == end {
                        break;
                    }
                }
            }
            other => {
                return Err((
                    ln,
                    format!("expected a section header ($...), found '{other}'"),
                ));
            }
        }
    }
    if version.is_none() {
        return Err((1, "no $MeshFormat section: not a Gmsh .msh file".into()));
    }
    build_mesh(&node_tags, coords, &elements, &names)
}

fn element_dim(ty: i64) -> i64 {
    match ty {
        15 => 0,
        1 | 8 => 1,
        2 | 3 | 9 | 10 => 2,
        _ => 3,
    }
}

pub(super) fn check_count(ty: i64, got: usize, line: usize) -> PResult<()> {
    // Volume elements other than 4-node tets would silently vanish from the body.
    if matches!(
        ty,
        5 | 6 | 7 | 11 | 12 | 13 | 14 | 17 | 18 | 19 | 29 | 30 | 31
    ) {
        return Err((
            line,
            format!(
                "element type {ty} is not a 4-node tetrahedron; mesh with linear tets only (Mesh.ElementOrder = 1, no hexes, prisms or pyramids)"
            ),
        ));
    }
    let want = match ty {
        15 => 1,
        1 => 2,
        2 => 3,
        4 => 4,
        _ => return Ok(()),
    };
    if got == want {
        Ok(())
    } else {
        Err((
            line,
            format!("element of type {ty} needs {want} nodes, found {got}"),
        ))
    }
}

pub(super) fn build_mesh(
    node_tags: &[u64],
    coords: Vec<[f64; 3]>,
    elements: &[RawElement],
    names: &HashMap<(i64, i64), String>,
) -> PResult<Mesh> {
    let index: HashMap<u64, u32> = node_tags
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, i as u32))
        .collect();
    if index.len() != node_tags.len() {
        return Err((0, "duplicate node tags in $Nodes".into()));
    }
    let map = |el: &RawElement| -> PResult<Vec<u32>> {
        el.nodes
            .iter()
            .map(|t| {
                index.get(t).copied().ok_or((
                    0,
                    format!("element {} refers to unknown node tag {t}", el.tag),
                ))
            })
            .collect()
    };
    let mut mesh = Mesh {
        nodes: coords,
        ..Default::default()
    };
    let mut sets: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for el in elements {
        if !matches!(el.ty, 1 | 2 | 4 | 15) {
            continue;
        }
        let nodes = map(el)?;
        if el.ty == 4 {
            mesh.tets.push([nodes[0], nodes[1], nodes[2], nodes[3]]);
            mesh.tet_ids.push(el.tag);
        }
        for &(dim, tag) in &el.physicals {
            let name = names
                .get(&(dim, tag))
                .cloned()
                .unwrap_or_else(|| format!("physical_{dim}_{tag}"));
            sets.entry(name.clone()).or_default().extend(&nodes);
            if el.ty == 2 {
                mesh.surfaces
                    .entry(name)
                    .or_default()
                    .push([nodes[0], nodes[1], nodes[2]]);
            }
        }
    }
    for (name, mut v) in sets {
        v.sort_unstable();
        v.dedup();
        mesh.node_sets.insert(name, v);
    }
    // Drop nodes that no element uses (e.g. geometry points): they would carry zero mass.
    compact_nodes(&mut mesh);
    Ok(mesh)
}

/// Removes nodes not referenced by any tetrahedron and renumbers everything.
fn compact_nodes(mesh: &mut Mesh) {
    let mut new = vec![u32::MAX; mesh.nodes.len()];
    let mut nodes = Vec::new();
    for t in &mesh.tets {
        for &i in t {
            if new[i as usize] == u32::MAX {
                new[i as usize] = nodes.len() as u32;
                nodes.push(mesh.nodes[i as usize]);
            }
        }
    }
    if nodes.len() == mesh.nodes.len() && new.iter().enumerate().all(|(i, &n)| n == i as u32) {
        return;
    }
    // Keep the file's node order where possible: renumber in increasing old index.
    let mut order: Vec<usize> = (0..mesh.nodes.len())
        .filter(|&i| new[i] != u32::MAX)
        .collect();
    order.sort_unstable();
    for (k, &i) in order.iter().enumerate() {
        new[i] = k as u32;
    }
    mesh.nodes = order.iter().map(|&i| mesh.nodes[i]).collect();
    for t in &mut mesh.tets {
        *t = t.map(|i| new[i as usize]);
    }
    for set in mesh.node_sets.values_mut() {
        set.retain(|&i| new[i as usize] != u32::MAX);
        for i in set.iter_mut() {
            *i = new[*i as usize];
        }
    }
    for tris in mesh.surfaces.values_mut() {
        tris.retain(|f| f.iter().all(|&i| new[i as usize] != u32::MAX));
        for f in tris.iter_mut() {
            *f = f.map(|i| new[i as usize]);
        }
    }
}
