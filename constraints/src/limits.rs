//! The numeric limits of what rade computes exactly, and where each is enforced.
//!
//! Times are integers (time steps), and every time rade computes is a sum of durations,
//! gaps and constants. Rather than let such a sum wrap or saturate somewhere deep in a
//! search (which would give a wrong schedule or a false proof, silently), every number that
//! comes from a file or a peer is checked against these limits where it enters, and refused
//! with an error naming it:
//!
//! * [`MAX_TIME`] bounds every constant and gap of a constraint ([`crate::expr::instantiate`]),
//!   every bound, and every duration a platform model can produce (the carrier and scenario
//!   loaders in `rade-platforms` check the worst case over all allocations when a file is
//!   read).
//! * [`MAX_COEFFICIENT`] bounds the factor of a variable in a linear constraint.
//!
//! With these, a network of at most [`MAX_POINTS`] time points has every path sum (and so
//! every earliest time, slack and intermediate value of the temporal core) below
//! `MAX_POINTS · MAX_TIME = 2^61`, and a linear constraint of a few dozen terms over times
//! below 2^40 stays far inside `i64`: the saturating operations that remain in the temporal
//! core and the solver are a backstop that inputs within the limits never reach.

/// The largest magnitude of a time, duration, gap, bound or constant: 2^40 time steps
/// (about 35,000 years in seconds).
pub const MAX_TIME: i64 = 1 << 40;

/// The largest magnitude of a variable's coefficient in a linear constraint.
pub const MAX_COEFFICIENT: i64 = 1 << 20;

/// The most time points one temporal network is meant to hold (C1000 has 24,002).
pub const MAX_POINTS: usize = 1 << 21;

/// Is `v` within `±MAX_TIME`?
pub fn time_ok(v: i64) -> bool {
    (-MAX_TIME..=MAX_TIME).contains(&v)
}

/// `v` as a time, or a message naming `what` and the limit. For floats computed from
/// file input (a travel time), NaN and infinities are refused too.
pub fn time_from_f64(what: &str, v: f64) -> Result<i64, String> {
    if v.is_finite() && v.abs() <= MAX_TIME as f64 {
        // Within ±2^40 the conversion is exact for integral values and never saturates.
        Ok(v as i64)
    } else {
        Err(format!(
            "{what} is {v:e}, outside rade's limit of ±{MAX_TIME} (2^40) time steps"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_sums_fit_with_room() {
        assert!((MAX_POINTS as i64)
            .checked_mul(MAX_TIME)
            .is_some_and(|s| s <= 1 << 61));
        assert!(MAX_TIME
            .checked_mul(MAX_COEFFICIENT)
            .is_some_and(|s| s <= 1 << 60));
    }

    #[test]
    fn floats_outside_the_limit_are_refused() {
        assert_eq!(time_from_f64("x", 12.0), Ok(12));
        for v in [f64::NAN, f64::INFINITY, 1e300, -1e13] {
            assert!(time_from_f64("travel", v).is_err(), "{v}");
        }
    }
}
