//! Coordination with the moving base, Jain & Kemp ICRA 2010 sec. VII eq. (13): near the arm's
//! planar workspace boundary the CEP's motion m freezes (only h acts) so the base can carry the
//! CEP back inside; a pull whose CEP stays frozen stops; far inside, eq. (2) as without a
//! boundary.

mod common;

use cep_controller_core::*;
use common::*;
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use robot_model::workspace::{WorkspaceBoundary, WorkspaceSlice};
use robot_model::{IkBudget, IkConfig, IkMode, IkSolver};

/// The bar pressing down on the Up hook with the default lift target (2 N): no lift step, so
/// the CEP's motion is eqs. (2)(13) alone.
const SEATED_Z_N: f64 = -2.0;

/// A slice of 1 cm cells i in `xs`, j in -60..=20 (y -0.60..0.20 m) in the torso frame: its
/// edges are at x = (min - 0.5) cm and (max + 0.5) cm.
fn boundary(xs: std::ops::RangeInclusive<i32>) -> WorkspaceBoundary {
    let cells: Vec<[i32; 2]> = xs.flat_map(|i| (-60..=20).map(move |j| [i, j])).collect();
    let slice = WorkspaceSlice {
        orientation: HookOrientation::Up,
        z_m: START_TIP_TORSO_M[2],
        grid_step_m: 0.01,
        area_m2: cells.len() as f64 * 1e-4,
        cells,
        boundary: Vec::new(),
        ik_calls: 0,
    };
    WorkspaceBoundary::new(&slice).unwrap()
}

/// Started with hook Up at the rig's posture (hook tip at x = 0.45 m in the torso frame) and
/// `boundary`; ticks `n` times with a 20 N resisting force and no estimate (a straight pull:
/// m = 1 cm along -x_w towards the robot, no h). Returns every output.
fn pull(rig: &Rig, boundary: Option<WorkspaceBoundary>, n: usize) -> Vec<TickOutput> {
    let q = rig.start_q(HookOrientation::Up);
    let mut ctl = rig.controller();
    ctl.start_coordinated(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None), boundary).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    let w = rig.wrench(&q, &ow, Vector3::new(20.0, 0.0, SEATED_Z_N));
    (1..=n).map(|k| ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, None)).unwrap()).collect()
}

#[test]
fn far_inside_the_workspace_the_pull_is_eq2_as_without_a_boundary() {
    let rig = Rig::identity();
    let free = pull(&rig, None, 5);
    let inside = pull(&rig, Some(boundary(0..=90)), 5);
    for (a, b) in free.iter().zip(&inside) {
        assert_eq!(a.cep_w, b.cep_w);
        assert_eq!(a.jep, b.jep);
        let r = b.boundary.unwrap();
        assert!(!r.frozen && r.frozen_ticks == 0 && r.distance_m > 0.3, "{r:?}");
    }
    assert!(free.iter().all(|o| o.boundary.is_none()));
}

#[test]
fn within_3cm_of_the_boundary_m_freezes_and_after_20_ticks_the_pull_stops() {
    let rig = Rig::identity();
    // Edge at x = 0.425 m: the hook tip (0.45) is 2.5 cm inside, on the robot's side.
    let outs = pull(&rig, Some(boundary(43..=90)), 21);
    let start = outs[0].cep_w.translation.vector;
    for (k, o) in outs.iter().take(19).enumerate() {
        let r = o.boundary.unwrap();
        assert!(r.frozen && r.frozen_ticks == k as u32 + 1, "tick {k}: {r:?}");
        assert_eq!(o.mode, CepMode::Boundary, "tick {k}");
        assert!((r.distance_m - 0.025).abs() < 0.002, "{r:?}");
        // Eq. (13): x_eq[t] = x_eq[t-1] + h, and h = 0 here: the CEP does not move.
        assert!((o.cep_w.translation.vector - start).norm() < 1e-12);
        assert!(o.stop.is_none());
    }
    let stop = outs[19].stop.clone().expect("stopped after 20 frozen ticks");
    assert_eq!(stop.reason, StopReason::LeftWorkspace);
    assert!(
        stop.message.contains("unable to move the equilibrium point away from the workspace boundary"),
        "{}",
        stop.message
    );
    assert_eq!(outs[20].mode, CepMode::Hold);
}

#[test]
fn between_3_and_4cm_m_freezes_only_when_it_points_outward() {
    let rig = Rig::identity();
    // 3.5 cm from an edge behind the hook (x = 0.415): m (towards -x) points outward: frozen.
    let behind = pull(&rig, Some(boundary(42..=90)), 1);
    let r = behind[0].boundary.unwrap();
    assert!((r.distance_m - 0.035).abs() < 0.002 && r.frozen, "{r:?}");
    // 3.5 cm from an edge ahead of it (x = 0.485): m points inward: eq. (2), the CEP moves 1 cm.
    let ahead = pull(&rig, Some(boundary(0..=48)), 1);
    let r = ahead[0].boundary.unwrap();
    assert!((r.distance_m - 0.035).abs() < 0.002 && !r.frozen, "{r:?}");
    let free = pull(&rig, None, 1);
    assert_eq!(ahead[0].cep_w, free[0].cep_w);
}

#[test]
fn the_base_carrying_the_cep_inside_unfreezes_it() {
    // The CEP stays in w (eq. 2); its torso-frame position (eq. 3) follows the base pose. The
    // base backs away from the mechanism by 3 cm: the CEP is then 5.5 cm from the edge.
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let mut ctl = rig.controller();
    let b = boundary(43..=90);
    ctl.start_coordinated(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None), Some(b)).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    let w = rig.wrench(&q, &ow, Vector3::new(20.0, 0.0, SEATED_Z_N));
    let frozen = ctl.tick(&rig.inputs(0.1, &q, w, None)).unwrap();
    assert!(frozen.boundary.unwrap().frozen);
    // The hook stays on the handle: the arm reaches 3 cm further forward in the torso frame.
    let [x, y, z] = START_TIP_TORSO_M;
    let target =
        Isometry3::from_parts(Translation3::new(x + 0.03, y, z), HookOrientation::Up.target_rotation_in_torso());
    let solver = IkSolver::new(rig.arm.clone(), IkConfig::default()).unwrap();
    let sol = solver.solve(&target, &q, IkMode::Pose, IkBudget::deterministic(200)).unwrap();
    let q2: [f64; 7] = std::array::from_fn(|i| sol.q[i]);
    let mut moved = rig.inputs(0.2, &q2, rig.wrench(&q2, &ow, Vector3::new(20.0, 0.0, SEATED_Z_N)), None);
    moved.odom_from_base = Isometry3::from_parts(Translation3::new(-0.03, 0.0, 0.0), Default::default());
    let out = ctl.tick(&moved).unwrap();
    let r = out.boundary.unwrap();
    assert!(!r.frozen && r.frozen_ticks == 0, "{r:?}");
    assert!((r.distance_m - 0.055).abs() < 0.002, "{r:?}");
    let d = out.cep_w.translation.vector - frozen.cep_w.translation.vector;
    assert!((d - Vector3::new(-0.01, 0.0, 0.0)).norm() < 1e-9, "m acts again: {d:?}");
}

#[test]
fn the_seated_force_of_these_tests_is_the_default_lift_target() {
    assert_eq!(SEATED_Z_N, -CepConfig::default().lift_force_target_n);
}

/// Hook yaws (deg) of 8 ticks of a Left-hook pull with `gain`, a rotary estimate turning the
/// approach axis, the arm following every JEP (`follow`) or held at its start, and the base
/// coordinating (`boundary`) or fixed.
fn left_hook_yaws(rig: &Rig, gain: f64, follow: bool, boundary: Option<WorkspaceBoundary>) -> Vec<f64> {
    let q0 = rig.start_q(HookOrientation::Left);
    let cfg = CepConfig {
        left_hook_yaw_deflection_gain: gain,
        max_yaw_lead_rad: 0.0,
        max_hook_yaw_rad: 20f64.to_radians(),
        ..Default::default()
    };
    let mut ctl = rig.controller_with(cfg);
    ctl.start_coordinated(goal(HookOrientation::Left), &rig.inputs(0.0, &q0, Wrench::zero(), None), boundary).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    let (turn, r) = (8f64.to_radians(), 0.4);
    // The hinge on +y, 8 deg ahead: v_tan at the tip is -x_w turned towards +y.
    let est = rotary_estimate(&ow, Point3::new(-r * turn.sin(), r * turn.cos(), 0.0), -Vector3::z(), 0.1, 0.05);
    let mut q = q0;
    let mut yaws = vec![];
    for k in 1..=8 {
        let w = rig.wrench(&q, &ow, Vector3::new(5.0, -5.0, 0.0));
        let o = ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, Some(est))).unwrap();
        assert!(o.stop.is_none(), "gain {gain} follow {follow}: {:?}", o.stop);
        yaws.push(o.hook_yaw_rad.to_degrees());
        if follow {
            q = o.jep;
        }
    }
    yaws
}

#[test]
fn a_left_hook_yaw_deflected_from_its_command_is_commanded_against_the_deflection() {
    // With the base coordinating: an arm following every JEP exactly (q = the last JEP) has the
    // measured hook yaw equal to the command, and the gain changes nothing; an arm held at its
    // start orientation (measured yaw 0, a hook lagging its command) is turned past anything the
    // estimate asked, up to the torso limit. With the base fixed the gain is off.
    let rig = Rig::identity();
    let inside = || Some(boundary(0..=90));
    let plain = left_hook_yaws(&rig, 0.0, true, inside());
    let followed = left_hook_yaws(&rig, 1.0, true, inside());
    let held = left_hook_yaws(&rig, 1.0, false, inside());
    let held_fixed = left_hook_yaws(&rig, 1.0, false, None);
    let held_plain = left_hook_yaws(&rig, 0.0, false, None);
    println!("no correction {plain:.2?}\nfollowed {followed:.2?}\nheld {held:.2?}\nheld, base fixed {held_fixed:.2?}");
    let asked = plain.iter().copied().fold(0.0, |m: f64, y| if y.abs() > m.abs() { y } else { m });
    assert!(asked.abs() > 4.0, "the estimate turns the hook: {plain:?}");
    for (a, b) in plain.iter().zip(&followed) {
        assert!((a - b).abs() < 0.5, "an arm that follows its JEP is not corrected: {plain:?} vs {followed:?}");
    }
    let last = held[held.len() - 1];
    assert!(last.abs() > asked.abs() + 4.0 && last.abs() <= 20.0 + 1e-6, "a held hook is commanded further: {held:?}");
    assert_eq!(last.signum(), asked.signum());
    assert_eq!(held_fixed, held_plain, "with the base fixed the gain is off");
}
