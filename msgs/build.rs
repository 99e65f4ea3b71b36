//! Generates the Rust message types from the interface files: `msg/`, `srv/`, `action/` of this
//! package (epc_msgs) and the standard ROS 2 packages transcribed under `ros2_std/`.

use std::path::{Path, PathBuf};

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let mut packages = Vec::new();
    let mut watch = vec![root.join("msg"), root.join("srv"), root.join("action"), root.join("ros2_std")];
    let mut load = |name: &str, dir: &Path| match epc_msgs_codegen::load_package(name, dir) {
        Ok((package, files)) => {
            packages.push(package);
            watch.extend(files);
        }
        Err(e) => panic!("epc_msgs: {e}"),
    };
    load("epc_msgs", &root);
    let std_dir = root.join("ros2_std");
    let mut std_packages: Vec<PathBuf> = std::fs::read_dir(&std_dir)
        .expect("msgs/ros2_std exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    std_packages.sort();
    for dir in std_packages {
        let name = dir.file_name().expect("dir name").to_string_lossy().into_owned();
        load(&name, &dir);
    }
    let code = epc_msgs_codegen::generate(&packages).unwrap_or_else(|e| panic!("epc_msgs: {e}"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("generated.rs");
    std::fs::write(&out, code).unwrap_or_else(|e| panic!("writing {}: {e}", out.display()));
    for path in watch {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}
