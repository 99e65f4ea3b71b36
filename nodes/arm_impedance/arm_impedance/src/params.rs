//! The node's parameters, declared once: the reference table in `docs/nodes/arm_impedance.md` is
//! generated from [`Params::declare`].

use arm_impedance_core::{ImpedanceGains, JepPolicy};
use epc_ros::{NodeParams, ParamSpec, ParamValues};

/// The parameters of `arm_impedance`.
#[derive(Debug, Clone)]
pub struct Params {
    /// Kp, Kd and the torque limits of J0..J4.
    pub gains: ImpedanceGains,
    /// The JEP input policy (limit margin, slew limit, control period).
    pub jep: JepPolicy,
    /// No arm state for this long (s, steady clock): stop commanding.
    pub state_timeout_s: f64,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = ImpedanceGains::default();
        let p = JepPolicy::default();
        vec![
            ParamSpec::double_array("stiffness_nm_per_rad", &d.stiffness_nm_per_rad, "Nm/rad", "Joint stiffness Kp of J0..J4 (paper sec. IV); settable at run time.").range(0.0, 500.0),
            ParamSpec::double_array("damping_nms_per_rad", &d.damping_nms_per_rad, "Nms/rad", "Joint damping Kd of J0..J4 (default: critical damping at the nominal pulling posture).").range(0.0, 50.0),
            ParamSpec::double_array("torque_limit_nm", &d.torque_limit_nm, "Nm", "Effort saturation of J0..J4 (the URDF effort limits).").range(0.01, 200.0),
            ParamSpec::double("state_timeout_s", 0.05, "s", "No arm state for this long (steady clock): say so and stop commanding; the hardware holds.").range(0.002, 5.0),
            ParamSpec::double("jep_limit_margin_rad", p.limit_margin_rad, "rad", "A JEP angle beyond its joint limit by at most this is clamped and reported; further beyond, the JEP is rejected and the previous one kept.").range(0.0, 0.5),
            ParamSpec::double("jep_max_step_rad", p.max_step_rad, "rad", "Largest change of the applied JEP of a joint in one control period (keep >= cep_controller's max_jep_step_rad).").range(0.001, 3.2),
            ParamSpec::double("jep_max_rate_rad_per_s", p.max_rate_rad_per_s, "rad/s", "Sustained slew limit of the applied JEP of a joint (above the CEP controller's 2.5 rad/s).").range(0.01, 100.0),
            ParamSpec::double("control_period_s", p.control_period_s, "s", "The time one arm state stands for (the hardware's period, 1 ms at 1 kHz); sets the slew budget per state.").range(1e-4, 0.1),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let gains = ImpedanceGains {
            stiffness_nm_per_rad: v.f64_n::<5>("stiffness_nm_per_rad")?,
            damping_nms_per_rad: v.f64_n::<5>("damping_nms_per_rad")?,
            torque_limit_nm: v.f64_n::<5>("torque_limit_nm")?,
        };
        gains.validate().map_err(|e| e.to_string())?;
        let jep = JepPolicy {
            limit_margin_rad: v.f64("jep_limit_margin_rad")?,
            max_step_rad: v.f64("jep_max_step_rad")?,
            max_rate_rad_per_s: v.f64("jep_max_rate_rad_per_s")?,
            control_period_s: v.f64("control_period_s")?,
        };
        jep.validate().map_err(|e| e.to_string())?;
        Ok(Self { gains, jep, state_timeout_s: v.f64("state_timeout_s")? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_defaults_are_the_core_defaults() {
        let values = ParamValues(Params::declare().into_iter().map(|s| (s.name, s.default)).collect());
        let p = Params::from_values(&values).unwrap();
        assert_eq!((p.gains, p.jep), (ImpedanceGains::default(), JepPolicy::default()));
    }
}
