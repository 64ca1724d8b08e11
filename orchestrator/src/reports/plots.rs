//! PNG plots of the run's monitor time series (`monitors.csv`), as the scenario's `[[plot]]`
//! tables ask: any columns against any column, each scaled (e.g. time x frequency = cycles).

use std::path::{Path, PathBuf};

use cosim_io::csv::CsvTable;
use plotters::prelude::*;

/// One `[[plot]]` table.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// Output file name in the run folder; must end in `.png`.
    pub file: String,
    /// Column on the horizontal axis (e.g. `time`, `fem.load`).
    pub x: String,
    /// Columns on the vertical axis, one line each.
    pub y: Vec<String>,
    /// Title; default: the file name.
    pub title: Option<String>,
    /// Axis labels; default: the column names.
    pub x_label: Option<String>,
    pub y_label: Option<String>,
    /// Factors applied to the values before plotting (e.g. -1000 for settlement in mm). Default 1.
    #[serde(default = "one")]
    pub x_scale: f64,
    #[serde(default = "one")]
    pub y_scale: f64,
    /// Which series: "monitors" (every step, `monitors.csv`) or "cycles" (one row per load cycle,
    /// `cycles.csv`, with columns `cycle`, `time` and the `[cycles]` columns). Default "monitors".
    #[serde(default)]
    pub data: PlotData,
}

/// `[[plot]] data`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlotData {
    #[default]
    Monitors,
    Cycles,
}

fn one() -> f64 {
    1.0
}

impl PlotSpec {
    /// Checks the spec against the available column names; the message names what is wrong.
    pub fn check(&self, columns: &[String]) -> Result<(), String> {
        if !self.file.ends_with(".png") || self.file.contains('/') {
            return Err(format!(
                "plot file '{}' must be a plain file name ending in .png",
                self.file
            ));
        }
        if self.y.is_empty() {
            return Err(format!(
                "plot '{}': y must name at least one column",
                self.file
            ));
        }
        for c in std::iter::once(&self.x).chain(&self.y) {
            if !columns.iter().any(|k| k == c) {
                return Err(format!(
                    "plot '{}': no monitor column '{c}' (available: {})",
                    self.file,
                    columns.join(", ")
                ));
            }
        }
        Ok(())
    }
}

/// The columns of a monitors CSV by the shared lenient reader ([`CsvTable::read_lenient`]: a
/// row of the wrong width, as a run killed mid-write leaves, is skipped; a non-number is NaN).
pub(crate) fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let t = CsvTable::read_lenient(path).map_err(|e| e.to_string())?;
    let cols = (0..t.header.len())
        .map(|j| t.rows.iter().map(|r| r[j]).collect())
        .collect();
    Ok((t.header, cols))
}

/// A monitors (or cycles) CSV read whole, its columns looked up by name.
pub(crate) struct Columns<'a> {
    path: &'a Path,
    header: Vec<String>,
    cols: Vec<Vec<f64>>,
}

impl<'a> Columns<'a> {
    /// Reads `path` by [`read_csv`].
    pub(crate) fn read(path: &'a Path) -> Result<Self, String> {
        let (header, cols) = read_csv(path)?;
        Ok(Columns { path, header, cols })
    }

    /// The column called `name`; the error names the file and the column.
    pub(crate) fn get(&self, name: &str) -> Result<&[f64], String> {
        self.header
            .iter()
            .position(|h| h == name)
            .map(|i| self.cols[i].as_slice())
            .ok_or_else(|| format!("{}: no column '{name}'", self.path.display()))
    }
}

/// Draws every spec from `csv` into `dir`; returns the files written.
pub fn write_plots(csv: &Path, specs: &[PlotSpec], dir: &Path) -> Result<Vec<PathBuf>, String> {
    if specs.is_empty() {
        return Ok(Vec::new());
    }
    let (header, cols) = read_csv(csv)?;
    let col = |name: &str| header.iter().position(|h| h == name).map(|i| &cols[i]);
    let mut written = Vec::new();
    for s in specs {
        s.check(&header)?;
        let x: Vec<f64> = col(&s.x)
            .into_iter()
            .flatten()
            .map(|v| v * s.x_scale)
            .collect();
        let ys: Vec<Vec<f64>> =
            s.y.iter()
                .map(|c| {
                    col(c)
                        .into_iter()
                        .flatten()
                        .map(|v| v * s.y_scale)
                        .collect()
                })
                .collect();
        let path = dir.join(&s.file);
        // Drawn into a temporary file (its name still ends in .png, which picks the encoder)
        // and renamed into place: a plot that cannot be written whole (a full disk) leaves no
        // broken file, and an earlier complete one stays.
        let tmp = dir.join(format!(".{}.partial.png", s.file.trim_end_matches(".png")));
        let drawn =
            draw(&tmp, s, &x, &ys).and_then(|()| std::fs::rename(&tmp, &path).map_err(Into::into));
        if let Err(e) = drawn {
            let _ = std::fs::remove_file(&tmp);
            return Err(format!("cannot draw {}: {e}", path.display()));
        }
        written.push(path);
    }
    Ok(written)
}

fn finite_range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * lo.abs().max(1e-300) {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
        return (lo - pad, hi + pad);
    }
    let pad = 0.03 * (hi - lo);
    (lo - pad, hi + pad)
}

fn draw(
    path: &Path,
    s: &PlotSpec,
    x: &[f64],
    ys: &[Vec<f64>],
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (1200, 750)).into_drawing_area();
    root.fill(&WHITE)?;
    let (x0, x1) = finite_range(x.iter().copied());
    let (y0, y1) = finite_range(ys.iter().flatten().copied());
    let title = s.title.clone().unwrap_or_else(|| s.file.clone());
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 28))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(s.x_label.clone().unwrap_or_else(|| s.x.clone()))
        .y_desc(s.y_label.clone().unwrap_or_else(|| s.y.join(", ")))
        .label_style(("sans-serif", 18))
        .draw()?;
    for (k, (y, name)) in ys.iter().zip(&s.y).enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                x.iter()
                    .zip(y)
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .map(|(a, b)| (*a, *b)),
                color.stroke_width(2),
            ))?
            .label(name.clone())
            .legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 20, py)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 18))
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_named_columns_and_refuses_unknown_ones() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("m.csv");
        std::fs::write(
            &csv,
            "step,time,fem.uz\n0,0.1,-1e-3\n1,0.2,-2e-3\n2,0.3,-2.5e-3\n",
        )
        .unwrap();
        let spec = PlotSpec {
            file: "u.png".into(),
            x: "time".into(),
            y: vec!["fem.uz".into()],
            title: None,
            x_label: None,
            y_label: Some("settlement (mm)".into()),
            x_scale: 1.0,
            y_scale: -1000.0,
            data: PlotData::Monitors,
        };
        let files = write_plots(&csv, std::slice::from_ref(&spec), dir.path()).unwrap();
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let bad = PlotSpec {
            y: vec!["fem.ux".into()],
            ..spec
        };
        let e = write_plots(&csv, &[bad], dir.path()).unwrap_err();
        assert!(e.contains("no monitor column 'fem.ux'"), "{e}");
    }
}
