//! The node's odometry state without DDS (tested with plain `cargo test`): the core's
//! [`VisualOdometry`] placed in `odom` at an origin pose, rebuilt without a jump when camera_info
//! or the configuration changes, reset to a pose on `~/reset`, and one [`Report`] per image
//! (what the node publishes on `odom`, `/tf` and `visual_odometry/status`).
//!
//! The core starts every track at the identity; the published pose is
//! `odom_from_origin * core_pose`. A rebuild (new intrinsics or VO parameters) sets the origin to
//! the current pose and carries the covariance accumulated so far, so neither the pose nor the
//! uncertainty jumps back. A reset sets the origin to the requested pose and forgets everything.

use msg_conversions::{ImageView, PinholeIntrinsics};
use nalgebra::{Isometry2, Isometry3, Matrix6, Rotation3, Vector3};
use visual_odometry_core::{
    CameraIntrinsics, Frame, FrameOutcome, SkipCounts, SkipReason, Twist2, VisualOdometry, VoConfig, VoError,
};

/// What happened to an image, as `visual_odometry/status` says it (its `OUTCOME_*` constants).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The first good image after start or reset.
    Initialised,
    /// Matched; the pose moved.
    Tracked,
    /// Skipped by the odometry; the pose held.
    Skipped,
    /// Tracking restarted after a gap.
    Restarted,
    /// Not given to the odometry (no camera_info yet); the pose held.
    Refused,
}

/// The state after one image: what the node publishes.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// `base_link` in `odom` (x, y m, yaw rad).
    pub odom_from_base: Isometry2<f64>,
    /// Velocity in `base_link` (zero while images are skipped).
    pub twist_in_base: Twist2,
    /// Pose covariance, 6 x 6 row-major (x, y, z, roll, pitch, yaw), in `odom`.
    pub covariance: [f64; 36],
    /// What happened.
    pub outcome: Outcome,
    /// Why it was skipped or refused (empty when tracked or initialised).
    pub reason: String,
    /// Inliers of the match (tracked), else 0.
    pub inliers: u32,
    /// Skips by reason since start or reset (including this image's).
    pub skipped: SkipCounts,
    /// No good image for longer than `max_gap_s`.
    pub in_gap: bool,
    /// A gap started with this image.
    pub gap_started: bool,
    /// Time since the last good image (s).
    pub since_good_image_s: f64,
    /// Gaps and restarts since start or reset.
    pub gaps: u64,
    /// Tracking restarts.
    pub restarts: u64,
    /// Distance travelled and rotation turned since reset (m, rad).
    pub distance_m: f64,
    /// See `distance_m`.
    pub turned_rad: f64,
}

impl Report {
    /// Standard deviation of x and of yaw from the covariance.
    pub fn std_xy_yaw(&self) -> (f64, f64) {
        (self.covariance[0].max(self.covariance[7]).sqrt(), self.covariance[35].sqrt())
    }
}

/// One line for a skip reason (the log and the status).
pub fn describe(reason: &SkipReason) -> String {
    match reason {
        SkipReason::WrongEncoding { encoding } => format!("wrong encoding `{encoding}` (mono8 expected)"),
        SkipReason::WrongSize { width, height, step, len, expected_width, expected_height } => format!(
            "wrong size {width} x {height} px (step {step}, {len} bytes); camera_info says {expected_width} x {expected_height}"
        ),
        SkipReason::TooDark { mean_dn } => format!("too dark (mean {mean_dn:.1} DN)"),
        SkipReason::Saturated { fraction } => format!("saturated ({:.0} % of pixels >= 250 DN)", fraction * 100.0),
        SkipReason::Textureless { texture_dn } => format!("textureless (texture {texture_dn:.1} DN)"),
        SkipReason::StampNotIncreasing { stamp_s, last_stamp_s } => {
            format!("stamp {stamp_s:.3} s not after the last {last_stamp_s:.3} s")
        }
        SkipReason::NoMatch { reason } => format!("no match ({reason})"),
        SkipReason::ExceedsMotionLimits { speed_m_per_s, yaw_rate_rad_per_s } => format!(
            "motion beyond the base's limits ({speed_m_per_s:.2} m/s, {:.0} deg/s)",
            yaw_rate_rad_per_s.to_degrees()
        ),
        SkipReason::Internal { error } => format!("internal error: {error}"),
        other => format!("{other:?}"),
    }
}

/// The odometry of the node (module docs).
pub struct Session {
    cfg: VoConfig,
    base_from_camera: Isometry3<f64>,
    intrinsics: Option<PinholeIntrinsics>,
    vo: Option<VisualOdometry>,
    odom_from_origin: Isometry2<f64>,
    carried_covariance: [f64; 36],
    last: Option<Report>,
    in_gap: bool,
}

/// A 6 x 6 covariance (row-major) expressed in a frame turned by `yaw` about z.
pub fn rotate_covariance(c: &[f64; 36], yaw_rad: f64) -> [f64; 36] {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_rad).into_inner();
    let mut j = Matrix6::<f64>::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    let m = Matrix6::from_row_slice(c);
    let out = j * m * j.transpose();
    let mut a = [0.0; 36];
    for row in 0..6 {
        for col in 0..6 {
            a[row * 6 + col] = out[(row, col)];
        }
    }
    a
}

impl Session {
    /// No odometry until the first camera_info; the pose starts at `initial`.
    pub fn new(cfg: VoConfig, base_from_camera: Isometry3<f64>, initial: Isometry2<f64>) -> Result<Self, VoError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            base_from_camera,
            intrinsics: None,
            vo: None,
            odom_from_origin: initial,
            carried_covariance: [0.0; 36],
            last: None,
            in_gap: false,
        })
    }

    /// The intrinsics in use.
    pub fn intrinsics(&self) -> Option<&PinholeIntrinsics> {
        self.intrinsics.as_ref()
    }

    /// The configuration in use.
    pub fn config(&self) -> &VoConfig {
        &self.cfg
    }

    /// The estimator's name (`lk_flow`, `phase_correlation`).
    pub fn method_name(&self) -> &'static str {
        match self.cfg.method {
            visual_odometry_core::Method::LkFlow => "lk_flow",
            visual_odometry_core::Method::PhaseCorrelation => "phase_correlation",
        }
    }

    /// The current pose (the origin before the first image).
    pub fn pose(&self) -> Isometry2<f64> {
        self.last.as_ref().map(|r| r.odom_from_base).unwrap_or(self.odom_from_origin)
    }

    /// New intrinsics: (re)builds the odometry at the current pose. `Ok(false)` if unchanged.
    pub fn set_intrinsics(&mut self, intrinsics: PinholeIntrinsics) -> Result<bool, VoError> {
        if self.intrinsics == Some(intrinsics) {
            return Ok(false);
        }
        self.rebuild(self.cfg.clone(), intrinsics)?;
        Ok(true)
    }

    /// A new configuration: rebuilds the odometry at the current pose (if there is one yet).
    /// `Ok(false)` if unchanged.
    pub fn set_config(&mut self, cfg: VoConfig) -> Result<bool, VoError> {
        if cfg == self.cfg {
            return Ok(false);
        }
        cfg.validate()?;
        match self.intrinsics {
            Some(i) => self.rebuild(cfg, i)?,
            None => self.cfg = cfg,
        }
        Ok(true)
    }

    fn rebuild(&mut self, cfg: VoConfig, intrinsics: PinholeIntrinsics) -> Result<(), VoError> {
        let PinholeIntrinsics { width_px, height_px, fx_px, fy_px, cx_px, cy_px } = intrinsics;
        let core_intrinsics = CameraIntrinsics { width_px, height_px, fx_px, fy_px, cx_px, cy_px };
        let vo = VisualOdometry::new(cfg.clone(), core_intrinsics, self.base_from_camera)?;
        if let Some(last) = &self.last {
            self.odom_from_origin = last.odom_from_base;
            self.carried_covariance = last.covariance;
        }
        (self.vo, self.cfg, self.intrinsics) = (Some(vo), cfg, Some(intrinsics));
        Ok(())
    }

    /// Back to `pose` with everything forgotten (counts, covariance, gaps).
    pub fn reset(&mut self, pose: Isometry2<f64>) {
        if let Some(vo) = &mut self.vo {
            vo.reset();
        }
        self.odom_from_origin = pose;
        self.carried_covariance = [0.0; 36];
        self.last = None;
        self.in_gap = false;
    }

    /// One image stamped `stamp_s`. Without intrinsics the image is refused (the pose holds);
    /// otherwise it goes to the odometry, which skips and counts a bad one (so an image the
    /// message rule refused is given too: it is counted and widens the covariance).
    pub fn on_image(&mut self, image: &ImageView<'_>, stamp_s: f64) -> Report {
        let Some(vo) = &mut self.vo else {
            let mut r = self.held();
            r.outcome = Outcome::Refused;
            r.reason = "no camera_info yet".into();
            return r;
        };
        let frame = Frame {
            width: image.width,
            height: image.height,
            encoding: image.encoding,
            step: image.step,
            data: image.data,
        };
        let out = vo.process(&frame, stamp_s);
        let (outcome, reason, inliers) = match &out.outcome {
            FrameOutcome::Initialised => (Outcome::Initialised, String::new(), 0),
            FrameOutcome::Tracked { inliers, .. } => (Outcome::Tracked, String::new(), *inliers as u32),
            FrameOutcome::Skipped(r) => (Outcome::Skipped, describe(r), 0),
            FrameOutcome::Restarted { reason } => (Outcome::Restarted, describe(reason), 0),
        };
        let yaw0 = self.odom_from_origin.rotation.angle();
        let mut covariance = rotate_covariance(&out.covariance, yaw0);
        for (c, carried) in covariance.iter_mut().zip(&self.carried_covariance) {
            *c += carried;
        }
        let gap_started = out.in_gap && !self.in_gap;
        self.in_gap = out.in_gap;
        let report = Report {
            odom_from_base: self.odom_from_origin * out.odom_from_base,
            twist_in_base: out.twist_in_base,
            covariance,
            outcome,
            reason,
            inliers,
            skipped: out.skipped,
            in_gap: out.in_gap,
            gap_started,
            since_good_image_s: out.since_good_frame_s,
            gaps: out.gaps,
            restarts: out.restarts,
            distance_m: out.distance_m,
            turned_rad: out.turned_rad,
        };
        self.last = Some(report.clone());
        report
    }

    /// The last report with the pose held (or the origin before any).
    fn held(&self) -> Report {
        let mut covariance = self.carried_covariance;
        if self.last.is_none() {
            let c = &self.cfg.covariance;
            for (i, v) in [
                c.initial_position_std_m.powi(2),
                c.initial_position_std_m.powi(2),
                c.planar_var,
                c.planar_var,
                c.planar_var,
                c.initial_yaw_std_rad.powi(2),
            ]
            .into_iter()
            .enumerate()
            {
                covariance[i * 7] += v;
            }
        }
        match &self.last {
            Some(r) => Report { twist_in_base: Twist2::default(), inliers: 0, gap_started: false, ..r.clone() },
            None => Report {
                odom_from_base: self.odom_from_origin,
                twist_in_base: Twist2::default(),
                covariance,
                outcome: Outcome::Refused,
                reason: String::new(),
                inliers: 0,
                skipped: SkipCounts::default(),
                in_gap: false,
                gap_started: false,
                since_good_image_s: 0.0,
                gaps: 0,
                restarts: 0,
                distance_m: 0.0,
                turned_rad: 0.0,
            },
        }
    }
}
