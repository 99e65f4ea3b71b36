//! `click_ui_core`: the click-to-3D pick of the handle interface (A. Jain and C. C. Kemp,
//! "Pulling Open Doors and Drawers: Coordinating an Omni-directional Base and a Compliant Arm
//! with Equilibrium Point Control", ICRA 2010, sec. II-A: "the user clicks on a location in an
//! image from the robot's camera ... the 3D location is the point in the tilting laser's point
//! cloud closest to the ray through that pixel") and the surface normal the approach aligns the
//! base with (sec. III: "aligned parallel to the surface", its normal from a plane fit to the
//! cloud around the handle).
//!
//! Pure: a pixel, the camera's intrinsics, the camera's pose in the cloud's frame and the cloud
//! in, a point (or why there is none) out. No ROS, no clock.
//!
//! # Frames and units
//! The camera's optical frame is REP-103's: z forward (the optical axis), x right, y down; pixel
//! (u, v) has its centre at whole numbers (OpenCV's convention, as sensor_msgs/CameraInfo's K).
//! The cloud and the answer are in the cloud's frame (`base_link` for the mock laser). Metres.
//!
//! # The pick ([`pick`])
//! 1. The ray through (u, v): `d = normalize(((u - cx) / fx, (v - cy) / fy, 1))` in the optical
//!    frame, rotated into the cloud's frame; its origin is the camera centre.
//! 2. Candidates: points in front of the camera (along-ray distance > `min_range_m`, and at
//!    most `max_range_m`: a click on the far floor or a wall beyond is not a handle) whose
//!    perpendicular distance to the ray is within `max_ray_distance_m` plus
//!    `ray_distance_per_m` x their range (a cone: the cloud's spacing grows with range).
//! 3. The answer, by [`PickMethod`]:
//!    - [`PickMethod::Nearest`], the paper's: the candidate closest to the ray. With the laser's
//!      10 mm range noise this point is off the surface by that noise, and at a handle's edge
//!      it may be a wall point behind it.
//!    - [`PickMethod::RayMedian`] (ours, the default): the `k_nearest` candidates closest to the
//!      ray among those on the first surface the ray meets (the points the pixel sees), and the
//!      point *on the ray* at the median of their along-ray distances: the noise is averaged, an
//!      occasional point of the surface behind is outvoted, and the answer lies on the ray the
//!      user clicked. The first surface (ours): the nearest run of `min_surface_points`
//!      candidates spanning at most `surface_depth_m` along the ray, and the candidates within
//!      `surface_depth_m` of that run's middle point. The laser sees from elsewhere than the camera: it also sees the panel behind a
//!      bar along the camera's ray, and with all candidates voting, a click near a bar's edge
//!      went to the panel 4.5 cm behind it, 6 cm below the bar on a ray from above (generated
//!      doors, 9-10 cm of handle error). `tests/click_to_3d.rs` of `composition` measures both
//!      methods on the ten mechanisms.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]
#![warn(missing_docs)]

pub mod tf_tree;

use nalgebra::{Isometry3, Matrix3, Point3, SymmetricEigen, Unit, Vector3};

pub use tf_tree::{Lookup, TfError, TransformTree};

/// Pinhole intrinsics (px), as sensor_msgs/CameraInfo's K without distortion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Focal length along x (px).
    pub fx_px: f64,
    /// Focal length along y (px).
    pub fy_px: f64,
    /// Principal point x (px).
    pub cx_px: f64,
    /// Principal point y (px).
    pub cy_px: f64,
}

impl Intrinsics {
    /// The unit ray through pixel (u, v) in the optical frame.
    pub fn ray(&self, u_px: f64, v_px: f64) -> Unit<Vector3<f64>> {
        Unit::new_normalize(Vector3::new((u_px - self.cx_px) / self.fx_px, (v_px - self.cy_px) / self.fy_px, 1.0))
    }

    /// The pixel a point of the optical frame projects to, if it lies in front of the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        (p.z > 1e-9).then(|| (self.cx_px + self.fx_px * p.x / p.z, self.cy_px + self.fy_px * p.y / p.z))
    }

    fn check(&self) -> Result<(), PickError> {
        let ok = [self.fx_px, self.fy_px, self.cx_px, self.cy_px].iter().all(|v| v.is_finite())
            && self.fx_px > 0.0
            && self.fy_px > 0.0
            && self.width_px > 0
            && self.height_px > 0;
        if ok {
            Ok(())
        } else {
            Err(PickError::BadIntrinsics { reason: format!("{self:?}") })
        }
    }
}

/// How the pick searches (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PickParams {
    /// Perpendicular distance from the ray within which a point is a candidate, at range 0 (m).
    pub max_ray_distance_m: f64,
    /// ... growing by this much per metre of range (m/m).
    pub ray_distance_per_m: f64,
    /// Points nearer the camera than this are ignored (m).
    pub min_range_m: f64,
    /// Points farther along the ray than this are ignored (m): the handle to open lies within
    /// a few metres; with the camera pitched 0.45 rad down even the image's top row sees the
    /// floor, 20-30 m away, where the laser still returns points. Default 5.
    pub max_range_m: f64,
    /// How the answer is formed from the candidates.
    pub method: PickMethod,
    /// [`PickMethod::RayMedian`]: how many of the candidates closest to the ray vote.
    pub k_nearest: usize,
    /// [`PickMethod::RayMedian`]: the first surface along the ray: a run of candidates spanning
    /// at most this much, and the candidates within this much of its middle (m). Default 0.03:
    /// 3 sigma of the mock laser's range noise, less than a bar's 4.5 cm standoff.
    pub surface_depth_m: f64,
    /// [`PickMethod::RayMedian`]: ... and has at least this many candidates (fewer anywhere:
    /// all candidates vote). Default 3: a lone noisy point in front is not a surface.
    pub min_surface_points: usize,
}

/// How [`pick`] forms its answer (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PickMethod {
    /// The cloud point closest to the ray (the paper, sec. II-A).
    Nearest,
    /// The point on the ray at the median range of the `k_nearest` points closest to it.
    RayMedian,
}

impl Default for PickParams {
    fn default() -> Self {
        // The mock laser's sweep puts ~7.5 mm between scan lines at 1 m and 4.4 mm between
        // beams: 1 cm + 1 cm per metre finds several points on a 16 mm bar at 1-2 m.
        Self {
            max_ray_distance_m: 0.01,
            ray_distance_per_m: 0.01,
            min_range_m: 0.2,
            max_range_m: 5.0,
            method: PickMethod::RayMedian,
            k_nearest: 5,
            surface_depth_m: 0.03,
            min_surface_points: 3,
        }
    }
}

/// The picked point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pick {
    /// The point, in the cloud's frame (m).
    pub point: Point3<f64>,
    /// Its distance from the camera centre (m).
    pub range_m: f64,
    /// Perpendicular distance from the pixel's ray of the point used ([`PickMethod::Nearest`])
    /// or of the median voter ([`PickMethod::RayMedian`]) (m).
    pub ray_distance_m: f64,
    /// Candidates that formed the answer (1 for [`PickMethod::Nearest`]).
    pub support: usize,
}

/// Why a pixel gives no point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PickError {
    /// The pixel is outside the image or not finite.
    #[error("pixel ({u_px}, {v_px}) is outside the {width_px} x {height_px} image")]
    PixelOutside {
        /// u (px).
        u_px: f64,
        /// v (px).
        v_px: f64,
        /// Image width.
        width_px: u32,
        /// Image height.
        height_px: u32,
    },
    /// The intrinsics cannot form a ray.
    #[error("camera intrinsics unusable: {reason}")]
    BadIntrinsics {
        /// What is wrong.
        reason: String,
    },
    /// The cloud has no point in front of the camera near the ray.
    #[error("no cloud point within {max_distance_m:.3} m of the ray (of {points} points, the nearest is {nearest_m:.3} m from it)")]
    NoPointNearRay {
        /// The search radius at the nearest point's range (m).
        max_distance_m: f64,
        /// The nearest point's perpendicular distance (m); infinite without points in front.
        nearest_m: f64,
        /// Points searched.
        points: usize,
    },
}

/// The point of `cloud` the pixel (u, v) shows (module docs): `cloud_from_optical` is the
/// camera's optical frame in the cloud's frame.
pub fn pick(
    u_px: f64,
    v_px: f64,
    intrinsics: &Intrinsics,
    cloud_from_optical: &Isometry3<f64>,
    cloud: &[Point3<f32>],
    params: &PickParams,
) -> Result<Pick, PickError> {
    intrinsics.check()?;
    let (w, h) = (intrinsics.width_px as f64, intrinsics.height_px as f64);
    if !(u_px.is_finite() && v_px.is_finite() && (-0.5..w - 0.5).contains(&u_px) && (-0.5..h - 0.5).contains(&v_px)) {
        return Err(PickError::PixelOutside {
            u_px,
            v_px,
            width_px: intrinsics.width_px,
            height_px: intrinsics.height_px,
        });
    }
    let origin = Point3::from(cloud_from_optical.translation.vector);
    let dir = cloud_from_optical.rotation * intrinsics.ray(u_px, v_px);
    let mut candidates: Vec<(f64, f64, Point3<f64>)> = Vec::new(); // (along, perpendicular, point)
    let mut nearest = (f64::INFINITY, 0.0);
    for p in cloud {
        let p = p.cast::<f64>();
        let op = p - origin;
        let along = op.dot(&dir);
        if along <= params.min_range_m || along > params.max_range_m {
            continue;
        }
        let perp = (op - dir.as_ref() * along).norm();
        let limit = params.max_ray_distance_m + params.ray_distance_per_m * along;
        if perp < nearest.0 {
            nearest = (perp, limit);
        }
        if perp <= limit {
            candidates.push((along, perp, p));
        }
    }
    if candidates.is_empty() {
        return Err(PickError::NoPointNearRay { max_distance_m: nearest.1, nearest_m: nearest.0, points: cloud.len() });
    }
    candidates.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (point, perp, support) = match params.method {
        PickMethod::Nearest => (candidates[0].2, candidates[0].1, 1),
        PickMethod::RayMedian => {
            // The first surface along the ray (module docs): what the camera's pixel sees.
            let mut along: Vec<f64> = candidates.iter().map(|c| c.0).collect();
            along.sort_by(f64::total_cmp);
            let depth = params.surface_depth_m;
            if let Some(at) = along
                .windows(params.min_surface_points.max(1))
                .find(|w| w[w.len() - 1] - w[0] <= depth)
                .map(|w| w[w.len() / 2])
            {
                candidates.retain(|c| (c.0 - at).abs() <= depth);
            }
            let voters = &candidates[..params.k_nearest.max(1).min(candidates.len())];
            let mut along: Vec<f64> = voters.iter().map(|c| c.0).collect();
            along.sort_by(f64::total_cmp);
            let median = if along.len() % 2 == 1 {
                along[along.len() / 2]
            } else {
                0.5 * (along[along.len() / 2 - 1] + along[along.len() / 2])
            };
            (origin + dir.as_ref() * median, voters[voters.len() / 2].1, voters.len())
        }
    };
    Ok(Pick { point, range_m: (point - origin).norm(), ray_distance_m: perp, support })
}

/// A plane fitted to points: its centroid, unit normal, and the RMS distance of the points used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Centroid of the points used (m).
    pub centroid: Point3<f64>,
    /// Unit normal, oriented towards `towards` of [`fit_plane_around`].
    pub normal: Unit<Vector3<f64>>,
    /// RMS distance of the points from the plane (m).
    pub rms_m: f64,
    /// Points used (after the trimming).
    pub points: usize,
}

/// Why no plane.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlaneError {
    /// Too few points in the annulus.
    #[error("{found} cloud points between {inner_m} m and {outer_m} m of the handle; a plane needs {needed}")]
    TooFewPoints {
        /// Points found.
        found: usize,
        /// Needed.
        needed: usize,
        /// Inner radius (m).
        inner_m: f64,
        /// Outer radius (m).
        outer_m: f64,
    },
}

/// The surface around a handle (sec. III: the approach aligns the base parallel to it): a
/// least-squares plane (the eigenvector of the smallest eigenvalue of the points' scatter) through
/// the cloud's points between `inner_m` and `outer_m` of `handle`: the largest plane among them
/// (RANSAC, 1.5 cm band, fixed seed), then least squares refitted up to six times on the points
/// within 3 robust sigmas (MAD; at least 1 cm) of the last fit (the bar and its posts
/// stand off the surface, a recess's pocket lies behind it),
/// with the normal oriented towards `towards` (the robot); last, moved onto the front when a
/// second layer as full as it lies in front ([`frontmost_layer`]: a pocket behind the front).
pub fn fit_plane_around(
    cloud: &[Point3<f32>],
    handle: &Point3<f64>,
    inner_m: f64,
    outer_m: f64,
    towards: &Point3<f64>,
) -> Result<Plane, PlaneError> {
    let near: Vec<Point3<f64>> = cloud
        .iter()
        .map(|p| p.cast::<f64>())
        .filter(|p| {
            let d = (p - handle).norm();
            d >= inner_m && d <= outer_m
        })
        .collect();
    if near.len() < PLANE_MIN_POINTS {
        return Err(PlaneError::TooFewPoints { found: near.len(), needed: PLANE_MIN_POINTS, inner_m, outer_m });
    }
    // The largest plane in the ring first (RANSAC, seeded: the same cloud gives the same plane):
    // around a small drawer front or a recess the front may be only half the ring's points, the
    // rest a pocket 4 cm behind, a carcass's edges, what shows past a panel; a least-squares
    // start then lay between them (14 deg off on a drawer with a recess).
    let mut used = largest_plane_inliers(&near, RANSAC_TOLERANCE_M)
        .filter(|v| v.len() >= PLANE_MIN_POINTS)
        .unwrap_or(near.clone());
    // Then least squares and up to six refits on the ring's points within 3 robust sigmas (at
    // least 1 cm) of the last plane, sigma = 1.4826 x the median distance of the points it was
    // fitted to (MAD). The bar and its posts stand 3-5 cm off the surface, a recess's pocket
    // lies 4 cm behind it: with a pocket in the ring a 3-RMS trim (2 cm RMS) kept the pocket in
    // the fit and the plane 1 cm behind the front.
    let mut plane = least_squares_plane(&used, towards);
    for _ in 0..6 {
        let mut dist: Vec<f64> = used.iter().map(|p| (p - plane.centroid).dot(&plane.normal).abs()).collect();
        dist.sort_by(f64::total_cmp);
        let keep = (3.0 * 1.4826 * dist[dist.len() / 2]).max(0.01);
        let inliers: Vec<Point3<f64>> =
            near.iter().copied().filter(|p| (p - plane.centroid).dot(&plane.normal).abs() <= keep).collect();
        if inliers.len() < PLANE_MIN_POINTS || inliers.len() == used.len() {
            break;
        }
        used = inliers;
        plane = least_squares_plane(&used, towards);
    }
    Ok(frontmost_layer(&near, plane, towards))
}

/// Half-width of a layer in [`frontmost_layer`] (m): 1.2 x the mock laser's 10 mm range noise.
const LAYER_HALF_WIDTH_M: f64 = 0.012;

/// The surface is the front (ours): a recess's pocket, or what shows through a gap beside a
/// drawer's front, can hold as many of the ring's points as the front itself, 3-5 cm behind it
/// and parallel to it; the trimmed fit then takes both layers in and lies between them (1.5-2 cm
/// behind the front of two generated recessed fronts, where `snap_to_handle` read the front's
/// noise as a bar). So the points' distances from `plane` are counted in a sliding window
/// (+-`LAYER_HALF_WIDTH_M`, 2.5 mm steps) and, when the frontmost local peak holding at least
/// half as many points as the fullest lies more than 7.5 mm in front of `plane`, the plane is
/// refitted to the points within `RANSAC_TOLERANCE_M` of that layer. Otherwise `plane` is kept.
fn frontmost_layer(near: &[Point3<f64>], plane: Plane, towards: &Point3<f64>) -> Plane {
    const STEP_M: f64 = 0.0025;
    const SPAN_STEPS: i32 = 24; // +-6 cm
    let h: Vec<f64> = near.iter().map(|p| (p - plane.centroid).dot(&plane.normal)).collect();
    let count = |o: f64| h.iter().filter(|&&v| (v - o).abs() <= LAYER_HALF_WIDTH_M).count();
    let counts: Vec<(f64, usize)> =
        (-SPAN_STEPS..=SPAN_STEPS).map(|i| (i as f64 * STEP_M, count(i as f64 * STEP_M))).collect();
    let fullest = counts.iter().map(|c| c.1).max().unwrap_or(0);
    let front = counts
        .windows(3)
        .filter(|w| w[1].1 >= w[0].1 && w[1].1 > w[2].1 && 2 * w[1].1 >= fullest)
        .map(|w| w[1].0)
        .fold(f64::NEG_INFINITY, f64::max);
    if front <= 3.0 * STEP_M {
        return plane;
    }
    let layer: Vec<Point3<f64>> =
        near.iter().zip(&h).filter(|(_, &v)| (v - front).abs() <= RANSAC_TOLERANCE_M).map(|(p, _)| *p).collect();
    if layer.len() < PLANE_MIN_POINTS {
        return plane;
    }
    least_squares_plane(&layer, towards)
}

/// Fewest points a plane is fitted to: the ring, RANSAC's inliers, a refit, a layer.
const PLANE_MIN_POINTS: usize = 20;
/// RANSAC's inlier band (m): 1.5 x the mock laser's 10 mm range noise.
const RANSAC_TOLERANCE_M: f64 = 0.015;
/// RANSAC's tries: with half the points on the plane, 1 - (1 - 0.5^3)^256 of finding it.
const RANSAC_TRIES: usize = 256;

/// The points within `tol` of the plane through three of `points` that has the most of them
/// (fixed seed), or `None` for fewer than three points or no plane spanned.
fn largest_plane_inliers(points: &[Point3<f64>], tol: f64) -> Option<Vec<Point3<f64>>> {
    use rand::{Rng, SeedableRng};
    if points.len() < 3 {
        return None;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0070_6c61_6e65);
    let mut best: Option<(usize, Point3<f64>, Vector3<f64>)> = None;
    for _ in 0..RANSAC_TRIES {
        let [a, b, c] = [(); 3].map(|_| points[rng.random_range(0..points.len())]);
        let cross = (b - a).cross(&(c - a));
        // Spread triples only: |cross| = twice the triangle's area, here >= 2 (2 cm)^2.
        if cross.norm() < 8e-4 {
            continue;
        }
        let n = cross.normalize();
        let count = points.iter().filter(|p| (*p - a).dot(&n).abs() <= tol).count();
        if best.as_ref().is_none_or(|(k, _, _)| count > *k) {
            best = Some((count, a, n));
        }
    }
    let (_, a, n) = best?;
    Some(points.iter().copied().filter(|p| (p - a).dot(&n).abs() <= tol).collect())
}

fn least_squares_plane(points: &[Point3<f64>], towards: &Point3<f64>) -> Plane {
    let n = points.len() as f64;
    let centroid = Point3::from(points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n);
    let scatter: Matrix3<f64> = points.iter().map(|p| (p - centroid) * (p - centroid).transpose()).sum();
    let eig = SymmetricEigen::new(scatter);
    let (i, _) =
        eig.eigenvalues.iter().enumerate().fold((0, f64::INFINITY), |m, (i, &v)| if v < m.1 { (i, v) } else { m });
    let mut normal = eig.eigenvectors.column(i).into_owned();
    if normal.dot(&(towards - centroid)) < 0.0 {
        normal = -normal;
    }
    let normal = Unit::new_normalize(normal);
    let rms_m = (points.iter().map(|p| (p - centroid).dot(&normal).powi(2)).sum::<f64>() / n).sqrt();
    Plane { centroid, normal, rms_m, points: points.len() }
}

/// Settings of [`snap_to_handle`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnapParams {
    /// Points within this distance of the pick, measured along the surface, are searched (m).
    /// Default 0.04: a click off a 2 cm bar by up to 3 cm still finds it.
    pub radius_m: f64,
    /// A handle point stands at least this far out from the surface (m). Default 0.025: 2.5
    /// sigma of the mock laser's 10 mm range noise (a bar's front stands 3.5-5.5 cm out).
    pub min_height_m: f64,
    /// ... and at most this far (m). Default 0.10.
    pub max_height_m: f64,
    /// Fewer handle points than this: no handle there (the pick stays). Default 4.
    pub min_points: usize,
}

impl Default for SnapParams {
    fn default() -> Self {
        Self { radius_m: 0.04, min_height_m: 0.025, max_height_m: 0.10, min_points: 4 }
    }
}

/// A pick moved onto the handle it was meant for (ours; the paper takes the point at the ray):
/// a click that misses a thin bar by a pixel or two lands on the surface behind it, 4-5 cm
/// deep and centimetres off along the surface, and the hooking then starts beside the wrong
/// spot. Handles stand out from the surface, so: the cloud points within `radius_m` of the pick
/// along the surface and between `min_height_m` and `max_height_m` out from `plane` (towards its
/// normal) are the handle's; with at least `min_points` of them, and more of them than points as
/// far behind the surface (range noise is symmetric; a recess's pocket lies behind: see
/// [`snap_to_recess`]), the answer is their component-wise median, else `None` (no handle near
/// the pick: keep it).
pub fn snap_to_handle(
    cloud: &[Point3<f32>],
    picked: &Point3<f64>,
    plane: &Plane,
    params: &SnapParams,
) -> Option<Point3<f64>> {
    let n = plane.normal.as_ref();
    let mut behind = 0;
    let handle: Vec<Point3<f64>> = cloud
        .iter()
        .map(|p| p.cast::<f64>())
        .filter(|p| {
            let h = (p - plane.centroid).dot(n);
            let d = p - picked;
            let along = d - n * d.dot(n);
            if along.norm() > params.radius_m {
                return false;
            }
            behind += usize::from((params.min_height_m..=params.max_height_m).contains(&-h));
            (params.min_height_m..=params.max_height_m).contains(&h)
        })
        .collect();
    // The laser's noise puts as many points behind the surface as in front of it; a recess puts
    // more behind: a bar is more points in front than behind.
    if handle.len() < params.min_points.max(1) || handle.len() <= behind {
        return None;
    }
    let median = |i: usize| {
        let mut v: Vec<f64> = handle.iter().map(|p| p[i]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Some(Point3::new(median(0), median(1), median(2)))
}

/// The constants of [`snap_to_recess`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecessParams {
    /// Points within this distance of the pick along the surface are searched (m). Default
    /// 0.08: a slot up to 12 cm wide picked at either edge.
    pub radius_m: f64,
    /// A pocket point lies at least this far behind the surface (m). Default 0.015: 1.5 sigma
    /// of the laser's range noise (a pocket's back wall lies 4 cm behind).
    pub min_depth_m: f64,
    /// ... and at most this far (m). Default 0.08.
    pub max_depth_m: f64,
    /// Fewer pocket points than this: no recess there. Default 10.
    pub min_points: usize,
    /// The grasp point lies this far beyond the lip's edge along the hook direction (m). Default
    /// 0.01: about the middle of an 18 mm lip (urdf/mechanisms/generate.py).
    pub lip_offset_m: f64,
    /// Pocket points farther than this past the pick along the hook direction are not the
    /// slot's, while others are there (m). Default 0.03: the click aims at the grasp point, 1 cm
    /// past the slot's edge, and the pick lands within ~2 cm of it.
    pub beyond_pick_m: f64,
}

impl Default for RecessParams {
    fn default() -> Self {
        Self {
            radius_m: 0.08,
            min_depth_m: 0.015,
            max_depth_m: 0.08,
            min_points: 10,
            lip_offset_m: 0.01,
            beyond_pick_m: 0.03,
        }
    }
}

/// A pick on a recessed handle moved onto the lip the hook will hold (ours; the paper says only
/// that its hooking works for recessed handles too): a user clicks the dark slot, and the point
/// the laser gives lies inside the pocket, centimetres short of the lip along the hook direction,
/// so the hooking would start over the lip instead of over the slot. The pocket points (between
/// `min_depth_m` and `max_depth_m` behind `plane`, within `radius_m` of the pick along it) give
/// the slot's middle across the hook direction `finger` (the finger's direction, projected on
/// the plane) and their median along it; the lip's edge is where the surface's own points start
/// again beyond that median in the slot's middle strip (the 3rd nearest, against stray points;
/// the pocket's far end when the surface shows none there). The answer lies on the plane,
/// `lip_offset_m` beyond the edge, or `None` without a pocket (fewer than `min_points`).
pub fn snap_to_recess(
    cloud: &[Point3<f32>],
    picked: &Point3<f64>,
    plane: &Plane,
    finger: &Vector3<f64>,
    params: &RecessParams,
) -> Option<Point3<f64>> {
    let n = plane.normal.as_ref();
    // The finger must lie mostly along the surface (as for the hooking's slide).
    let d = Unit::try_new(finger - n * finger.dot(n), 0.5 * finger.norm().max(1e-9))?;
    let e = n.cross(&d);
    let on_plane = picked - n * (picked - plane.centroid).dot(n);
    // (s along the finger, t across, h out of the plane) of every cloud point near the pick.
    let near: Vec<[f64; 3]> = cloud
        .iter()
        .map(|p| {
            let p = p.cast::<f64>();
            let r = p - on_plane;
            [r.dot(&d), r.dot(&e), (p - plane.centroid).dot(n)]
        })
        .filter(|[s, t, _]| (s * s + t * t).sqrt() <= params.radius_m + 0.05)
        .collect();
    let in_pocket = |[s, t, h]: &[f64; 3]| {
        (s * s + t * t).sqrt() <= params.radius_m && (-params.max_depth_m..=-params.min_depth_m).contains(h)
    };
    // The user clicked the lip, at the slot's end along the finger: pocket points more than
    // `beyond_pick_m` past the pick that way are something else (the gap past a drawer front's
    // edge put the "slot" there, 9 cm off), unless they are all there is (a click short of the
    // slot).
    let mut pocket: Vec<&[f64; 3]> = near.iter().filter(|p| in_pocket(p) && p[0] <= params.beyond_pick_m).collect();
    if pocket.len() < params.min_points.max(1) {
        pocket = near.iter().filter(|p| in_pocket(p)).collect();
    }
    if pocket.len() < params.min_points.max(1) {
        return None;
    }
    let quantile = |mut v: Vec<f64>, q: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    };
    let s_mid = quantile(pocket.iter().map(|p| p[0]).collect(), 0.5);
    let (t_lo, t_mid, t_hi) = {
        let t: Vec<f64> = pocket.iter().map(|p| p[1]).collect();
        (quantile(t.clone(), 0.05), quantile(t.clone(), 0.5), quantile(t, 0.95))
    };
    let strip = (0.25 * (t_hi - t_lo)).max(0.005);
    let mut beyond: Vec<f64> = near
        .iter()
        .filter(|[s, t, h]| *s > s_mid && (t - t_mid).abs() <= strip && h.abs() < 0.01)
        .map(|p| p[0])
        .collect();
    beyond.sort_by(f64::total_cmp);
    let edge = match beyond.get(2) {
        Some(&s) => s,
        None => quantile(pocket.iter().map(|p| p[0]).collect(), 0.95),
    };
    Some(on_plane + d.as_ref() * (edge + params.lip_offset_m) + e * t_mid)
}

/// Where [`snap`] moved a handle point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Snapped {
    /// Onto a bar standing out of the surface ([`snap_to_handle`]).
    Bar(Point3<f64>),
    /// Onto a recessed handle's lip ([`snap_to_recess`]).
    Lip(Point3<f64>),
}

impl Snapped {
    /// The moved point.
    pub fn point(&self) -> Point3<f64> {
        match self {
            Self::Bar(p) | Self::Lip(p) => *p,
        }
    }
}

/// A pick moved onto the handle it was meant for: [`snap_to_handle`] (with `bar`), or with no
/// bar there [`snap_to_recess`] (with `recess`, the hook's `finger` direction); `None` keeps it.
pub fn snap(
    cloud: &[Point3<f32>],
    picked: &Point3<f64>,
    plane: &Plane,
    finger: &Vector3<f64>,
    bar: Option<&SnapParams>,
    recess: Option<&RecessParams>,
) -> Option<Snapped> {
    bar.and_then(|p| snap_to_handle(cloud, picked, plane, p))
        .map(Snapped::Bar)
        .or_else(|| recess.and_then(|p| snap_to_recess(cloud, picked, plane, finger, p)).map(Snapped::Lip))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn intrinsics() -> Intrinsics {
        Intrinsics { width_px: 320, height_px: 240, fx_px: 277.0, fy_px: 277.0, cx_px: 159.5, cy_px: 119.5 }
    }

    /// The camera at (0, 0, 1) looking along +x of the cloud frame (z_opt = +x, x_opt = -y, y_opt = -z).
    fn camera() -> Isometry3<f64> {
        let r = Rotation3::from_basis_unchecked(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
        Isometry3::from_parts(Translation3::new(0.0, 0.0, 1.0), UnitQuaternion::from_rotation_matrix(&r))
    }

    /// A wall at x = 1.5 sampled every 5 mm with 1 cm noise along x, and a bar (radius 8 mm,
    /// vertical, at y = 0.1, z 0.9..1.1) 4.5 cm in front of it.
    fn scene(rng: &mut ChaCha8Rng) -> (Vec<Point3<f32>>, Point3<f64>) {
        let mut pts = Vec::new();
        for iy in -100..100 {
            for iz in 0..100 {
                let (y, z) = (iy as f64 * 0.005, 0.75 + iz as f64 * 0.005);
                pts.push(Point3::new(1.5 + 0.01 * (rng.random::<f64>() - 0.5), y, z).cast::<f32>());
            }
        }
        let bar = Point3::new(1.5 - 0.045, 0.1, 1.0);
        for iz in 0..40 {
            for a in [-0.5f64, 0.0, 0.5] {
                let z = 0.9 + iz as f64 * 0.005;
                pts.push(Point3::new(bar.x - 0.008 * a.cos(), bar.y + 0.008 * a.sin(), z).cast::<f32>());
            }
        }
        (pts, bar)
    }

    #[test]
    fn a_click_on_the_bar_picks_the_bar_not_the_wall_behind() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (cloud, bar) = scene(&mut rng);
        let cam = camera();
        let (u, v) = intrinsics().project(&(cam.inverse() * bar)).unwrap();
        let p = pick(u, v, &intrinsics(), &cam, &cloud, &PickParams::default()).unwrap();
        assert!((p.point - bar).norm() < 0.02, "{:?} vs {bar}", p.point);
        assert!(p.point.x < 1.47, "on the bar's front, not the wall: {:?}", p.point);
        assert!(p.support >= 1 && p.ray_distance_m < 0.02);
        // A click beside the bar finds the wall.
        let (u2, v2) = intrinsics().project(&(cam.inverse() * Point3::new(1.5, -0.2, 1.0))).unwrap();
        let w = pick(u2, v2, &intrinsics(), &cam, &cloud, &PickParams::default()).unwrap();
        assert!((w.point.x - 1.5).abs() < 0.01 && (w.point.y + 0.2).abs() < 0.02, "{:?}", w.point);
    }

    #[test]
    fn a_click_at_the_bars_edge_picks_the_first_surface_not_the_wall_the_laser_sees_behind() {
        // The ray passes 4 mm beside the bar's edge: the wall behind, 4.5 cm further along it,
        // has the candidates nearest the ray, the bar the nearest surface within the cone.
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (cloud, bar) = scene(&mut rng);
        let cam = camera();
        let (u, v) = intrinsics().project(&(cam.inverse() * (bar + Vector3::new(0.0, 0.012, 0.0)))).unwrap();
        let first = pick(u, v, &intrinsics(), &cam, &cloud, &PickParams::default()).unwrap();
        assert!(first.point.x < 1.47 && (first.point - bar).norm() < 0.02, "{:?} vs {bar}", first.point);
        // All candidates voting (no run of that many): the wall.
        let all = PickParams { min_surface_points: usize::MAX, ..PickParams::default() };
        let wall = pick(u, v, &intrinsics(), &cam, &cloud, &all).unwrap();
        assert!(wall.point.x > 1.48, "{:?}", wall.point);
    }

    #[test]
    fn the_far_floor_along_the_ray_is_not_a_handle() {
        // A floor point 24 m out on the ray through the top of the image, 20 cm off it: inside
        // the candidates' cone there (1 cm + 1 cm/m), beyond `max_range_m`.
        let cam = camera();
        let far = cam * Point3::from(intrinsics().ray(159.5, 2.0).into_inner() * 24.0) + Vector3::new(0.0, 0.2, 0.0);
        let cloud = vec![far.cast::<f32>()];
        let err = pick(159.5, 2.0, &intrinsics(), &cam, &cloud, &PickParams::default()).unwrap_err();
        assert!(err.to_string().contains("no cloud point"), "{err}");
        let p = PickParams { max_range_m: 30.0, ..PickParams::default() };
        let hit = pick(159.5, 2.0, &intrinsics(), &cam, &cloud, &p).unwrap();
        assert!((hit.point - far).norm() < 0.3, "with a 30 m range it is a candidate: {:?}", hit.point);
    }

    #[test]
    fn a_click_on_empty_space_says_how_far_the_nearest_point_is() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (cloud, _) = scene(&mut rng);
        let err = pick(159.5, 5.0, &intrinsics(), &camera(), &cloud, &PickParams::default()).unwrap_err();
        match err {
            PickError::NoPointNearRay { nearest_m, points, .. } => {
                assert!(nearest_m > 0.02 && points == cloud.len(), "{nearest_m}")
            }
            e => panic!("{e}"),
        }
        assert!(err.to_string().contains("no cloud point"), "{err}");
        let empty = pick(100.0, 100.0, &intrinsics(), &camera(), &[], &PickParams::default()).unwrap_err();
        assert!(matches!(empty, PickError::NoPointNearRay { points: 0, .. }));
    }

    #[test]
    fn bad_pixels_and_intrinsics_are_refused() {
        let cam = camera();
        for (u, v) in [(-1.0, 10.0), (320.0, 10.0), (10.0, 240.0), (f64::NAN, 1.0)] {
            let e = pick(u, v, &intrinsics(), &cam, &[], &PickParams::default()).unwrap_err();
            assert!(matches!(e, PickError::PixelOutside { .. }), "{e}");
        }
        let bad = Intrinsics { fx_px: 0.0, ..intrinsics() };
        assert!(matches!(
            pick(1.0, 1.0, &bad, &cam, &[], &PickParams::default()),
            Err(PickError::BadIntrinsics { .. })
        ));
    }

    #[test]
    fn the_plane_around_the_handle_is_the_wall_with_its_normal_towards_the_robot() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (cloud, bar) = scene(&mut rng);
        let plane = fit_plane_around(&cloud, &bar, 0.06, 0.2, &Point3::origin()).unwrap();
        assert!(plane.normal.x < -0.999, "{:?}", plane.normal);
        assert!((plane.centroid.x - 1.5).abs() < 0.003);
        assert!(plane.rms_m < 0.004, "uniform noise of 1 cm: rms {}", plane.rms_m);
        let e = fit_plane_around(&cloud, &Point3::new(5.0, 5.0, 5.0), 0.06, 0.2, &Point3::origin()).unwrap_err();
        assert!(e.to_string().contains("a plane needs"), "{e}");
    }

    #[test]
    fn a_pick_on_the_wall_below_the_bar_snaps_onto_the_bar() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let (cloud, bar) = scene(&mut rng);
        let plane = fit_plane_around(&cloud, &bar, 0.06, 0.2, &Point3::origin()).unwrap();
        // The ray missed the bar by 2 cm sideways: the pick is on the wall, 4.5 cm behind.
        let missed = Point3::new(1.5, bar.y + 0.02, 1.0);
        let snapped = snap_to_handle(&cloud, &missed, &plane, &SnapParams::default()).unwrap();
        assert!((snapped.y - bar.y).abs() < 0.005, "{snapped:?} vs {bar:?}");
        assert!((snapped.x - (bar.x - 0.008)).abs() < 0.005, "on the bar's front: {snapped:?}");
        assert!((snapped.z - 1.0).abs() < 0.02, "at the click's height: {snapped:?}");
        // Far from any handle the pick stays.
        let wall = Point3::new(1.5, -0.3, 0.85);
        assert_eq!(snap_to_handle(&cloud, &wall, &plane, &SnapParams::default()), None);
    }

    #[test]
    fn the_plane_is_the_front_even_when_most_of_the_ring_lies_behind_it() {
        // A narrow front (x = 1.5, y in [-0.12, 0.12]; ~45 % of the ring's points), a wall 4 cm
        // behind it on its left (a carcass, a pocket) and clutter 10 cm either side of it on its
        // right (what shows past a panel's edge). From a least-squares start the trimmed refits
        // (MAD) alone ended 5 mm behind the front.
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut cloud = Vec::new();
        for iy in -50..50 {
            for iz in -50..50 {
                let (y, z) = (iy as f64 * 0.005, 1.0 + iz as f64 * 0.005);
                let x = match y {
                    y if y.abs() <= 0.12 => 1.5,
                    y if y > 0.0 => 1.54,
                    _ => 1.4 + 0.2 * rng.random::<f64>(),
                };
                cloud.push(Point3::new(x + 0.006 * (rng.random::<f64>() - 0.5) * 2.0, y, z).cast::<f32>());
            }
        }
        let handle = Point3::new(1.5, 0.0, 1.0);
        let plane = fit_plane_around(&cloud, &handle, 0.06, 0.2, &Point3::origin()).unwrap();
        assert!((plane.centroid.x - 1.5).abs() < 0.003, "on the front: {:?}", plane.centroid);
        assert!(plane.normal.x < -0.9995, "the front's normal: {:?}", plane.normal);
        // Deterministic: the same cloud, the same plane.
        assert_eq!(fit_plane_around(&cloud, &handle, 0.06, 0.2, &Point3::origin()).unwrap(), plane);
    }

    #[test]
    fn a_pick_in_a_recess_moves_onto_its_lip() {
        // A wall at x = 1.5 (normal -x towards the robot at the origin) with a slot 10 cm wide
        // along y (the finger's +y: hook LEFT) and 20 cm high, y in [0, 0.10]; the lip's edge at
        // y = 0.10. Behind it a pocket wall 4 cm deep seen through the slot, its part under the
        // lip hidden (y in [0, 0.085]).
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut cloud = Vec::new();
        for iy in 0..120 {
            for iz in 0..60 {
                let (y, z) = (-0.2 + iy as f64 * 0.005, 0.85 + iz as f64 * 0.005);
                let in_slot = (0.0..0.10).contains(&y) && (0.9..1.1).contains(&z);
                let x = if in_slot { 1.54 } else { 1.5 };
                if in_slot && y > 0.085 {
                    continue;
                }
                cloud.push(Point3::new(x + rng.random_range(-0.005..0.005), y, z).cast::<f32>());
            }
        }
        let plane = fit_plane_around(&cloud, &Point3::new(1.5, 0.05, 1.0), 0.06, 0.2, &Point3::origin()).unwrap();
        assert!((plane.centroid.x - 1.5).abs() < 0.005, "the pocket is not the surface: {:?}", plane.centroid);
        let picked = Point3::new(1.54, 0.03, 0.98);
        let lip = snap_to_recess(&cloud, &picked, &plane, &Vector3::y(), &RecessParams::default()).unwrap();
        // (The cloud's 5 mm grid: the first wall point beyond the slot is at 0.100-0.105.)
        assert!((lip.y - 0.11).abs() < 0.008, "10 mm beyond the lip's edge at 0.10: {lip:?}");
        // Across the slot the pick's height stays (the pocket points within 8 cm of it).
        assert!(
            (lip.x - 1.5).abs() < 0.005 && (lip.z - 0.98).abs() < 0.01,
            "on the surface at the pick's height: {lip:?}"
        );
        // A bar handle has no pocket: nothing behind the surface near it.
        let (bar_cloud, bar) = scene(&mut rng);
        let bar_plane = fit_plane_around(&bar_cloud, &bar, 0.06, 0.2, &Point3::origin()).unwrap();
        assert_eq!(snap_to_recess(&bar_cloud, &bar, &bar_plane, &Vector3::z(), &RecessParams::default()), None);
        // A finger along the normal has no direction along the surface.
        assert_eq!(snap_to_recess(&cloud, &picked, &plane, &Vector3::x(), &RecessParams::default()), None);
    }

    #[test]
    fn project_inverts_ray() {
        let k = intrinsics();
        let r = k.ray(12.0, 200.0);
        let (u, v) = k.project(&Point3::from(r.into_inner() * 2.0)).unwrap();
        assert!((u - 12.0).abs() < 1e-9 && (v - 200.0).abs() < 1e-9);
    }
}
