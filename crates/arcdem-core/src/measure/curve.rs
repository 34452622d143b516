//! Statistics of a recorded stress-ratio curve R(ε1) = σ1/σ3: the raw peak, the peak of a
//! running mean, and the mean level over a strain range. Used by the biaxial summary and by
//! `arcdem compare` (runs compared over the strain range they all reached), so that both report
//! the same numbers for the same records.
//!
//! A dense specimen's ratio jumps by a few per cent from record to record (force chains
//! building and collapsing), so the raw peak is the largest such jump on the hardening plateau
//! and scatters by about ±0.5° in φ between runs that differ only by chaos; the running-mean
//! peak and the mean level are the steadier numbers.

/// The largest running mean of `ratio` over a window of `window` axial strain centred on each
/// record: for record k, the mean of all records j with |ε_j − ε_k| ≤ window/2. Returns
/// (k, mean) of the first record where it is largest; `None` for no records. A window of 0 gives
/// the raw peak (the first largest record). `strain` and `ratio` have the same length.
pub fn running_mean_peak(strain: &[f64], ratio: &[f64], window: f64) -> Option<(usize, f64)> {
    assert_eq!(strain.len(), ratio.len(), "one strain per ratio");
    let half = 0.5 * window + 1e-12;
    (0..strain.len())
        .map(|k| {
            let (sum, n) = strain
                .iter()
                .zip(ratio)
                .filter(|(e, _)| (*e - strain[k]).abs() <= half)
                .fold((0.0, 0usize), |(s, n), (_, r)| (s + r, n + 1));
            (k, sum / n as f64)
        })
        .fold(None, |best, (k, r)| match best {
            Some((_, b)) if b >= r => best,
            _ => Some((k, r)),
        })
}

/// The mean of `ratio` over the records with `from ≤ ε1 ≤ to` (a 10⁻⁹ tolerance on both ends,
/// so that a record written at exactly the limit counts); `None` if there are none.
pub fn mean_over(strain: &[f64], ratio: &[f64], from: f64, to: f64) -> Option<f64> {
    let (sum, n) = strain
        .iter()
        .zip(ratio)
        .filter(|(e, _)| **e >= from - 1e-9 && **e <= to + 1e-9)
        .fold((0.0, 0usize), |(s, n), (_, r)| (s + r, n + 1));
    (n > 0).then(|| sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_mean_of_a_ramp_and_a_spike() {
        let e: Vec<f64> = (0..11).map(|k| k as f64 * 1e-3).collect();
        let r: Vec<f64> = e.iter().map(|x| 1.0 + 100.0 * x).collect();
        // raw peak: the last record of a rising line
        assert_eq!(running_mean_peak(&e, &r, 0.0), Some((10, 2.0)));
        // a window of 2‰ averages three records inside, two at the end
        let (k, m) = running_mean_peak(&e, &r, 2e-3).unwrap();
        assert_eq!(k, 10);
        assert!((m - 1.95).abs() < 1e-12);
        // on a flat curve a spike is the raw peak; the running mean spreads it over the window
        let mut r = vec![2.0; 11];
        r[5] = 5.0;
        r[6] = 2.5;
        assert_eq!(running_mean_peak(&e, &r, 0.0), Some((5, 5.0)));
        let (k, m) = running_mean_peak(&e, &r, 2e-3).unwrap();
        assert_eq!(
            k, 5,
            "records 5 and 6 tie at (2 + 5 + 2.5)/3: the first wins"
        );
        assert!((m - 9.5 / 3.0).abs() < 1e-12);
        // ties go to the first record
        assert_eq!(
            running_mean_peak(&[0.0, 1.0], &[2.0, 2.0], 0.0),
            Some((0, 2.0))
        );
        assert_eq!(running_mean_peak(&[], &[], 0.0), None);
    }

    #[test]
    fn mean_over_counts_the_records_at_the_ends() {
        let e = [0.0, 0.01, 0.02, 0.03];
        let r = [1.0, 2.0, 3.0, 5.0];
        assert_eq!(mean_over(&e, &r, 0.01, 0.03), Some(10.0 / 3.0));
        assert_eq!(mean_over(&e, &r, 0.015, 0.025), Some(3.0));
        assert_eq!(mean_over(&e, &r, 0.04, 0.05), None);
    }
}
