//! Report of a displacement-controlled push (the scenario's `[push]` table, e.g. the single-sleeper lateral
//! push test): the resistance against the prescribed displacement, at chosen displacements and at its peak,
//! with the share each named part of the surface carries, in `summary.txt`.

use std::path::Path;

/// `[push]`: a force column against a displacement column of the monitors.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSpec {
    /// Monitor column of the pushed body's displacement (m), e.g. `fem.zmax_ux`.
    pub displacement: String,
    /// Monitor column of the resisting force (N), e.g. `dem.fem_fx`.
    pub force: String,
    /// Start of the push (s): earlier rows (the laying, at zero displacement) are left out. Default 0.
    #[serde(default)]
    pub t_start: f64,
    /// Factor on the force and on every part (e.g. −2: the resistance opposes a push in +x, and a half
    /// model carries half of it). Default 1.
    #[serde(default = "one")]
    pub force_scale: f64,
    /// Displacements (m, same sign as the push) at which the resistance is reported, e.g. `[0.002]`.
    #[serde(default)]
    pub at: Vec<f64>,
    /// Width (m) of the displacement bins over which the force is averaged: a DEM force's step-to-step
    /// noise would otherwise make the peak the largest spike. Default 0.2 mm.
    #[serde(default = "default_bin")]
    pub bin: f64,
    /// Monitor columns of the parts' shares of `force` (e.g. `fem.zmin_contact_x`), reported as fractions
    /// of the resistance at each `at` and at the peak.
    #[serde(default)]
    pub parts: Vec<String>,
}

fn one() -> f64 {
    1.0
}

fn default_bin() -> f64 {
    2e-4
}

impl PushSpec {
    /// Checks the values that need no run.
    pub fn check_values(&self) -> Result<(), String> {
        if !(self.force_scale.is_finite() && self.force_scale != 0.0) {
            return Err(format!(
                "push.force_scale must be a non-zero number, got {}",
                self.force_scale
            ));
        }
        if !(self.t_start >= 0.0 && self.t_start.is_finite()) {
            return Err(format!("push.t_start must be >= 0 s, got {}", self.t_start));
        }
        if !(self.bin > 0.0 && self.bin.is_finite()) {
            return Err(format!(
                "push.bin must be a positive length (m), got {}",
                self.bin
            ));
        }
        if let Some(a) = self.at.iter().find(|a| !a.is_finite() || **a == 0.0) {
            return Err(format!("push.at: {a} is not a non-zero displacement (m)"));
        }
        Ok(())
    }

    /// Checks the values and the column names against the run's monitor columns.
    pub fn check(&self, available: &[String]) -> Result<(), String> {
        self.check_values()?;
        let named = [&self.displacement, &self.force]
            .into_iter()
            .chain(&self.parts);
        for c in named {
            if !available.iter().any(|a| a == c) {
                return Err(format!(
                    "push: no monitor column '{c}' (available: {})",
                    available.join(", ")
                ));
            }
        }
        Ok(())
    }
}

/// The binned curve of a push: bin k holds the samples whose displacement d has |d| in
/// [k·bin, (k+1)·bin) (the push's own direction is that of the largest |d|), each bin the means of its samples.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PushCurve {
    /// Mean displacement (m) of each non-empty bin, in order.
    pub displacement: Vec<f64>,
    /// Mean scaled force (N) of each bin.
    pub force: Vec<f64>,
    /// Mean scaled share (N) of each part, per bin: `parts[j][k]`.
    pub parts: Vec<Vec<f64>>,
}

impl PushCurve {
    /// Bins the samples (d, f, parts) by displacement; forces and parts are multiplied by `scale`.
    pub fn from_samples(d: &[f64], f: &[f64], parts: &[&[f64]], bin: f64, scale: f64) -> PushCurve {
        let sign = match d
            .iter()
            .copied()
            .fold(0.0_f64, |m, x| if x.abs() > m.abs() { x } else { m })
        {
            x if x < 0.0 => -1.0,
            _ => 1.0,
        };
        let mut sums: Vec<(f64, f64, Vec<f64>, f64)> = Vec::new();
        for (i, (&di, &fi)) in d.iter().zip(f).enumerate() {
            let k = (sign * di / bin).floor();
            if !(k >= 0.0 && fi.is_finite()) {
                continue;
            }
            let k = k as usize;
            if sums.len() <= k {
                sums.resize(k + 1, (0.0, 0.0, vec![0.0; parts.len()], 0.0));
            }
            let s = &mut sums[k];
            s.0 += di;
            s.1 += fi * scale;
            for (acc, p) in s.2.iter_mut().zip(parts) {
                *acc += p[i] * scale;
            }
            s.3 += 1.0;
        }
        let mut c = PushCurve {
            parts: vec![Vec::new(); parts.len()],
            ..PushCurve::default()
        };
        for (sd, sf, sp, n) in sums.into_iter().filter(|s| s.3 > 0.0) {
            c.displacement.push(sd / n);
            c.force.push(sf / n);
            for (dst, v) in c.parts.iter_mut().zip(sp) {
                dst.push(v / n);
            }
        }
        c
    }

    /// The bin of the largest mean force, if any.
    pub fn peak(&self) -> Option<usize> {
        (0..self.force.len()).max_by(|&a, &b| self.force[a].total_cmp(&self.force[b]))
    }

    /// The curve's value at displacement `at` by linear interpolation between the bins' means, as
    /// (force, parts); `None` outside the pushed range.
    pub fn at(&self, at: f64) -> Option<(f64, Vec<f64>)> {
        let d = &self.displacement;
        let k = (1..d.len()).find(|&k| (d[k - 1] - at) * (d[k] - at) <= 0.0 && d[k] != d[k - 1])?;
        let w = (at - d[k - 1]) / (d[k] - d[k - 1]);
        let lerp = |v: &[f64]| v[k - 1] + w * (v[k] - v[k - 1]);
        Some((
            lerp(&self.force),
            self.parts.iter().map(|p| lerp(p)).collect(),
        ))
    }
}

/// Reads the push's columns from the monitors CSV and bins them.
pub fn read_curve(monitors: &Path, spec: &PushSpec) -> Result<PushCurve, String> {
    let table = super::plots::Columns::read(monitors)?;
    let col = |name: &str| table.get(name);
    let from = col("time")?.partition_point(|&t| t < spec.t_start);
    let parts = spec
        .parts
        .iter()
        .map(|c| col(c).map(|v| &v[from..]))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PushCurve::from_samples(
        &col(&spec.displacement)?[from..],
        &col(&spec.force)?[from..],
        &parts,
        spec.bin,
        spec.force_scale,
    ))
}

/// Summary lines: the resistance at each `at` and at the peak, and each part's share (fraction) there.
pub fn summary_lines(spec: &PushSpec, c: &PushCurve) -> Vec<String> {
    let mut lines = Vec::new();
    let shares = |lines: &mut Vec<String>, key: &str, force: f64, parts: &[f64]| {
        for (name, p) in spec.parts.iter().zip(parts) {
            lines.push(format!("{key}.share.\"{name}\" = {:.4}", p / force));
        }
    };
    for &a in &spec.at {
        let key = format!("push.at_{:.1}mm", a * 1e3);
        match c.at(a) {
            Some((f, parts)) => {
                lines.push(format!("{key}.force_N = {f:.1}"));
                shares(&mut lines, &key, f, &parts);
            }
            None => lines.push(format!("# {key}: the push did not reach {a} m")),
        }
    }
    if let Some(k) = c.peak() {
        lines.push(format!("push.peak.force_N = {:.1}", c.force[k]));
        lines.push(format!(
            "push.peak.displacement_mm = {:.3}",
            c.displacement[k] * 1e3
        ));
        let parts: Vec<f64> = c.parts.iter().map(|p| p[k]).collect();
        shares(&mut lines, "push.peak", c.force[k], &parts);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A saw-tooth-free curve F = 1000·(1 − e^(−d/1 mm)) sampled with an alternating ±50 N noise: the bins
    /// average the noise out exactly (an even number of samples per bin), the interpolated force at 2 mm is
    /// within the curve's own change over one bin's half-width, and the parts (0.6 and 0.4 of F) keep their
    /// fractions. A push in −x bins the same way.
    #[test]
    fn binned_push_curve_interpolates_and_keeps_the_shares() {
        let n = 5000;
        let d: Vec<f64> = (0..n).map(|i| 5e-3 * i as f64 / n as f64).collect();
        let truth = |x: f64| 1000.0 * (1.0 - (-x / 1e-3).exp());
        let f: Vec<f64> = d
            .iter()
            .enumerate()
            .map(|(i, &x)| truth(x) + if i % 2 == 0 { 50.0 } else { -50.0 })
            .collect();
        let (p0, p1): (Vec<f64>, Vec<f64>) = f.iter().map(|v| (0.6 * v, 0.4 * v)).unzip();
        let c = PushCurve::from_samples(&d, &f, &[&p0, &p1], 2e-4, 1.0);
        assert_eq!(c.force.len(), 25);
        let (f2, parts) = c.at(2e-3).unwrap();
        // Over a bin the curve's slope is at most 1000/1 mm; binning a convex curve errs by < slope·bin²/8.
        assert!((f2 - truth(2e-3)).abs() < 1.0, "{f2} vs {}", truth(2e-3));
        assert!((parts[0] / f2 - 0.6).abs() < 1e-12 && (parts[1] / f2 - 0.4).abs() < 1e-12);
        assert_eq!(c.peak(), Some(24));
        assert!(c.at(6e-3).is_none());
        let neg: Vec<f64> = d.iter().map(|x| -x).collect();
        let c2 = PushCurve::from_samples(&neg, &f, &[], 2e-4, -1.0);
        let (g, _) = c2.at(-2e-3).unwrap();
        assert!((g + f2).abs() < 1e-9, "{g} {f2}");
    }

    /// Column names are checked against the monitors, bad values before any run; each message names the key.
    #[test]
    fn push_spec_names_what_is_wrong() {
        let spec: PushSpec = toml::from_str(
            "displacement = \"fem.top_ux\"\nforce = \"dem.fem_fx\"\nparts = [\"fem.base_contact_x\"]",
        )
        .unwrap();
        let have: Vec<String> = ["time", "fem.top_ux", "dem.fem_fx"]
            .map(String::from)
            .to_vec();
        let e = spec.check(&have).unwrap_err();
        assert!(
            e.contains("push: no monitor column 'fem.base_contact_x'"),
            "{e}"
        );
        let zero = PushSpec {
            at: vec![0.0],
            ..spec.clone()
        };
        assert!(zero.check_values().unwrap_err().contains("push.at"));
        let bin = PushSpec { bin: -1.0, ..spec };
        assert!(bin.check_values().unwrap_err().contains("push.bin"));
    }
}
