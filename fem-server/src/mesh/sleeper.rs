//! Generator of a B70-like monoblock concrete sleeper.
//!
//! Frame: x along the sleeper (centre at x = 0, ends at +-1.3 m), y across, z up with the base at
//! z = 0. The section is a symmetric trapezoid: base width `b(x)`, top width `t(x)`, height `h(x)`.
//! Rail-seat zones (|x| >= 0.55 m) are 0.214 m high, 0.30 m wide at the base and 0.17 m at the top;
//! the middle (|x| <= 0.35 m) is 0.175 m high, 0.25 m and 0.15 m wide; linear in between. The volume is
//! about 0.117 m^3, i.e. 281-293 kg at 2400-2500 kg/m^3.
//!
//! The mesh is a structured hex grid (x lines at every kink and rail-seat edge) mapped onto this
//! shape (each hex split into six Kuhn tets), so every element keeps a positive Jacobian.

use super::{Mesh, boxmesh};
use crate::error::Result;

/// Sleeper length (m).
pub const LENGTH: f64 = 2.6;
/// Rail-seat centres at x = +-RAIL_SEAT_X (m): 1.50 m apart for standard gauge.
pub const RAIL_SEAT_X: f64 = 0.75;
/// Half width (along x) of a rail-seat surface (m): a 150 mm rail foot.
pub const RAIL_SEAT_HALF_WIDTH: f64 = 0.075;

/// Section of the sleeper at abscissa x: (base width, top width, height), in m.
pub fn section(x: f64) -> (f64, f64, f64) {
    let a = x.abs();
    let s = ((a - 0.35) / 0.20).clamp(0.0, 1.0);
    let lerp = |mid: f64, seat: f64| mid + s * (seat - mid);
    (lerp(0.25, 0.30), lerp(0.15, 0.17), lerp(0.175, 0.214))
}

/// Abscissae (m) where the profile kinks or a part begins or ends; they are grid lines, so
/// the section is exact at every kink and the rail seats are exactly 0.15 m long.
const BREAKS: [f64; 10] = [
    -1.3, -0.825, -0.675, -0.55, -0.35, 0.35, 0.55, 0.675, 0.825, 1.3,
];

/// Coordinates along x: each interval between `breaks` cut into pieces of at most `size`.
fn x_axis(size: f64, breaks: &[f64]) -> Vec<f64> {
    let mut xs = vec![breaks[0]];
    for w in breaks.windows(2) {
        let m = ((w[1] - w[0]) / size - 1e-9).ceil().max(1.0) as usize;
        for i in 1..=m {
            xs.push(if i == m {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * i as f64 / m as f64
            });
        }
    }
    xs
}

/// Which part of the sleeper a mesh models.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SleeperPart {
    Whole,
    /// y >= 0, for models symmetric about the sleeper's vertical centre plane y = 0.
    Half,
    /// x >= 0 and y >= 0, for models also symmetric about the track's centre line x = 0.
    Quarter,
}

/// Meshes the sleeper with elements of about `size` (m) along each axis; with `half`, only its half
/// y >= 0 (for models symmetric about the sleeper's vertical centre plane y = 0). See
/// [`sleeper_part_mesh`].
pub fn sleeper_mesh(size: f64, half: bool) -> Result<Mesh> {
    sleeper_part_mesh(
        size,
        if half {
            SleeperPart::Half
        } else {
            SleeperPart::Whole
        },
    )
}

/// Meshes `part` of the sleeper with elements of about `size` (m) along each axis.
///
/// Named parts (node set and surface of each name): `base` (z = 0), `top`, `rail_seat_left`
/// (top face, |x + 0.75| <= 0.075 m), `rail_seat_right` (|x - 0.75| <= 0.075 m), `end_left`,
/// `end_right`; in a half or quarter also `centre_plane` (the cut face y = 0, where a symmetric
/// model fixes the y displacement) and `side` (the sloped side y > 0); in a quarter (x >= 0, so
/// without `rail_seat_left` and `end_left`) also `mid_plane` (the cut face x = 0, where the model
/// fixes the x displacement).
pub fn sleeper_part_mesh(size: f64, part: SleeperPart) -> Result<Mesh> {
    let half = part != SleeperPart::Whole;
    let [_, ny, nz] = boxmesh::divisions_for_size([0.0; 3], [LENGTH, 0.30, 0.214], size)?;
    // Even number across the width so that y = 0 is a grid line (symmetric mesh).
    let ny = ny + ny % 2;
    let xs = if part == SleeperPart::Quarter {
        let from_centre: Vec<f64> = std::iter::once(0.0)
            .chain(BREAKS.iter().copied().filter(|&x| x > 0.0))
            .collect();
        x_axis(size, &from_centre)
    } else {
        x_axis(size, &BREAKS)
    };
    let first = if half { ny / 2 } else { 0 };
    let ts: Vec<f64> = (first..=ny).map(|j| j as f64 / ny as f64).collect();
    let rs: Vec<f64> = (0..=nz).map(|k| k as f64 / nz as f64).collect();
    let mut mesh = boxmesh::grid_mesh([&xs, &ts, &rs])?;
    for p in &mut mesh.nodes {
        let x = p[0];
        let (b, t, h) = section(x);
        let w = b + p[2] * (t - b);
        *p = [x, (p[1] - 0.5) * w, p[2] * h];
    }
    // Rename the faces of the parameter box to the sleeper's parts; the top surface gives the seats.
    let rename = [
        ("zmin", "base"),
        ("zmax", "top"),
        (
            "xmin",
            if part == SleeperPart::Quarter {
                "mid_plane"
            } else {
                "end_left"
            },
        ),
        ("xmax", "end_right"),
    ];
    for (from, to) in rename {
        if let Some(s) = mesh.node_sets.remove(from) {
            mesh.node_sets.insert(to.into(), s);
        }
        if let Some(s) = mesh.surfaces.remove(from) {
            mesh.surfaces.insert(to.into(), s);
        }
    }
    // The cut face of a half sleeper is a part, and so is its one sloped side; a whole sleeper's two
    // sides are not.
    for (name, to) in [("ymin", "centre_plane"), ("ymax", "side")] {
        let set = mesh.node_sets.remove(name);
        let surface = mesh.surfaces.remove(name);
        if half {
            mesh.node_sets.insert(to.into(), set.unwrap_or_default());
            mesh.surfaces.insert(to.into(), surface.unwrap_or_default());
        }
    }
    let top = mesh.surfaces.get("top").cloned().unwrap_or_default();
    let seats: &[(&str, f64)] = if part == SleeperPart::Quarter {
        &[("rail_seat_right", RAIL_SEAT_X)]
    } else {
        &[
            ("rail_seat_left", -RAIL_SEAT_X),
            ("rail_seat_right", RAIL_SEAT_X),
        ]
    };
    for &(name, xc) in seats {
        let tris: Vec<[u32; 3]> = top
            .iter()
            .copied()
            .filter(|f| {
                f.iter()
                    .all(|&i| (mesh.nodes[i as usize][0] - xc).abs() <= RAIL_SEAT_HALF_WIDTH + 1e-9)
            })
            .collect();
        let mut set: Vec<u32> = tris.iter().flatten().copied().collect();
        set.sort_unstable();
        set.dedup();
        mesh.node_sets.insert(name.into(), set);
        mesh.surfaces.insert(name.into(), tris);
    }
    Ok(mesh)
}
