//! `docgen`: the parameter reference tables of `docs/nodes/<node>.md`, generated from each
//! node's `NodeParams::declare` (the one place a parameter is described: name, type, default,
//! unit, range, read-only, meaning). Each page carries its table between two markers:
//!
//! ```text
//! <!-- BEGIN GENERATED: parameters (cargo run -p docgen) -->
//! ...
//! <!-- END GENERATED: parameters -->
//! ```
//!
//! `cargo run -p docgen` rewrites the blocks; `cargo run -p docgen -- --check` (and the test in
//! `tests/docs_agree.rs`) fails when a page and the declarations differ.

use std::path::{Path, PathBuf};

use anyhow::Context;
use epc_ros::params::markdown_table;

/// Start marker of a generated block.
pub const BEGIN: &str = "<!-- BEGIN GENERATED: parameters (cargo run -p docgen) -->";
/// End marker of a generated block.
pub const END: &str = "<!-- END GENERATED: parameters -->";

/// Every node's page and its generated parameter table.
pub fn tables() -> Vec<(&'static str, String)> {
    vec![
        ("arm_impedance", markdown_table::<arm_impedance::Params>()),
        ("base_controller", markdown_table::<base_controller::Params>()),
        ("cep_controller", markdown_table::<cep_controller::Params>()),
        ("kinematics_estimator", markdown_table::<kinematics_estimator::Params>()),
        ("mock_hardware", markdown_table::<mock_hardware::Params>()),
        ("visual_odometry", markdown_table::<visual_odometry::Params>()),
        ("click_ui", markdown_table::<click_ui::Params>()),
        ("epc_echo", markdown_table::<epc_echo::EchoParams>()),
    ]
}

/// The repository's `docs/nodes`.
pub fn docs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../docs/nodes")
}

/// `page` with its generated block replaced by `table`; an error if the markers are missing.
pub fn with_table(page: &str, table: &str) -> anyhow::Result<String> {
    let start = page.find(BEGIN).context("no BEGIN GENERATED marker")? + BEGIN.len();
    let end = page[start..].find(END).context("no END GENERATED marker")? + start;
    Ok(format!("{}\n{}{}", &page[..start], table, &page[end..]))
}

/// The pages whose block differs from the declarations (and, with `write`, rewrites them).
pub fn update(dir: &Path, write: bool) -> anyhow::Result<Vec<PathBuf>> {
    let mut stale = Vec::new();
    for (node, table) in tables() {
        let path = dir.join(format!("{node}.md"));
        let page = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        let new = with_table(&page, &table).with_context(|| path.display().to_string())?;
        if new != page {
            if write {
                std::fs::write(&path, &new).with_context(|| format!("writing {}", path.display()))?;
            }
            stale.push(path);
        }
    }
    Ok(stale)
}
