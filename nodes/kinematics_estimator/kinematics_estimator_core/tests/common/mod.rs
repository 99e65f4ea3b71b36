//! Synthetic hook-tip trajectories with seeded Gaussian noise (SplitMix64 + Box-Muller).
#![allow(dead_code)]

use nalgebra::Vector2;

/// A tiny deterministic RNG: SplitMix64.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    pub fn noise(&mut self, sigma: f64) -> Vector2<f64> {
        Vector2::new(sigma * self.normal(), sigma * self.normal())
    }
}

/// A door in the world frame w: the handle starts at the origin, the door surface is the plane
/// x = 0, and the hinge is at (0, side * r) (side = +1: hinge on +Y, the handle turns clockwise
/// seen from above; side = -1: counter-clockwise). Pulling moves the handle towards -X.
#[derive(Clone, Copy, Debug)]
pub struct Door {
    pub radius_m: f64,
    pub side: f64,
}

impl Door {
    pub fn center(&self) -> Vector2<f64> {
        Vector2::new(0.0, self.side * self.radius_m)
    }
    /// Handle position at opening `theta` (rad).
    pub fn handle(&self, theta: f64) -> Vector2<f64> {
        self.center() + self.radius_m * Vector2::new(-theta.sin(), -self.side * theta.cos())
    }
    /// The true rotation axis Z sign, right-handed with the opening.
    pub fn axis_z(&self) -> f64 {
        -self.side
    }
    /// `n` noisy points evenly spread over [0, theta_max].
    pub fn arc(&self, theta_max: f64, n: usize, sigma: f64, rng: &mut Rng) -> Vec<Vector2<f64>> {
        (0..n).map(|i| self.handle(theta_max * i as f64 / (n - 1) as f64) + rng.noise(sigma)).collect()
    }
}

/// `n` noisy points evenly spread along a straight segment from `start` to `start + length * dir`.
pub fn line(
    start: Vector2<f64>,
    dir: Vector2<f64>,
    length: f64,
    n: usize,
    sigma: f64,
    rng: &mut Rng,
) -> Vec<Vector2<f64>> {
    let d = dir.normalize();
    (0..n).map(|i| start + d * (length * i as f64 / (n - 1) as f64) + rng.noise(sigma)).collect()
}
