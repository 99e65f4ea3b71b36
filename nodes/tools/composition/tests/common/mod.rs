//! Helpers shared by the behaviour tests.
#![allow(dead_code)]

/// Degrees to radians, element-wise.
pub fn rad<const N: usize>(deg: [f64; N]) -> [f64; N] {
    deg.map(f64::to_radians)
}

/// Largest |a_i - b_i| over the joints, in degrees (inputs in rad).
pub fn max_abs_diff_deg(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max).to_degrees()
}
