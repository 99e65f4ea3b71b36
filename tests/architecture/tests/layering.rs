//! The shape of the workspace, checked on `cargo metadata`'s resolved graph:
//!
//! - every crate declares its role (`[package.metadata.epc] role`): `algorithm` (pure math, plain
//!   `cargo test`), `ros` (talks ROS 2) or `tool` (benchmarks, plots, tests, generators);
//! - algorithm crates never reach the ROS 2 / DDS stack or the node layer, directly or
//!   transitively (STYLE rule 1), nor a plotting library;
//! - the tree is the paper's Fig. 5: each block folder `nodes/<block>/` holds exactly its core
//!   crate `<block>_core` (an algorithm crate) and its node crate `<block>` (a ros crate), or,
//!   for a block still to come, only a README, or, while its node is being written, the core and
//!   a README that says "The node crate is to come"; the shared libraries live in `nodes/shared/`, the
//!   tools in `nodes/tools/` (role tool);
//! - a crate's name is its folder's name (`msgs/`, the ROS 2 package `epc_msgs`, aside);
//! - product crates (algorithm and ros) never depend on tools.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;

/// What the README of a block says while its core exists and its node crate does not yet.
const NODE_TO_COME: &str = "The node crate is to come";

const FORBIDDEN_FOR_ALGORITHMS: &[&str] = &["ros2-client", "rustdds", "epc_ros", "epc_msgs", "png", "plotters"];

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("the workspace root exists")
}

/// `cargo metadata` of the workspace, run once per test binary.
fn metadata() -> &'static Value {
    static META: OnceLock<Value> = OnceLock::new();
    META.get_or_init(run_cargo_metadata)
}

fn run_cargo_metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = workspace_root().join("Cargo.toml");
    let out = Command::new(cargo)
        // Offline: the test runs in a network namespace; `cargo fetch --locked` (test.sh) has
        // downloaded every manifest the graph names, excluded members' dependencies included.
        .args(["metadata", "--offline", "--locked", "--format-version", "1", "--manifest-path"])
        .arg(&manifest)
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed (run `cargo fetch --locked` first): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

/// A workspace member: name, role, folder relative to the workspace root.
struct Member {
    id: String,
    name: String,
    role: Option<String>,
    dir: PathBuf,
}

fn members(meta: &Value) -> Vec<Member> {
    let ids: BTreeSet<&str> =
        meta["workspace_members"].as_array().expect("members").iter().filter_map(|m| m.as_str()).collect();
    let root = workspace_root();
    meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .filter(|p| ids.contains(p["id"].as_str().unwrap_or_default()))
        .map(|p| {
            let manifest = PathBuf::from(p["manifest_path"].as_str().unwrap_or_default());
            let dir =
                manifest.parent().unwrap_or(Path::new("")).strip_prefix(&root).unwrap_or(Path::new("")).to_path_buf();
            Member {
                id: p["id"].as_str().unwrap_or_default().to_string(),
                name: p["name"].as_str().unwrap_or_default().to_string(),
                role: p["metadata"]["epc"]["role"].as_str().map(str::to_string),
                dir,
            }
        })
        .collect()
}

/// id -> ids of its normal (non-dev, non-build) dependencies.
fn normal_deps(meta: &Value) -> BTreeMap<String, Vec<String>> {
    meta["resolve"]["nodes"]
        .as_array()
        .expect("resolve.nodes")
        .iter()
        .map(|node| {
            let deps = node["deps"]
                .as_array()
                .into_iter()
                .flatten()
                .filter(|d| d["dep_kinds"].as_array().into_iter().flatten().any(|k| k["kind"].is_null()))
                .filter_map(|d| d["pkg"].as_str().map(str::to_string))
                .collect();
            (node["id"].as_str().unwrap_or_default().to_string(), deps)
        })
        .collect()
}

fn names_by_id(meta: &Value) -> BTreeMap<String, String> {
    meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| (p["id"].as_str().unwrap_or_default().to_string(), p["name"].as_str().unwrap_or_default().to_string()))
        .collect()
}

/// Every path root -> ... -> a crate named in `forbidden`, through normal dependencies.
fn paths_to(
    root: &str,
    forbidden: &[&str],
    deps: &BTreeMap<String, Vec<String>>,
    names: &BTreeMap<String, String>,
) -> Vec<String> {
    let mut found = Vec::new();
    let mut seen = BTreeSet::new();
    let mut stack = vec![(root.to_string(), vec![names[root].clone()])];
    while let Some((id, path)) = stack.pop() {
        for dep in deps.get(&id).into_iter().flatten() {
            let name = names.get(dep).cloned().unwrap_or_else(|| "?".into());
            let mut p = path.clone();
            p.push(name.clone());
            if forbidden.contains(&name.as_str()) {
                found.push(p.join(" -> "));
            } else if seen.insert(dep.clone()) {
                stack.push((dep.clone(), p));
            }
        }
    }
    found
}

#[test]
fn algorithm_crates_do_not_depend_on_ros_dds_or_plotting() {
    let meta = metadata();
    let (deps, names) = (normal_deps(meta), names_by_id(meta));
    let algorithms: Vec<Member> =
        members(meta).into_iter().filter(|m| m.role.as_deref() == Some("algorithm")).collect();
    assert!(algorithms.len() >= 5, "only {} algorithm crates", algorithms.len());
    let violations: Vec<String> =
        algorithms.iter().flat_map(|m| paths_to(&m.id, FORBIDDEN_FOR_ALGORITHMS, &deps, &names)).collect();
    assert!(violations.is_empty(), "algorithm crates reach ROS/DDS or plotting:\n{}", violations.join("\n"));
}

#[test]
fn every_workspace_crate_declares_its_role() {
    let missing: Vec<String> = members(metadata())
        .into_iter()
        .filter(|m| !matches!(m.role.as_deref(), Some("algorithm" | "ros" | "tool")))
        .map(|m| m.name)
        .collect();
    assert!(missing.is_empty(), "crates without a [package.metadata.epc] role of algorithm, ros or tool: {missing:?}");
}

#[test]
fn crate_names_are_folder_names() {
    let wrong: Vec<String> = members(metadata())
        .into_iter()
        .filter(|m| m.dir != Path::new("msgs") && m.dir != Path::new("msgs/codegen"))
        .filter(|m| m.dir.file_name().and_then(|f| f.to_str()) != Some(m.name.as_str()))
        .map(|m| format!("{} in {}", m.name, m.dir.display()))
        .collect();
    assert!(wrong.is_empty(), "crate name != folder name: {wrong:?}");
}

#[test]
fn each_block_folder_holds_its_core_and_its_node_side_by_side() {
    let members = members(metadata());
    let root = workspace_root();
    let blocks: Vec<String> = std::fs::read_dir(root.join("nodes"))
        .expect("nodes/")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| n != "shared" && n != "tools")
        .collect();
    let mut problems = Vec::new();
    let mut implemented = 0;
    for block in &blocks {
        let inside: Vec<&Member> =
            members.iter().filter(|m| m.dir.starts_with(Path::new("nodes").join(block))).collect();
        if inside.is_empty() {
            if !root.join("nodes").join(block).join("README.md").exists() {
                problems.push(format!("nodes/{block}: no crates and no README for a block to come"));
            }
            continue;
        }
        let role = |name: &str| inside.iter().find(|m| m.name == name).and_then(|m| m.role.clone());
        let core = format!("{block}_core");
        if role(&core).as_deref() != Some("algorithm") {
            problems.push(format!("nodes/{block}: no algorithm crate {core}"));
        }
        // A block whose core exists and whose node is being written says so in its README.
        let readme = std::fs::read_to_string(root.join("nodes").join(block).join("README.md")).unwrap_or_default();
        if inside.len() == 1 && readme.contains(NODE_TO_COME) {
            continue;
        }
        implemented += 1;
        if role(block).as_deref() != Some("ros") {
            problems.push(format!("nodes/{block}: no ros crate {block}"));
        }
        if inside.len() != 2 {
            problems.push(format!("nodes/{block}: {} crates, expected {core} and {block}", inside.len()));
        }
    }
    assert!(implemented >= 4, "only {implemented} blocks implemented");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    for m in &members {
        if m.dir.starts_with("nodes/tools") {
            assert_eq!(m.role.as_deref(), Some("tool"), "{} is in nodes/tools", m.name);
        }
    }
}

#[test]
fn product_crates_do_not_depend_on_tools() {
    let meta = metadata();
    let members = members(meta);
    let (deps, names) = (normal_deps(meta), names_by_id(meta));
    let tools: Vec<&str> =
        members.iter().filter(|m| m.role.as_deref() == Some("tool")).map(|m| m.name.as_str()).collect();
    let violations: Vec<String> = members
        .iter()
        .filter(|m| matches!(m.role.as_deref(), Some("algorithm" | "ros")))
        .flat_map(|m| paths_to(&m.id, &tools, &deps, &names))
        .collect();
    assert!(violations.is_empty(), "product crates reach tools:\n{}", violations.join("\n"));
}
