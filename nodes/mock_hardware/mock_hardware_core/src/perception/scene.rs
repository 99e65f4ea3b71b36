//! What the perception sensors see: the URDF `<visual>` geometry of the robot and of the
//! mechanism (URDF semantics: physics uses `<collision>`, sensors `<visual>`), posed at one
//! instant of the simulation, plus the floor (the plane z = 0 of the world, tiled). Rays are cast
//! against it with parry's exact ray-shape tests (boxes, cylinders, spheres, capsules), after a
//! bounding-sphere test per object; a scene holds a few dozen objects, so a linear scan beats a
//! BVH rebuilt every frame.
//!
//! Frames: everything is in the world frame of the simulation (z up, floor at z = 0).

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use rapier3d_f64::parry::query::Ray;
use rapier3d_f64::prelude::SharedShape;

use crate::world::{to_glam, to_na, to_pose, urdf_geometry_shape, urdf_pose};

/// What a surface is, for the sensors' reflectance and for tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SurfaceKind {
    /// The floor plane.
    Floor,
    /// A link of the robot.
    Robot,
    /// A door panel, drawer front or cabinet body.
    Mechanism,
    /// A handle (link name containing `handle`).
    Handle,
}

/// Surface appearance: linear RGB albedo in [0, 1] (the camera) and the kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Diffuse reflectance per channel (linear, 0..1).
    pub albedo: [f64; 3],
    /// What the surface belongs to.
    pub kind: SurfaceKind,
}

/// Albedo of a mechanism link without a `<material>` colour: painted cabinet wood.
pub const PANEL_ALBEDO: [f64; 3] = [0.62, 0.48, 0.33];
/// Albedo of a handle without a `<material>` colour: brushed metal.
pub const HANDLE_ALBEDO: [f64; 3] = [0.72, 0.72, 0.74];
/// Albedo of a robot link without a `<material>` colour.
pub const ROBOT_ALBEDO: [f64; 3] = [0.5, 0.5, 0.5];

/// A ray's first hit.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Distance along the (unit) ray (m).
    pub range_m: f64,
    /// The hit point (world, m).
    pub point: Point3<f64>,
    /// Unit surface normal at the hit, facing the ray's origin.
    pub normal: Unit<Vector3<f64>>,
    /// The surface's appearance (for the floor: its tile or grout albedo at the point).
    pub material: Material,
}

/// One `<visual>` element of a link: shape, pose in the link frame, appearance.
#[derive(Clone)]
struct Visual {
    link: String,
    shape: SharedShape,
    link_from_shape: Isometry3<f64>,
    material: Material,
}

/// The visual geometry of one URDF model (the robot or a mechanism), read once.
#[derive(Clone, Default)]
pub struct VisualModel {
    visuals: Vec<Visual>,
}

impl VisualModel {
    /// The `<visual>` elements of `robot`'s links, except those of `exclude` (a sensor does not
    /// see its own housing). `kind` is the kind of every link but those whose name contains
    /// `handle` ([`SurfaceKind::Handle`]); a visual without a colour gets `default_albedo` (or
    /// [`HANDLE_ALBEDO`] for handles). Meshes are skipped (this project uses none).
    pub fn from_urdf(robot: &urdf_rs::Robot, kind: SurfaceKind, default_albedo: [f64; 3], exclude: &[&str]) -> Self {
        let named: HashMap<&str, [f64; 3]> =
            robot.materials.iter().filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), rgb(c)))).collect();
        let mut visuals = Vec::new();
        for link in robot.links.iter().filter(|l| !exclude.contains(&l.name.as_str())) {
            let is_handle = link.name.contains("handle");
            let kind = if is_handle { SurfaceKind::Handle } else { kind };
            for v in &link.visual {
                let Some((shape, link_from_shape)) = urdf_geometry_shape(&v.geometry, &urdf_pose(&v.origin)) else {
                    continue;
                };
                let albedo = v
                    .material
                    .as_ref()
                    .and_then(|m| m.color.as_ref().map(rgb).or_else(|| named.get(m.name.as_str()).copied()))
                    .unwrap_or(if is_handle { HANDLE_ALBEDO } else { default_albedo });
                visuals.push(Visual {
                    link: link.name.clone(),
                    shape,
                    link_from_shape,
                    material: Material { albedo, kind },
                });
            }
        }
        Self { visuals }
    }

    /// Number of visual elements.
    pub fn len(&self) -> usize {
        self.visuals.len()
    }

    /// True without visual elements.
    pub fn is_empty(&self) -> bool {
        self.visuals.is_empty()
    }

    /// Adds every visual to `scene` at the link poses `world_from_link` gives (links it does
    /// not know are left out).
    pub fn pose_into(&self, scene: &mut Scene, mut world_from_link: impl FnMut(&str) -> Option<Isometry3<f64>>) {
        let mut cache: HashMap<&str, Option<Isometry3<f64>>> = HashMap::new();
        for v in &self.visuals {
            let pose = *cache.entry(v.link.as_str()).or_insert_with(|| world_from_link(&v.link));
            if let Some(world_from_link) = pose {
                scene.push(v.shape.clone(), world_from_link * v.link_from_shape, v.material);
            }
        }
    }
}

fn rgb(c: &urdf_rs::Color) -> [f64; 3] {
    [c.rgba.0[0], c.rgba.0[1], c.rgba.0[2]].map(|x| x.clamp(0.0, 1.0))
}

/// The floor's look from a few metres: square tiles with grout lines, each tile's albedo varied
/// by a hash of its index (no texture lookup: the floor camera's fine texture is not resolved at
/// this distance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorPattern {
    /// Tile pitch (m).
    pub tile_m: f64,
    /// Grout width (m).
    pub grout_m: f64,
    /// Mean tile albedo (linear RGB).
    pub tile_albedo: [f64; 3],
    /// Tile-to-tile albedo variation (fraction, uniform +-).
    pub tile_variation: f64,
    /// Grout albedo.
    pub grout_albedo: [f64; 3],
}

impl Default for FloorPattern {
    fn default() -> Self {
        Self {
            tile_m: 0.30,
            grout_m: 0.004,
            tile_albedo: [0.55, 0.53, 0.50],
            tile_variation: 0.08,
            grout_albedo: [0.30, 0.29, 0.28],
        }
    }
}

impl FloorPattern {
    /// Albedo at the floor point (x, y) (m, world).
    pub fn albedo_at(&self, x_m: f64, y_m: f64) -> [f64; 3] {
        let (u, v) = (x_m / self.tile_m, y_m / self.tile_m);
        let (fu, fv) = (u - u.floor(), v - v.floor());
        let g = self.grout_m / self.tile_m / 2.0;
        if fu < g || fu > 1.0 - g || fv < g || fv > 1.0 - g {
            return self.grout_albedo;
        }
        let h = hash2(u.floor() as i64, v.floor() as i64);
        let s = 1.0 + self.tile_variation * (2.0 * h - 1.0);
        self.tile_albedo.map(|a| (a * s).clamp(0.0, 1.0))
    }
}

/// A value in [0, 1) from two integers (SplitMix64 of their combination).
fn hash2(a: i64, b: i64) -> f64 {
    let mut z = (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// One posed shape.
#[derive(Clone)]
struct Object {
    shape: SharedShape,
    pose: rapier3d_f64::prelude::Pose,
    centre: Vector3<f64>,
    radius_m: f64,
    material: Material,
}

/// The posed shapes and the floor at one instant.
#[derive(Clone, Default)]
pub struct Scene {
    objects: Vec<Object>,
    floor: Option<FloorPattern>,
}

impl Scene {
    /// An empty scene with (or without) the floor plane z = 0.
    pub fn new(floor: Option<FloorPattern>) -> Self {
        Self { objects: Vec::new(), floor }
    }

    /// Adds `shape` at `world_from_shape`.
    pub fn push(&mut self, shape: SharedShape, world_from_shape: Isometry3<f64>, material: Material) {
        let pose = to_pose(&world_from_shape);
        let sphere = shape.compute_bounding_sphere(&pose);
        self.objects.push(Object { shape, pose, centre: to_na(sphere.center), radius_m: sphere.radius, material });
    }

    /// Number of objects (the floor not counted).
    pub fn len(&self) -> usize {
        self.objects.len()
    }

    /// True without objects.
    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }

    /// The first surface along the ray from `origin` in direction `dir` within `max_range_m`.
    /// A ray starting inside a shape hits it at range 0.
    pub fn cast(&self, origin: &Point3<f64>, dir: &Unit<Vector3<f64>>, max_range_m: f64) -> Option<Hit> {
        let mut best = max_range_m;
        let mut hit: Option<(f64, Vector3<f64>, Material)> = None;
        if let Some(floor) = &self.floor {
            if dir.z < -1e-12 && origin.z > 0.0 {
                let t = -origin.z / dir.z;
                if t < best {
                    let p = origin + dir.as_ref() * t;
                    best = t;
                    let albedo = floor.albedo_at(p.x, p.y);
                    hit = Some((t, Vector3::z(), Material { albedo, kind: SurfaceKind::Floor }));
                }
            }
        }
        let ray = Ray::new(to_glam(&origin.coords), to_glam(dir.as_ref()));
        for o in &self.objects {
            // Bounding sphere: skip when the ray passes it or it lies beyond the best hit.
            let oc = o.centre - origin.coords;
            let along = oc.dot(dir);
            if along + o.radius_m < 0.0 || along - o.radius_m > best {
                continue;
            }
            if oc.norm_squared() - along * along > o.radius_m * o.radius_m {
                continue;
            }
            if let Some(i) = o.shape.cast_ray_and_get_normal(&o.pose, &ray, best, true) {
                if i.time_of_impact < best {
                    best = i.time_of_impact;
                    hit = Some((i.time_of_impact, to_na(i.normal), o.material));
                }
            }
        }
        hit.map(|(t, n, material)| {
            let n = if n.dot(dir) > 0.0 { -n } else { n };
            let normal = Unit::try_new(n, 1e-12).unwrap_or(-*dir);
            Hit { range_m: t, point: origin + dir.as_ref() * t, normal, material }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(kind: SurfaceKind) -> Material {
        Material { albedo: [0.5; 3], kind }
    }

    #[test]
    fn a_ray_hits_the_nearest_box_face_with_its_normal() {
        let mut s = Scene::new(None);
        s.push(SharedShape::cuboid(0.1, 0.5, 0.5), Isometry3::translation(2.0, 0.0, 1.0), grey(SurfaceKind::Mechanism));
        s.push(SharedShape::cuboid(0.1, 0.5, 0.5), Isometry3::translation(3.0, 0.0, 1.0), grey(SurfaceKind::Robot));
        let hit = s.cast(&Point3::new(0.0, 0.0, 1.0), &Vector3::x_axis(), 10.0).unwrap();
        assert!((hit.range_m - 1.9).abs() < 1e-9, "{}", hit.range_m);
        assert_eq!(hit.material.kind, SurfaceKind::Mechanism);
        assert!((hit.normal.x + 1.0).abs() < 1e-9, "normal faces the ray: {:?}", hit.normal);
    }

    #[test]
    fn the_floor_is_hit_below_and_never_above() {
        let s = Scene::new(Some(FloorPattern::default()));
        let down = Unit::new_normalize(Vector3::new(1.0, 0.0, -1.0));
        let hit = s.cast(&Point3::new(0.0, 0.0, 1.0), &down, 10.0).unwrap();
        assert!((hit.range_m - 2f64.sqrt()).abs() < 1e-9);
        assert!((hit.point.z).abs() < 1e-12 && (hit.point.x - 1.0).abs() < 1e-9);
        assert_eq!(hit.material.kind, SurfaceKind::Floor);
        let up = Unit::new_normalize(Vector3::new(1.0, 0.0, 0.1));
        assert!(s.cast(&Point3::new(0.0, 0.0, 1.0), &up, 10.0).is_none());
        assert!(s.cast(&Point3::new(0.0, 0.0, 1.0), &down, 1.0).is_none(), "beyond the max range");
    }

    #[test]
    fn floor_tiles_vary_and_grout_is_darker() {
        let f = FloorPattern::default();
        let grout = f.albedo_at(0.3, 0.15);
        assert_eq!(grout, f.grout_albedo);
        let a = f.albedo_at(0.15, 0.15);
        let b = f.albedo_at(0.45, 0.15);
        assert!(a[0] > grout[0] && b[0] > grout[0]);
        assert_ne!(a, b, "neighbouring tiles differ");
    }

    #[test]
    fn the_robot_urdf_gives_coloured_visuals_without_the_sensor_housings() {
        let robot = urdf_rs::read_from_string(robot_model::EPC_ROBOT_URDF).unwrap();
        let all = VisualModel::from_urdf(&robot, SurfaceKind::Robot, ROBOT_ALBEDO, &[]);
        let seen =
            VisualModel::from_urdf(&robot, SurfaceKind::Robot, ROBOT_ALBEDO, &["laser_link", "front_camera_link"]);
        assert!(seen.len() >= 10, "{} visuals", seen.len());
        assert_eq!(all.len(), seen.len() + 2);
        let mut scene = Scene::new(None);
        seen.pose_into(&mut scene, |_| Some(Isometry3::identity()));
        assert_eq!(scene.len(), seen.len());
        assert!(seen.visuals.iter().any(|v| v.material.albedo != ROBOT_ALBEDO), "materials read");
    }
}
