//! The visual odometry (paper sec. III: "visual odometry from a floor-facing camera with a light
//! ring"; Fig. 5's 10 Hz block, here on every camera frame): the base pose o (`base_link` in
//! `odom`, planar x, y, yaw) from consecutive floor images. Each frame is gated (encoding, size,
//! stamp, darkness, saturation, texture), matched against the keyframe by the configured
//! [`MotionEstimator`], its correspondences mapped to floor metres in `base_link` and fitted
//! with RANSAC (`estimateAffinePartial2D`: rotation, translation and a scale that must stay ~1),
//! and checked against the base's motion limits. A frame failing anything is skipped: the pose
//! holds, the reason is counted and the covariance widens. The keyframe is replaced when the
//! image has moved or turned too far from it or the match weakens; between keyframes the pose is
//! `odom_from_key * key_from_current`, so errors do not accumulate while the base stands or
//! creeps. No good frame for `max_gap_s` is a gap; a failed match after a gap restarts tracking
//! at the held pose (the motion during the gap is lost, and the covariance says so).

use nalgebra::{Isometry2, Isometry3, Vector2};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Vector};
use opencv::prelude::*;

use crate::camera::{CameraIntrinsics, FloorCameraModel};
use crate::config::{Method, VoConfig};
use crate::error::{CvContext, VoError};
use crate::estimator::{Correspondences, LkFlow, MotionEstimator, PhaseCorrelation};
use crate::flat_field::FlatField;
use crate::frame::{frame_to_mat, gate, measure_quality, Frame, SkipCounts, SkipReason};

/// Planar base velocity in `base_link`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Twist2 {
    /// Forward (m/s).
    pub vx_m_per_s: f64,
    /// Left (m/s).
    pub vy_m_per_s: f64,
    /// Yaw rate (rad/s).
    pub wz_rad_per_s: f64,
}

/// What happened to one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameOutcome {
    /// The first good frame (or the first after a reset): it becomes the keyframe at the origin.
    Initialised,
    /// Matched; the pose moved.
    Tracked {
        /// Correspondences that supported the fit.
        inliers: usize,
        /// This frame became the keyframe.
        new_keyframe: bool,
    },
    /// Skipped; the pose held.
    Skipped(SkipReason),
    /// After a gap the frame could not be matched: tracking restarted from it at the held pose.
    Restarted {
        /// Why the match failed.
        reason: SkipReason,
    },
}

/// The odometry after one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct VoOutput {
    /// The frame's stamp (s).
    pub stamp_s: f64,
    /// x, y (m) and yaw (rad) of `base_link` in `odom`.
    pub odom_from_base: Isometry2<f64>,
    /// Velocity in `base_link` over the last two good frames.
    pub twist_in_base: Twist2,
    /// Pose covariance, 6 x 6 row-major in nav_msgs/Odometry order (x, y, z, roll, pitch, yaw).
    pub covariance: [f64; 36],
    /// What happened to this frame.
    pub outcome: FrameOutcome,
    /// Skips by reason so far.
    pub skipped: SkipCounts,
    /// Time since the last good frame (s; 0 on a good frame).
    pub since_good_frame_s: f64,
    /// True while no good frame has come for longer than `max_gap_s`.
    pub in_gap: bool,
    /// Gaps so far (each counted once, when it starts).
    pub gaps: u64,
    /// Tracking restarts so far.
    pub restarts: u64,
    /// Distance travelled by the estimate (m).
    pub distance_m: f64,
    /// Rotation turned by the estimate, absolute (rad).
    pub turned_rad: f64,
}

struct Track {
    odom_from_key: Isometry2<f64>,
    key_from_current: Isometry2<f64>,
    odom_from_base: Isometry2<f64>,
    last_good_stamp_s: f64,
    twist: Twist2,
}

/// The visual odometry (module docs).
pub struct VisualOdometry {
    cfg: VoConfig,
    camera: FloorCameraModel,
    estimator: Box<dyn MotionEstimator + Send>,
    flat_field: FlatField,
    /// The current frame after the flat field (reused buffer).
    normalised: Mat,
    track: Option<Track>,
    last_stamp_s: Option<f64>,
    skipped: SkipCounts,
    bad_frames: u64,
    gaps: u64,
    in_gap: bool,
    restarts: u64,
    distance_m: f64,
    turned_rad: f64,
}

impl VisualOdometry {
    /// The odometry for a camera with `intrinsics` (from camera_info) mounted at
    /// `base_from_camera` (`base_link` -> the optical frame). Fails on a bad config, bad
    /// intrinsics or a camera that does not see the floor.
    pub fn new(cfg: VoConfig, intrinsics: CameraIntrinsics, base_from_camera: Isometry3<f64>) -> Result<Self, VoError> {
        cfg.validate()?;
        let camera = FloorCameraModel::new(intrinsics, base_from_camera)?;
        let estimator: Box<dyn MotionEstimator + Send> = match cfg.method {
            Method::LkFlow => Box::new(LkFlow::new(cfg.lk_max_corners, cfg.lk_window_px, cfg.lk_pyramid_levels)),
            Method::PhaseCorrelation => Box::new(PhaseCorrelation::new(
                intrinsics.width_px,
                intrinsics.height_px,
                cfg.phase_patch_px,
                cfg.min_phase_response,
            )?),
        };
        Ok(Self {
            cfg,
            camera,
            estimator,
            flat_field: FlatField::default(),
            normalised: Mat::default(),
            track: None,
            last_stamp_s: None,
            skipped: SkipCounts::default(),
            bad_frames: 0,
            gaps: 0,
            in_gap: false,
            restarts: 0,
            distance_m: 0.0,
            turned_rad: 0.0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &VoConfig {
        &self.cfg
    }

    /// The estimator's name.
    pub fn method_name(&self) -> &'static str {
        self.estimator.name()
    }

    /// Forgets everything: the next good frame starts again at the origin of `odom`, with the
    /// counters and the covariance back to their start.
    pub fn reset(&mut self) {
        self.track = None;
        self.last_stamp_s = None;
        self.skipped = SkipCounts::default();
        self.bad_frames = 0;
        self.gaps = 0;
        self.in_gap = false;
        self.restarts = 0;
        self.distance_m = 0.0;
        self.turned_rad = 0.0;
    }

    /// Processes one frame taken at `stamp_s` (s, any clock, increasing). Never fails: a bad
    /// frame is skipped and reported in the output.
    pub fn process(&mut self, frame: &Frame<'_>, stamp_s: f64) -> VoOutput {
        let outcome = match self.try_process(frame, stamp_s) {
            Ok(o) => o,
            Err(e) => FrameOutcome::Skipped(SkipReason::Internal { error: e.to_string() }),
        };
        match &outcome {
            FrameOutcome::Skipped(reason) => {
                self.skipped.add(reason);
                self.bad_frames += 1;
            }
            FrameOutcome::Restarted { reason } => {
                self.skipped.add(reason);
                self.restarts += 1;
            }
            _ => {}
        }
        self.output(stamp_s, outcome)
    }

    fn try_process(&mut self, frame: &Frame<'_>, stamp_s: f64) -> Result<FrameOutcome, VoError> {
        let last = self.last_stamp_s.unwrap_or(f64::NEG_INFINITY);
        if !(stamp_s.is_finite() && stamp_s > last) {
            return Ok(FrameOutcome::Skipped(SkipReason::StampNotIncreasing { stamp_s, last_stamp_s: last }));
        }
        self.last_stamp_s = Some(stamp_s);
        if let Some(t) = &self.track {
            if stamp_s - t.last_good_stamp_s > self.cfg.max_gap_s && !self.in_gap {
                self.in_gap = true;
                self.gaps += 1;
            }
        }
        let image = match frame_to_mat(frame, self.camera.intrinsics())? {
            Ok(m) => m,
            Err(reason) => return Ok(FrameOutcome::Skipped(reason)),
        };
        if let Some(reason) = gate(&measure_quality(&image)?, &self.cfg.quality) {
            return Ok(FrameOutcome::Skipped(reason));
        }
        // The estimators see the image with the light ring's shading divided out.
        let mut normalised = std::mem::take(&mut self.normalised);
        let intr = self.camera.intrinsics();
        self.flat_field.apply(&image, intr.cx_px, intr.cy_px, &mut normalised)?;
        let result = self.track_normalised(&normalised, stamp_s);
        self.normalised = normalised;
        result
    }

    /// Matches a gated, flat-fielded image and updates the track.
    fn track_normalised(&mut self, image: &Mat, stamp_s: f64) -> Result<FrameOutcome, VoError> {
        let Some(track) = &self.track else {
            self.estimator.set_keyframe(image)?;
            self.track = Some(Track {
                odom_from_key: Isometry2::identity(),
                key_from_current: Isometry2::identity(),
                odom_from_base: Isometry2::identity(),
                last_good_stamp_s: stamp_s,
                twist: Twist2::default(),
            });
            return Ok(FrameOutcome::Initialised);
        };
        let dt = stamp_s - track.last_good_stamp_s;
        // Constant velocity first; if that finds no match (the base stopped or turned during a
        // run of skipped frames), no motion since the last good frame.
        let hold = track.key_from_current;
        let mut matched = self.match_with(image, &predict(track, dt))?;
        if matched.is_err() {
            matched = self.match_with(image, &hold)?;
        }
        let (key_from_current, inliers) = match matched.and_then(|m| self.check_limits(m, dt)) {
            Ok(m) => m,
            Err(reason) if self.in_gap => {
                // Lost: restart from this frame at the held pose.
                self.estimator.set_keyframe(image)?;
                if let Some(t) = &mut self.track {
                    t.odom_from_key = t.odom_from_base;
                    t.key_from_current = Isometry2::identity();
                    t.last_good_stamp_s = stamp_s;
                    t.twist = Twist2::default();
                }
                self.in_gap = false;
                return Ok(FrameOutcome::Restarted { reason });
            }
            Err(reason) => return Ok(FrameOutcome::Skipped(reason)),
        };
        self.accept(image, stamp_s, key_from_current, inliers)
    }

    /// Tracks with a predicted key_from_current and fits the motion.
    fn match_with(
        &mut self,
        image: &Mat,
        predicted: &Isometry2<f64>,
    ) -> Result<Result<(Isometry2<f64>, usize), SkipReason>, VoError> {
        let pixel_prediction = self.camera.key_px_from_current_px(predicted);
        Ok(match self.estimator.track(image, &pixel_prediction)? {
            Ok(c) => self.fit(&c)?,
            Err(why) => Err(SkipReason::NoMatch { reason: why }),
        })
    }

    /// Maps correspondences to the floor and fits key_from_current with RANSAC.
    fn fit(&self, c: &Correspondences) -> Result<Result<(Isometry2<f64>, usize), SkipReason>, VoError> {
        if c.key_px.len() < 3 {
            return Ok(Err(SkipReason::NoMatch { reason: format!("{} correspondences", c.key_px.len()) }));
        }
        let mut key = Vector::<Point2f>::with_capacity(c.key_px.len());
        let mut cur = Vector::<Point2f>::with_capacity(c.key_px.len());
        for (k, p) in c.key_px.iter().zip(&c.current_px) {
            let (Ok(fk), Ok(fc)) = (self.camera.floor_from_pixel(k[0], k[1]), self.camera.floor_from_pixel(p[0], p[1]))
            else {
                continue;
            };
            // Millimetres: the fit's tolerances are absolute.
            key.push(Point2f::new((fk.x * 1e3) as f32, (fk.y * 1e3) as f32));
            cur.push(Point2f::new((fc.x * 1e3) as f32, (fc.y * 1e3) as f32));
        }
        let mut inlier_mask = Vector::<u8>::new();
        let m = calib3d::estimate_affine_partial_2d(
            &cur,
            &key,
            &mut inlier_mask,
            calib3d::RANSAC,
            self.cfg.ransac_threshold_m * 1e3,
            2000,
            0.995,
            10,
        )
        .cv("estimateAffinePartial2D")?;
        if m.empty() {
            return Ok(Err(SkipReason::NoMatch { reason: "RANSAC found no motion".into() }));
        }
        let inliers = inlier_mask.iter().filter(|&v| v != 0).count();
        let needed = match self.cfg.method {
            Method::LkFlow => self.cfg.min_inliers,
            Method::PhaseCorrelation => key.len().saturating_sub(1).max(3),
        };
        if inliers < needed {
            return Ok(Err(SkipReason::NoMatch { reason: format!("{inliers} inliers < {needed}") }));
        }
        let a = *m.at_2d::<f64>(0, 0).cv("at_2d")?;
        let b = *m.at_2d::<f64>(1, 0).cv("at_2d")?;
        let tx = *m.at_2d::<f64>(0, 2).cv("at_2d")?;
        let ty = *m.at_2d::<f64>(1, 2).cv("at_2d")?;
        let scale = a.hypot(b);
        if !scale.is_finite() || (scale - 1.0).abs() > self.cfg.max_scale_error {
            return Ok(Err(SkipReason::NoMatch { reason: format!("fitted scale {scale:.4}") }));
        }
        Ok(Ok((Isometry2::new(Vector2::new(tx * 1e-3, ty * 1e-3), b.atan2(a)), inliers)))
    }

    /// Refuses a motion faster than the base can move since the last good frame.
    fn check_limits(&self, m: (Isometry2<f64>, usize), dt: f64) -> Result<(Isometry2<f64>, usize), SkipReason> {
        let Some(t) = &self.track else { return Ok(m) };
        let last_from_current = t.key_from_current.inverse() * m.0;
        let (d, r) = (last_from_current.translation.vector.norm(), last_from_current.rotation.angle().abs());
        let l = &self.cfg.limits;
        let k = 1.0 + l.margin_fraction;
        if d > l.max_speed_m_per_s * k * dt + l.slack_m || r > l.max_yaw_rate_rad_per_s * k * dt + l.slack_rad {
            return Err(SkipReason::ExceedsMotionLimits { speed_m_per_s: d / dt, yaw_rate_rad_per_s: r / dt });
        }
        Ok(m)
    }

    fn accept(
        &mut self,
        image: &Mat,
        stamp_s: f64,
        key_from_current: Isometry2<f64>,
        inliers: usize,
    ) -> Result<FrameOutcome, VoError> {
        let cfg = &self.cfg;
        let Some(t) = &mut self.track else { return Ok(FrameOutcome::Initialised) };
        let dt = stamp_s - t.last_good_stamp_s;
        let odom_from_base = t.odom_from_key * key_from_current;
        let step = t.odom_from_base.inverse() * odom_from_base;
        self.distance_m += step.translation.vector.norm();
        self.turned_rad += step.rotation.angle().abs();
        t.twist = Twist2 {
            vx_m_per_s: step.translation.x / dt,
            vy_m_per_s: step.translation.y / dt,
            wz_rad_per_s: step.rotation.angle() / dt,
        };
        t.odom_from_base = odom_from_base;
        t.key_from_current = key_from_current;
        t.last_good_stamp_s = stamp_s;
        self.in_gap = false;
        let intr = self.camera.intrinsics();
        let shift_px = key_from_current.translation.vector.norm() / self.camera.metres_per_px();
        let max_shift_px = cfg.keyframe_max_shift_fraction * f64::from(intr.width_px.min(intr.height_px));
        let new_keyframe = shift_px >= max_shift_px
            || key_from_current.rotation.angle().abs() > cfg.keyframe_max_rotation_rad
            || (cfg.method == Method::LkFlow && inliers < cfg.keyframe_min_inliers);
        if new_keyframe {
            t.odom_from_key = odom_from_base;
            t.key_from_current = Isometry2::identity();
            self.estimator.set_keyframe(image)?;
        }
        Ok(FrameOutcome::Tracked { inliers, new_keyframe })
    }

    fn output(&self, stamp_s: f64, outcome: FrameOutcome) -> VoOutput {
        let (pose, twist, since) = match &self.track {
            Some(t) => (t.odom_from_base, t.twist, (stamp_s - t.last_good_stamp_s).max(0.0)),
            None => (Isometry2::identity(), Twist2::default(), 0.0),
        };
        VoOutput {
            stamp_s,
            odom_from_base: pose,
            twist_in_base: if since > 0.0 { Twist2::default() } else { twist },
            covariance: self.covariance(),
            outcome,
            skipped: self.skipped,
            since_good_frame_s: since,
            in_gap: self.in_gap,
            gaps: self.gaps,
            restarts: self.restarts,
            distance_m: self.distance_m,
            turned_rad: self.turned_rad,
        }
    }

    /// The covariance model of [`crate::config::CovarianceModel`].
    fn covariance(&self) -> [f64; 36] {
        let c = &self.cfg.covariance;
        let bad = self.bad_frames as f64;
        let lost = self.restarts as f64;
        let pos = (c.initial_position_std_m + c.position_std_per_m * self.distance_m).powi(2)
            + c.position_var_per_bad_frame_m2 * bad
            + c.position_var_per_loss_m2 * lost;
        let yaw = (c.initial_yaw_std_rad + c.yaw_std_per_rad * self.turned_rad + c.yaw_std_per_m * self.distance_m)
            .powi(2)
            + c.yaw_var_per_bad_frame_rad2 * bad
            + c.yaw_var_per_loss_rad2 * lost;
        let mut m = [0.0; 36];
        for (i, v) in [pos, pos, c.planar_var, c.planar_var, c.planar_var, yaw].into_iter().enumerate() {
            m[i * 6 + i] = v;
        }
        m
    }
}

/// key_from_current predicted from the last good frame at constant velocity.
fn predict(t: &Track, dt: f64) -> Isometry2<f64> {
    let step =
        Isometry2::new(Vector2::new(t.twist.vx_m_per_s * dt, t.twist.vy_m_per_s * dt), t.twist.wz_rad_per_s * dt);
    t.key_from_current * step
}
