//! The tilting laser range finder (paper sec. II-A: the 3-D point cloud from which the clicked
//! handle point is taken): a planar scanner of the Hokuyo UTM-30LX class on `laser_tilt_joint`
//! (URDF: on the torso, tilting about its y axis), swept up and down by its servo; the scans of
//! one sweep are assembled into one cloud.
//!
//! # The scanner (Hokuyo UTM-30LX data sheet)
//! 270 deg field of view in the `laser_link` x-y plane (beam 0 at -135 deg, counter-clockwise
//! about +z), 0.25 deg steps (1081 beams), 40 Hz (25 ms per scan), ranges 0.1-30 m, accuracy
//! +-30 mm (0.1-10 m): modelled as Gaussian range noise of sigma 10 mm (3 sigma = the data sheet's
//! bound). Dropouts: every beam is lost with probability `dropout_probability` (1 %); at grazing
//! incidence (|cos| of the angle between beam and normal below `grazing_cos`, 0.15: ~81 deg)
//! with probability `grazing_dropout_probability` (50 %); beyond the range limits the beam
//! returns nothing. All draws come from one seeded ChaCha8 stream, consumed in scan order.
//!
//! # The sweep
//! The tilt follows a triangle wave between `tilt_min_rad` and `tilt_max_rad` (positive tilt =
//! looking down, the URDF axis +y), one sweep per `sweep_duration_s` (4 s: 160 scans, ~7.5 mm
//! between scan lines at 1 m); each scan is taken at the tilt of its start time (the tilt's
//! motion during the 25 ms scan is ignored: ~0.2 mrad). The cloud of a sweep is expressed in
//! `base_link` at the sweep's last scan: every scan's points are taken to the world with the
//! laser's true pose at that scan and back with the base's true pose at the end, i.e. motion
//! compensated with the truth (a real driver would use odometry; the robot stands still while
//! it scans, as the paper's did).

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::scene::Scene;
use super::PerceptionError;

/// Scanner and sweep parameters (see the module docs for the sources).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TiltLaserConfig {
    /// Scans per second (Hz).
    pub scan_rate_hz: f64,
    /// Field of view, centred on +x (rad).
    pub fov_rad: f64,
    /// Angle between beams (rad).
    pub angular_step_rad: f64,
    /// Nearest range returned (m).
    pub min_range_m: f64,
    /// Farthest range returned (m).
    pub max_range_m: f64,
    /// Range noise, Gaussian standard deviation (m).
    pub range_noise_std_m: f64,
    /// Probability that a beam returns nothing.
    pub dropout_probability: f64,
    /// |cos(incidence)| below which a beam is grazing.
    pub grazing_cos: f64,
    /// Probability that a grazing beam returns nothing.
    pub grazing_dropout_probability: f64,
    /// Upper tilt end of the sweep (rad; negative looks up).
    pub tilt_min_rad: f64,
    /// Lower tilt end of the sweep (rad; positive looks down).
    pub tilt_max_rad: f64,
    /// Duration of one sweep from one end to the other (s).
    pub sweep_duration_s: f64,
}

impl Default for TiltLaserConfig {
    fn default() -> Self {
        Self {
            scan_rate_hz: 40.0,
            fov_rad: 270f64.to_radians(),
            angular_step_rad: 0.25f64.to_radians(),
            min_range_m: 0.1,
            max_range_m: 30.0,
            range_noise_std_m: 0.01,
            dropout_probability: 0.01,
            grazing_cos: 0.15,
            grazing_dropout_probability: 0.5,
            tilt_min_rad: -0.4,
            tilt_max_rad: 0.8,
            sweep_duration_s: 4.0,
        }
    }
}

impl TiltLaserConfig {
    /// Every field finite and in range; the tilt within `limits` (the URDF joint's).
    pub fn validate(&self, limits: (f64, f64)) -> Result<(), PerceptionError> {
        let bad = |field: &str, reason: String| Err(PerceptionError::InvalidConfig { field: field.into(), reason });
        let positive = [
            ("scan_rate_hz", self.scan_rate_hz),
            ("fov_rad", self.fov_rad),
            ("angular_step_rad", self.angular_step_rad),
            ("min_range_m", self.min_range_m),
            ("max_range_m", self.max_range_m),
            ("sweep_duration_s", self.sweep_duration_s),
        ];
        for (f, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(f, format!("{v} must be finite and > 0"));
            }
        }
        if self.fov_rad > 2.0 * std::f64::consts::PI {
            return bad("fov_rad", format!("{} exceeds a full turn", self.fov_rad));
        }
        if self.max_range_m <= self.min_range_m {
            return bad("max_range_m", format!("{} must exceed min_range_m {}", self.max_range_m, self.min_range_m));
        }
        for (f, v) in [
            ("range_noise_std_m", self.range_noise_std_m),
            ("dropout_probability", self.dropout_probability),
            ("grazing_cos", self.grazing_cos),
            ("grazing_dropout_probability", self.grazing_dropout_probability),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(f, format!("{v} must be finite and >= 0"));
            }
        }
        for (f, v) in [
            ("dropout_probability", self.dropout_probability),
            ("grazing_cos", self.grazing_cos),
            ("grazing_dropout_probability", self.grazing_dropout_probability),
        ] {
            if v > 1.0 {
                return bad(f, format!("{v} must be <= 1"));
            }
        }
        let (lo, hi) = limits;
        if !(self.tilt_min_rad.is_finite() && self.tilt_max_rad.is_finite() && self.tilt_min_rad < self.tilt_max_rad) {
            return bad("tilt_min_rad", format!("[{}, {}] is not an interval", self.tilt_min_rad, self.tilt_max_rad));
        }
        if self.tilt_min_rad < lo || self.tilt_max_rad > hi {
            return bad(
                "tilt_max_rad",
                format!("[{}, {}] outside the joint limits [{lo}, {hi}]", self.tilt_min_rad, self.tilt_max_rad),
            );
        }
        if self.scans_per_sweep() < 2 {
            return bad("sweep_duration_s", "fewer than 2 scans per sweep".into());
        }
        Ok(())
    }

    /// Beams per scan.
    pub fn beams(&self) -> usize {
        (self.fov_rad / self.angular_step_rad).floor() as usize + 1
    }

    /// Scans in one sweep.
    pub fn scans_per_sweep(&self) -> usize {
        (self.sweep_duration_s * self.scan_rate_hz).round() as usize
    }
}

/// When the scans happen, on the 1 ms physics clock: one scan every `period_steps`, the tilt
/// of each, and which scan closes a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanTick {
    /// The laser tilt of this scan (rad).
    pub tilt_rad: f64,
    /// Index of the sweep (even: tilting down from `tilt_min_rad`; odd: back up).
    pub sweep: u64,
    /// True for the sweep's last scan: its cloud is complete.
    pub closes_sweep: bool,
}

/// The scan schedule of a [`TiltLaserConfig`] on a physics step of `dt_s`.
#[derive(Debug, Clone, Copy)]
pub struct ScanSchedule {
    period_steps: u64,
    scans_per_sweep: u64,
    tilt: (f64, f64),
}

impl ScanSchedule {
    /// The schedule; the scan period is rounded to whole steps.
    pub fn new(cfg: &TiltLaserConfig, dt_s: f64) -> Result<Self, PerceptionError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PerceptionError::InvalidConfig { field: "dt_s".into(), reason: format!("{dt_s}") });
        }
        let period_steps = ((1.0 / cfg.scan_rate_hz) / dt_s).round().max(1.0) as u64;
        Ok(Self {
            period_steps,
            scans_per_sweep: cfg.scans_per_sweep().max(2) as u64,
            tilt: (cfg.tilt_min_rad, cfg.tilt_max_rad),
        })
    }

    /// Steps between scans.
    pub fn period_steps(&self) -> u64 {
        self.period_steps
    }

    /// The scan taken at `step` (counted from the simulation's reset), if one is.
    pub fn on_step(&self, step: u64) -> Option<ScanTick> {
        if !step.is_multiple_of(self.period_steps) {
            return None;
        }
        let scan = step / self.period_steps;
        let (sweep, j) = (scan / self.scans_per_sweep, scan % self.scans_per_sweep);
        let f = j as f64 / (self.scans_per_sweep - 1) as f64;
        let f = if sweep.is_multiple_of(2) { f } else { 1.0 - f };
        let (lo, hi) = self.tilt;
        Some(ScanTick { tilt_rad: lo + f * (hi - lo), sweep, closes_sweep: j + 1 == self.scans_per_sweep })
    }
}

/// The scanner: casts its beams into a scene, with noise and dropouts.
#[derive(Debug, Clone)]
pub struct TiltLaser {
    cfg: TiltLaserConfig,
    /// Beam directions in `laser_link`.
    beams: Vec<Unit<Vector3<f64>>>,
    rng: ChaCha8Rng,
}

/// What one scan returned.
#[derive(Debug, Clone, Default)]
pub struct ScanPoints {
    /// The returns, in the world frame (m).
    pub world_points: Vec<Point3<f64>>,
    /// Beams that hit a surface within range but were dropped (noise model).
    pub dropped: usize,
    /// Beams without a surface within range.
    pub no_return: usize,
}

impl TiltLaser {
    /// A scanner with the noise stream of `seed`.
    pub fn new(cfg: TiltLaserConfig, seed: u64) -> Self {
        let n = cfg.beams();
        let start = -cfg.fov_rad / 2.0;
        let beams = (0..n)
            .map(|i| {
                let a = start + i as f64 * cfg.angular_step_rad;
                Unit::new_unchecked(Vector3::new(a.cos(), a.sin(), 0.0))
            })
            .collect();
        Self { cfg, beams, rng: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// The configuration.
    pub fn config(&self) -> &TiltLaserConfig {
        &self.cfg
    }

    /// `laser_link` in the world at tilt `tilt_rad`, given the pose of the joint's parent frame
    /// (`world_from_joint`: the parent link pose times the joint's origin) and its axis.
    pub fn world_from_laser(
        world_from_joint: &Isometry3<f64>,
        axis: &Unit<Vector3<f64>>,
        tilt_rad: f64,
    ) -> Isometry3<f64> {
        world_from_joint * UnitQuaternion::from_axis_angle(axis, tilt_rad)
    }

    /// One whole sweep of a robot standing still (`scene` and the poses fixed), on the schedule of
    /// a `dt_s` physics step: the scans from `tilt_min_rad` down to `tilt_max_rad`, assembled in
    /// `base_link` at `world_from_base`. `world_from_joint` and `axis` as for [`Self::world_from_laser`].
    pub fn sweep(
        &mut self,
        scene: &Scene,
        world_from_joint: &Isometry3<f64>,
        axis: &Unit<Vector3<f64>>,
        world_from_base: &Isometry3<f64>,
        dt_s: f64,
    ) -> Result<Cloud, PerceptionError> {
        let schedule = ScanSchedule::new(&self.cfg, dt_s)?;
        let mut assembler = SweepAssembler::default();
        for scan in 0..schedule.scans_per_sweep {
            let tick = schedule.on_step(scan * schedule.period_steps);
            let tilt = tick.map_or(self.cfg.tilt_min_rad, |t| t.tilt_rad);
            assembler.push(self.scan(scene, &Self::world_from_laser(world_from_joint, axis, tilt)));
        }
        Ok(assembler.finish(world_from_base))
    }

    /// One scan from `world_from_laser` into `scene`.
    pub fn scan(&mut self, scene: &Scene, world_from_laser: &Isometry3<f64>) -> ScanPoints {
        let origin = Point3::from(world_from_laser.translation.vector);
        let mut out = ScanPoints { world_points: Vec::with_capacity(self.beams.len()), ..Default::default() };
        for b in &self.beams {
            let dir = world_from_laser.rotation * *b;
            let Some(hit) = scene.cast(&origin, &dir, self.cfg.max_range_m) else {
                out.no_return += 1;
                continue;
            };
            let cos = hit.normal.dot(&dir).abs();
            let p_drop = if cos < self.cfg.grazing_cos {
                self.cfg.grazing_dropout_probability
            } else {
                self.cfg.dropout_probability
            };
            // Draw both numbers for every hit, so the stream does not depend on the branch.
            let u: f64 = self.rng.random();
            let noise = self.cfg.range_noise_std_m * gaussian(&mut self.rng);
            let range = hit.range_m + noise;
            if u < p_drop || range < self.cfg.min_range_m || range > self.cfg.max_range_m {
                out.dropped += 1;
                continue;
            }
            out.world_points.push(origin + dir.as_ref() * range);
        }
        out
    }
}

/// The scans of one sweep, assembled.
#[derive(Debug, Clone, Default)]
pub struct SweepAssembler {
    world_points: Vec<Point3<f64>>,
    scans: usize,
    dropped: usize,
}

/// A finished sweep's cloud.
#[derive(Debug, Clone)]
pub struct Cloud {
    /// The points in `base_link` at the sweep's end (m).
    pub points: Vec<Point3<f32>>,
    /// Scans assembled.
    pub scans: usize,
    /// Returns dropped by the noise model.
    pub dropped: usize,
}

impl SweepAssembler {
    /// Adds one scan.
    pub fn push(&mut self, scan: ScanPoints) {
        self.world_points.extend(scan.world_points);
        self.scans += 1;
        self.dropped += scan.dropped;
    }

    /// Scans so far.
    pub fn scans(&self) -> usize {
        self.scans
    }

    /// Drops the scans so far (the simulation was reset).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// The cloud in `base_link` at `world_from_base` (the base at the last scan); empties.
    pub fn finish(&mut self, world_from_base: &Isometry3<f64>) -> Cloud {
        let base_from_world = world_from_base.inverse();
        let done = std::mem::take(self);
        Cloud {
            points: done.world_points.iter().map(|p| (base_from_world * p).cast::<f32>()).collect(),
            scans: done.scans,
            dropped: done.dropped,
        }
    }
}

/// One standard normal draw (Box-Muller; u1 in (0, 1]).
pub(crate) fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::scene::{Material, SurfaceKind};
    use rapier3d_f64::prelude::SharedShape;

    fn wall_at(x: f64) -> Scene {
        let mut s = Scene::new(Some(Default::default()));
        let m = Material { albedo: [0.6; 3], kind: SurfaceKind::Mechanism };
        s.push(SharedShape::cuboid(0.01, 2.0, 2.0), Isometry3::translation(x + 0.01, 0.0, 1.0), m);
        s
    }

    #[test]
    fn the_data_sheet_numbers() {
        let c = TiltLaserConfig::default();
        assert_eq!(c.beams(), 1081);
        assert_eq!(c.scans_per_sweep(), 160);
        c.validate((-0.8, 0.8)).unwrap();
        let bad = TiltLaserConfig { tilt_max_rad: 1.0, ..c };
        assert!(bad.validate((-0.8, 0.8)).unwrap_err().to_string().contains("joint limits"));
        let bad = TiltLaserConfig { dropout_probability: f64::NAN, ..c };
        assert!(bad.validate((-0.8, 0.8)).is_err());
    }

    #[test]
    fn the_schedule_sweeps_down_then_up() {
        let c = TiltLaserConfig { sweep_duration_s: 0.1, ..Default::default() }; // 4 scans
        let s = ScanSchedule::new(&c, 0.001).unwrap();
        assert_eq!(s.period_steps(), 25);
        assert!(s.on_step(1).is_none());
        let ticks: Vec<ScanTick> = (0..8).map(|k| s.on_step(k * 25).unwrap()).collect();
        assert!((ticks[0].tilt_rad - c.tilt_min_rad).abs() < 1e-12);
        assert!((ticks[3].tilt_rad - c.tilt_max_rad).abs() < 1e-12 && ticks[3].closes_sweep);
        assert!((ticks[4].tilt_rad - c.tilt_max_rad).abs() < 1e-12 && ticks[4].sweep == 1);
        assert!((ticks[7].tilt_rad - c.tilt_min_rad).abs() < 1e-12 && ticks[7].closes_sweep);
        assert_eq!(ticks.iter().filter(|t| t.closes_sweep).count(), 2);
    }

    #[test]
    fn a_wall_ahead_is_measured_within_the_noise() {
        let cfg = TiltLaserConfig { dropout_probability: 0.0, ..Default::default() };
        let mut laser = TiltLaser::new(cfg, 7);
        let scene = wall_at(2.0);
        let pose = Isometry3::translation(0.0, 0.0, 1.0);
        let scan = laser.scan(&scene, &pose);
        // Beams within +-45 deg reach the 4 m wide wall; the rest see nothing (horizontal plane).
        let on_wall: Vec<f64> = scan.world_points.iter().map(|p| p.x - 2.0).collect();
        assert!(on_wall.len() > 300, "{} returns", on_wall.len());
        let mean = on_wall.iter().sum::<f64>() / on_wall.len() as f64;
        let std = (on_wall.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / on_wall.len() as f64).sqrt();
        assert!(mean.abs() < 0.002, "mean {mean}");
        assert!((std - 0.01).abs() < 0.003, "std {std} (cos-weighted sigma ~10 mm)");
        assert!(scan.no_return > 500);
    }

    #[test]
    fn dropouts_follow_their_probability_and_the_stream_is_seeded() {
        let cfg = TiltLaserConfig { dropout_probability: 0.2, ..Default::default() };
        let scene = wall_at(1.0);
        let pose = Isometry3::translation(0.0, 0.0, 1.0);
        let a = TiltLaser::new(cfg, 3).scan(&scene, &pose);
        let b = TiltLaser::new(cfg, 3).scan(&scene, &pose);
        assert_eq!(a.world_points, b.world_points, "same seed, same scan");
        let hits = a.world_points.len() + a.dropped;
        let rate = a.dropped as f64 / hits as f64;
        assert!(rate > 0.12 && rate < 0.35, "drop rate {rate} of {hits} (incl. grazing beams at 50 %)");
    }

    #[test]
    fn a_sweep_over_a_wall_and_floor_assembles_into_base_link() {
        let cfg = TiltLaserConfig { dropout_probability: 0.0, range_noise_std_m: 0.0, ..Default::default() };
        let mut laser = TiltLaser::new(cfg, 1);
        let scene = wall_at(1.5);
        let schedule = ScanSchedule::new(&cfg, 0.001).unwrap();
        let world_from_base = Isometry3::new(Vector3::new(0.3, -0.2, 0.0), Vector3::z() * 0.1);
        let world_from_joint = world_from_base * Isometry3::translation(0.07, 0.0, 1.4);
        let mut sweep = SweepAssembler::default();
        let mut step = 0;
        let cloud = loop {
            if let Some(t) = schedule.on_step(step) {
                let pose = TiltLaser::world_from_laser(&world_from_joint, &Vector3::y_axis(), t.tilt_rad);
                sweep.push(laser.scan(&scene, &pose));
                if t.closes_sweep {
                    break sweep.finish(&world_from_base);
                }
            }
            step += 1;
        };
        assert_eq!(cloud.scans, 160);
        let base_from_world = world_from_base.inverse();
        // Every point lies on the wall (world x = 1.5) or on the floor (z = 0).
        for p in &cloud.points {
            let w = world_from_base * p.cast::<f64>();
            assert!((w.x - 1.5).abs() < 1e-4 || w.z.abs() < 1e-4, "{w:?}");
        }
        let on_floor = cloud.points.iter().filter(|p| p.z.abs() < 1e-3).count();
        assert!(on_floor > 1000 && cloud.points.len() - on_floor > 1000, "{on_floor} of {}", cloud.points.len());
        // The wall's points in base_link: x = the wall's distance along the base's heading.
        let wall_in_base = base_from_world * Point3::new(1.5, 0.0, 1.0);
        assert!(cloud.points.iter().any(|p| (p.cast::<f64>() - wall_in_base).norm() < 0.02));
    }
}
