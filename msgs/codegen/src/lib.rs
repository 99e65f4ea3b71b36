//! Build-time code generator for `epc_msgs`: reads ROS 2 interface packages (`msg/`, `srv/`,
//! `action/` directories) and emits Rust types with ROS 2's CDR layout.
//!
//! The `.msg`/`.srv`/`.action` files are the single source of truth; the generated Rust is
//! never edited by hand (STYLE.md rule 6). The same files are built for Python by rosidl.

pub mod generate;
pub mod parse;

use std::path::{Path, PathBuf};

pub use generate::{generate, Interface, Package};

#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    #[error("{file}:{line}: {reason}")]
    Syntax { file: String, line: usize, reason: String },
    #[error("{type_name}: {reason}")]
    Generate { type_name: String, reason: String },
    #[error("{in_type}.{field}: unknown type {missing} (add its interface file)")]
    Unresolved { in_type: String, field: String, missing: String },
    #[error("reading {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
}

fn sorted_files(dir: &Path, ext: &str) -> Result<Vec<PathBuf>, CodegenError> {
    if !dir.is_dir() {
        return Ok(vec![]);
    }
    let entries = std::fs::read_dir(dir).map_err(|source| CodegenError::Io { path: dir.into(), source })?;
    let mut files: Vec<PathBuf> =
        entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|e| e == ext)).collect();
    files.sort();
    Ok(files)
}

fn read(path: &Path) -> Result<(String, String), CodegenError> {
    let text = std::fs::read_to_string(path).map_err(|source| CodegenError::Io { path: path.into(), source })?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok((stem, text))
}

/// Load the interface package `name` whose `msg/`, `srv/`, `action/` directories are in `dir`.
/// Returns the package and the files read (for `cargo:rerun-if-changed`).
pub fn load_package(name: &str, dir: &Path) -> Result<(Package, Vec<PathBuf>), CodegenError> {
    let mut package = Package { name: name.into(), interfaces: vec![] };
    let mut files = Vec::new();
    for path in sorted_files(&dir.join("msg"), "msg")? {
        let (stem, text) = read(&path)?;
        package.interfaces.push(Interface::Message(parse::parse_message(name, &stem, &text)?));
        files.push(path);
    }
    for path in sorted_files(&dir.join("srv"), "srv")? {
        let (stem, text) = read(&path)?;
        let mut parts = parse::parse_parts(name, &[&format!("{stem}_Request"), &format!("{stem}_Response")], &text)?;
        let response = parts.pop().expect("two parts");
        let request = parts.pop().expect("two parts");
        package.interfaces.push(Interface::Service { name: stem, request, response });
        files.push(path);
    }
    for path in sorted_files(&dir.join("action"), "action")? {
        let (stem, text) = read(&path)?;
        let mut parts = parse::parse_parts(
            name,
            &[&format!("{stem}_Goal"), &format!("{stem}_Result"), &format!("{stem}_Feedback")],
            &text,
        )?;
        let feedback = parts.pop().expect("three parts");
        let result = parts.pop().expect("three parts");
        let goal = parts.pop().expect("three parts");
        package.interfaces.push(Interface::Action { name: stem, goal, result, feedback });
        files.push(path);
    }
    Ok((package, files))
}
