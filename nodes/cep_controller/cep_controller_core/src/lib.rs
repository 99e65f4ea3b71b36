//! `cep_controller_core`: the Cartesian equilibrium point (CEP) controller for pulling doors and
//! drawers open, after A. Jain and C. C. Kemp, "Pulling Open Doors and Drawers: Coordinating an
//! Omni-directional Base and a Compliant Arm with Equilibrium Point Control", ICRA 2010, sec. V
//! (eqs. (2)-(8)), with the base coordination of sec. VII (eq. (13),
//! `CepController::start_coordinated`) and the approach's goal of sec. III ([`approach`]; not yet
//! driven by the node). Pure library (no ROS, no DDS, no clock reads): the `cep_controller` node
//! and the in-process composition drive the same [`CepController`] with [`Inputs`] at 10 Hz.
//!
//! # Frames
//! - `odom`: fixed to the floor, z up. Base pose o = `base_link` in `odom` ([`Inputs::odom_from_base`]).
//! - `torso_link` = the paper's frame l; `base_link -> torso_link` is the prismatic
//!   `torso_lift_joint` ([`Inputs::torso_m`]); the arm chain is `torso_link -> hook_tip`.
//! - `hook_tip`: x = approach (tool) axis into the mechanism, z = finger direction.
//! - `w` (the paper's world frame, fixed per goal by [`CepController::start`]): origin = the
//!   hook tip at start (in odom); x_w = the horizontal projection of the hook's approach axis at
//!   start, normalised (into the mechanism, away from the robot); z_w = odom z; y_w = z_w x x_w.
//! - Hook tip in odom: p = T_odom_base(o) T_base_torso(torso) FK(q).
//!
//! # The update (sec. V-A), every tick
//! - (2) x_eq^w[t] = x_eq^w[t-1] + m^w[t] + h^w[t]; m and the eq. (6) part of h are
//!   horizontal (the mechanism moves in a plane parallel to the floor). For hook LEFT the CEP
//!   stays at the start height (z_w = 0); for hook UP h also lifts it (see "Hook Up: the lift").
//! - (5) m = `step_m` (1 cm) * v_tan.
//! - (6) h = k (F_rad - 5 N) v_rad, k = 0.001 m/N when F_rad - 5 N > 0 and 0.002 m/N when < 0
//!   (the released code's asymmetry: losing the handle is corrected twice as fast as pressing
//!   too hard), |h| capped at `max_radial_step_m` (3 cm; our addition).
//! - (3) x_eq^l = T_l_w x_eq^w with T_l_w = (T_odom_base(o[t]) T_base_torso)^-1 T_odom_w, from the
//!   base pose and torso height of this tick's inputs.
//! - (4) q_eq = IK(x_eq^l) in `Pose` mode, seeded with the previous JEP; if that fails, seeded
//!   from the [`SeedTable`] (nearest neighbour on a 5 cm grid at the start height, built at
//!   start by a flood fill from the start posture). The first JEP is the measured posture (the
//!   arm is already hooked), so the first tick starts from zero spring deflection. A solution
//!   that moves any joint by more than `max_jep_step_rad` from the previous JEP is refused (an
//!   IK branch jump would whip the compliant arm).
//!
//! # Task frame and signs
//! F = the force the environment exerts ON THE HOOK (the `ft/wrench` convention), rotated from
//! `ft_sensor_link` into w with FK of the measured posture and the base pose. All task vectors
//! are horizontal unit vectors in w, evaluated at the measured hook tip p.
//! - **Rotary estimate** (centre c, axis a, transformed from odom to w): v_rad = unit vector
//!   from p towards c (inward). v_tan = a x (p - c), normalised (a right-handed with the sense of
//!   opening, so v_tan points along the opening motion); if |a_z| < 0.5 (axis unusable), v_tan
//!   is the perpendicular of v_rad that continues the previous tick's v_tan, which starts as
//!   -x_w (the handle comes towards the robot).
//! - **F_rad = F . v_rad.** The hook keeps the handle by pushing it outward, away from the
//!   hinge; by reaction the handle pushes the hook inward, towards the hinge, i.e. along v_rad:
//!   F_rad = +5 N is the set point. F_rad > 5 N (pushing out too hard) gives h along +v_rad: the
//!   CEP moves inward and the spring pushes out less; F_rad < 5 N (losing contact) gives h along
//!   -v_rad: the CEP moves outward, the hook presses the handle harder. F_tan = F . v_tan is
//!   negative while the mechanism resists opening.
//! - **Hook Left on a door hinged on the finger's side** (our extension; the paper does not
//!   say): a Left hook holds a vertical bar from its right, the shank pressing the bar towards
//!   the finger (left). On a door hinged on the right that press is outward, as above; on a door
//!   hinged on the left it is inward, towards the hinge (which takes it), so v_rad = unit vector
//!   from the centre towards p (outward) and the same F_rad = +5 N set point makes the hook press
//!   the handle inward with 5 N. The rule: for hook Left, v_rad is the one of +-(towards the
//!   centre) opposite to the horizontal finger direction, as without a rotary estimate.
//! - **Hook Up with a rotary estimate**: (6) acts along v_rad as above; on a horizontal bar that
//!   direction runs along the bar, where only friction or a standoff post can carry the force,
//!   so the hook slides along the bar until one does (the paper's Right Door 2 behaviour).
//! - **Hook Up: the lift** (our extension, [`CepConfig::lift_force_target_n`]): each tick the
//!   CEP's height changes by `lift_gain_m_per_n` (`lift_force_target_n` - (-F_z)), F_z the
//!   force on the hook along z_w (the bar pressing down on the crook: negative), capped per tick
//!   at `max_radial_step_m`, kept within 0..`max_lift_m` above the start height. The crook then
//!   presses the bar up with 2 N, as the hooking of sec. VIII-C ends with the hook pressing the
//!   handle along the hook direction; that gives friction along the bar and keeps |F| above the
//!   1 N slip floor on doors that need less than 1 N to swing.
//! - **Prismatic estimate**: v_tan = the horizontal direction of motion, signed to continue the
//!   previous v_tan (so it points towards the robot at start).
//! - **No usable estimate** (none yet, UNKNOWN, too few points, stamped before this goal's
//!   start, or non-finite): straight pull, v_tan = -x_w (mode STRAIGHT_PULL).
//! - **Following the hook's motion** (our addition, after Niemeyer and Slotine, "A simple
//!   strategy for opening an unknown door", ICRA 1997): without a rotary estimate, once the hook
//!   tip has moved `follow_motion_m` (5 cm), v_tan is the horizontal direction of its last 5 cm
//!   of path instead of either rule above, when within 90 deg of the previous v_tan.
//! - **v_rad without a rotary estimate** (prismatic or straight pull): for hook LEFT the hook is
//!   kept on by pressing the handle towards its finger side, so the handle pushes the hook
//!   against the finger: v_rad = -f_h, where f_h is the finger direction (z of the desired hook
//!   orientation) projected onto the horizontal plane and made perpendicular to v_tan, then
//!   normalised (no radial term if that vector is shorter than 0.5 before normalising); the same
//!   F_rad = +5 N set point then holds. For hook UP (finger vertical) there is no horizontal
//!   side to press: h = 0.
//! - An estimate is *usable* when it is ROTARY (radius > 0) or PRISMATIC (axis non-zero) with
//!   at least `min_estimate_points` points, finite, stamped at or after the goal start. The last
//!   usable estimate stays in use (latched) if the estimator later publishes UNKNOWN or garbage.
//!
//! # Hook orientation (sec. V-A: "keep the hook aligned with the estimated task frame, subject
//! to the joint limits")
//! The desired hook orientation in w is Rz(psi) R_start, where R_start is the measured hook
//! orientation at start (so the first JEP needs no jump) and psi is a yaw about z_w that turns
//! the approach axis from x_w to -v_tan (into the door surface as it swings). psi moves at most
//! `max_hook_yaw_step_rad` (5 deg) per tick and is clamped to +-`max_hook_yaw_rad` (20 deg: the
//! wrist's +-45 deg J5, J6 are the joint limits that bind; see [`CepConfig::max_hook_yaw_rad`]).
//! If Pose IK fails, the controller tries in turn the previous psi, half of it, and 0, all
//! seeded with the previous JEP first (continuity), then all from the seed table (another IK
//! branch). It never falls back to `Position` IK: a free orientation would let the hook roll
//! about its finger and drop the handle.
//!
//! # Stop conditions (sec. V-B), checked each tick in this order
//! 1. Non-finite input (time, q, torso, base pose or wrench): the tick holds (the CEP does not
//!    move, the previous JEP is returned, mode HOLD) and is counted; non-finite input for longer
//!    than `sensor_timeout_s` (on `time_s`) gives [`StopReason::SensorTimeout`].
//! 2. (7)(8) |F| > F_th: F_th = 80 N until t_mv, the first tick the measured hook tip is >= 10 cm
//!    (3-D) from its start; then min(|F(t_mv)| + 30 N, 80 N) -> [`StopReason::ForceThreshold`].
//! 3. |F| < 1 N continuously for more than 1 s of `time_s` -> [`StopReason::HookSlipped`].
//! 4. Goal: the usable estimate's opening >= goal_angle (rotary) or goal_distance (prismatic),
//!    a goal of 0 meaning none (the pull goes on until another stop) -> [`StopReason::GoalReached`].
//! 5. Workspace: no acceptable IK solution for the new CEP for `ik_fail_limit` (3) consecutive
//!    ticks -> [`StopReason::LeftWorkspace`]; on a failing tick the CEP and JEP hold. Where a
//!    solution exists only on another IK branch the hold lasts up to `branch_wait_tick_limit`
//!    (20) ticks while the base moves on -> [`StopReason::IkFailed`] (our addition). This is
//!    the paper's "the CEP leaves the workspace" for a fixed base; the planar workspace boundary
//!    of the base controller (eqs. (9)-(13)) is not part of this crate yet.
//!
//! After a stop, or [`CepController::cancel`], every tick holds the last JEP and repeats the
//! [`Stop`]. Units: m, rad, N, Nm, s throughout.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]
#![warn(missing_docs)]

pub mod approach;
pub mod config;
pub mod controller;
pub mod error;
pub mod hook_arm;
pub mod hooking;
pub mod seed_table;
pub mod stops;
pub mod task;
pub mod types;

pub use approach::{approach_goal, ApproachGoal, TARGET_2_HANDLE_IN_TORSO_M, TARGET_OFFSETS_M};
pub use config::CepConfig;
pub use controller::CepController;
pub use error::CepError;
pub use hook_arm::{ready_posture, HookArm, HookArmParams, HookArmPhase, HookArmTick, JointRamp};
pub use hooking::{HookPhase, Hooking, HookingParams};
pub use robot_model::HookOrientation;
pub use seed_table::{SeedGrid, SeedTable};
pub use stops::StopMonitor;
pub use task::{TaskFrame, TaskFrameSource};
pub use types::{
    BoundaryReport, CepMode, ClosePoint, Inputs, MechanismEstimate, MechanismKind, PullGoal, Stop, StopReason,
    TickOutput, Wrench, ARM_DOF,
};
