//! sensor_msgs/PointCloud2 <-> xyz points (paper sec. II-A: the tilting laser's cloud, in which
//! the clicked pixel's 3-D point is looked up).
//!
//! The rule, PointCloud2 -> points ([`xyz_points`]): `header.frame_id` non-empty (the caller
//! looks the frame up in tf); fields `x`, `y`, `z` present, each FLOAT32 with count 1 and
//! within `point_step`; little-endian (`is_bigendian` false: every producer on this robot and
//! x86/ARM hosts); `row_step` >= `width * point_step`; `data` exactly `row_step * height` bytes.
//! Points with a non-finite coordinate are skipped and counted (a cloud that is not `is_dense`
//! may carry them for dropouts). Other fields (intensity, rgb) are ignored.
//! The cloud the mock laser publishes ([`point_cloud2_xyz_msg`]) is unorganised (height 1),
//! dense, x/y/z FLOAT32 at offsets 0/4/8, `point_step` 12.

use epc_msgs::sensor_msgs::msg::{PointCloud2, PointField};
use nalgebra::Point3;

use crate::time::{header, TimeNs};
use crate::InputError;

/// An unorganised, dense cloud of `points` (x, y, z FLOAT32) in `frame`.
pub fn point_cloud2_xyz_msg(stamp_ns: TimeNs, frame: &str, points: &[Point3<f32>]) -> PointCloud2 {
    let field = |name: &str, offset| PointField { name: name.into(), offset, datatype: PointField::FLOAT32, count: 1 };
    let mut data = Vec::with_capacity(points.len() * 12);
    for p in points {
        for c in [p.x, p.y, p.z] {
            data.extend_from_slice(&c.to_le_bytes());
        }
    }
    PointCloud2 {
        header: header(stamp_ns, frame),
        height: 1,
        width: points.len() as u32,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        is_bigendian: false,
        point_step: 12,
        row_step: 12 * points.len() as u32,
        data,
        is_dense: true,
    }
}

/// The points of a cloud and how many were skipped as non-finite.
#[derive(Debug, Clone, PartialEq)]
pub struct XyzPoints {
    /// The finite points, in the message's frame (m).
    pub points: Vec<Point3<f32>>,
    /// Points skipped for a NaN or infinite coordinate.
    pub non_finite: usize,
}

/// The x, y, z of every point of `msg`, by the rule in the module docs.
pub fn xyz_points(msg: &PointCloud2) -> Result<XyzPoints, InputError> {
    let wrong = |field: &str, got: String, expected: &str| InputError::WrongValue {
        field: field.into(),
        got,
        expected: expected.into(),
    };
    if msg.header.frame_id.is_empty() {
        return Err(wrong("header.frame_id", "``".into(), "a frame"));
    }
    if msg.is_bigendian {
        return Err(wrong("is_bigendian", "true".into(), "false (little-endian data)"));
    }
    let step = msg.point_step as usize;
    let mut offsets = [0usize; 3];
    for (i, name) in ["x", "y", "z"].iter().enumerate() {
        let f = msg
            .fields
            .iter()
            .find(|f| f.name == *name)
            .ok_or_else(|| wrong("fields", format!("no `{name}`"), "x, y and z fields"))?;
        if f.datatype != PointField::FLOAT32 || f.count != 1 {
            return Err(wrong(
                &format!("fields.{name}"),
                format!("datatype {} count {}", f.datatype, f.count),
                "FLOAT32 (7), count 1",
            ));
        }
        if f.offset as usize + 4 > step {
            return Err(wrong(&format!("fields.{name}.offset"), f.offset.to_string(), "within point_step"));
        }
        offsets[i] = f.offset as usize;
    }
    let (w, h, row) = (msg.width as usize, msg.height as usize, msg.row_step as usize);
    if row < w * step {
        return Err(wrong("row_step", row.to_string(), "at least width * point_step"));
    }
    if msg.data.len() != row * h {
        return Err(wrong("data", format!("{} bytes", msg.data.len()), "row_step * height bytes"));
    }
    let read = |i: usize| f32::from_le_bytes([msg.data[i], msg.data[i + 1], msg.data[i + 2], msg.data[i + 3]]);
    let mut out = XyzPoints { points: Vec::with_capacity(w * h), non_finite: 0 };
    for r in 0..h {
        for c in 0..w {
            let base = r * row + c * step;
            let p = Point3::new(read(base + offsets[0]), read(base + offsets[1]), read(base + offsets[2]));
            if p.iter().all(|v| v.is_finite()) {
                out.points.push(p);
            } else {
                out.non_finite += 1;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cloud_round_trips() {
        let pts = vec![Point3::new(1.0f32, -2.0, 0.5), Point3::new(0.25, 0.0, 3.0)];
        let msg = point_cloud2_xyz_msg(7, "base_link", &pts);
        assert_eq!((msg.width, msg.height, msg.point_step, msg.row_step, msg.data.len()), (2, 1, 12, 24, 24));
        let back = xyz_points(&msg).unwrap();
        assert_eq!(back.points, pts);
        assert_eq!(back.non_finite, 0);
    }

    #[test]
    fn padded_points_with_extra_fields_and_nans_are_read() {
        // x y z intensity, point_step 16, one NaN point, organised 2 x 1.
        let mut msg = point_cloud2_xyz_msg(0, "laser", &[]);
        msg.fields.push(PointField { name: "intensity".into(), offset: 12, datatype: PointField::FLOAT32, count: 1 });
        msg.point_step = 16;
        msg.width = 1;
        msg.height = 2;
        msg.row_step = 16;
        for v in [1.0f32, 2.0, 3.0, 9.0, f32::NAN, 0.0, 0.0, 9.0] {
            msg.data.extend_from_slice(&v.to_le_bytes());
        }
        let back = xyz_points(&msg).unwrap();
        assert_eq!(back.points, vec![Point3::new(1.0, 2.0, 3.0)]);
        assert_eq!(back.non_finite, 1);
    }

    #[test]
    fn malformed_clouds_are_refused_by_field() {
        let good = point_cloud2_xyz_msg(0, "base_link", &[Point3::new(1.0, 2.0, 3.0)]);
        let refused = |m: PointCloud2| xyz_points(&m).unwrap_err().to_string();
        let mut m = good.clone();
        m.data.pop();
        assert!(refused(m).contains("data"));
        let mut m = good.clone();
        m.fields[2].datatype = PointField::FLOAT64;
        assert!(refused(m).contains("fields.z"));
        let mut m = good.clone();
        m.fields.remove(1);
        assert!(refused(m).contains("no `y`"));
        let mut m = good.clone();
        m.header.frame_id.clear();
        assert!(refused(m).contains("frame_id"));
        let mut m = good.clone();
        m.is_bigendian = true;
        assert!(refused(m).contains("is_bigendian"));
        let mut m = good;
        m.fields[0].offset = 10;
        assert!(refused(m).contains("fields.x.offset"));
    }
}
