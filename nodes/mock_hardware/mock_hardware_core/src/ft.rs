//! The wrist F/T stream as `mock_hardware` publishes it on `ft/wrench`: the mean of the 1 kHz
//! samples since the last message (a real sensor's driver low-pass filters and decimates the
//! same way). The node and the in-process composition average through the same [`FtAverager`].

use nalgebra::Vector3;
use robot_model::Wrench;

use crate::sim::ArmState;

/// Sums F/T samples and hands out their mean (see the module docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FtAverager {
    sum: [f64; 6],
    samples: u32,
}

impl FtAverager {
    /// Adds the F/T sample of one simulation step.
    pub fn push(&mut self, state: &ArmState) {
        for i in 0..3 {
            self.sum[i] += state.ft_force_n[i];
            self.sum[i + 3] += state.ft_torque_nm[i];
        }
        self.samples += 1;
    }

    /// Samples since the last mean.
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// The mean wrench of the samples since the last call (`None` without samples), and starts
    /// a new window.
    pub fn take_mean(&mut self) -> Option<Wrench> {
        if self.samples == 0 {
            return None;
        }
        let m = |i: usize| self.sum[i] / self.samples as f64;
        let mean = Wrench { force_n: Vector3::new(m(0), m(1), m(2)), torque_nm: Vector3::new(m(3), m(4), m(5)) };
        self.clear();
        Some(mean)
    }

    /// Drops the samples of the current window (after a simulation reset).
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(f: [f64; 3], t: [f64; 3]) -> ArmState {
        ArmState { ft_force_n: f, ft_torque_nm: t, ..ArmState::default() }
    }

    #[test]
    fn the_mean_covers_the_samples_since_the_last_one_and_an_empty_window_has_none() {
        let mut a = FtAverager::default();
        assert_eq!(a.take_mean(), None);
        a.push(&state([1.0, 2.0, 3.0], [0.1, 0.2, 0.3]));
        a.push(&state([3.0, 2.0, 1.0], [0.3, 0.2, 0.1]));
        let w = a.take_mean().unwrap();
        assert_eq!(w.force_n, Vector3::new(2.0, 2.0, 2.0));
        assert!((w.torque_nm - Vector3::new(0.2, 0.2, 0.2)).norm() < 1e-15);
        assert_eq!(a.samples(), 0);
        a.push(&state([5.0, 0.0, 0.0], [0.0; 3]));
        assert_eq!(a.take_mean().unwrap().force_n.x, 5.0, "a new window");
    }
}
