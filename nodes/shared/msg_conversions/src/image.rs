//! sensor_msgs/Image and sensor_msgs/CameraInfo <-> the floor camera's images and intrinsics
//! (paper sec. III: the floor-facing camera under the base).
//!
//! The rules:
//! - Image -> [`ImageView`] ([`mono8_image`]): `encoding` exactly `mono8`; `width` and `height`
//!   those of the camera_info in use; `step` >= `width` (rows may be padded); `data` exactly
//!   `step * height` bytes (sensor_msgs/Image's definition). `is_bigendian` is meaningless for 8-bit
//!   pixels and not checked; the header is the node's business (stamp, frame).
//! - CameraInfo -> [`PinholeIntrinsics`] ([`pinhole_intrinsics`]): `header.frame_id` the expected
//!   optical frame; `width`, `height` > 0; `k` finite and of the form [fx 0 cx; 0 fy cy; 0 0 1]
//!   with fx, fy > 0; no distortion (`d` empty or all zero: the consumers do not undistort);
//!   no binning (`binning_x`, `binning_y` 0 or 1) and no region of interest (`roi` all zero or
//!   the full image). `r` and `p` are not used (monocular, rectified = raw).

use epc_msgs::sensor_msgs::msg::{CameraInfo, Image, RegionOfInterest};

use crate::error::{expect_frame, finite};
use crate::time::{header, TimeNs};
use crate::InputError;

/// The only image encoding the floor camera and its consumers use.
pub const MONO8: &str = "mono8";

/// An image's pixels as sensor_msgs/Image carries them (borrowed, not copied).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageView<'a> {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// The encoding as the message says it.
    pub encoding: &'a str,
    /// Row length (bytes).
    pub step: u32,
    /// `step * height` bytes, row by row.
    pub data: &'a [u8],
}

/// The raw fields of an image, unchecked: for handing a refused image on to a consumer that
/// counts it (the visual odometry counts and reports every bad frame and widens its
/// covariance).
pub fn image_view(msg: &Image) -> ImageView<'_> {
    ImageView { width: msg.width, height: msg.height, encoding: &msg.encoding, step: msg.step, data: &msg.data }
}

/// A mono8 image of `expected_width` x `expected_height` px (from camera_info), by the rule in
/// the module docs.
pub fn mono8_image(msg: &Image, expected_width: u32, expected_height: u32) -> Result<ImageView<'_>, InputError> {
    let wrong =
        |field: &str, got: String, expected: String| InputError::WrongValue { field: field.into(), got, expected };
    if msg.encoding != MONO8 {
        return Err(wrong("encoding", format!("`{}`", msg.encoding), format!("`{MONO8}`")));
    }
    if msg.width != expected_width || msg.height != expected_height {
        return Err(wrong(
            "width x height",
            format!("{} x {}", msg.width, msg.height),
            format!("{expected_width} x {expected_height} (camera_info)"),
        ));
    }
    if msg.step < msg.width {
        return Err(wrong("step", msg.step.to_string(), format!(">= width {} (1 byte per mono8 pixel)", msg.width)));
    }
    let needed = u64::from(msg.step) * u64::from(msg.height);
    if msg.data.len() as u64 != needed {
        return Err(wrong(
            "data",
            format!("{} bytes", msg.data.len()),
            format!("{needed} (step {} x height {})", msg.step, msg.height),
        ));
    }
    Ok(image_view(msg))
}

/// The front camera's colour encoding.
pub const RGB8: &str = "rgb8";

/// A tightly packed rgb8 image (`step` = 3 `width`) stamped `stamp_ns` in `frame`.
pub fn rgb8_image_msg(stamp_ns: TimeNs, frame: &str, width: u32, height: u32, data: Vec<u8>) -> Image {
    Image {
        header: header(stamp_ns, frame),
        height,
        width,
        encoding: RGB8.into(),
        is_bigendian: 0,
        step: 3 * width,
        data,
    }
}

/// A tightly packed mono8 image (`step` = `width`) stamped `stamp_ns` in `frame`.
pub fn mono8_image_msg(stamp_ns: TimeNs, frame: &str, width: u32, height: u32, data: Vec<u8>) -> Image {
    Image { header: header(stamp_ns, frame), height, width, encoding: MONO8.into(), is_bigendian: 0, step: width, data }
}

/// Pinhole intrinsics without distortion (OpenCV convention: pixel centres at integers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeIntrinsics {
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

impl PinholeIntrinsics {
    /// K, row-major 3 x 3.
    pub fn k(&self) -> [f64; 9] {
        [self.fx_px, 0.0, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0]
    }
}

/// The intrinsics of a CameraInfo in `optical_frame`, by the rule in the module docs.
pub fn pinhole_intrinsics(msg: &CameraInfo, optical_frame: &str) -> Result<PinholeIntrinsics, InputError> {
    expect_frame("header.frame_id", &msg.header.frame_id, optical_frame)?;
    let wrong = |field: &str, got: String, expected: &str| InputError::WrongValue {
        field: field.into(),
        got,
        expected: expected.into(),
    };
    if msg.width == 0 || msg.height == 0 {
        return Err(wrong("width x height", format!("{} x {}", msg.width, msg.height), "both > 0"));
    }
    for (i, &v) in msg.k.iter().enumerate() {
        finite(|| format!("k[{i}]"), v)?;
    }
    for (i, want) in [(1, 0.0), (3, 0.0), (6, 0.0), (7, 0.0), (8, 1.0)] {
        if msg.k[i] != want {
            return Err(wrong(
                &format!("k[{i}]"),
                msg.k[i].to_string(),
                &format!("{want} (K = [fx 0 cx; 0 fy cy; 0 0 1])"),
            ));
        }
    }
    for i in [0, 4] {
        if msg.k[i] <= 0.0 {
            return Err(wrong(&format!("k[{i}]"), msg.k[i].to_string(), "a focal length > 0 (px)"));
        }
    }
    if let Some((i, &v)) = msg.d.iter().enumerate().find(|(_, v)| **v != 0.0) {
        return Err(wrong(
            &format!("d[{i}]"),
            v.to_string(),
            "0 (distortion is not corrected: give a rectified camera)",
        ));
    }
    for (field, b) in [("binning_x", msg.binning_x), ("binning_y", msg.binning_y)] {
        if b > 1 {
            return Err(wrong(field, b.to_string(), "0 or 1 (no binning)"));
        }
    }
    let r = &msg.roi;
    let full = r.x_offset == 0 && r.y_offset == 0 && r.width == msg.width && r.height == msg.height;
    let none = r.x_offset == 0 && r.y_offset == 0 && r.width == 0 && r.height == 0;
    if !(full || none) {
        return Err(wrong(
            "roi",
            format!("{} x {} at ({}, {})", r.width, r.height, r.x_offset, r.y_offset),
            "all zero or the full image",
        ));
    }
    let k = &msg.k;
    Ok(PinholeIntrinsics {
        width_px: msg.width,
        height_px: msg.height,
        fx_px: k[0],
        fy_px: k[4],
        cx_px: k[2],
        cy_px: k[5],
    })
}

/// The CameraInfo of an undistorted pinhole camera: `plumb_bob` with D = 0, R = identity,
/// P = [K | 0], no binning, no region of interest.
pub fn camera_info_msg(stamp_ns: TimeNs, optical_frame: &str, c: &PinholeIntrinsics) -> CameraInfo {
    let k = c.k();
    CameraInfo {
        header: header(stamp_ns, optical_frame),
        height: c.height_px,
        width: c.width_px,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k,
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [k[0], 0.0, k[2], 0.0, 0.0, k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: &str = "floor_camera_optical_frame";

    fn intrinsics() -> PinholeIntrinsics {
        PinholeIntrinsics { width_px: 160, height_px: 120, fx_px: 120.0, fy_px: 120.0, cx_px: 79.5, cy_px: 59.5 }
    }

    fn image() -> Image {
        mono8_image_msg(5, FRAME, 160, 120, vec![7; 160 * 120])
    }

    fn image_reason(m: &Image) -> String {
        mono8_image(m, 160, 120).unwrap_err().to_string()
    }

    #[test]
    fn a_mono8_image_of_the_camera_info_size_passes_with_its_pixels() {
        let m = image();
        let v = mono8_image(&m, 160, 120).unwrap();
        assert_eq!((v.width, v.height, v.step, v.data.len()), (160, 120, 160, 19_200));
        let mut padded = image();
        padded.step = 164;
        padded.data = vec![1; 164 * 120];
        assert!(mono8_image(&padded, 160, 120).is_ok(), "padded rows are allowed");
    }

    #[test]
    fn wrong_encoding_size_step_or_length_is_refused_naming_the_field() {
        let mut m = image();
        m.encoding = "rgb8".into();
        assert_eq!(image_reason(&m), "field `encoding` is `rgb8`; expected `mono8`");
        let mut m = image();
        m.encoding = "8UC1".into();
        assert!(image_reason(&m).contains("encoding"), "only mono8 is the camera's encoding");
        let m = mono8_image_msg(5, FRAME, 80, 60, vec![7; 80 * 60]);
        assert_eq!(image_reason(&m), "field `width x height` is 80 x 60; expected 160 x 120 (camera_info)");
        let mut m = image();
        m.step = 100;
        assert!(image_reason(&m).starts_with("field `step` is 100"), "{}", image_reason(&m));
        let mut m = image();
        m.data.truncate(19_000);
        assert_eq!(image_reason(&m), "field `data` is 19000 bytes; expected 19200 (step 160 x height 120)");
        let mut m = image();
        m.data.push(0);
        assert!(image_reason(&m).contains("19201 bytes"), "too long is refused too");
        assert_eq!(image_view(&m).data.len(), 19_201, "the raw view is unchecked");
    }

    #[test]
    fn camera_info_round_trips_and_bad_intrinsics_are_refused_naming_the_field() {
        let info = camera_info_msg(3, FRAME, &intrinsics());
        assert_eq!(pinhole_intrinsics(&info, FRAME).unwrap(), intrinsics());
        assert_eq!(info.p[2], 79.5);
        let reason = |m: &CameraInfo| pinhole_intrinsics(m, FRAME).unwrap_err().to_string();
        let mut m = info.clone();
        m.header.frame_id = "camera".into();
        assert!(reason(&m).contains("header.frame_id"));
        let mut m = info.clone();
        m.k[0] = f64::NAN;
        assert_eq!(reason(&m), "field `k[0]` is NaN (not finite)");
        let mut m = info.clone();
        m.k[1] = 0.5;
        assert!(reason(&m).starts_with("field `k[1]` is 0.5"));
        let mut m = info.clone();
        m.k[4] = -120.0;
        assert!(reason(&m).contains("focal length"));
        let mut m = info.clone();
        m.d[0] = -0.1;
        assert!(reason(&m).contains("d[0]"));
        let mut m = info.clone();
        m.d.clear();
        assert!(pinhole_intrinsics(&m, FRAME).is_ok(), "an empty D is no distortion");
        let mut m = info.clone();
        m.width = 0;
        assert!(reason(&m).contains("width x height"));
        let mut m = info.clone();
        m.binning_x = 2;
        assert!(reason(&m).contains("binning_x"));
        let mut m = info.clone();
        m.roi.width = 10;
        m.roi.height = 10;
        assert!(reason(&m).contains("roi"));
        let mut m = info;
        m.roi.width = 160;
        m.roi.height = 120;
        assert!(pinhole_intrinsics(&m, FRAME).is_ok(), "an ROI of the full image is no ROI");
    }
}
