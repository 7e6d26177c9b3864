//! The recorded history of a lab test: one [`CurvePoint`] per sampling interval, written as
//! `curve.csv` and `/curve/*` in the HDF5 file (docs/design.md).
//!
//! Sign conventions (what a lab sheet shows):
//! - `axial_stress_mpa` and `axial_strain` are positive along the load: compression positive in
//!   `ucs`, `biaxial`, `elastic` and `brazilian`, extension positive in `tension`.
//! - `lateral_strain` is the geometric lateral strain, extension positive (it grows in a
//!   compression test and shrinks in a tension test).
//! - `volumetric_strain` is compression positive (plane strain: ε_v = ε_axial − ε_lateral in
//!   compression tests), so its maximum marks the onset of dilatancy (crack damage, §8).

/// One sample of the lab test, averaged over its sampling interval where noted.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CurvePoint {
    /// Simulated time at the end of the interval, s.
    pub time_s: f64,
    /// Axial strain from the platen displacement over the specimen height (or diameter), –.
    pub axial_strain: f64,
    /// Lateral strain from the mean displacement of the specimen sides, –.
    pub lateral_strain: f64,
    /// Axial stress: platen force / (width · thickness), interval mean, MPa. Brazilian:
    /// the indirect tensile stress 2P/(πDt). Biaxial: the axial stress σ₁ (deviator = σ₁ − σ₃).
    pub axial_stress_mpa: f64,
    /// Broken joints so far.
    pub broken_total: u64,
    /// Volumetric strain, compression positive, –.
    pub volumetric_strain: f64,
    /// Broken intraphase joints (intragranular cracks).
    pub broken_intraphase: u64,
    /// Broken homophase joints.
    pub broken_homophase: u64,
    /// Broken interphase joints.
    pub broken_interphase: u64,
    /// Broken joints that failed in mode I.
    pub broken_mode_i: u64,
    /// Broken joints that failed in mode II.
    pub broken_mode_ii: u64,
    /// Broken joints that failed in mixed mode.
    pub broken_mixed: u64,
    /// Mean platen force over the interval (N per metre of thickness), along the load.
    pub platen_force_n: f64,
    /// Kinetic energy at the last energy monitor, J per metre.
    pub kinetic_j: f64,
    /// Work put in (external work plus initial energy) at the last energy monitor, J per metre.
    pub external_j: f64,
    /// Energy balance error at the last energy monitor (docs/physics.md §7.8), –.
    pub balance_error: f64,
}

/// Samples whose work put in is below this fraction of the run's final work are left out of
/// [`Curve::max_balance_error`] and [`Curve::max_kinetic_ratio`]: at the start of a run both
/// sides of the budget are near zero and their ratio is round-off.
pub const ENERGY_CHECK_MIN_WORK_FRACTION: f64 = 0.01;

/// Column names of `curve.csv`, in order (the five of docs/design.md §5.3 first).
pub const CURVE_COLUMNS: [&str; 16] = [
    "time_s",
    "axial_strain",
    "lateral_strain",
    "axial_stress_mpa",
    "broken_total",
    "volumetric_strain",
    "broken_intraphase",
    "broken_homophase",
    "broken_interphase",
    "broken_mode_i",
    "broken_mode_ii",
    "broken_mixed",
    "platen_force_n",
    "kinetic_j",
    "external_j",
    "balance_error",
];

impl CurvePoint {
    /// The values in [`CURVE_COLUMNS`] order, as f64.
    pub fn values(&self) -> [f64; 16] {
        [
            self.time_s,
            self.axial_strain,
            self.lateral_strain,
            self.axial_stress_mpa,
            self.broken_total as f64,
            self.volumetric_strain,
            self.broken_intraphase as f64,
            self.broken_homophase as f64,
            self.broken_interphase as f64,
            self.broken_mode_i as f64,
            self.broken_mode_ii as f64,
            self.broken_mixed as f64,
            self.platen_force_n,
            self.kinetic_j,
            self.external_j,
            self.balance_error,
        ]
    }
}

/// The whole history, in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Curve {
    /// Samples, in time order.
    pub points: Vec<CurvePoint>,
}

impl Curve {
    /// Index of the first sample with the largest axial stress (None for an empty curve).
    pub fn peak_index(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, p) in self.points.iter().enumerate() {
            match best {
                Some(b) if self.points[b].axial_stress_mpa >= p.axial_stress_mpa => {}
                _ => best = Some(i),
            }
        }
        best
    }

    /// Samples that count for the energy checks: work put in at least
    /// [`ENERGY_CHECK_MIN_WORK_FRACTION`] of the last sample's.
    fn energy_checked(&self) -> impl Iterator<Item = (usize, &CurvePoint)> {
        let floor = self.points.last().map_or(f64::INFINITY, |p| {
            ENERGY_CHECK_MIN_WORK_FRACTION * p.external_j
        });
        self.points
            .iter()
            .enumerate()
            .filter(move |(_, p)| p.external_j > 0.0 && p.external_j >= floor)
    }

    /// The largest energy balance error of the run's samples (0 without samples that count).
    pub fn max_balance_error(&self) -> f64 {
        self.energy_checked()
            .map(|(_, p)| p.balance_error)
            .fold(0.0, f64::max)
    }

    /// The largest kinetic energy over work put in of the samples up to `last` (the peak): a
    /// quasi-static loading keeps it small (0 without samples that count).
    pub fn max_kinetic_ratio(&self, last: usize) -> f64 {
        self.energy_checked()
            .take_while(|(i, _)| *i <= last)
            .map(|(_, p)| p.kinetic_j / p.external_j)
            .fold(0.0, f64::max)
    }

    /// One column by name (see [`CURVE_COLUMNS`]).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = CURVE_COLUMNS.iter().position(|c| *c == name)?;
        Some(self.points.iter().map(|p| p.values()[k]).collect())
    }

    /// `curve.csv`: a header line and one line per sample. Floats in Rust's shortest
    /// round-trip form, so the file reproduces the run's numbers exactly.
    pub fn to_csv(&self) -> String {
        let mut out = CURVE_COLUMNS.join(",");
        out.push('\n');
        for p in &self.points {
            let v = p.values();
            let line: Vec<String> = v
                .iter()
                .enumerate()
                .map(|(k, x)| {
                    if is_count_column(k) {
                        format!("{}", *x as u64)
                    } else {
                        format!("{x:e}")
                    }
                })
                .collect();
            out.push_str(&line.join(","));
            out.push('\n');
        }
        out
    }
}

/// Whether column `k` of [`CURVE_COLUMNS`] holds an integer count.
pub fn is_count_column(k: usize) -> bool {
    CURVE_COLUMNS[k].starts_with("broken_")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_has_the_spec_columns_first_and_one_line_per_point() {
        let mut c = Curve::default();
        for i in 0..3 {
            c.points.push(CurvePoint {
                time_s: i as f64 * 1e-6,
                axial_stress_mpa: [1.0, 3.0, 2.0][i],
                broken_total: i as u64,
                ..CurvePoint::default()
            });
        }
        let csv = c.to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert!(
            lines[0]
                .starts_with("time_s,axial_strain,lateral_strain,axial_stress_mpa,broken_total")
        );
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[2].split(',').count(), CURVE_COLUMNS.len());
        assert_eq!(lines[2].split(',').nth(4), Some("1"));
        assert_eq!(c.peak_index(), Some(1));
        assert_eq!(c.column("broken_total").unwrap(), vec![0.0, 1.0, 2.0]);
    }

    #[test]
    fn energy_checks_skip_the_start_and_stop_at_the_peak() {
        let mut c = Curve::default();
        // (work in, kinetic, balance error): the first sample's 50 % error is round-off at
        // 0.1 % of the final work; the last sample is after the peak.
        for (w, k, e) in [
            (0.001, 0.0005, 0.5),
            (0.2, 0.02, 0.01),
            (0.5, 0.01, 0.003),
            (1.0, 0.5, 0.02),
        ] {
            c.points.push(CurvePoint {
                external_j: w,
                kinetic_j: k,
                balance_error: e,
                ..CurvePoint::default()
            });
        }
        assert_eq!(c.max_balance_error(), 0.02);
        assert_eq!(c.max_kinetic_ratio(2), 0.02 / 0.2);
        assert_eq!(c.max_kinetic_ratio(3), 0.5);
        assert_eq!(Curve::default().max_balance_error(), 0.0);
    }
}
