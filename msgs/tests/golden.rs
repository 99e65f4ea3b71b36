//! Golden CDR test: bytes serialized by rclpy (`tests/golden/generate_fixtures.py`) decode to the
//! values rclpy wrote, and re-encode byte for byte (padding aside), for every generated message type.

use std::collections::BTreeSet;
use std::path::PathBuf;

use serde_json::Value;

const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Packages without an rclpy build; covered through the types they are made of. (tf2_msgs has no
/// PyPI wheel, but `launch_scripts/setup_python.sh` builds it from `msgs/ros2_std/tf2_msgs`.)
const NO_PYTHON: &[&str] = &[];

fn fixtures_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/fixtures")
}

/// Numbers compare with float32 tolerance when either side is fractional (float32 fields are
/// widened differently by Python and serde_json); everything else exactly.
fn same(a: &Value, b: &Value, path: &str, errors: &mut Vec<String>) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            if x.is_f64() || y.is_f64() {
                let (x, y) = (x.as_f64().unwrap_or(f64::NAN), y.as_f64().unwrap_or(f64::NAN));
                if (x - y).abs() > 1e-6 * x.abs().max(1.0) {
                    errors.push(format!("{path}: {x} != {y}"));
                }
            } else if x != y {
                errors.push(format!("{path}: {x} != {y}"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            // rosidl's placeholder of empty structures is not visible in Python.
            let kx: Vec<_> = x.keys().filter(|k| *k != "structure_needs_at_least_one_member").collect();
            let ky: Vec<_> = y.keys().collect();
            if kx != ky {
                errors.push(format!("{path}: fields {kx:?} != {ky:?}"));
                return;
            }
            for (k, v) in x.iter().filter(|(k, _)| ky.contains(k)) {
                same(v, &y[k], &format!("{path}.{k}"), errors);
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            if x.len() != y.len() {
                errors.push(format!("{path}: length {} != {}", x.len(), y.len()));
                return;
            }
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                same(u, v, &format!("{path}[{i}]"), errors);
            }
        }
        _ if a != b => errors.push(format!("{path}: {a} != {b}")),
        _ => {}
    }
}

fn check<T>(package: &str, kind: &str, rust_name: &str) -> Result<(), String>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let stem = format!("{package}__{kind}__{rust_name}");
    let bytes = std::fs::read(fixtures_dir().join(format!("{stem}.cdr"))).map_err(|e| format!("{stem}.cdr: {e}"))?;
    let expected: Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures_dir().join(format!("{stem}.json")))
            .map_err(|e| format!("{stem}.json: {e}"))?,
    )
    .map_err(|e| format!("{stem}.json: {e}"))?;
    if bytes[..4] != CDR_LE_HEADER {
        return Err(format!("{stem}: unexpected encapsulation {:02x?}", &bytes[..4]));
    }
    let (decoded, used): (T, usize) = cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&bytes[4..])
        .map_err(|e| format!("{stem}: decode: {e}"))?;
    // Fast CDR pads the payload (uninitialised), and aligns an empty trailing sequence of 8-byte
    // elements to 8 as well; nothing but such padding may be left over.
    let rest = &bytes[4 + used..];
    if rest.len() >= 8 {
        return Err(format!("{stem}: {} undecoded bytes", rest.len()));
    }
    let value = serde_json::to_value(&decoded).map_err(|e| format!("{stem}: to json: {e}"))?;
    let mut errors = Vec::new();
    same(&value, &expected, rust_name, &mut errors);
    if !errors.is_empty() {
        return Err(format!("{stem}: values differ: {}", errors.join("; ")));
    }
    let encoded =
        cdr_encoding::to_vec::<T, byteorder::LittleEndian>(&decoded).map_err(|e| format!("{stem}: encode: {e}"))?;
    // Byte for byte, except alignment padding: Fast CDR leaves padding uninitialised (whatever
    // was in memory), RustDDS writes zeros. Decoding above used the same layout, and the values
    // matched, so a differing byte can only be padding, which must be zero on our side.
    let original = &bytes[4..4 + used];
    let bad = encoded.len() != original.len()
        || encoded.iter().zip(original).any(|(ours, theirs)| ours != theirs && *ours != 0);
    if bad {
        return Err(format!("{stem}: re-encoded bytes differ\n rclpy: {original:02x?}\n  rust: {encoded:02x?}"));
    }
    Ok(())
}

#[test]
fn every_message_type_decodes_rclpy_bytes_and_reencodes_them_exactly() {
    let mut checked = BTreeSet::new();
    let mut failures = Vec::new();
    macro_rules! golden {
        ($pkg:ident, $kind:ident, $name:ident) => {
            let package = stringify!($pkg);
            if !NO_PYTHON.contains(&package) {
                if let Err(e) = check::<epc_msgs::$pkg::$kind::$name>(package, stringify!($kind), stringify!($name)) {
                    failures.push(e);
                }
                checked.insert(format!("{package}__{}__{}", stringify!($kind), stringify!($name)));
            }
        };
    }
    epc_msgs::for_each_message_type!(golden);
    assert!(failures.is_empty(), "{} of {} types failed:\n{}", failures.len(), checked.len(), failures.join("\n"));
    // Every fixture belongs to a generated type, and every generated type has a fixture.
    let on_disk: BTreeSet<String> = std::fs::read_dir(fixtures_dir())
        .expect("fixtures directory")
        .filter_map(|e| e.ok())
        .filter_map(|e| e.path().file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    assert_eq!(
        on_disk, checked,
        "fixtures and generated types differ: regenerate with tests/golden/generate_fixtures.py"
    );
    assert!(checked.len() > 60, "only {} types checked", checked.len());
}

#[test]
fn empty_messages_carry_rosidl_placeholder_byte() {
    let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&epc_msgs::std_srvs::srv::TriggerRequest::default())
        .unwrap();
    assert_eq!(bytes, vec![0u8]);
}

#[test]
fn constants_and_type_names_follow_the_interface_files() {
    use epc_msgs::{RosAction, RosMessage};
    assert_eq!(epc_msgs::msg::MechanismKinematics::KIND_PRISMATIC, 2);
    assert_eq!(epc_msgs::action::OpenMechanismResult::STOP_HOOK_SLIPPED, 2);
    assert_eq!(epc_msgs::msg::MechanismKinematics::full_name(), "epc_msgs/msg/MechanismKinematics");
    assert_eq!(epc_msgs::action::OpenMechanism::NAME, "OpenMechanism");
    assert_eq!(epc_msgs::visualization_msgs::msg::Marker::DELETEALL, 3);
    assert_eq!(epc_msgs::geometry_msgs::msg::PoseWithCovariance::default().covariance.len(), 36);
}
