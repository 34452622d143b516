//! What a finished (or running) biaxial test measured, as statistics of its records: the raw
//! and smoothed peaks of σ1/σ3, the residual level, the largest contraction, the worst σ3 servo
//! error, the platens' force imbalance and the share of the input power local damping took.
//! Pure functions of the records, so a library user gets the same numbers as `summary.json`.
//! Compression positive; ratios dimensionless; strains as fractions.

use super::curve::running_mean_peak;
use serde::{Deserialize, Serialize};

/// One record of a biaxial test (SI, compression positive).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BiaxialRecord {
    /// Step index.
    pub step: u64,
    /// Simulated time since the start of shearing (s).
    pub time: f64,
    /// ε1 = (H0 − H)/H0.
    pub axial_strain: f64,
    /// εv = (A0 − A)/A0.
    pub volumetric_strain: f64,
    /// σ1 from the platens (Pa).
    pub sigma1: f64,
    /// σ3 from the lateral walls (Pa).
    pub sigma3: f64,
    /// σ1/σ3.
    pub stress_ratio: f64,
    /// Void ratio.
    pub void_ratio: f64,
    /// Coordination number.
    pub coordination_number: f64,
    /// Inertial number.
    pub inertial_number: f64,
    /// Unbalanced-force ratio.
    pub unbalanced_ratio: f64,
    /// Power dissipated by local damping over the power the walls put in
    /// ([`crate::World::local_damping_power`] / [`crate::World::wall_power`]; 0 when no power goes in).
    #[serde(default)]
    pub damping_power_ratio: f64,
    /// Width W (m).
    pub width: f64,
    /// Height H (m).
    pub height: f64,
    /// Normal stress of each wall (Pa): bottom, top, left, right.
    pub wall_stress: [f64; 4],
    /// Tangential force of the particles on each wall along its tangent (N/m): bottom, top,
    /// left, right (tangents +x, −x, +y, −y).
    pub wall_shear: [f64; 4],
}

impl BiaxialRecord {
    /// Net vertical force of the walls on the specimen over the axial force,
    /// ((σ_bottom − σ_top) W − T_left + T_right)/(σ1 W): the platens' normal forces and the
    /// laterals' friction balance in a quasi-static test (0); a stress wave or an
    /// accelerating specimen shows here.
    pub fn vertical_imbalance(&self) -> f64 {
        let [sb, st, _, _] = self.wall_stress;
        let [_, _, tl, tr] = self.wall_shear;
        ((sb - st) * self.width - tl + tr) / (self.sigma1 * self.width)
    }
}

/// The peak of σ1/σ3 after the first record (the first is the state at the start of shearing,
/// before the platen moved): (index into `records`, ratio); the first of equal largest.
pub fn peak(records: &[BiaxialRecord]) -> Option<(usize, f64)> {
    records
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, r)| (k, r.stress_ratio))
        .fold(None, |best, (k, r)| match best {
            Some((_, b)) if b >= r => best,
            _ => Some((k, r)),
        })
}

/// The peak of the running mean of σ1/σ3 over a window of `window` axial strain centred on
/// each record (records after the first): (index into `records`, mean ratio). A dense
/// specimen's ratio fluctuates by a few per cent from record to record (force-chain
/// collapses), so the raw [`peak`] is the largest fluctuation on the hardening plateau; the
/// smoothed peak is the robust number to compare runs by. A window of 0 gives the raw peak.
pub fn smoothed_peak(records: &[BiaxialRecord], window: f64) -> Option<(usize, f64)> {
    let rec = records.get(1..)?;
    let strain: Vec<f64> = rec.iter().map(|r| r.axial_strain).collect();
    let ratio: Vec<f64> = rec.iter().map(|r| r.stress_ratio).collect();
    running_mean_peak(&strain, &ratio, window).map(|(k, r)| (k + 1, r))
}

/// The statistics of a biaxial test's records (see the module doc). Means and maxima leave
/// out the first record (the state before loading) unless said otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShearStatistics {
    /// Raw peak of σ1/σ3: (record index, ratio).
    pub peak: Option<(usize, f64)>,
    /// Peak of the running mean of σ1/σ3 over `window`: (record index, mean ratio).
    pub smoothed_peak: Option<(usize, f64)>,
    /// Mean σ1/σ3 over the records at ε1 ≥ 0.9 ε1,max (NaN with none).
    pub residual_stress_ratio: f64,
    /// Largest εv over all records (compression positive: the most contracted state).
    pub max_contraction_volumetric_strain: f64,
    /// Largest inertial number.
    pub max_inertial_number: f64,
    /// Largest |σ3,wall − σ3| / σ3 of the lateral servos.
    pub max_sigma3_servo_error: f64,
    /// Largest |vertical imbalance| ([`BiaxialRecord::vertical_imbalance`]).
    pub max_vertical_wall_imbalance: f64,
    /// Mean |vertical imbalance|.
    pub mean_vertical_wall_imbalance: f64,
    /// Mean share of the walls' input power dissipated by local damping.
    pub mean_damping_power_ratio: f64,
}

impl ShearStatistics {
    /// The statistics of `records` of a test at confining pressure `pressure` (Pa) that stops
    /// at `max_axial_strain`, with the smoothed peak over `window` of axial strain.
    pub fn of(
        records: &[BiaxialRecord],
        pressure: f64,
        max_axial_strain: f64,
        window: f64,
    ) -> ShearStatistics {
        let loaded = || records.iter().skip(1);
        let tail: Vec<f64> = records
            .iter()
            .filter(|x| x.axial_strain >= 0.9 * max_axial_strain)
            .map(|x| x.stress_ratio)
            .collect();
        let imbalance: Vec<f64> = loaded().map(|x| x.vertical_imbalance().abs()).collect();
        ShearStatistics {
            peak: peak(records),
            smoothed_peak: smoothed_peak(records, window),
            residual_stress_ratio: tail.iter().sum::<f64>() / tail.len().max(1) as f64,
            max_contraction_volumetric_strain: records
                .iter()
                .map(|x| x.volumetric_strain)
                .fold(f64::NEG_INFINITY, f64::max),
            max_inertial_number: loaded().map(|r| r.inertial_number).fold(0.0, f64::max),
            max_sigma3_servo_error: loaded()
                .map(|x| (x.sigma3 - pressure).abs() / pressure)
                .fold(0.0, f64::max),
            max_vertical_wall_imbalance: imbalance.iter().copied().fold(0.0, f64::max),
            mean_vertical_wall_imbalance: imbalance.iter().sum::<f64>()
                / imbalance.len().max(1) as f64,
            mean_damping_power_ratio: loaded().map(|x| x.damping_power_ratio).sum::<f64>()
                / (records.len().max(2) - 1) as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(strain: f64, ratio: f64) -> BiaxialRecord {
        BiaxialRecord {
            step: 0,
            time: 0.0,
            axial_strain: strain,
            volumetric_strain: -strain,
            sigma1: ratio * 1e5,
            sigma3: 1e5,
            stress_ratio: ratio,
            void_ratio: 0.2,
            coordination_number: 4.0,
            inertial_number: 1e-4,
            unbalanced_ratio: 0.0,
            damping_power_ratio: 0.1,
            width: 0.1,
            height: 0.2,
            wall_stress: [ratio * 1e5, ratio * 1e5, 1e5, 1e5],
            wall_shear: [0.0; 4],
        }
    }

    #[test]
    fn statistics_of_a_known_curve() {
        // R = 1 (start), 3, 2, 4, 3.5 at ε1 = 0, 1, 2, 3, 4 %
        let r: Vec<BiaxialRecord> = [1.0, 3.0, 2.0, 4.0, 3.5]
            .iter()
            .enumerate()
            .map(|(k, &x)| record(0.01 * k as f64, x))
            .collect();
        let s = ShearStatistics::of(&r, 1e5, 0.04, 0.02);
        assert_eq!(s.peak, Some((3, 4.0)));
        // window 2 %, records after the first: the means at ε1 = 1, 2, 3, 4 % are
        // (3 + 2)/2, (3 + 2 + 4)/3, (2 + 4 + 3.5)/3 and (4 + 3.5)/2 = 3.75, the largest
        let (k, m) = s.smoothed_peak.unwrap();
        assert_eq!(k, 4);
        assert!((m - 3.75).abs() < 1e-12);
        // ε1 ≥ 3.6 %: the last record only
        assert_eq!(s.residual_stress_ratio, 3.5);
        // εv = −ε1: the start is the most contracted
        assert_eq!(s.max_contraction_volumetric_strain, 0.0);
        assert_eq!(s.max_sigma3_servo_error, 0.0);
        assert_eq!(s.max_vertical_wall_imbalance, 0.0);
        assert!((s.mean_damping_power_ratio - 0.1).abs() < 1e-15);
        assert_eq!(peak(&r[..1]), None);
    }
}
