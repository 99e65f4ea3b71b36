//! `kinematics_estimator_core`: the mechanism kinematics estimator of Jain & Kemp, ICRA 2010, section V-B
//! ("Mechanism Kinematics Estimator"): from the trajectory of the hook tip while it
//! pulls a door or a drawer, estimate whether the joint is rotary or prismatic, and its centre
//! of rotation, axis and radius, so the CEP controller can move along the tangent and regulate
//! the radial force (eqs. (5), (6)).
//!
//! # Frames and units
//! Input: hook-tip positions in the world frame w (fixed at the initial handle location, X
//! normal to the mechanism surface pointing into it, Z up), in metres, in trajectory order.
//! The mechanism is assumed to move in a plane parallel to the floor, so everything is fitted in
//! the XY plane of w; callers pass `(x, y)` (see [`Estimator::push_world`] for 3-D points).
//! Outputs are in the same frame: centre and vectors in w, radius and residuals in m, opening in
//! rad (rotary) or m (prismatic).
//!
//! # The released code, and what is done here
//! The released code fits a circle by 2-D nonlinear least squares on the radial distances,
//! started from two initial centres, one on each side of the trajectory, keeping the fit with
//! the lower cost; a mechanism it cannot fit is treated as a very large radius, and no estimate
//! is published before the hook has moved 0.15 m. Here:
//! 1. **Algebraic start**: Taubin's circle fit (G. Taubin, PAMI 1991; the Newton-on-the-
//!    characteristic-polynomial form of N. Chernov, "Circular and Linear Regression", 2010),
//!    which, unlike Kasa's fit, is nearly unbiased on short arcs.
//! 2. **Geometric refinement**: Levenberg-Marquardt on the orthogonal distances
//!    `|p_i - c| - r` (the maximum-likelihood circle under isotropic Gaussian noise). The
//!    released code's two one-sided starts are also refined, and the lowest cost of the three
//!    is kept, so a failed algebraic start (near-collinear data) falls back to the released
//!    method.
//! 3. **Line fit** (total least squares: principal axis of the scatter) for prismatic joints.
//! 4. **Model selection on evidence** instead of "always a circle": the Bayesian information
//!    criterion of each model under a Gaussian noise model, as in the articulation_models
//!    package (Sturm, Stachniss, Burgard, JAIR 2011), with the noise variance estimated by
//!    maximum likelihood but floored at the expected sensor noise
//!    ([`EstimatorConfig::noise_floor_m`]), so curvature far below the noise is never
//!    "significant". Rotary needs [`EstimatorConfig::min_bic_margin`] of evidence over
//!    prismatic (the line has one parameter fewer and wins ties).
//! 5. **Guards**, each reported in [`Reason`]: too few points, too short a path, residual too
//!    large or path too short relative to the residual (noise only), a radius below the
//!    smallest plausible door (tight curve -> unknown) or above the largest (a huge circle over a
//!    short arc is a line -> prismatic), and non-finite points rejected. The result is UNKNOWN
//!    rather than a wild radius.
//! 6. [`Estimator`] accumulates the stream incrementally: samples closer than
//!    [`EstimatorConfig::min_spacing_m`] to the start of the current bin are averaged into one
//!    fitted point, so a stationary hook does not pile up a dense cluster (which would weight
//!    the fit towards it) while the samples' information is kept (the mean is less noisy).
//! 7. **The newest points when the hook slid** (our addition, [`refit_recent`]): a circle fit
//!    that leaves out the oldest quarter or half of the points replaces the full fit when it
//!    is [`EstimatorConfig::min_refit_improvement`] times closer (RMS) and the full fit is
//!    above twice the noise floor, the newest points span 25 deg and the implied slide is
//!    plausible for a bar. An Up hook slides along a horizontal bar during the
//!    straight pull and then holds it; the radius is then measured from the centre to the
//!    first point, where the pull began on the handle.
//!
//! The radius of a short arc is fundamentally uncertain: for `n` points spread evenly over an
//! arc of `theta` rad with noise `sigma`, `std(r) ~= sqrt(720 / n) * sigma / theta^2`
//! (independent of r; Chernov 2010, ch. 7). At 30 deg and 1 mm that is 0.098 m / sqrt(n): the
//! 1 cm of radius error needs a few hundred independent points.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

use nalgebra::{Matrix3, Vector2, Vector3};
pub use robot_model::MechanismKind;
use serde::Deserialize;

mod published;
mod track;

pub use published::track_estimate;
pub use track::{Pushed, Track, Tracker, JUMP_RESET_M};

/// The released code's radius guess for its two one-sided starting centres (m).
pub const TWO_SIDED_START_RADIUS_M: f64 = 0.5;
/// A refined radius beyond this is treated as a diverged fit (the line limit) (m).
const DIVERGED_RADIUS_M: f64 = 1.0e3;
const MAX_LM_ITERATIONS: usize = 100;

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    #[error("estimator config: {field} = {value}: {reason}")]
    BadConfig { field: &'static str, value: f64, reason: &'static str },
}

/// Estimator parameters (read once; the node's parameters map onto these fields).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Fewest fitted points for any estimate (>= 5). Default 10.
    pub min_points: usize,
    /// [m] Shortest path (largest distance of a point from the first) for any estimate (> 0).
    /// Default 0.03.
    pub min_travel_m: f64,
    /// Path length over RMS residual below which the data are noise only (UNKNOWN) (>= 1).
    /// Default 20.
    pub min_travel_to_rms: f64,
    /// [m] RMS residual of the chosen model above which the result is UNKNOWN (> 0).
    /// Default 0.01.
    pub max_rms_residual_m: f64,
    /// [m] Expected hook-tip position noise (1 sigma, per axis); the noise model's standard
    /// deviation is never taken below it (> 0). Default 0.001.
    pub noise_floor_m: f64,
    /// BIC(line) - BIC(circle) needed to call the mechanism rotary (>= 0; 6 is "strong"
    /// evidence on the Kass-Raftery scale). Default 6.
    pub min_bic_margin: f64,
    /// [m] Smallest plausible hinge-to-handle radius; a significantly better circle with a
    /// smaller radius gives UNKNOWN (> 0). Default 0.1.
    pub min_radius_m: f64,
    /// [m] Largest radius reported as rotary; a larger circle is a line (> min_radius_m).
    /// Default 2.5.
    pub max_radius_m: f64,
    /// [m] [`Estimator`]: samples closer than this to the start of the current bin are averaged
    /// into one point. Should be >= ~3x `noise_floor_m` to thin a stationary hook well (>= 0).
    /// Default 0.002.
    pub min_spacing_m: f64,
    /// [`Estimator`]: most stored points; when reached, every other point is dropped and the
    /// spacing doubled (>= 2 * min_points). Default 4000.
    pub max_points: usize,
    /// [m] [`Tracker`]: the point of the hook that is tracked and fitted, in the `hook_tip` frame
    /// (x the approach axis, z the finger). [`BAR_IN_CROOK_M`] is where the centre of a handle
    /// bar of [`NOMINAL_BAR_RADIUS_M`] sits in the hook's crook (against the finger's inner face
    /// and the shank); it moves on the handle's circle while the hook turns relative to the
    /// door, which `hook_tip` (18 mm from it) does not (docs/nodes/kinematics_estimator.md,
    /// "Which point is tracked"). The same for every mechanism: the robot does not know the
    /// handle's size. Each component within +-0.1. Default [0, 0, 0] (`hook_tip`): with
    /// [`BAR_IN_CROOK_M`] the fixed-base closed loop changes (Right Door 1 loses the bar at
    /// 49 deg on seed 1), see the docs page.
    pub tracked_point_in_hook_tip_m: [f64; 3],
    /// A rotary fit may leave out up to this fraction of the oldest points, in steps of a
    /// quarter, when the remaining points fit a circle [`Self::min_refit_improvement`] times
    /// better (our addition, see [`refit_recent`]): the hook slid along a horizontal bar at the
    /// start of the pull, then held it. Within [0, 0.75]; 0 = every point, as in the paper.
    /// Default 0.5: Left Door 3 and Right Door 4 open 97-103 deg with the radius within 1.7 cm
    /// (72-80 deg and 4-6 cm short with every point); see docs/nodes/kinematics_estimator.md.
    pub max_discarded_fraction: f64,
    /// The RMS residual over all points must exceed the remaining points' by this factor (and
    /// be above twice `noise_floor_m`) for the oldest to be left out (>= 1). Default 2.
    pub min_refit_improvement: f64,
    /// [rad] The newest points must span at least this arc about their circle's centre for the
    /// oldest to be left out (> 0): an early cut on a short arc is noise. Default 0.436 (25 deg).
    pub min_refit_arc_rad: f64,
    /// [m] ... and their circle's radius may differ from the centre's distance to the first point
    /// (the slide along the bar) by at most this (> 0). Default 0.10 (0.06, the bars'
    /// half-lengths, refused Right Door 2's 8.6 cm after a 19 cm slide to the post).
    pub max_refit_slide_m: f64,
}

/// [m] The handle bar radius [`BAR_IN_CROOK_M`] assumes (a 16 mm bar, the size of the paper's
/// mechanisms' bars and of every file in urdf/mechanisms).
pub const NOMINAL_BAR_RADIUS_M: f64 = 0.008;
/// [m] Half-thickness of the hook's shank along the finger (urdf/epc_robot.urdf, `hook_link`
/// collision `hook_shank`, 16 mm): the crook's inner corner is this far from `hook_tip` along z.
pub const HOOK_SHANK_HALF_THICKNESS_M: f64 = 0.008;
/// [m] The centre of a bar of [`NOMINAL_BAR_RADIUS_M`] seated in the hook's crook, in the
/// `hook_tip` frame: behind the finger's inner face by the radius (x), beyond the shank's face
/// by the radius (z). Measured under load in the fixed-base trials: x -6.2..-9.4 mm, z
/// 14.6..20.5 mm while the bar stays seated.
pub const BAR_IN_CROOK_M: [f64; 3] = [-NOMINAL_BAR_RADIUS_M, 0.0, HOOK_SHANK_HALF_THICKNESS_M + NOMINAL_BAR_RADIUS_M];

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            min_points: 10,
            min_travel_m: 0.03,
            min_travel_to_rms: 20.0,
            max_rms_residual_m: 0.01,
            noise_floor_m: 0.001,
            min_bic_margin: 6.0,
            min_radius_m: 0.1,
            max_radius_m: 2.5,
            min_spacing_m: 0.002,
            max_points: 4000,
            tracked_point_in_hook_tip_m: [0.0; 3],
            max_discarded_fraction: 0.5,
            min_refit_improvement: 2.0,
            min_refit_arc_rad: 25f64.to_radians(),
            max_refit_slide_m: 0.10,
        }
    }
}

impl EstimatorConfig {
    /// Checks every field against the range in its documentation.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        let bad = |field, value: f64, reason| Err(EstimatorError::BadConfig { field, value, reason });
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if self.min_points < 5 {
            return bad("min_points", self.min_points as f64, "must be >= 5");
        }
        if !pos(self.min_travel_m) {
            return bad("min_travel_m", self.min_travel_m, "must be finite and > 0");
        }
        if !(self.min_travel_to_rms.is_finite() && self.min_travel_to_rms >= 1.0) {
            return bad("min_travel_to_rms", self.min_travel_to_rms, "must be finite and >= 1");
        }
        if !pos(self.max_rms_residual_m) {
            return bad("max_rms_residual_m", self.max_rms_residual_m, "must be finite and > 0");
        }
        if !pos(self.noise_floor_m) {
            return bad("noise_floor_m", self.noise_floor_m, "must be finite and > 0");
        }
        if !(self.min_bic_margin.is_finite() && self.min_bic_margin >= 0.0) {
            return bad("min_bic_margin", self.min_bic_margin, "must be finite and >= 0");
        }
        if !pos(self.min_radius_m) {
            return bad("min_radius_m", self.min_radius_m, "must be finite and > 0");
        }
        if !(self.max_radius_m.is_finite() && self.max_radius_m > self.min_radius_m) {
            return bad("max_radius_m", self.max_radius_m, "must be finite and > min_radius_m");
        }
        if !(self.min_spacing_m.is_finite() && self.min_spacing_m >= 0.0) {
            return bad("min_spacing_m", self.min_spacing_m, "must be finite and >= 0");
        }
        if self.max_points < 2 * self.min_points {
            return bad("max_points", self.max_points as f64, "must be >= 2 * min_points");
        }
        for v in self.tracked_point_in_hook_tip_m {
            if !(v.is_finite() && v.abs() <= 0.1) {
                return bad("tracked_point_in_hook_tip_m", v, "each component must be finite and within +-0.1");
            }
        }
        if !(self.max_discarded_fraction.is_finite() && (0.0..=0.75).contains(&self.max_discarded_fraction)) {
            return bad("max_discarded_fraction", self.max_discarded_fraction, "must be within 0 .. 0.75");
        }
        if !(self.min_refit_improvement.is_finite() && self.min_refit_improvement >= 1.0) {
            return bad("min_refit_improvement", self.min_refit_improvement, "must be finite and >= 1");
        }
        if !pos(self.min_refit_arc_rad) {
            return bad("min_refit_arc_rad", self.min_refit_arc_rad, "must be finite and > 0");
        }
        if !pos(self.max_refit_slide_m) {
            return bad("max_refit_slide_m", self.max_refit_slide_m, "must be finite and > 0");
        }
        Ok(())
    }
}

/// Why the estimate is what it is (for logs; UNKNOWN has one of the guard reasons).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// A model was chosen.
    Fitted,
    /// The configuration failed [`EstimatorConfig::validate`].
    BadConfig,
    /// Fewer than `min_points` finite points.
    TooFewPoints,
    /// The path is shorter than `min_travel_m`.
    TooShort,
    /// Residual above `max_rms_residual_m`, or path shorter than `min_travel_to_rms` residuals.
    TooNoisy,
    /// Significantly curved with a radius below `min_radius_m`.
    TooTightCurve,
}

/// The estimated kinematics, in the world frame w (XY plane).
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Rotary or prismatic; `None` while there is not enough evidence (UNKNOWN).
    pub kind: Option<MechanismKind>,
    pub reason: Reason,
    /// [m] Centre of rotation (ROTARY); the first point otherwise (zero if there is none).
    pub center_m: Vector2<f64>,
    /// [m] Hinge-to-handle radius (ROTARY); 0 otherwise.
    pub radius_m: f64,
    /// Unit vector: ROTARY: +-Z, right-handed with the sense of motion (counter-clockwise seen
    /// from above is +Z); PRISMATIC: the direction of motion (first to last point); zero when
    /// UNKNOWN.
    pub axis: Vector3<f64>,
    /// [m] RMS orthogonal distance of the points from the chosen circle or line; UNKNOWN: of the
    /// line if it was fitted, else 0.
    pub rms_residual_m: f64,
    /// Finite points used.
    pub num_points: usize,
    /// [rad] (ROTARY, >= 0, unwrapped, so it can exceed pi) or [m] (PRISMATIC, along `axis`):
    /// how far the mechanism moved from the first point to the last; 0 when UNKNOWN.
    pub opening: f64,
    /// Unit tangent of the trajectory at the last point, along the motion (v_tan of eq. (5));
    /// zero when UNKNOWN.
    pub tangent_xy: Vector2<f64>,
    /// Unit radial vector at the last point (v_rad of eq. (6)): ROTARY: from the centre
    /// outwards through the handle; PRISMATIC: `tangent` turned by -90 deg about Z (the sign is
    /// a convention: a drawer has no centre); zero when UNKNOWN.
    pub radial_xy: Vector2<f64>,
    /// BIC of the circle model (lower is better); NaN when not fitted.
    pub bic_rotary: f64,
    /// BIC of the line model; NaN when not fitted.
    pub bic_prismatic: f64,
    /// ROTARY: how many of the oldest points the circle leaves out ([`refit_recent`]); then
    /// `radius_m` is the distance from the centre to the first point (where the pull began on
    /// the handle), not the circle's radius, and `rms_residual_m` is over the points fitted.
    pub discarded_points: usize,
}

impl Estimate {
    fn unknown(reason: Reason, first: Option<Vector2<f64>>, num_points: usize) -> Self {
        Self {
            kind: None,
            reason,
            center_m: first.unwrap_or_else(Vector2::zeros),
            radius_m: 0.0,
            axis: Vector3::zeros(),
            rms_residual_m: 0.0,
            num_points,
            opening: 0.0,
            tangent_xy: Vector2::zeros(),
            radial_xy: Vector2::zeros(),
            bic_rotary: f64::NAN,
            bic_prismatic: f64::NAN,
            discarded_points: 0,
        }
    }
}

/// A circle fitted to points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleFit {
    /// [m] Centre.
    pub center_m: Vector2<f64>,
    /// [m] Radius (> 0).
    pub radius_m: f64,
    /// [m^2] Sum of squared orthogonal distances.
    pub rss_m2: f64,
}

/// A line fitted to points (total least squares).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// [m] A point on the line (the centroid).
    pub point_m: Vector2<f64>,
    /// Unit direction (sign arbitrary).
    pub direction: Vector2<f64>,
    /// [m^2] Sum of squared orthogonal distances.
    pub rss_m2: f64,
}

fn rms(rss: f64, n: usize) -> f64 {
    (rss / n as f64).sqrt()
}

/// Total-least-squares line: the principal axis of the points' scatter. None for fewer than 2
/// points or all points identical.
pub fn fit_line(points: &[Vector2<f64>]) -> Option<LineFit> {
    if points.len() < 2 {
        return None;
    }
    let mean = points.iter().sum::<Vector2<f64>>() / points.len() as f64;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p - mean;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    if !(sxx + syy).is_finite() || sxx + syy <= 0.0 {
        return None;
    }
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let direction = Vector2::new(phi.cos(), phi.sin());
    let normal = Vector2::new(-direction.y, direction.x);
    let rss = points.iter().map(|p| (p - mean).dot(&normal).powi(2)).sum();
    Some(LineFit { point_m: mean, direction, rss_m2: rss })
}

/// Taubin's algebraic circle fit (Chernov's Newton form). None when the points are (numerically)
/// collinear or fewer than 3.
pub fn fit_circle_algebraic(points: &[Vector2<f64>]) -> Option<(Vector2<f64>, f64)> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let mean = points.iter().sum::<Vector2<f64>>() / nf;
    let (mut mxx, mut myy, mut mxy, mut mxz, mut myz, mut mzz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in points {
        let (x, y) = (p.x - mean.x, p.y - mean.y);
        let z = x * x + y * y;
        mxx += x * x;
        myy += y * y;
        mxy += x * y;
        mxz += x * z;
        myz += y * z;
        mzz += z * z;
    }
    let (mxx, myy, mxy, mxz, myz, mzz) = (mxx / nf, myy / nf, mxy / nf, mxz / nf, myz / nf, mzz / nf);
    let mz = mxx + myy;
    let cov_xy = mxx * myy - mxy * mxy;
    let var_z = mzz - mz * mz;
    let a3 = 4.0 * mz;
    let a2 = -3.0 * mz * mz - mzz;
    let a1 = var_z * mz + 4.0 * cov_xy * mz - mxz * mxz - myz * myz;
    let a0 = mxz * (mxz * myy - myz * mxy) + myz * (myz * mxx - mxz * mxy) - var_z * cov_xy;
    let (mut x, mut y) = (0.0_f64, a0);
    for _ in 0..100 {
        let dy = a1 + x * (2.0 * a2 + 3.0 * a3 * x);
        let x_new = x - y / dy;
        if x_new == x || !x_new.is_finite() {
            break;
        }
        let y_new = a0 + x_new * (a1 + x_new * (a2 + x_new * a3));
        if y_new.abs() >= y.abs() {
            break;
        }
        x = x_new;
        y = y_new;
    }
    let det = x * x - x * mz + cov_xy;
    let cx = (mxz * (myy - x) - myz * mxy) / det / 2.0;
    let cy = (myz * (mxx - x) - mxz * mxy) / det / 2.0;
    let r = (cx * cx + cy * cy + mz).sqrt();
    let c = Vector2::new(cx, cy) + mean;
    (c.iter().all(|v| v.is_finite()) && r.is_finite() && r > 0.0 && r < DIVERGED_RADIUS_M).then_some((c, r))
}

fn circle_rss(points: &[Vector2<f64>], c: &Vector2<f64>, r: f64) -> f64 {
    points.iter().map(|p| ((p - c).norm() - r).powi(2)).sum()
}

/// Levenberg-Marquardt on the orthogonal distances `|p_i - c| - r`, from `(c0, r0)`. None if
/// the fit diverges (towards the line limit) or the start is not finite.
pub fn refine_circle(points: &[Vector2<f64>], c0: Vector2<f64>, r0: f64) -> Option<CircleFit> {
    let (mut c, mut r) = (c0, r0);
    let mut cost = circle_rss(points, &c, r);
    if points.len() < 3 || !cost.is_finite() {
        return None;
    }
    let mut lambda = 1e-3;
    'outer: for _ in 0..MAX_LM_ITERATIONS {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for p in points {
            let d = p - c;
            let rho = d.norm();
            let u = if rho > 1e-12 { d / rho } else { Vector2::zeros() };
            let j = Vector3::new(-u.x, -u.y, -1.0);
            jtj += j * j.transpose();
            jtr += j * (rho - r);
        }
        loop {
            let mut a = jtj;
            for k in 0..3 {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let step = a.cholesky().map(|ch| ch.solve(&(-jtr)));
            if let Some(step) = step.filter(|s| s.iter().all(|v| v.is_finite())) {
                let (c_new, r_new) = (c + step.xy(), r + step.z);
                let cost_new = circle_rss(points, &c_new, r_new);
                if cost_new.is_finite() && cost_new <= cost {
                    let decrease = cost - cost_new;
                    (c, r, cost) = (c_new, r_new, cost_new);
                    lambda = (lambda / 3.0).max(1e-12);
                    if r.abs() > DIVERGED_RADIUS_M {
                        return None;
                    }
                    if step.norm() <= 1e-12 * (1.0 + r.abs()) || decrease <= 1e-15 * (cost + 1e-30) {
                        break 'outer;
                    }
                    continue 'outer;
                }
            }
            lambda *= 4.0;
            if lambda > 1e12 {
                break 'outer;
            }
        }
    }
    (r > 0.0 && r < DIVERGED_RADIUS_M && c.iter().all(|v| v.is_finite())).then_some(CircleFit {
        center_m: c,
        radius_m: r,
        rss_m2: cost,
    })
}

/// Geometric circle fit: refined from Taubin's algebraic fit and from the released code's two
/// one-sided starts (centres on either side of the chord, radius guess
/// [`TWO_SIDED_START_RADIUS_M`]); the lowest cost is kept. None if every start fails.
pub fn fit_circle(points: &[Vector2<f64>]) -> Option<CircleFit> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let mut starts: Vec<(Vector2<f64>, f64)> = fit_circle_algebraic(points).into_iter().collect();
    let (first, last) = (points[0], points[n - 1]);
    let chord = last - first;
    let chord_dir =
        if chord.norm() > 1e-9 { Some(chord / chord.norm()) } else { fit_line(points).map(|l| l.direction) };
    if let Some(dir) = chord_dir {
        let mid = 0.5 * (first + last);
        let normal = Vector2::new(-dir.y, dir.x);
        let half = 0.5 * chord.norm();
        let offset =
            (TWO_SIDED_START_RADIUS_M.powi(2) - half * half).max(0.0).sqrt().max(0.1 * TWO_SIDED_START_RADIUS_M);
        for side in [1.0, -1.0] {
            let c = mid + side * offset * normal;
            starts.push((c, (first - c).norm()));
        }
    }
    starts.into_iter().filter_map(|(c, r)| refine_circle(points, c, r)).min_by(|a, b| a.rss_m2.total_cmp(&b.rss_m2))
}

/// -2 log-likelihood of residuals with sum of squares `rss` over `n` 2-D points' orthogonal
/// distances, Gaussian with variance `max(rss / n, floor^2)` (the ML estimate, floored).
fn neg2_log_likelihood(rss: f64, n: usize, floor_m: f64) -> f64 {
    let nf = n as f64;
    let var = (rss / nf).max(floor_m * floor_m);
    nf * (2.0 * std::f64::consts::PI * var).ln() + rss / var
}

/// BIC = -2 ln L + k ln n.
fn bic(rss: f64, n: usize, params: usize, floor_m: f64) -> f64 {
    neg2_log_likelihood(rss, n, floor_m) + params as f64 * (n as f64).ln()
}

/// Estimates the mechanism's kinematics from hook-tip positions `points_xy_m` ([m], world frame
/// XY, trajectory order). Non-finite points are skipped. Never panics; an invalid `cfg` gives
/// UNKNOWN with [`Reason::BadConfig`].
pub fn estimate(points_xy_m: &[Vector2<f64>], cfg: &EstimatorConfig) -> Estimate {
    let pts: Vec<Vector2<f64>> = points_xy_m.iter().copied().filter(|p| p.x.is_finite() && p.y.is_finite()).collect();
    let n = pts.len();
    let first = pts.first().copied();
    if cfg.validate().is_err() {
        return Estimate::unknown(Reason::BadConfig, first, n);
    }
    let (Some(p0), true) = (first, n >= cfg.min_points) else {
        return Estimate::unknown(Reason::TooFewPoints, first, n);
    };
    let travel = pts.iter().map(|p| (p - p0).norm()).fold(0.0, f64::max);
    if travel < cfg.min_travel_m {
        return Estimate::unknown(Reason::TooShort, first, n);
    }
    let p_last = pts[n - 1];
    let Some(line) = fit_line(&pts) else {
        return Estimate::unknown(Reason::TooShort, first, n);
    };
    let bic_line = bic(line.rss_m2, n, 2, cfg.noise_floor_m);
    let circle = fit_circle(&pts);
    let bic_circle = circle.map_or(f64::NAN, |c| bic(c.rss_m2, n, 3, cfg.noise_floor_m));
    let mut out = Estimate::unknown(Reason::TooNoisy, first, n);
    out.bic_rotary = bic_circle;
    out.bic_prismatic = bic_line;
    out.rms_residual_m = rms(line.rss_m2, n);

    let noise_ok = |rss: f64| {
        let r = rms(rss, n);
        r <= cfg.max_rms_residual_m && travel >= cfg.min_travel_to_rms * r
    };
    let curved = circle.filter(|_| bic_circle + cfg.min_bic_margin < bic_line);
    if let Some(c) = curved {
        if c.radius_m < cfg.min_radius_m {
            out.reason = Reason::TooTightCurve;
            return out;
        }
        if c.radius_m <= cfg.max_radius_m {
            let from_recent = |out: Estimate, recent: CircleFit, discarded: usize| {
                let mut e = rotary(out, &pts, recent, n - discarded);
                e.radius_m = (p0 - recent.center_m).norm();
                e.discarded_points = discarded;
                e
            };
            if !noise_ok(c.rss_m2) {
                // Too rough as a whole: an Up hook's early slide along the bar can do that (Right
                // Door 2: 25 mm RMS over all points, 3.5 mm over the newest half, 19 cm slid
                // until the hook met the post); the newest points alone may be a clean circle,
                // which must pass the same noise test on its own points.
                if let Some((recent, discarded)) = refit_recent(&pts, &c, cfg) {
                    let r = rms(recent.rss_m2, n - discarded);
                    if r <= cfg.max_rms_residual_m && travel >= cfg.min_travel_to_rms * r {
                        return from_recent(out, recent, discarded);
                    }
                }
                return out;
            }
            return match refit_recent(&pts, &c, cfg) {
                Some((recent, discarded)) => from_recent(out, recent, discarded),
                None => rotary(out, &pts, c, n),
            };
        }
        // A significantly curved path with a radius beyond the cap: treated as a line.
    }
    if !noise_ok(line.rss_m2) {
        return out;
    }
    let mut dir = line.direction;
    if (p_last - p0).dot(&dir) < 0.0 {
        dir = -dir;
    }
    out.kind = Some(MechanismKind::Prismatic);
    out.reason = Reason::Fitted;
    out.axis = Vector3::new(dir.x, dir.y, 0.0);
    out.opening = (p_last - p0).dot(&dir);
    out.tangent_xy = dir;
    out.radial_xy = Vector2::new(dir.y, -dir.x);
    out
}

/// Our addition to the paper's fit (sec. V-B fits every point): an Up hook on a horizontal bar
/// slides along the bar while the straight pull of the first 20-30 deg does not follow the
/// door (docs/nodes/kinematics_estimator.md, "Which point is tracked"), until a post or the
/// friction holds it; from then on the hook's track is a circle about the hinge again, but the
/// early slide bends the fit of every point (Left Door 3: r 0.288 m, centre 8 cm from the
/// hinge, for 0.33 m). The circle of the newest points, leaving out the oldest quarter or half
/// (up to `max_discarded_fraction`), is kept when its RMS residual is at least
/// `min_refit_improvement` times smaller than the full fit's, which must itself be above twice
/// the noise floor (a clean circle is never cut), when its radius is plausible, when the newest
/// points span `min_refit_arc_rad` about its centre (a cut on a short early arc is noise: Left
/// Door 2 slipped on one) and when its radius differs from the centre's distance to the first
/// point by at most `max_refit_slide_m` (a slide no bar is long enough for: Right Door 2's
/// cut fits of 0.14-0.17 m, 0.31 m from the first point). [`estimate`] also tries it when the
/// full fit fails the noise test, and then asks the same of the newest points. Returns the
/// circle and how many of the oldest points it leaves out; `None` keeps the full fit.
pub fn refit_recent(pts: &[Vector2<f64>], full: &CircleFit, cfg: &EstimatorConfig) -> Option<(CircleFit, usize)> {
    let n = pts.len();
    let full_rms = rms(full.rss_m2, n);
    if cfg.max_discarded_fraction <= 0.0 || full_rms <= 2.0 * cfg.noise_floor_m {
        return None;
    }
    let mut best: Option<(CircleFit, usize, f64)> = None;
    for quarters in 1..=3 {
        let fraction = 0.25 * quarters as f64;
        if fraction > cfg.max_discarded_fraction + 1e-9 {
            break;
        }
        let k = (fraction * n as f64) as usize;
        if n - k < cfg.min_points {
            break;
        }
        let Some(c) = fit_circle(&pts[k..]) else { continue };
        let r = rms(c.rss_m2, n - k);
        let (a, b) = (pts[k] - c.center_m, pts[n - 1] - c.center_m);
        let arc = a.perp(&b).atan2(a.dot(&b)).abs();
        let slide = (c.radius_m - (pts[0] - c.center_m).norm()).abs();
        let plausible = (cfg.min_radius_m..=cfg.max_radius_m).contains(&c.radius_m)
            && arc >= cfg.min_refit_arc_rad
            && slide <= cfg.max_refit_slide_m;
        if plausible && r * cfg.min_refit_improvement <= full_rms && best.as_ref().is_none_or(|b| r < b.2) {
            best = Some((c, k, r));
        }
    }
    best.map(|(c, k, _)| (c, k))
}

/// The rotary estimate from circle `c` fitted to `fitted` of the points (the newest): the
/// opening is swept from the first of all `pts`.
fn rotary(mut out: Estimate, pts: &[Vector2<f64>], c: CircleFit, fitted: usize) -> Estimate {
    let angle = |p: &Vector2<f64>| (p.y - c.center_m.y).atan2(p.x - c.center_m.x);
    // Unwrapped angle swept from the first point to the last.
    let mut swept = 0.0;
    let mut prev = angle(&pts[0]);
    for p in &pts[1..] {
        let a = angle(p);
        let mut d = a - prev;
        d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
        swept += d;
        prev = a;
    }
    let sense = if swept >= 0.0 { 1.0 } else { -1.0 };
    let last = pts[pts.len() - 1] - c.center_m;
    let radial = if last.norm() > 0.0 { last / last.norm() } else { Vector2::x() };
    // tangent = axis x radial (right-handed: counter-clockwise motion has axis +Z).
    let tangent = sense * Vector2::new(-radial.y, radial.x);
    out.kind = Some(MechanismKind::Rotary);
    out.reason = Reason::Fitted;
    out.center_m = c.center_m;
    out.radius_m = c.radius_m;
    out.axis = Vector3::new(0.0, 0.0, sense);
    out.rms_residual_m = rms(c.rss_m2, fitted);
    out.opening = swept.abs();
    out.tangent_xy = tangent;
    out.radial_xy = radial;
    out
}

/// Incremental estimator: accumulates the hook-tip stream (averaging samples within
/// `min_spacing_m` of the current bin's first sample into one point), fits on demand.
#[derive(Debug, Clone)]
pub struct Estimator {
    cfg: EstimatorConfig,
    spacing_m: f64,
    points: Vec<Vector2<f64>>,
    bin_start: Vector2<f64>,
    bin_sum: Vector2<f64>,
    bin_count: usize,
    z_sum_m: f64,
    z_count: usize,
}

impl Estimator {
    /// A new, empty estimator; fails if `cfg` is invalid.
    pub fn new(cfg: EstimatorConfig) -> Result<Self, EstimatorError> {
        cfg.validate()?;
        Ok(Self {
            spacing_m: cfg.min_spacing_m,
            cfg,
            points: Vec::new(),
            bin_start: Vector2::zeros(),
            bin_sum: Vector2::zeros(),
            bin_count: 0,
            z_sum_m: 0.0,
            z_count: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    /// Forgets every point (a new goal starts).
    pub fn reset(&mut self) {
        self.points.clear();
        self.bin_count = 0;
        self.bin_sum = Vector2::zeros();
        self.z_sum_m = 0.0;
        self.z_count = 0;
        self.spacing_m = self.cfg.min_spacing_m;
    }

    /// Adds a hook-tip sample `[m]` in the world frame XY. Returns false (and ignores it) if it
    /// is not finite.
    pub fn push(&mut self, p_xy_m: Vector2<f64>) -> bool {
        if !(p_xy_m.x.is_finite() && p_xy_m.y.is_finite()) {
            return false;
        }
        if self.bin_count > 0 && (p_xy_m - self.bin_start).norm() < self.spacing_m {
            self.bin_sum += p_xy_m;
            self.bin_count += 1;
            return true;
        }
        if self.bin_count > 0 {
            self.points.push(self.bin_sum / self.bin_count as f64);
            if self.points.len() >= self.cfg.max_points {
                let kept: Vec<_> = self.points.iter().step_by(2).copied().collect();
                self.points = kept;
                self.spacing_m *= 2.0;
            }
        }
        self.bin_start = p_xy_m;
        self.bin_sum = p_xy_m;
        self.bin_count = 1;
        true
    }

    /// Adds a 3-D hook-tip sample [m] in the world frame: fits its XY, keeps the mean Z (for the
    /// message's rotation_center). Returns false if it is not finite.
    pub fn push_world(&mut self, p_m: &Vector3<f64>) -> bool {
        if !p_m.z.is_finite() || !self.push(p_m.xy()) {
            return false;
        }
        self.z_sum_m += p_m.z;
        self.z_count += 1;
        true
    }

    /// [m] Mean Z of the samples given to [`Estimator::push_world`] (0 if none).
    pub fn mean_z_m(&self) -> f64 {
        if self.z_count == 0 {
            0.0
        } else {
            self.z_sum_m / self.z_count as f64
        }
    }

    /// The fitted points so far (closed bins, then the open bin's mean).
    pub fn points(&self) -> Vec<Vector2<f64>> {
        let mut pts = self.points.clone();
        if self.bin_count > 0 {
            pts.push(self.bin_sum / self.bin_count as f64);
        }
        pts
    }

    /// The estimate from every point so far.
    pub fn estimate(&self) -> Estimate {
        estimate(&self.points(), &self.cfg)
    }
}
