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
    /// Area A (m²): W H inside rigid walls, the membrane's polygon under the flexible
    /// boundary (absent in records written before it existed: read as 0).
    #[serde(default)]
    pub area: f64,
    /// Normal stress of each wall (Pa): bottom, top, left, right.
    pub wall_stress: [f64; 4],
    /// Tangential force of the particles on each wall along its tangent (N/m): bottom, top,
    /// left, right (tangents −x, +x, +y, −y: each wall's `Wall::tangent`, its normal turned
    /// counter-clockwise).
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
    /// Mean σ1/σ3 over the records at ε1 ≥ 0.9 ε1,max (0 when there are none).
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

    /// Record k of a made-up test: ε1 = k %, R as given, σ3 = 10⁵ + 1000 k Pa, I = 10⁻⁴ k,
    /// εv as given, platen stresses differing by `d` (so the imbalance is d/σ1), damping power
    /// ratio 0.1 k. Record 0 gets absurd values where the statistics must leave it out.
    fn record(k: usize, ratio: f64, ev: f64, d: f64) -> BiaxialRecord {
        let sigma3 = 1e5 + 1000.0 * k as f64;
        let sigma1 = ratio * sigma3;
        BiaxialRecord {
            step: k as u64,
            time: 0.0,
            axial_strain: 0.01 * k as f64,
            volumetric_strain: ev,
            sigma1,
            sigma3,
            stress_ratio: ratio,
            void_ratio: 0.2,
            coordination_number: 4.0,
            inertial_number: if k == 0 { 1.0 } else { 1e-4 * k as f64 },
            unbalanced_ratio: 0.0,
            damping_power_ratio: if k == 0 { 9.0 } else { 0.1 * k as f64 },
            width: 0.1,
            height: 0.2,
            area: 0.0,
            wall_stress: [sigma1 + 0.5 * d, sigma1 - 0.5 * d, sigma3, sigma3],
            wall_shear: [0.0; 4],
        }
    }

    #[test]
    fn statistics_of_a_known_curve() {
        let ratio = [1.0, 3.0, 2.0, 4.0, 3.5];
        let ev = [0.0, 0.002, 0.001, -0.005, -0.01];
        let d = [1e9, 1000.0, -2000.0, 1000.0, -2000.0];
        let r: Vec<BiaxialRecord> = (0..5).map(|k| record(k, ratio[k], ev[k], d[k])).collect();
        let s = ShearStatistics::of(&r, 1e5, 0.04, 0.02);
        assert_eq!(s.peak, Some((3, 4.0)));
        // window 2 %, records after the first: the means at ε1 = 1, 2, 3, 4 % are
        // (3 + 2)/2, (3 + 2 + 4)/3, (2 + 4 + 3.5)/3 and (4 + 3.5)/2 = 3.75, the largest
        let (k, m) = s.smoothed_peak.unwrap();
        assert_eq!(k, 4);
        assert!((m - 3.75).abs() < 1e-12);
        // ε1 ≥ 3.6 %: the last record only
        assert_eq!(s.residual_stress_ratio, 3.5);
        assert_eq!(s.max_contraction_volumetric_strain, 0.002);
        // record 0's I = 1 is left out
        assert!((s.max_inertial_number - 4e-4).abs() < 1e-18);
        // |σ3 − p|/p over records 1–4: largest at k = 4
        assert!((s.max_sigma3_servo_error - 0.04).abs() < 1e-15);
        // |d|/σ1 = 1000/3.03e5, 2000/2.04e5, 1000/4.12e5, 2000/3.64e5 (σ1 = R σ3)
        let imb: Vec<f64> = (1..5)
            .map(|k| d[k].abs() / (ratio[k] * (1e5 + 1000.0 * k as f64)))
            .collect();
        let max = imb.iter().copied().fold(0.0, f64::max);
        let mean = imb.iter().sum::<f64>() / 4.0;
        assert!((s.max_vertical_wall_imbalance - max).abs() < 1e-15, "{s:?}");
        assert!(
            (s.mean_vertical_wall_imbalance - mean).abs() < 1e-15,
            "{s:?}"
        );
        // (0.1 + 0.2 + 0.3 + 0.4)/4, record 0's 9.0 left out
        assert!((s.mean_damping_power_ratio - 0.25).abs() < 1e-15);
        // no record reaches 0.9 × 50 %: no residual level
        assert_eq!(
            ShearStatistics::of(&r, 1e5, 0.5, 0.02).residual_stress_ratio,
            0.0
        );
        assert_eq!(peak(&r[..1]), None);
    }
}
