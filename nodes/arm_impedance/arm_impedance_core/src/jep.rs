//! The input policy of the joint equilibrium point (JEP) the impedance law tracks (paper sec.
//! IV: the CEP controller sends a JEP every 0.1 s; "the JEP", q_eq, is where the virtual springs
//! pull the arm). One rule for whoever sends it, the CEP controller or a user with the ros2 CLI:
//!
//! - **Limits.** A joint angle beyond its URDF limit by at most [`JepPolicy::limit_margin_rad`]
//!   (0.05 rad, ~2.9 deg: IK round-off, a measured posture at a limit) is clamped to the limit
//!   and reported; further beyond, the whole JEP is rejected and the previous one kept (a 1e9 rad
//!   JEP is an error, not "the limit").
//! - **Rate.** The *applied* JEP follows the requested one with a slew limit per joint, as a
//!   token bucket over control periods (one arm state, `control_period_s` = 1 ms at 1 kHz): a joint
//!   may move by at most [`JepPolicy::max_step_rad`] (0.3 rad) at once, and by at most
//!   [`JepPolicy::max_rate_rad_per_s`] (3 rad/s) sustained; the bucket holds one CEP period's
//!   (0.1 s) worth of motion at that rate. The CEP controller steps a joint by at most its
//!   `max_jep_step_rad` (0.25 rad) per 0.1 s tick, i.e. 2.5 rad/s: its JEPs pass unchanged,
//!   applied in the period they arrive; a hand-sent JEP 2 rad away is approached at 3 rad/s
//!   instead of whipping the arm there at full torque.

use robot_model::ARM_DOF;

use crate::ImpedanceError;

/// The JEP input policy (see the module docs). `Default` is the documented policy.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JepPolicy {
    /// [rad] How far beyond a joint limit a JEP angle is clamped rather than rejected. Default 0.05.
    pub limit_margin_rad: f64,
    /// [rad] Largest change of the applied JEP of one joint in one control period (the bucket's
    /// capacity). Default 0.3 (3 rad/s over the CEP controller's 0.1 s period; above its
    /// `max_jep_step_rad` of 0.25).
    pub max_step_rad: f64,
    /// [rad/s] Sustained rate limit of the applied JEP of one joint. Default 3.0 (above the CEP
    /// controller's 0.25 rad per 0.1 s = 2.5 rad/s).
    pub max_rate_rad_per_s: f64,
    /// [s] The control period: the time one arm state stands for (1 ms at the hardware's 1 kHz).
    pub control_period_s: f64,
}

impl Default for JepPolicy {
    fn default() -> Self {
        Self { limit_margin_rad: 0.05, max_step_rad: 0.3, max_rate_rad_per_s: 3.0, control_period_s: 0.001 }
    }
}

impl JepPolicy {
    /// Every value finite and positive (the margin may be 0); else [`ImpedanceError::BadPolicy`]
    /// naming the first bad one.
    pub fn validate(&self) -> Result<(), ImpedanceError> {
        let checks = [
            ("limit_margin_rad", self.limit_margin_rad, self.limit_margin_rad >= 0.0),
            ("max_step_rad", self.max_step_rad, self.max_step_rad > 0.0),
            ("max_rate_rad_per_s", self.max_rate_rad_per_s, self.max_rate_rad_per_s > 0.0),
            ("control_period_s", self.control_period_s, self.control_period_s > 0.0),
        ];
        match checks.into_iter().find(|(_, v, ok)| !(v.is_finite() && *ok)) {
            Some((field, value, _)) => Err(ImpedanceError::BadPolicy { field, value }),
            None => Ok(()),
        }
    }
}

/// The applied JEP chasing the requested one within the policy's slew limit.
#[derive(Debug, Clone, PartialEq)]
pub struct JepSlew {
    applied_rad: Option<[f64; ARM_DOF]>,
    /// [rad] What each joint may still move now (refills at `max_rate_rad_per_s`).
    budget_rad: [f64; ARM_DOF],
    /// Control periods in which some joint was held back by the limit.
    limited_periods: u64,
}

impl JepSlew {
    /// No applied JEP yet; full budgets.
    pub fn new(policy: &JepPolicy) -> Self {
        Self { applied_rad: None, budget_rad: [policy.max_step_rad; ARM_DOF], limited_periods: 0 }
    }

    /// The applied JEP (rad), once a period has run.
    pub fn applied(&self) -> Option<&[f64; ARM_DOF]> {
        self.applied_rad.as_ref()
    }

    /// Control periods so far in which the limit held some joint back.
    pub fn limited_periods(&self) -> u64 {
        self.limited_periods
    }

    /// Forget the applied JEP: the next period starts from the measured posture again.
    pub fn reset(&mut self, policy: &JepPolicy) {
        *self = Self { limited_periods: self.limited_periods, ..Self::new(policy) };
    }

    /// One control period: refill the budgets, move the applied JEP (starting from the measured
    /// `q_now` the first time) towards `target`, each joint by at most its budget. A joint within
    /// its budget lands exactly on the target. Returns the applied JEP.
    pub fn step(&mut self, target: &[f64; ARM_DOF], q_now: &[f64; ARM_DOF], policy: &JepPolicy) -> [f64; ARM_DOF] {
        let refill = policy.max_rate_rad_per_s * policy.control_period_s;
        let applied = self.applied_rad.get_or_insert(*q_now);
        let mut limited = false;
        for i in 0..ARM_DOF {
            let budget = (self.budget_rad[i] + refill).min(policy.max_step_rad);
            let delta = target[i] - applied[i];
            if delta.abs() <= budget {
                applied[i] = target[i];
                self.budget_rad[i] = budget - delta.abs();
            } else {
                applied[i] += budget.copysign(delta);
                self.budget_rad[i] = 0.0;
                limited = true;
            }
        }
        self.limited_periods += u64::from(limited);
        *applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cep_sized_step_lands_at_once_and_a_large_one_at_the_sustained_rate() {
        let policy = JepPolicy::default();
        let mut slew = JepSlew::new(&policy);
        let q0 = [0.0; ARM_DOF];
        let mut target = q0;
        target[1] = 0.25;
        assert_eq!(slew.step(&target, &q0, &policy), target, "0.25 rad (the CEP's largest): within the 0.3 rad step");
        // 100 periods (0.1 s) later the budget is full again: the next CEP-sized step lands too.
        for _ in 0..100 {
            slew.step(&target, &q0, &policy);
        }
        target[1] = 0.5;
        assert_eq!(slew.step(&target, &q0, &policy)[1], 0.5);
        assert_eq!(slew.limited_periods(), 0);
        // 2 rad away: 0.3 rad at once, then 3 mrad per period.
        target[2] = 2.0;
        assert!((slew.step(&target, &q0, &policy)[2] - 0.3).abs() < 1e-12);
        let a = slew.step(&target, &q0, &policy)[2];
        assert!((a - 0.303).abs() < 1e-12, "{a}");
        let mut periods = 2;
        while slew.applied().unwrap()[2] < 2.0 {
            slew.step(&target, &q0, &policy);
            periods += 1;
        }
        assert!((567..=569).contains(&periods), "{periods} periods for 2 rad");
        assert!(slew.limited_periods() > 500);
    }

    #[test]
    fn the_first_period_starts_from_the_measured_posture() {
        let policy = JepPolicy::default();
        let mut slew = JepSlew::new(&policy);
        let q_now = [0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0];
        let mut target = q_now;
        target[3] = 2.0;
        assert!((slew.step(&target, &q_now, &policy)[3] - 1.3).abs() < 1e-12);
    }

    #[test]
    fn a_bad_policy_names_its_field() {
        let bad = JepPolicy { max_rate_rad_per_s: 0.0, ..JepPolicy::default() }.validate();
        assert!(
            matches!(bad, Err(ImpedanceError::BadPolicy { field: "max_rate_rad_per_s", value }) if value == 0.0),
            "{bad:?}"
        );
        assert!(JepPolicy::default().validate().is_ok());
    }
}
