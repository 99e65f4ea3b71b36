//! The wrench the wrist F/T sensor measures (paper sec. II: a 6-axis F/T sensor at the base of
//! the hook). Convention everywhere in this workspace, as on `ft/wrench`: the force and torque
//! the environment exerts ON THE HOOK, the torque about the `ft_sensor_link` origin, both in
//! `ft_sensor_link`; tared (the hook's weight in the tare posture removed).

use std::collections::VecDeque;

use nalgebra::Vector3;

/// Force (N) and torque (Nm) on the hook, in `ft_sensor_link` (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force on the hook (N).
    pub force_n: Vector3<f64>,
    /// Torque on the hook about the sensor origin (Nm).
    pub torque_nm: Vector3<f64>,
}

impl Wrench {
    /// No load.
    pub fn zero() -> Self {
        Self { force_n: Vector3::zeros(), torque_nm: Vector3::zeros() }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.force_n.iter().chain(self.torque_nm.iter()).all(|v| v.is_finite())
    }
}

impl Default for Wrench {
    fn default() -> Self {
        Self::zero()
    }
}

/// The recent F/T samples of a stream, for the mean over a controller's tick (a 10 Hz controller
/// reading a 100 Hz stream takes the mean of the tick's ten samples, not the last one: a contact
/// that chatters, a hook tapping a light door's handle open, lands between single samples, and
/// a one-sample spike is not the pulling force). Times are the caller's (ns, the node clock).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WrenchWindow {
    samples: VecDeque<(i64, Wrench)>,
}

impl WrenchWindow {
    /// Samples kept at most (the oldest go first): 2.5 s of a 100 Hz stream.
    pub const CAPACITY: usize = 256;

    /// An empty window.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a sample taken (or received) at `t_ns`; a non-finite one is not kept (the caller
    /// refuses it with the reason before).
    pub fn push(&mut self, t_ns: i64, w: Wrench) {
        if !w.is_finite() {
            return;
        }
        if self.samples.len() == Self::CAPACITY {
            self.samples.pop_front();
        }
        self.samples.push_back((t_ns, w));
    }

    /// The mean of the samples in (`now_ns - span_ns`, `now_ns`], `None` if there are none.
    pub fn mean(&self, now_ns: i64, span_ns: i64) -> Option<Wrench> {
        let from = now_ns.saturating_sub(span_ns);
        let (mut f, mut t, mut n) = (Vector3::zeros(), Vector3::zeros(), 0u32);
        for (_, w) in self.samples.iter().rev().take_while(|(ts, _)| *ts > from).filter(|(ts, _)| *ts <= now_ns) {
            f += w.force_n;
            t += w.torque_nm;
            n += 1;
        }
        (n > 0).then(|| Wrench { force_n: f / f64::from(n), torque_nm: t / f64::from(n) })
    }

    /// Forgets every sample (a reset of the sensor's tare, a new goal).
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// Samples kept.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(x: f64) -> Wrench {
        Wrench { force_n: Vector3::new(x, 0.0, 0.0), torque_nm: Vector3::new(0.0, 0.0, -x) }
    }

    #[test]
    fn the_mean_is_over_the_span_ending_now_only() {
        let mut w = WrenchWindow::new();
        for k in 0..20 {
            w.push(k * 10_000_000, fx(k as f64)); // 100 Hz, 0..190 ms
        }
        // (90 ms, 190 ms]: samples 10..=19, mean 14.5.
        let m = w.mean(190_000_000, 100_000_000).unwrap();
        assert!((m.force_n.x - 14.5).abs() < 1e-12 && (m.torque_nm.z + 14.5).abs() < 1e-12, "{m:?}");
        // A `now` between samples: (45 ms, 145 ms] holds 50..=140 ms, samples 5..=14.
        assert!((w.mean(145_000_000, 100_000_000).unwrap().force_n.x - 9.5).abs() < 1e-12);
        assert_eq!(w.mean(400_000_000, 100_000_000), None, "nothing within the last 100 ms");
    }

    #[test]
    fn a_contact_that_chatters_between_samples_shows_in_the_mean() {
        // A hook tapping a light door open: 4 N on one sample in four, nothing between.
        let mut w = WrenchWindow::new();
        for k in 0..10 {
            w.push(k * 10_000_000, fx(if k % 4 == 2 { 4.0 } else { 0.0 }));
        }
        assert_eq!(w.mean(90_000_000, 10_000_000).unwrap().force_n.x, 0.0, "the last sample alone: no contact");
        let m = w.mean(90_000_000, 100_000_000).unwrap();
        assert!((m.force_n.x - 0.8).abs() < 1e-12, "{m:?}");
    }

    #[test]
    fn the_window_is_bounded_and_refuses_non_finite_samples() {
        let mut w = WrenchWindow::new();
        for k in 0..1000 {
            w.push(k, fx(1.0));
        }
        assert_eq!(w.len(), WrenchWindow::CAPACITY);
        w.push(1000, fx(f64::NAN));
        assert_eq!(w.len(), WrenchWindow::CAPACITY);
        assert_eq!(w.mean(1000, 10).unwrap().force_n.x, 1.0);
        w.clear();
        assert!(w.is_empty());
    }
}
