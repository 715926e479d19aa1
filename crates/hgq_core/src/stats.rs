//! Order statistics of measured figures (per-seed lengths, times, step counts) as
//! every report here prints them: one rule for each, so the same numbers give the
//! same figures everywhere.
//!
//! - NaN values are left out (a run that produced no figure); infinities count.
//! - [`median`]: the middle value of the sorted values, the mean of the two middle
//!   values for an even count; NaN when no value is left.
//! - [`percentile`]: nearest rank, the `ceil(q n)`-th smallest value (at least the
//!   first), `q` clamped to `[0, 1]`; NaN when no value is left.
//!
//! The `_sorted` forms take values already sorted by [`f64::total_cmp`] without NaN.

/// The values of `v` that are not NaN, sorted by [`f64::total_cmp`].
fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    s.sort_by(f64::total_cmp);
    s
}

/// The median of the values of `v` that are not NaN (see the module documentation).
pub fn median(v: &[f64]) -> f64 {
    median_sorted(&sorted(v))
}

/// The nearest-rank `q` quantile of the values of `v` that are not NaN (see the
/// module documentation): `percentile(v, 0.95)` is the 95th percentile.
pub fn percentile(v: &[f64], q: f64) -> f64 {
    percentile_sorted(&sorted(v), q)
}

/// [`median`] of values sorted by [`f64::total_cmp`], without NaN.
pub fn median_sorted(s: &[f64]) -> f64 {
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// [`percentile`] of values sorted by [`f64::total_cmp`], without NaN.
pub fn percentile_sorted(s: &[f64], q: f64) -> f64 {
    if s.is_empty() {
        return f64::NAN;
    }
    let k = ((q.clamp(0.0, 1.0) * s.len() as f64).ceil() as usize).clamp(1, s.len());
    s[k - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_odd_even_empty() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        assert!(median(&[f64::NAN]).is_nan());
    }

    #[test]
    fn nan_is_left_out_and_infinity_counts() {
        assert_eq!(median(&[f64::NAN, 1.0, 3.0, f64::NAN]), 2.0);
        assert_eq!(median(&[1.0, f64::INFINITY, 5.0]), 5.0);
        assert_eq!(median(&[1.0, f64::INFINITY]), f64::INFINITY);
    }

    #[test]
    fn percentile_is_nearest_rank() {
        let v: Vec<f64> = (1..=20).rev().map(f64::from).collect();
        assert_eq!(percentile(&v, 0.95), 19.0);
        assert_eq!(percentile(&v, 0.5), 10.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 1.0), 20.0);
        assert_eq!(percentile(&v, 2.0), 20.0);
        assert_eq!(percentile(&[7.0], 0.95), 7.0);
        assert!(percentile(&[f64::NAN], 0.5).is_nan());
    }
}
