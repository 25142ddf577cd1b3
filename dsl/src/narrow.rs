//! The one rule for numbers that reach the GPU as 32-bit floats: a value the files give as a
//! 64-bit number must survive the narrowing. A finite value beyond f32's range becomes
//! infinity; a non-zero value below its normal range becomes 0 or a subnormal, which GPUs may
//! flush to 0. Either would change the scene silently (a `rate` of 1e-50 renders at the default
//! rate, a `spacing` of 1e-46 reads as 0), so both are errors at the value's position.

/// Why `x` cannot be narrowed to an f32 unchanged in kind, if it cannot: `None` for 0, for
/// non-finite values (the callers' own checks say what is wrong with those) and for every
/// value f32 holds as a normal number.
pub fn f32_narrowing_problem(x: f64) -> Option<String> {
    if !x.is_finite() || x == 0.0 {
        return None;
    }
    let y = x as f32;
    if y.is_infinite() {
        Some(format!("{x:e} is beyond the largest 32-bit float ({:e}), which the GPU computes in", f32::MAX))
    } else if !y.is_normal() {
        let read = if y == 0.0 { "0".to_owned() } else { format!("{y:e}, a subnormal that GPUs may flush to 0") };
        Some(format!(
            "{x:e} is below the smallest normal 32-bit float ({:e}): the GPU would read it as {read}",
            f32::MIN_POSITIVE
        ))
    } else {
        None
    }
}

/// The hint that goes with [`f32_narrowing_problem`].
pub const NARROWING_HINT: &str =
    "values reach the GPU as 32-bit floats: use 0, or a magnitude between 1.2e-38 and 3.4e38";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_values_zero_and_non_finite_pass() {
        for x in [0.0, -0.0, 1.0, -1e-30, 3.0e38, f64::from(f32::MIN_POSITIVE), f64::NAN, f64::INFINITY] {
            assert_eq!(f32_narrowing_problem(x), None, "{x}");
        }
    }

    #[test]
    fn underflow_and_overflow_are_problems() {
        for x in [1e-50, -1e-46, 1e-39, 1e39, -5e300] {
            assert!(f32_narrowing_problem(x).is_some(), "{x}");
        }
    }
}
