//! Algorithm crates (marked `[package.metadata.epc] role = "algorithm"`) must not depend,
//! directly or transitively (normal dependencies), on the ROS 2 / DDS stack or on the node
//! layer, so the algorithms are testable with plain `cargo test` and reusable without ROS
//! (STYLE.md rule 1). The check reads `cargo metadata`'s resolved dependency graph.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;

const FORBIDDEN: &[&str] = &["ros2-client", "rustdds", "epc_ros", "epc_msgs"];

fn metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../../Cargo.toml");
    let out = Command::new(cargo)
        // Offline: the test runs in a network namespace; `cargo fetch --locked` (test.sh) has
        // downloaded every manifest the graph names, excluded members' dependencies included.
        .args(["metadata", "--offline", "--locked", "--format-version", "1", "--manifest-path", manifest])
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed (run `cargo fetch --locked` first): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

#[test]
fn algorithm_crates_do_not_depend_on_ros_or_dds() {
    let meta = metadata();
    let packages = meta["packages"].as_array().expect("packages");
    let name_of: BTreeMap<&str, &str> = packages
        .iter()
        .map(|p| (p["id"].as_str().unwrap_or_default(), p["name"].as_str().unwrap_or_default()))
        .collect();
    let algorithm_ids: Vec<&str> = packages
        .iter()
        .filter(|p| p["metadata"]["epc"]["role"].as_str() == Some("algorithm"))
        .map(|p| p["id"].as_str().unwrap_or_default())
        .collect();
    assert!(!algorithm_ids.is_empty(), "no crate is marked as an algorithm crate");
    // id -> ids of its normal (non-dev, non-build) dependencies.
    let mut deps: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for node in meta["resolve"]["nodes"].as_array().expect("resolve.nodes") {
        let id = node["id"].as_str().unwrap_or_default();
        let normal = node["deps"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|d| d["dep_kinds"].as_array().into_iter().flatten().any(|k| k["kind"].is_null()))
            .filter_map(|d| d["pkg"].as_str())
            .collect();
        deps.insert(id, normal);
    }
    let mut violations = Vec::new();
    for root in &algorithm_ids {
        let mut seen = BTreeSet::new();
        let mut stack = vec![(*root, vec![name_of[root]])];
        while let Some((id, path)) = stack.pop() {
            for dep in deps.get(id).into_iter().flatten() {
                let name = name_of.get(dep).copied().unwrap_or("?");
                let mut p = path.clone();
                p.push(name);
                if FORBIDDEN.contains(&name) {
                    violations.push(p.join(" -> "));
                } else if seen.insert(*dep) {
                    stack.push((dep, p));
                }
            }
        }
    }
    assert!(violations.is_empty(), "algorithm crates reach the ROS/DDS stack:\n{}", violations.join("\n"));
}

#[test]
fn every_workspace_crate_declares_its_role() {
    let meta = metadata();
    let members: BTreeSet<&str> =
        meta["workspace_members"].as_array().expect("members").iter().filter_map(|m| m.as_str()).collect();
    let missing: Vec<&str> = meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .filter(|p| members.contains(p["id"].as_str().unwrap_or_default()))
        .filter(|p| p["metadata"]["epc"]["role"].as_str().is_none())
        .map(|p| p["name"].as_str().unwrap_or_default())
        .collect();
    assert!(missing.is_empty(), "crates without [package.metadata.epc] role: {missing:?}");
}
