//! Summary statistics of a sample: the quantiles a report prints.

use serde::{Deserialize, Serialize};

/// Order statistics of a non-empty sample (linear interpolation between order statistics,
/// the usual "type 7" quantile).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    /// Sample size.
    pub n: usize,
    /// Smallest value.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Largest value.
    pub max: f64,
    /// Arithmetic mean.
    pub mean: f64,
}

impl Quantiles {
    /// The statistics of `values`; `None` for an empty sample or one with a non-finite value.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Some(Self {
            n: v.len(),
            min: v[0],
            median: quantile_sorted(&v, 0.5),
            p90: quantile_sorted(&v, 0.9),
            max: v[v.len() - 1],
            mean: v.iter().sum::<f64>() / v.len() as f64,
        })
    }
}

/// Quantile `q` in [0, 1] of a sorted, non-empty sample.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let q = Quantiles::of(&[4.0, 1.0, 3.0, 2.0, 5.0]).unwrap();
        assert_eq!(
            (q.n, q.min, q.median, q.max, q.mean),
            (5, 1.0, 3.0, 5.0, 3.0)
        );
        // h = 4 * 0.9 = 3.6 -> 4 + 0.6 * (5 - 4).
        assert!((q.p90 - 4.6).abs() < 1e-12);
        assert_eq!(Quantiles::of(&[]), None);
        assert_eq!(Quantiles::of(&[1.0, f64::NAN]), None);
    }
}
