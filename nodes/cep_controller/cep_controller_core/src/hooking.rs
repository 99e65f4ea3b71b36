//! Hooking the handle (paper sec. VIII-C): "move the CEP in a line towards the mechanism until
//! the F/T sensor detects contact with the surface, at a point offset from the handle; then slide
//! laterally along the surface towards the handle with a bang-bang controller (each step the CEP
//! moves out of the surface by 0.2 cm if the pushing force is above 3 N, into it by 0.2 cm if
//! below 1 N) until a force threshold indicates contact with the handle, or after 10 cm".
//! Defaults from the paper and, where it is silent, the released code (`search_and_hook`): the
//! start 3 cm from the handle opposite the hook direction (measured from the finger's tip: the
//! hook tip starts the finger's 5 cm further back, so that the finger passes beside the handle on
//! its way to the surface) and 10 cm out from the surface, the
//! approach to the surface until 2 N in the released code's step (3.5 mm: 0.07 m/s at its 20 Hz;
//! at our 10 Hz tick 0.035 m/s, since 7 mm per tick drove the hook 2 cm into a drawer front at
//! once and tripped the 30 N limit in `composition/tests/hooking.rs`), 0.2 cm along the hook direction per tick, in by
//! 0.3 cm below 1 N (the paper: 0.2 cm), never more than 5 cm into the surface, "hooked" when the
//! force against the slide exceeds 5 N (ours: and exceeds the push into the surface, which the
//! surface's friction alone could explain, see [`HookingParams::max_friction_ratio`]; a stop
//! within the first 5 cm of slide, short of
//! where the handle should be, is an obstacle, a panel's edge or a bar's underside, and the CEP
//! hops 3 cm out and slides on, at most 3 times), give up above 30 N or after 20 cm of slide (the released
//! code's limit: from a start 8 cm before the handle, the paper's 10 cm would leave 2 cm past it,
//! and the compliant arm, ~126 N/m along the surface, needs ~4 cm of CEP past the handle to build
//! the 5 N; measured in `composition/tests/hooking.rs`).
//!
//! Frames and signs (all in `odom`): n = the surface's unit normal, towards the robot (from the
//! plane fit around the clicked handle); d = the hook direction along the surface (the finger's
//! direction projected on the surface plane: +z for hook UP, the robot's left for hook LEFT).
//! F = the force the environment exerts on the hook (the `ft/wrench` convention, rotated into
//! `odom`): the surface pushes the hook out, F . n > 0; the handle stops the slide, F . d < 0.
//! Pure: one [`Hooking::tick`] per CEP tick gives the next CEP position; the caller turns it into
//! a hook-tip pose (the hook orientation held) and a JEP as for the pull.

use nalgebra::{Point3, Unit, Vector3};

use crate::error::CepError;

/// The hooking's constants (module docs for the sources).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HookingParams {
    /// The start: the finger's tip this far from the handle, opposite the hook direction (m).
    pub start_offset_m: f64,
    /// The finger's length along the hook direction from the hook tip (m; urdf/epc_robot.urdf
    /// `hook_finger`: 5 cm).
    pub finger_length_m: f64,
    /// The start: this far out from the surface (m).
    pub start_standoff_m: f64,
    /// Speed of the move towards the surface (m/s).
    pub approach_speed_m_per_s: f64,
    /// |F . n| that ends the move towards the surface: contact (N).
    pub contact_force_n: f64,
    /// Slide per tick along the hook direction (m).
    pub slide_step_m: f64,
    /// Pushing force above which the CEP moves out of the surface (N).
    pub push_high_n: f64,
    /// ... by this much per tick (m).
    pub out_step_m: f64,
    /// Pushing force below which the CEP moves into the surface (N).
    pub push_low_n: f64,
    /// ... by this much per tick (m).
    pub in_step_m: f64,
    /// The CEP never goes deeper than this behind the surface (m).
    pub max_depth_m: f64,
    /// Force against the slide that means the handle is in the hook (N).
    pub hooked_force_n: f64,
    /// ... and it must exceed this times the push into the surface (ours): the surface's friction
    /// (rubber on paint or metal, mu < 1) resists the slide too, by up to mu x F . n, and a finger
    /// pressed 12-17 N into the panel below a bar read as "hooked" 5 cm short of it (the
    /// handle then slipped out at the pull's start). Default 1.0.
    pub max_friction_ratio: f64,
    /// |F| above which the hooking gives up (N).
    pub give_up_force_n: f64,
    /// Slide distance after which the hooking gives up (m).
    pub max_slide_m: f64,
    /// Distance covered towards the surface without contact after which it gives up (m).
    pub max_approach_m: f64,
    /// A stop against the slide before this much slide is an obstacle, not the handle (ours):
    /// the handle lies `start_offset_m + finger_length_m` (8 cm) ahead, so a stop after 4 cm is
    /// a panel's edge or the underside of a bar the hook is in front of (a handle estimate that
    /// landed on the panel behind a bar starts the hooking centimetres short) (m). Default 0.05.
    pub min_slide_m: f64,
    /// The hop over such an obstacle: the CEP moves this far out from the surface at once, then
    /// slides on without moving in for `hop_ticks` ticks (m). Default 0.03.
    pub hop_out_m: f64,
    /// See `hop_out_m` (ticks). Default 5.
    pub hop_ticks: u32,
    /// More hops than this give up (STOP_HOOK_FAILED). Default 3.
    pub max_hops: u32,
}

impl Default for HookingParams {
    fn default() -> Self {
        Self {
            start_offset_m: 0.03,
            finger_length_m: 0.05,
            start_standoff_m: 0.10,
            approach_speed_m_per_s: 0.035,
            contact_force_n: 2.0,
            slide_step_m: 0.002,
            push_high_n: 3.0,
            out_step_m: 0.002,
            push_low_n: 1.0,
            in_step_m: 0.003,
            max_depth_m: 0.05,
            hooked_force_n: 5.0,
            max_friction_ratio: 1.0,
            give_up_force_n: 30.0,
            max_slide_m: 0.20,
            max_approach_m: 0.20,
            min_slide_m: 0.05,
            hop_out_m: 0.03,
            hop_ticks: 5,
            max_hops: 3,
        }
    }
}

/// Where the hooking is.
#[derive(Debug, Clone, PartialEq)]
pub enum HookPhase {
    /// Moving towards the surface.
    ToSurface,
    /// Sliding along it towards the handle.
    Slide,
    /// The handle is in the hook: the pull can start.
    Hooked,
    /// Gave up (STOP_HOOK_FAILED), with the reason.
    Failed(String),
}

/// The hooking of one goal.
#[derive(Debug, Clone)]
pub struct Hooking {
    p: HookingParams,
    n: Unit<Vector3<f64>>,
    d: Unit<Vector3<f64>>,
    surface_point: Point3<f64>,
    cep: Point3<f64>,
    approached_m: f64,
    slid_m: f64,
    hops: u32,
    hop_left: u32,
    phase: HookPhase,
}

impl Hooking {
    /// Starts at `handle` (odom) on the surface through `surface_point` with normal `normal`
    /// (towards the robot), the hook's finger along `finger` (odom; projected on the surface).
    pub fn new(
        handle: &Point3<f64>,
        surface_point: &Point3<f64>,
        normal: &Unit<Vector3<f64>>,
        finger: &Vector3<f64>,
        p: HookingParams,
    ) -> Result<Self, CepError> {
        let bad = |reason: String| CepError::InvalidGoal { reason: format!("hooking: {reason}") };
        if !handle.iter().chain(surface_point.iter()).chain(normal.iter()).chain(finger.iter()).all(|v| v.is_finite()) {
            return Err(bad("a non-finite handle, surface point, normal or finger direction".into()));
        }
        let along = finger - normal.as_ref() * finger.dot(normal);
        let d = Unit::try_new(along, 0.5 * finger.norm().max(1e-9))
            .ok_or_else(|| bad(format!("the finger {finger:?} points into the surface, not along it")))?;
        // Start: off the handle against the hook direction, out from the surface.
        let on_surface = handle - normal.as_ref() * (handle - surface_point).dot(normal);
        let cep =
            on_surface - d.as_ref() * (p.start_offset_m + p.finger_length_m) + normal.as_ref() * p.start_standoff_m;
        Ok(Self {
            p,
            n: *normal,
            d,
            surface_point: *surface_point,
            cep,
            approached_m: 0.0,
            slid_m: 0.0,
            hops: 0,
            hop_left: 0,
            phase: HookPhase::ToSurface,
        })
    }

    /// The CEP now (odom).
    pub fn cep(&self) -> Point3<f64> {
        self.cep
    }

    /// The phase now.
    pub fn phase(&self) -> &HookPhase {
        &self.phase
    }

    /// How far the slide went (m).
    pub fn slid_m(&self) -> f64 {
        self.slid_m
    }

    /// Hops over obstacles so far ([`HookingParams::min_slide_m`]).
    pub fn hops(&self) -> u32 {
        self.hops
    }

    /// The CEP's depth behind the surface (m; negative in front of it).
    pub fn depth_m(&self) -> f64 {
        (self.surface_point - self.cep).dot(&self.n)
    }

    /// Give up with `reason` (the caller's: an unreachable CEP, a cancel); a finished hooking
    /// (hooked or failed) keeps its outcome.
    pub fn fail(&mut self, reason: String) {
        if !matches!(self.phase, HookPhase::Hooked | HookPhase::Failed(_)) {
            self.phase = HookPhase::Failed(reason);
        }
    }

    /// One tick of `dt_s` with the measured force `force` (odom, on the hook): the next CEP.
    pub fn tick(&mut self, force: &Vector3<f64>, dt_s: f64) -> Point3<f64> {
        if !(force.iter().all(|v| v.is_finite()) && dt_s.is_finite() && dt_s > 0.0) {
            return self.cep; // hold: the caller refuses non-finite inputs before this
        }
        if matches!(self.phase, HookPhase::Hooked | HookPhase::Failed(_)) {
            return self.cep;
        }
        if force.norm() > self.p.give_up_force_n {
            self.phase = HookPhase::Failed(format!(
                "|F| {:.1} N > {} N while hooking ({:.1} cm slid)",
                force.norm(),
                self.p.give_up_force_n,
                self.slid_m * 100.0
            ));
            return self.cep;
        }
        let push = force.dot(&self.n);
        match self.phase {
            HookPhase::ToSurface => {
                if push >= self.p.contact_force_n {
                    self.phase = HookPhase::Slide;
                } else if self.approached_m >= self.p.max_approach_m {
                    self.phase = HookPhase::Failed(format!(
                        "no contact with the surface after {:.0} cm towards it (|F . n| {:.1} N)",
                        self.approached_m * 100.0,
                        push
                    ));
                } else {
                    let step = self.p.approach_speed_m_per_s * dt_s;
                    self.cep -= self.n.as_ref() * step;
                    self.approached_m += step;
                }
            }
            HookPhase::Slide => {
                let against = -force.dot(&self.d);
                let stopped = against > self.p.hooked_force_n && against > self.p.max_friction_ratio * push;
                if stopped && self.hop_left == 0 && self.slid_m < self.p.min_slide_m {
                    if self.hops >= self.p.max_hops {
                        self.phase = HookPhase::Failed(format!(
                            "stopped {} times within {:.0} cm of slide: obstacles, not the handle",
                            self.hops + 1,
                            self.p.min_slide_m * 100.0
                        ));
                        return self.cep;
                    }
                    self.hops += 1;
                    self.hop_left = self.p.hop_ticks;
                    self.cep += self.n.as_ref() * self.p.hop_out_m;
                    return self.cep;
                }
                if stopped && self.hop_left == 0 {
                    self.phase = HookPhase::Hooked;
                    return self.cep;
                }
                if self.slid_m >= self.p.max_slide_m {
                    self.phase = HookPhase::Failed(format!(
                        "no handle felt after {:.0} cm along the surface",
                        self.slid_m * 100.0
                    ));
                    return self.cep;
                }
                self.cep += self.d.as_ref() * self.p.slide_step_m;
                self.slid_m += self.p.slide_step_m;
                if self.hop_left > 0 {
                    self.hop_left -= 1;
                } else if push > self.p.push_high_n {
                    self.cep += self.n.as_ref() * self.p.out_step_m;
                } else if push < self.p.push_low_n && self.depth_m() + self.p.in_step_m <= self.p.max_depth_m {
                    self.cep -= self.n.as_ref() * self.p.in_step_m;
                }
            }
            HookPhase::Hooked | HookPhase::Failed(_) => {}
        }
        self.cep
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stiff hook (tip = CEP less the compliance) against a wall at x = 1 (normal -x) and a
    /// vertical bar at y = `bar_y` 4.5 cm in front of it that the finger (+y) catches.
    struct World {
        k_n_per_m: f64,
        bar_y: Option<f64>,
    }

    impl World {
        fn force(&self, cep: &Point3<f64>) -> Vector3<f64> {
            let mut f = Vector3::zeros();
            let depth = cep.x - 1.0; // behind the wall
            if depth > 0.0 {
                f.x -= self.k_n_per_m * depth; // pushes the hook out, towards the robot (-x)
            }
            if let Some(y) = self.bar_y {
                // The shank meets the bar once the tip is past it and deep enough (behind its front).
                if cep.x > 1.0 - 0.045 && cep.y > y {
                    f.y -= self.k_n_per_m * (cep.y - y);
                }
            }
            f
        }
    }

    fn start(bar: Option<f64>) -> (Hooking, World) {
        let handle = Point3::new(1.0 - 0.045 - 0.008, 0.0, 0.9);
        let n = -Vector3::x_axis();
        let h = Hooking::new(
            &handle,
            &Point3::new(1.0, 0.2, 0.9),
            &n,
            &Vector3::new(0.0, 1.0, 0.05),
            HookingParams::default(),
        )
        .unwrap();
        (h, World { k_n_per_m: 300.0, bar_y: bar })
    }

    #[test]
    fn it_starts_off_the_handle_goes_to_the_surface_then_slides_until_the_bar_stops_it() {
        let (mut h, w) = start(Some(0.0));
        let c0 = h.cep();
        assert!((c0.y + 0.08).abs() < 1e-3 && (c0.x - 0.90).abs() < 1e-9, "3 cm + the finger right, 10 cm out: {c0:?}");
        let mut ticks = 0;
        let mut saw_slide = false;
        while !matches!(h.phase(), HookPhase::Hooked | HookPhase::Failed(_)) && ticks < 1000 {
            let f = w.force(&h.cep());
            h.tick(&f, 0.1);
            saw_slide |= *h.phase() == HookPhase::Slide;
            ticks += 1;
        }
        assert_eq!(*h.phase(), HookPhase::Hooked, "after {ticks} ticks, slid {} m", h.slid_m());
        assert!(saw_slide);
        // Hooked just past the bar (its y = 0): 8 cm plus the few mm that build 5 N at 300 N/m.
        assert!(h.slid_m() > 0.08 && h.slid_m() < 0.10, "slid {}", h.slid_m());
        assert!(h.depth_m() > 0.0 && h.depth_m() <= 0.05, "pressing lightly on the surface: {}", h.depth_m());
    }

    #[test]
    fn without_a_handle_it_gives_up_after_20_cm_and_without_a_surface_after_20_cm() {
        let (mut h, w) = start(None);
        for _ in 0..2000 {
            let f = w.force(&h.cep());
            h.tick(&f, 0.1);
        }
        match h.phase() {
            HookPhase::Failed(r) => assert!(r.contains("no handle felt after 20 cm"), "{r}"),
            p => panic!("{p:?}"),
        }
        let (mut h, _) = start(None);
        for _ in 0..2000 {
            h.tick(&Vector3::zeros(), 0.1);
        }
        assert!(
            matches!(h.phase(), HookPhase::Failed(r) if r.contains("no contact with the surface")),
            "{:?}",
            h.phase()
        );
    }

    #[test]
    fn a_stop_before_the_handle_is_hopped_over_and_the_bar_is_hooked_after_it() {
        // A ridge on the wall 3 cm into the slide (y = -0.05 .. -0.035, standing 1.5 cm out) stops
        // the hook first; the bar at y = 0 is the handle.
        let (mut h, w) = start(Some(0.0));
        let mut ticks = 0;
        while !matches!(h.phase(), HookPhase::Hooked | HookPhase::Failed(_)) && ticks < 1000 {
            let c = h.cep();
            let mut f = w.force(&c);
            if c.x > 1.0 - 0.015 && c.y > -0.05 && c.y < -0.035 {
                f.y -= 1000.0 * (c.y + 0.05); // the ridge's face against the slide
            }
            h.tick(&f, 0.1);
            ticks += 1;
        }
        assert_eq!(*h.phase(), HookPhase::Hooked, "after {ticks} ticks, slid {} m", h.slid_m());
        assert!(h.hops() >= 1, "the ridge was hopped");
        assert!(h.slid_m() > 0.08, "hooked at the bar, not the ridge: slid {}", h.slid_m());
        // Obstacles all along (min_slide_m beyond the whole slide): after max_hops it gives up.
        let handle = Point3::new(1.0 - 0.053, 0.0, 0.9);
        let p = HookingParams { min_slide_m: 0.5, ..HookingParams::default() };
        let mut h = Hooking::new(&handle, &Point3::new(1.0, 0.2, 0.9), &-Vector3::x_axis(), &Vector3::y(), p).unwrap();
        for _ in 0..400 {
            let c = h.cep();
            let f = if c.x > 0.999 { Vector3::new(-3.0 * (c.x - 0.999) * 1000.0, -8.0, 0.0) } else { Vector3::zeros() };
            h.tick(&f, 0.1);
        }
        assert!(matches!(h.phase(), HookPhase::Failed(r) if r.contains("obstacles")), "{:?}", h.phase());
    }

    #[test]
    fn friction_against_a_hard_push_is_not_the_handle() {
        // 5 cm below the bar the panel bulges 1 cm out (1000 N/m): the finger is pressed 10-20 N
        // into it and friction (mu 0.75) holds the slide back by more than 5 N. That is no handle:
        // the slide goes on over the bulge and hooks the bar.
        let (mut h, w) = start(Some(0.0));
        let mut ticks = 0;
        let mut max_friction: f64 = 0.0;
        while !matches!(h.phase(), HookPhase::Hooked | HookPhase::Failed(_)) && ticks < 1000 {
            let c = h.cep();
            let mut f = w.force(&c);
            if c.x > 1.0 - 0.01 && c.y > -0.05 && c.y < -0.03 {
                f.x -= 1000.0 * (c.x - (1.0 - 0.01)); // the bulge pushes the hook out
            }
            let push = -f.x;
            if push > 0.0 && h.phase() == &HookPhase::Slide {
                f.y -= 0.75 * push; // friction against the slide (+y)
                max_friction = max_friction.max(0.75 * push);
            }
            h.tick(&f, 0.1);
            ticks += 1;
        }
        assert!(max_friction > 5.0, "the test pushes hard enough: friction up to {max_friction} N");
        assert_eq!(*h.phase(), HookPhase::Hooked, "after {ticks} ticks, slid {} m: {:?}", h.slid_m(), h.phase());
        assert!(h.slid_m() > 0.08, "hooked at the bar, not on the bulge's friction: slid {}", h.slid_m());
        // Without the friction bound (ratio 0) the same bulge reads as the handle's stop.
        let p = HookingParams { max_friction_ratio: 0.0, min_slide_m: 0.0, ..HookingParams::default() };
        let (_, w) = start(Some(0.0));
        let mut h = Hooking::new(
            &Point3::new(1.0 - 0.053, 0.0, 0.9),
            &Point3::new(1.0, 0.2, 0.9),
            &-Vector3::x_axis(),
            &Vector3::new(0.0, 1.0, 0.05),
            p,
        )
        .unwrap();
        for _ in 0..1000 {
            let c = h.cep();
            let mut f = w.force(&c);
            if c.x > 1.0 - 0.01 && c.y > -0.05 && c.y < -0.03 {
                f.x -= 1000.0 * (c.x - (1.0 - 0.01));
            }
            let push = -f.x;
            if push > 0.0 && h.phase() == &HookPhase::Slide {
                f.y -= 0.75 * push;
            }
            h.tick(&f, 0.1);
            if matches!(h.phase(), HookPhase::Hooked | HookPhase::Failed(_)) {
                break;
            }
        }
        assert_eq!(*h.phase(), HookPhase::Hooked);
        assert!(h.slid_m() < 0.06, "the bulge stopped it: slid {}", h.slid_m());
    }

    #[test]
    fn a_hard_hit_gives_up_and_bad_inputs_are_refused() {
        let (mut h, _) = start(Some(0.0));
        h.tick(&Vector3::new(40.0, 0.0, 0.0), 0.1);
        assert!(matches!(h.phase(), HookPhase::Failed(r) if r.contains("> 30 N")));
        let n = -Vector3::x_axis();
        let p = Point3::new(1.0, 0.0, 0.9);
        let e = Hooking::new(&p, &p, &n, &Vector3::new(1.0, 0.0, 0.0), HookingParams::default()).unwrap_err();
        assert!(e.to_string().contains("into the surface"), "{e}");
        assert!(
            Hooking::new(&Point3::new(f64::NAN, 0.0, 0.0), &p, &n, &Vector3::y(), HookingParams::default()).is_err()
        );
    }
}
