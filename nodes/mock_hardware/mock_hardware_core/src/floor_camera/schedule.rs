//! When the floor camera exposes, on the physics clock: frame k starts its exposure at step
//! `k * period_steps` and ends it `exposure_steps` later, with `period_steps` =
//! round(1 / (`rate_hz` dt)) and `exposure_steps` = round(`exposure_s` / dt) (20 Hz, 4 ms at 1 ms
//! steps: steps 0 and 4 of every 50). The caller gives the true camera pose only on those two
//! steps (a closure: the other 48 steps cost a modulo), and gets an [`Exposure`] to render at the
//! end. Stamps follow the image convention of the camera: the middle of the exposure.

use nalgebra::Isometry3;

use super::config::FloorCameraConfig;
use super::FloorCameraError;

/// One exposure to render: the true optical-frame poses at its start and end, and its times.
#[derive(Debug, Clone, PartialEq)]
pub struct Exposure {
    /// `world -> floor_camera_optical_frame` when the exposure starts.
    pub world_from_camera_at_start: Isometry3<f64>,
    /// ... and when it ends.
    pub world_from_camera_at_end: Isometry3<f64>,
    /// Start of the exposure (s, the caller's clock).
    pub start_s: f64,
    /// Middle of the exposure (s): the image's stamp.
    pub mid_s: f64,
    /// Frame number since the schedule was made (monotonic across [`ExposureSchedule::clear`]).
    pub frame: u64,
}

/// The exposure schedule of the floor camera on a fixed-step clock (module docs).
#[derive(Debug, Clone)]
pub struct ExposureSchedule {
    period_steps: u64,
    exposure_steps: u64,
    dt_s: f64,
    started: Option<(Isometry3<f64>, f64)>,
    frames: u64,
}

impl ExposureSchedule {
    /// The schedule of `cfg` on a clock of `dt_s` steps. Fails if the exposure does not fit in
    /// a frame period at that step.
    pub fn new(cfg: &FloorCameraConfig, dt_s: f64) -> Result<Self, FloorCameraError> {
        cfg.validate()?;
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(FloorCameraError::NonFinite { what: format!("step dt_s {dt_s}") });
        }
        let period_steps = (cfg.period_s() / dt_s).round().max(1.0) as u64;
        let exposure_steps = (cfg.exposure_s / dt_s).round() as u64;
        if exposure_steps >= period_steps {
            return Err(FloorCameraError::InvalidConfig {
                field: "exposure_s".into(),
                reason: format!("{exposure_steps} steps of {dt_s} s do not fit in a period of {period_steps} steps"),
            });
        }
        Ok(Self { period_steps, exposure_steps, dt_s, started: None, frames: 0 })
    }

    /// Steps per frame.
    pub fn period_steps(&self) -> u64 {
        self.period_steps
    }

    /// The frame rate actually produced (Hz): 1 / (period_steps dt).
    pub fn rate_hz(&self) -> f64 {
        1.0 / (self.period_steps as f64 * self.dt_s)
    }

    /// Steps per exposure.
    pub fn exposure_steps(&self) -> u64 {
        self.exposure_steps
    }

    /// At the state of `step` (time `time_s`): records the pose at an exposure's start, and
    /// returns the exposure at its end. `world_from_camera` is called only on those steps.
    pub fn on_step(
        &mut self,
        step: u64,
        time_s: f64,
        world_from_camera: impl FnOnce() -> Option<Isometry3<f64>>,
    ) -> Option<Exposure> {
        let phase = step % self.period_steps;
        if phase != 0 && phase != self.exposure_steps {
            return None;
        }
        let pose = world_from_camera()?;
        if phase == 0 {
            self.started = Some((pose, time_s));
        }
        if phase != self.exposure_steps {
            return None;
        }
        let (start_pose, start_s) = self.started.take()?;
        self.frames += 1;
        Some(Exposure {
            world_from_camera_at_start: start_pose,
            world_from_camera_at_end: pose,
            start_s,
            mid_s: 0.5 * (start_s + time_s),
            frame: self.frames - 1,
        })
    }

    /// Drops an exposure in progress (the simulation was reset: its start pose is gone).
    pub fn clear(&mut self) {
        self.started = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn pose(x: f64) -> Option<Isometry3<f64>> {
        Some(Isometry3::from_parts(Translation3::new(x, 0.0, 0.12), UnitQuaternion::identity()))
    }

    #[test]
    fn twenty_hz_with_a_4_ms_exposure_at_1_ms_steps_exposes_steps_0_to_4_of_every_50() {
        let mut s = ExposureSchedule::new(&FloorCameraConfig::default(), 0.001).unwrap();
        assert_eq!((s.period_steps(), s.exposure_steps()), (50, 4));
        assert!((s.rate_hz() - 20.0).abs() < 1e-9);
        let mut calls = 0;
        let mut frames = Vec::new();
        for step in 0..200u64 {
            let t = step as f64 * 0.001;
            if let Some(e) = s.on_step(step, t, || {
                calls += 1;
                pose(t)
            }) {
                frames.push(e);
            }
        }
        assert_eq!(calls, 8, "the pose is asked for twice per frame only");
        assert_eq!(frames.len(), 4);
        let f = &frames[1];
        assert_eq!(f.frame, 1);
        assert!((f.start_s - 0.050).abs() < 1e-12 && (f.mid_s - 0.052).abs() < 1e-12);
        assert!((f.world_from_camera_at_start.translation.x - 0.050).abs() < 1e-12);
        assert!((f.world_from_camera_at_end.translation.x - 0.054).abs() < 1e-12);
    }

    #[test]
    fn a_reset_during_an_exposure_drops_that_frame_only() {
        let mut s = ExposureSchedule::new(&FloorCameraConfig::default(), 0.001).unwrap();
        assert!(s.on_step(0, 0.0, || pose(0.0)).is_none());
        s.clear();
        assert!(s.on_step(4, 0.004, || pose(0.0)).is_none(), "no start pose: no frame");
        assert!(s.on_step(50, 0.05, || pose(0.0)).is_none());
        assert!(s.on_step(54, 0.054, || pose(0.0)).is_some());
    }

    #[test]
    fn a_zero_exposure_is_one_pose_and_an_exposure_longer_than_the_period_is_refused() {
        let cfg = FloorCameraConfig { exposure_s: 0.0, ..FloorCameraConfig::default() };
        let mut s = ExposureSchedule::new(&cfg, 0.001).unwrap();
        let e = s.on_step(0, 0.0, || pose(1.0)).unwrap();
        assert_eq!(e.world_from_camera_at_start, e.world_from_camera_at_end);
        assert_eq!(e.mid_s, 0.0);
        let whole_period = FloorCameraConfig { exposure_s: 0.05, ..FloorCameraConfig::default() };
        assert!(ExposureSchedule::new(&whole_period, 0.001).is_err(), "the exposure must end before the next starts");
    }
}
