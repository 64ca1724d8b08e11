//! Reader of Gmsh ASCII `.msh` files, formats 2.2 and 4.1.

use std::collections::HashMap;

use super::raw::{PResult, RawElement, build_mesh, check_count};
use crate::mesh::Mesh;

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
