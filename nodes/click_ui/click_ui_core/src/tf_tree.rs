//! The transforms of `/tf` and `/tf_static` as a tree (tf2's model: every frame has at most one
//! parent), holding the newest transform of each edge: enough to register the camera with the
//! cloud while the robot stands still for the click (no interpolation in time; the newest
//! dynamic transform's stamp is reported so the caller can refuse a stale one).

use std::collections::HashMap;

use nalgebra::Isometry3;

/// One edge: `parent_from_child`, its stamp (ns) and whether it came on `/tf_static`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Edge {
    parent_from_child: Isometry3<f64>,
    stamp_ns: i64,
    is_static: bool,
}

/// The tree.
#[derive(Debug, Clone, Default)]
pub struct TransformTree {
    /// child -> (parent, edge)
    edges: HashMap<String, (String, Edge)>,
}

/// Why a lookup failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    /// The two frames are not connected (a transform is missing).
    #[error("no transform from `{source_frame}` to `{target_frame}`: the chain from `{source_frame}` reaches `{source_root}`, from `{target_frame}` reaches `{target_root}`")]
    NotConnected {
        /// The frame looked up.
        source_frame: String,
        /// The frame it is expressed in.
        target_frame: String,
        /// Where the source's chain ends.
        source_root: String,
        /// Where the target's chain ends.
        target_root: String,
    },
    /// A transform would make a frame its own ancestor.
    #[error("`{parent} -> {child}` would close a loop in the transform tree")]
    Loop {
        /// Parent frame.
        parent: String,
        /// Child frame.
        child: String,
    },
}

/// A transform found: `target_from_source` and the oldest stamp of the dynamic edges it used
/// (`None` when it used static edges only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lookup {
    /// The source frame's pose in the target frame.
    pub target_from_source: Isometry3<f64>,
    /// Oldest stamp (ns) among the dynamic transforms used.
    pub oldest_dynamic_stamp_ns: Option<i64>,
}

impl TransformTree {
    /// Sets (or replaces) `parent -> child`. A frame re-parented takes the new parent (as tf2).
    pub fn set(
        &mut self,
        parent: &str,
        child: &str,
        parent_from_child: Isometry3<f64>,
        stamp_ns: i64,
        is_static: bool,
    ) -> Result<(), TfError> {
        // Refuse a loop: the new parent must not descend from the child.
        let mut f = parent.to_string();
        for _ in 0..=self.edges.len() {
            if f == child {
                return Err(TfError::Loop { parent: parent.into(), child: child.into() });
            }
            match self.edges.get(&f) {
                Some((p, _)) => f = p.clone(),
                None => break,
            }
        }
        self.edges.insert(child.into(), (parent.into(), Edge { parent_from_child, stamp_ns, is_static }));
        Ok(())
    }

    /// Frames known (as a child of an edge).
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// True without edges.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Up the chain from `frame`: the frames, `chain[i]_from_frame`, and the oldest dynamic
    /// stamp among the edges up to `chain[i]`.
    fn to_root(&self, frame: &str) -> (Vec<String>, Vec<Isometry3<f64>>, Vec<Option<i64>>) {
        let mut chain = vec![frame.to_string()];
        let mut poses = vec![Isometry3::identity()];
        let mut oldest_to = vec![None];
        let mut oldest: Option<i64> = None;
        let mut f = frame.to_string();
        let mut acc = Isometry3::identity();
        while let Some((p, e)) = self.edges.get(&f) {
            acc = e.parent_from_child * acc;
            if !e.is_static {
                oldest = Some(oldest.map_or(e.stamp_ns, |o| o.min(e.stamp_ns)));
            }
            chain.push(p.clone());
            poses.push(acc);
            oldest_to.push(oldest);
            f = p.clone();
            if chain.len() > self.edges.len() + 1 {
                break; // cannot happen: set() refuses loops
            }
        }
        (chain, poses, oldest_to)
    }

    /// `target_from_source`: the source frame's pose in the target frame.
    pub fn lookup(&self, target: &str, source: &str) -> Result<Lookup, TfError> {
        let (sc, sp, so) = self.to_root(source);
        let (tc, tp, to) = self.to_root(target);
        // The lowest common ancestor: the first frame of the source's chain in the target's.
        for (i, f) in sc.iter().enumerate() {
            if let Some(j) = tc.iter().position(|g| g == f) {
                // sp[i] = ancestor_from_source, tp[j] = ancestor_from_target.
                let target_from_source = tp[j].inverse() * sp[i];
                let oldest = match (so[i], to[j]) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                };
                return Ok(Lookup { target_from_source, oldest_dynamic_stamp_ns: oldest });
            }
        }
        Err(TfError::NotConnected {
            source_frame: source.into(),
            target_frame: target.into(),
            source_root: sc.last().cloned().unwrap_or_default(),
            target_root: tc.last().cloned().unwrap_or_default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Vector3};

    #[test]
    fn a_chain_through_static_and_dynamic_edges_composes() {
        let mut t = TransformTree::default();
        let lift = Isometry3::translation(0.0, 0.0, 1.2);
        let mount = Isometry3::new(Vector3::new(0.06, 0.0, 0.3), Vector3::y() * 0.35);
        let optical = Isometry3::new(Vector3::zeros(), Vector3::new(-1.2, 0.0, -1.2));
        t.set("base_link", "torso_link", lift, 5, false).unwrap();
        t.set("torso_link", "front_camera_link", mount, 0, true).unwrap();
        t.set("front_camera_link", "front_camera_optical_frame", optical, 0, true).unwrap();
        let l = t.lookup("base_link", "front_camera_optical_frame").unwrap();
        let expect = lift * mount * optical;
        assert!((l.target_from_source.to_homogeneous() - expect.to_homogeneous()).abs().max() < 1e-12);
        assert_eq!(l.oldest_dynamic_stamp_ns, Some(5));
        // And the other way, and between siblings through their common parent.
        let back = t.lookup("front_camera_optical_frame", "base_link").unwrap();
        let p = Point3::new(0.3, -0.2, 0.9);
        assert!((back.target_from_source * (l.target_from_source * p) - p).norm() < 1e-12);
        t.set("torso_link", "laser_link", Isometry3::translation(0.07, 0.0, 0.24), 9, false).unwrap();
        let s = t.lookup("laser_link", "front_camera_link").unwrap();
        assert!((s.target_from_source.translation.vector - Vector3::new(-0.01, 0.0, 0.06)).norm() < 1e-12);
        assert_eq!(s.oldest_dynamic_stamp_ns, Some(9));
        assert_eq!(t.lookup("front_camera_link", "front_camera_link").unwrap().oldest_dynamic_stamp_ns, None);
    }

    #[test]
    fn missing_transforms_and_loops_are_named() {
        let mut t = TransformTree::default();
        t.set("torso_link", "front_camera_link", Isometry3::identity(), 0, true).unwrap();
        let e = t.lookup("base_link", "front_camera_link").unwrap_err();
        assert!(e.to_string().contains("reaches `torso_link`"), "{e}");
        t.set("base_link", "torso_link", Isometry3::identity(), 0, false).unwrap();
        let e = t.set("front_camera_link", "base_link", Isometry3::identity(), 0, false).unwrap_err();
        assert!(matches!(e, TfError::Loop { .. }), "{e}");
        assert!(t.lookup("base_link", "front_camera_link").is_ok());
    }
}
