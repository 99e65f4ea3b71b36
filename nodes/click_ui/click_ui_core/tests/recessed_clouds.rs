//! The surface fit and the snap onto a recessed handle's lip on two laser sweeps recorded from
//! the simulator (`tests/data/`: generated drawers of the held-out set, each a recessed handle
//! hooked UP). Both once ended in "no handle felt after 20 cm along the surface": on one the
//! plane fit took the front and the pocket 4 cm behind it in and lay 1.5 cm behind the front,
//! where the front's own noise read as a bar (`snap_to_handle`), the handle 44 mm off; on the
//! other the gap past the drawer front's top edge, 5-8 cm beyond the clicked lip, was taken for
//! the slot, the handle 9 cm too high.

use click_ui_core::{fit_plane_around, snap, RecessParams, SnapParams, Snapped};
use nalgebra::{Point3, Vector3};

struct Sweep {
    picked: Point3<f64>,
    grasp: Point3<f64>,
    finger: Vector3<f64>,
    cloud: Vec<Point3<f32>>,
}

fn load(name: &str) -> Sweep {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let (mut picked, mut grasp, mut finger, mut cloud) = (None, None, None, Vec::new());
    for line in text.lines().filter(|l| !l.starts_with('#') && !l.is_empty()) {
        let mut words = line.split_whitespace().peekable();
        let key = words.next_if(|w| w.parse::<f64>().is_err());
        let v: Vec<f64> = words.map(|w| w.parse().unwrap()).collect();
        assert_eq!(v.len(), 3, "{path}: {line}");
        match key {
            Some("picked") => picked = Some(Point3::new(v[0], v[1], v[2])),
            Some("grasp") => grasp = Some(Point3::new(v[0], v[1], v[2])),
            Some("finger") => finger = Some(Vector3::new(v[0], v[1], v[2])),
            Some(k) => panic!("{path}: unknown line {k}"),
            None => cloud.push(Point3::new(v[0], v[1], v[2]).cast::<f32>()),
        }
    }
    Sweep { picked: picked.unwrap(), grasp: grasp.unwrap(), finger: finger.unwrap(), cloud }
}

/// The evaluation's perception: the plane in the ring 6-20 cm around the pick, then the snap.
fn handle(s: &Sweep) -> (f64, Option<Snapped>) {
    let plane = fit_plane_around(&s.cloud, &s.picked, 0.06, 0.20, &Point3::origin()).unwrap();
    // The grasp point is the middle of the 18 mm lip: 9 mm behind the front.
    let grasp_depth_m = (s.grasp - plane.centroid).dot(&plane.normal);
    let snapped =
        snap(&s.cloud, &s.picked, &plane, &s.finger, Some(&SnapParams::default()), Some(&RecessParams::default()));
    (grasp_depth_m, snapped)
}

#[test]
fn a_pocket_as_full_as_the_front_behind_it_leaves_the_plane_on_the_front() {
    let s = load("gen_2_088_target_3.txt");
    let (grasp_depth_m, snapped) = handle(&s);
    assert!((-0.015..=-0.004).contains(&grasp_depth_m), "the grasp {grasp_depth_m} m off the plane");
    let Some(Snapped::Lip(p)) = snapped else { panic!("not snapped onto the lip: {snapped:?}") };
    assert!((p - s.grasp).norm() < 0.02, "{p} vs {}", s.grasp);
}

#[test]
fn a_gap_past_the_fronts_edge_beyond_the_clicked_lip_is_not_the_slot() {
    let s = load("gen_2_021_target_1.txt");
    let (_, snapped) = handle(&s);
    let Some(Snapped::Lip(p)) = snapped else { panic!("not snapped onto the lip: {snapped:?}") };
    assert!((p - s.grasp).norm() < 0.025, "{p} vs {}", s.grasp);
}
