//! The autonomous trial of sec. IX end to end in process (`composition::autonomy`): from about
//! 1 m away, with only a clicked pixel (with its simulated error) and the hook orientation, the
//! robot perceives the handle in the laser cloud, drives up on visual odometry, hooks the handle
//! and pulls it open with the base moving; one door per hook orientation and a drawer. A too
//! short approach budget fails in the approach phase with the reason, and nothing after it runs.
//! On a light door the panel's friction under the finger is not taken for the bar; on a low bar
//! the arm takes its approach posture before the base drives up, so the hook does not land on it.
//! With a fifth of the floor-camera frames lost (a fault of the fault matrix) a drawer still
//! opens, and the losses are counted. A drawer met at its end stop with the base backing away is
//! pressed at most 10 N over F_th, through the stop and the second after it, and the arm then
//! rests pressing with less than F_th (the force stop's release).

use cep_controller_core::{HookArmParams, HookOrientation};
use composition::autonomy::{run_autonomous_trial, AutonomyConfig, Phase};
use composition::trial::{BaseSetup, OdometrySource};
use mock_hardware_core::load_mechanism;

fn config(target: usize, seed: u64) -> AutonomyConfig {
    let mut cfg = AutonomyConfig { target_position: target, ..AutonomyConfig::default() };
    cfg.trial.sim.seed = seed;
    cfg.trial.base = BaseSetup::moving(OdometrySource::Visual);
    cfg
}

#[test]
fn from_a_click_one_metre_away_the_robot_drives_up_hooks_and_opens_the_mechanism() {
    for (name, target, seed) in [("right_door_1", 2, 1062), ("left_door_3", 1, 1051), ("drawer_2", 4, 1014)] {
        let r = run_autonomous_trial(load_mechanism(name).unwrap(), &config(target, seed)).unwrap();
        println!(
            "{name} target {target}: {} ({}), start {:.2} m, handle {:.1} mm off (pick {:.1} mm, snapped {}), normal {:.1} deg, approach {:.1} s ({:.0} mm), hook {:.1} s slid {:.1} cm, opened {:.3}",
            r.success,
            r.message,
            r.start_distance_m,
            r.handle_error_m * 1e3,
            r.pick_error_m * 1e3,
            r.snapped,
            r.normal_error_deg,
            r.approach_s,
            r.approach_error_m * 1e3,
            r.hook_s,
            r.hook_slid_m * 100.0,
            r.opening_true
        );
        assert_eq!(r.failed, None, "{name}: {}", r.message);
        assert!(r.success, "{name}: {}", r.message);
        assert!((0.85..1.2).contains(&r.start_distance_m), "{name}: started {} m away", r.start_distance_m);
        // The handle estimate: within 2 cm out of the surface and along the finger (where the
        // hooking starts and slides), within 4 cm along the bar (anywhere on it hooks).
        let [n, h, v] = r.handle_error_nhv_m;
        let (along_finger, along_bar) = if r.hook == HookOrientation::Up { (v, h) } else { (h, v) };
        assert!(
            n.abs() < 0.02 && along_finger.abs() < 0.02 && along_bar.abs() < 0.04,
            "{name}: handle {n:.3} {h:.3} {v:.3} m off"
        );
        assert!(r.normal_error_deg < 8.0, "{name}: normal {} deg off", r.normal_error_deg);
        assert!(r.approach_error_m < 0.05, "{name}: the handle {} m off its target", r.approach_error_m);
        assert!(r.hook_slid_m > 0.02 && r.hook_slid_m < 0.20, "{name}: slid {}", r.hook_slid_m);
        let pull = r.pull.as_ref().unwrap();
        assert!(pull.base_moving && pull.base_distance_m > 0.05, "{name}: the base moved {} m", pull.base_distance_m);
        assert!(r.hook_trace.iter().any(|(_, p, _)| *p == "slide"), "{name}: the trace shows the slide");
    }
}

#[test]
fn an_approach_out_of_time_fails_in_the_approach_with_the_reason() {
    let mut cfg = config(2, 7);
    cfg.approach_timeout_s = 1.0;
    let r = run_autonomous_trial(load_mechanism("right_door_1").unwrap(), &cfg).unwrap();
    assert_eq!(r.failed, Some(Phase::Approach), "{}", r.message);
    assert!(r.message.contains("not at the goal after 1 s"), "{}", r.message);
    assert!(!r.success && r.pull.is_none() && r.hook_trace.is_empty());
    assert!(r.opening_true.abs() < 0.01, "nothing touched the door: {}", r.opening_true);
}

#[test]
fn a_recessed_handle_is_found_from_its_pocket_and_hooked_by_its_lip() {
    // urdf/mechanisms/recessed/: a vertical slot hooked LEFT, a horizontal one hooked UP. The
    // click lands in the pocket or on the lip; `snap_to_recess` moves it onto the lip, the
    // hooking starts over the slot and the finger catches the lip.
    for (name, target, seed) in [("recessed_right_door", 2, 1022), ("recessed_left_door", 3, 1013)] {
        let path = format!("{}/recessed/{name}.urdf", mock_hardware_core::mechanism::REPOSITORY_MECHANISM_DIR);
        let r = run_autonomous_trial(load_mechanism(&path).unwrap(), &config(target, seed)).unwrap();
        println!(
            "{name} target {target}: {} ({}), handle {:.1} mm off (pick {:.1} mm), slid {:.1} cm, opened {:.3}",
            r.success,
            r.message,
            r.handle_error_m * 1e3,
            r.pick_error_m * 1e3,
            r.hook_slid_m * 100.0,
            r.opening_true
        );
        assert!(r.recess_snapped && !r.snapped, "{name}: the lip, not a bar ({})", r.message);
        assert!(r.handle_error_m < 0.025, "{name}: the lip estimate {} m off the grasp point", r.handle_error_m);
        assert_eq!(r.failed, None, "{name}: {}", r.message);
        assert!(r.success && r.opening_true > 60f64.to_radians(), "{name}: {} ({})", r.opening_true, r.message);
    }
}

#[test]
fn on_a_light_bar_door_the_panels_friction_is_not_taken_for_the_bar() {
    // tests/data/light_bar_door.urdf: 0.2 N at the handle. The finger, sliding up the panel
    // towards the bar, is pressed 12-17 N into it and friction holds the slide back by more than
    // 5 N. Taken for the bar (`max_friction_ratio` 0: the force against the slide alone), the
    // hooking ended 5 cm short, with the finger's end at the bar's height, and the bar slipped off
    // at the pull's start.
    let path = format!("{}/tests/data/light_bar_door.urdf", env!("CARGO_MANIFEST_DIR"));
    let run = |ratio: f64| {
        let mut cfg = config(3, 1773);
        cfg.hook_arm.hooking.max_friction_ratio = ratio;
        // The pick as when this case was found (all candidates voting): the first-surface pick
        // starts this hooking 2.5 mm elsewhere, where friction alone did not stop the slide.
        cfg.pick.min_surface_points = usize::MAX;
        run_autonomous_trial(load_mechanism(&path).unwrap(), &cfg).unwrap()
    };
    let r = run(HookArmParams::default().hooking.max_friction_ratio);
    println!(
        "light bar door: {} ({}), slid {:.1} cm, opened {:.3}",
        r.success,
        r.message,
        r.hook_slid_m * 100.0,
        r.opening_true
    );
    assert_eq!(r.failed, None, "{}", r.message);
    assert!(r.hook_slid_m > 0.10, "hooked at the bar, 8 cm ahead plus the arm's lag: slid {}", r.hook_slid_m);
    assert!(r.success && r.opening_true > 60f64.to_radians(), "{} ({})", r.opening_true, r.message);
    let without = run(0.0);
    println!(
        "without the friction bound: {} ({}), slid {:.1} cm",
        without.success,
        without.message,
        without.hook_slid_m * 100.0
    );
    assert!(without.hook_slid_m < 0.08, "the friction read as the bar: slid {}", without.hook_slid_m);
    assert!(!without.success, "{}", without.message);
}

#[test]
fn on_a_low_bar_the_arm_takes_its_approach_posture_before_the_base_drives_up() {
    // tests/data/low_bar_door.urdf: the bar at 0.568 m. At target 4 the lift cannot bring the
    // handle down to its height in the torso frame, and the arm's start posture holds the hook
    // tip about 9 cm from the bar there: driven up in it, the hook lay on the bar, stayed 9 cm off
    // the hooking's start, and a tare there would have read the lost contact as a steady pull.
    let path = format!("{}/tests/data/low_bar_door.urdf", env!("CARGO_MANIFEST_DIR"));
    let run = |clearance: f64| {
        let mut cfg = config(4, 7);
        cfg.hook_arm.approach_clearance_m = clearance;
        run_autonomous_trial(load_mechanism(&path).unwrap(), &cfg).unwrap()
    };
    let r = run(HookArmParams::default().approach_clearance_m);
    println!(
        "low bar door: {} ({}), hook peak {:.1} N, slid {:.1} cm, opened {:.3}",
        r.success,
        r.message,
        r.hook_peak_force_n,
        r.hook_slid_m * 100.0,
        r.opening_true
    );
    assert_eq!(r.failed, None, "{}", r.message);
    assert!(r.success && r.opening_true > 60f64.to_radians(), "{} ({})", r.opening_true, r.message);
    let without = run(0.0);
    println!("without the approach posture: {:?} ({})", without.failed, without.message);
    assert_eq!(without.failed, Some(Phase::Hook), "{}", without.message);
    assert!(without.message.contains("held off by an obstacle"), "{}", without.message);
}

#[test]
fn with_a_fifth_of_the_floor_camera_frames_lost_the_drawer_still_opens_and_the_losses_are_counted() {
    // (At target 4, seed 1014, the same loss makes the approach stall 4 cm and 6 deg from its
    // goal: docs/reliability.md, the fault matrix.)
    let mut cfg = config(2, 1012);
    cfg.trial.vo_frame_drop_probability = 0.2;
    let r = run_autonomous_trial(load_mechanism("drawer_2").unwrap(), &cfg).unwrap();
    assert!(r.success, "{:?}: {}", r.failed, r.message);
    let pull = r.pull.as_ref().unwrap();
    // The camera runs at 20 Hz of sim time from the first step; a fifth of its frames lost.
    let frames = r.total_s * 20.0;
    let share = pull.vo_frames_dropped as f64 / frames;
    println!(
        "{} of ~{frames:.0} frames lost ({:.1} %), opened {:.3} m",
        pull.vo_frames_dropped,
        100.0 * share,
        r.opening_true
    );
    assert!((0.15..0.25).contains(&share), "{} of ~{frames:.0} frames lost", pull.vo_frames_dropped);
    cfg.trial.vo_frame_drop_probability = 1.5;
    let e = run_autonomous_trial(load_mechanism("drawer_2").unwrap(), &cfg).unwrap_err().to_string();
    assert!(e.contains("vo_frame_drop_probability 1.5 not in [0, 1]"), "{e}");
}

#[test]
fn a_drawer_met_at_its_end_stop_is_pressed_at_most_10_n_over_its_threshold_and_then_released() {
    // Drawer 3 target 3, seed 1023: the worst pull of the fault-free matrix before the fixes
    // (+20.2 N over F_th): the base backs away at 0.1 m/s when the drawer meets its end stop.
    let run = |ticks: u32, release: f64| {
        let mut cfg = config(3, 1023);
        cfg.trial.cep.force_threshold_ticks = ticks;
        cfg.trial.cep.force_stop_release = release;
        run_autonomous_trial(load_mechanism("drawer_3").unwrap(), &cfg).unwrap()
    };
    let r = run(1, 0.5);
    assert!(r.success, "{:?}: {}", r.failed, r.message);
    let p = r.pull.as_ref().unwrap();
    assert_eq!(p.stop, Some(cep_controller_core::StopReason::ForceThreshold), "{}", p.message);
    let (held, th) = p.held_force_n.unwrap();
    println!(
        "peak |F| {:.1} N ({:+.1} N over F_th), held {held:.1} N (F_th {th:.1} N)",
        p.peak_force_n, p.peak_force_over_threshold_n
    );
    assert!(p.peak_force_over_threshold_n <= 10.0, "{:+.1} N over F_th", p.peak_force_over_threshold_n);
    assert!(held < th, "the arm rests pressing with {held:.1} N >= F_th {th:.1} N");
    // Two ticks and no release (the CEP held where it pressed): more force, and it stays.
    let old = run(2, 1.0);
    let po = old.pull.as_ref().unwrap();
    let (held_old, _) = po.held_force_n.unwrap();
    println!("before: peak {:+.1} N over F_th, held {held_old:.1} N", po.peak_force_over_threshold_n);
    assert!(po.peak_force_over_threshold_n > p.peak_force_over_threshold_n + 3.0);
    assert!(held_old > held + 10.0);
}
