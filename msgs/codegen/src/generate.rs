//! Rust code generation from parsed interface definitions.
//!
//! Each message becomes a `serde` struct whose fields are in `.msg` order, so that a CDR
//! serializer (RustDDS / `cdr-encoding`) produces exactly the bytes of ROS 2's rosidl
//! typesupport: primitives map to the Rust type of the same width, `T[]` and `T[<=N]` to
//! `Vec<T>` (u32 length prefix), `T[N]` to `[T; N]` (no prefix; `serde-big-array` above 32),
//! strings to `String`. A message without fields gets rosidl's
//! `structure_needs_at_least_one_member: uint8`, as rosidl does.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use crate::parse::{ArrayKind, BaseType, Constant, Field, FieldType, MessageSpec, Primitive};
use crate::CodegenError;

/// What one interface file becomes.
#[derive(Debug, Clone)]
pub enum Interface {
    Message(MessageSpec),
    /// Request and response.
    Service {
        name: String,
        request: MessageSpec,
        response: MessageSpec,
    },
    /// Goal, result, feedback.
    Action {
        name: String,
        goal: MessageSpec,
        result: MessageSpec,
        feedback: MessageSpec,
    },
}

/// All interfaces of one package.
#[derive(Debug, Clone, Default)]
pub struct Package {
    pub name: String,
    pub interfaces: Vec<Interface>,
}

const RUST_KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for", "if", "impl", "in",
    "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "self", "static", "struct", "super", "trait",
    "true", "type", "unsafe", "use", "where", "while", "async", "await", "dyn", "abstract", "become", "box", "do",
    "final", "macro", "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
];

fn field_ident(name: &str) -> String {
    if RUST_KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

fn write_doc(out: &mut String, indent: &str, doc: &[String]) {
    for line in doc {
        // Plain doc text: escape nothing, but never let a comment start a code fence.
        let line = line.replace("```", "'''");
        let _ = writeln!(out, "{indent}/// {}", line.trim_end());
    }
}

fn element_rust_type(base: &BaseType) -> String {
    match base {
        BaseType::Primitive(p) => p.rust_type().to_string(),
        BaseType::Nested { package, name } => format!("crate::{package}::msg::{name}"),
    }
}

fn rust_type(ty: &FieldType) -> String {
    let element = element_rust_type(&ty.base);
    match ty.array {
        ArrayKind::Single => element,
        ArrayKind::Unbounded | ArrayKind::Bounded(_) => format!("::std::vec::Vec<{element}>"),
        ArrayKind::Fixed(n) => format!("[{element}; {n}]"),
    }
}

fn primitive_literal(p: Primitive, value: &str) -> Result<String, String> {
    let v = value.trim();
    Ok(match p {
        Primitive::Bool => match v.to_ascii_lowercase().as_str() {
            "true" | "1" => "true".into(),
            "false" | "0" => "false".into(),
            _ => return Err(format!("bad bool `{v}`")),
        },
        Primitive::Float32 | Primitive::Float64 => {
            let f: f64 = v.parse().map_err(|_| format!("bad float `{v}`"))?;
            if !f.is_finite() {
                return Err(format!("non-finite float `{v}`"));
            }
            format!("{f:?}")
        }
        Primitive::String => {
            let unquoted = if (v.starts_with('"') && v.ends_with('"') && v.len() >= 2)
                || (v.starts_with('\'') && v.ends_with('\'') && v.len() >= 2)
            {
                &v[1..v.len() - 1]
            } else {
                v
            };
            format!("{unquoted:?}")
        }
        _ => {
            let i: i128 = if let Some(hex) = v.strip_prefix("0x") {
                i128::from_str_radix(hex, 16).map_err(|_| format!("bad integer `{v}`"))?
            } else {
                v.parse().map_err(|_| format!("bad integer `{v}`"))?
            };
            format!("{i}")
        }
    })
}

fn default_expr(field: &Field) -> Result<String, String> {
    let ty = &field.ty;
    if let (Some(value), BaseType::Primitive(p)) = (&field.default, &ty.base) {
        let p = *p;
        return match ty.array {
            ArrayKind::Single => {
                let lit = primitive_literal(p, value)?;
                Ok(if p == Primitive::String { format!("::std::string::String::from({lit})") } else { lit })
            }
            _ => {
                let inner = value
                    .trim()
                    .strip_prefix('[')
                    .and_then(|s| s.strip_suffix(']'))
                    .ok_or_else(|| format!("array default must be [..], got `{value}`"))?;
                let items: Result<Vec<String>, String> = inner
                    .split(',')
                    .map(str::trim)
                    .filter(|s| !s.is_empty())
                    .map(|s| {
                        primitive_literal(p, s).map(|lit| {
                            if p == Primitive::String {
                                format!("::std::string::String::from({lit})")
                            } else {
                                lit
                            }
                        })
                    })
                    .collect();
                let items = items?.join(", ");
                Ok(match ty.array {
                    ArrayKind::Fixed(_) => format!("[{items}]"),
                    _ => format!("::std::vec![{items}]"),
                })
            }
        };
    }
    Ok(match ty.array {
        ArrayKind::Single => "::core::default::Default::default()".into(),
        ArrayKind::Unbounded | ArrayKind::Bounded(_) => "::std::vec::Vec::new()".into(),
        ArrayKind::Fixed(_) => "::std::array::from_fn(|_| ::core::default::Default::default())".into(),
    })
}

fn constant_item(c: &Constant) -> Result<String, String> {
    let lit = primitive_literal(c.ty, &c.value)?;
    let ty = if c.ty == Primitive::String { "&'static str" } else { c.ty.rust_type() };
    Ok(format!("pub const {}: {ty} = {lit};", c.name))
}

/// Generate one struct. `rust_name` is the struct's Rust name, `ros_name` the ROS type name
/// (`Foo`, `Foo_Request`, `Foo_Goal`, ...), `kind` the module (`msg`, `srv`, `action`).
fn generate_struct(
    out: &mut String,
    spec: &MessageSpec,
    rust_name: &str,
    ros_name: &str,
    kind: &str,
) -> Result<(), CodegenError> {
    let err = |reason: String| CodegenError::Generate { type_name: format!("{}/{ros_name}", spec.package), reason };
    let indent = "        ";
    let mut doc = spec.doc.clone();
    if !doc.is_empty() {
        doc.push(String::new());
    }
    doc.push(format!(
        "ROS 2 type `{}/{kind}/{ros_name}`; generated from the interface file, do not edit.",
        spec.package
    ));
    write_doc(out, indent, &doc);
    let _ = writeln!(out, "{indent}#[derive(Debug, Clone, PartialEq, ::serde::Serialize, ::serde::Deserialize)]");
    let _ = writeln!(out, "{indent}pub struct {rust_name} {{");
    let mut defaults = Vec::new();
    if spec.fields.is_empty() {
        let _ = writeln!(out, "{indent}    /// rosidl's placeholder member of an empty structure.");
        let _ = writeln!(out, "{indent}    pub structure_needs_at_least_one_member: u8,");
        defaults.push(("structure_needs_at_least_one_member".to_string(), "0".to_string()));
    }
    for field in &spec.fields {
        let mut doc = field.doc.clone();
        if let ArrayKind::Bounded(n) = field.ty.array {
            doc.push(format!("At most {n} elements (not enforced on encode)."));
        }
        if let Some(n) = field.ty.string_bound {
            doc.push(format!("At most {n} characters (not enforced on encode)."));
        }
        write_doc(out, &format!("{indent}    "), &doc);
        if matches!(field.ty.array, ArrayKind::Fixed(n) if n > 32) {
            let _ = writeln!(out, "{indent}    #[serde(with = \"::serde_big_array::BigArray\")]");
        }
        let ident = field_ident(&field.name);
        let _ = writeln!(out, "{indent}    pub {ident}: {},", rust_type(&field.ty));
        defaults.push((ident, default_expr(field).map_err(err)?));
    }
    let _ = writeln!(out, "{indent}}}");
    if !spec.constants.is_empty() {
        let _ = writeln!(out, "{indent}impl {rust_name} {{");
        for c in &spec.constants {
            write_doc(out, &format!("{indent}    "), &c.doc);
            let _ = writeln!(out, "{indent}    {}", constant_item(c).map_err(err)?);
        }
        let _ = writeln!(out, "{indent}}}");
    }
    let _ = writeln!(out, "{indent}impl ::core::default::Default for {rust_name} {{");
    let _ = writeln!(out, "{indent}    fn default() -> Self {{");
    let _ = writeln!(out, "{indent}        Self {{");
    for (ident, expr) in defaults {
        let _ = writeln!(out, "{indent}            {ident}: {expr},");
    }
    let _ = writeln!(out, "{indent}        }}\n{indent}    }}\n{indent}}}");
    let _ = writeln!(out, "{indent}impl ::ros2_client::Message for {rust_name} {{}}");
    let _ = writeln!(
        out,
        "{indent}impl crate::RosMessage for {rust_name} {{\n{indent}    const PACKAGE: &'static str = \"{}\";\n\
         {indent}    const KIND: &'static str = \"{kind}\";\n{indent}    const NAME: &'static str = \"{ros_name}\";\n{indent}}}",
        spec.package
    );
    Ok(())
}

/// Generate the Rust source for all packages. Fails if a nested type does not resolve.
pub fn generate(packages: &[Package]) -> Result<String, CodegenError> {
    // Resolve every nested reference against the known messages.
    let mut known: BTreeSet<(String, String)> = BTreeSet::new();
    for p in packages {
        for i in &p.interfaces {
            if let Interface::Message(m) = i {
                known.insert((p.name.clone(), m.name.clone()));
            }
        }
    }
    for p in packages {
        for i in &p.interfaces {
            let specs: Vec<&MessageSpec> = match i {
                Interface::Message(m) => vec![m],
                Interface::Service { request, response, .. } => vec![request, response],
                Interface::Action { goal, result, feedback, .. } => vec![goal, result, feedback],
            };
            for s in specs {
                for f in &s.fields {
                    if let BaseType::Nested { package, name } = &f.ty.base {
                        if !known.contains(&(package.clone(), name.clone())) {
                            return Err(CodegenError::Unresolved {
                                in_type: format!("{}/{}", s.package, s.name),
                                field: f.name.clone(),
                                missing: format!("{package}/{name}"),
                            });
                        }
                    }
                }
            }
        }
    }

    let mut out = String::new();
    out.push_str("// @generated by epc_msgs_codegen from the interface files. Do not edit.\n");
    let mut registry: Vec<String> = Vec::new();
    let mut by_package: BTreeMap<&str, &Package> = BTreeMap::new();
    for p in packages {
        by_package.insert(&p.name, p);
    }
    for (name, p) in by_package {
        let _ = writeln!(out, "#[allow(clippy::all, non_snake_case, unused_imports)]\npub mod {name} {{");
        let mut msgs = String::new();
        let mut srvs = String::new();
        let mut actions = String::new();
        for i in &p.interfaces {
            match i {
                Interface::Message(m) => {
                    generate_struct(&mut msgs, m, &m.name, &m.name, "msg")?;
                    registry.push(format!("{name}, msg, {}", m.name));
                }
                Interface::Service { name: srv, request, response } => {
                    generate_struct(&mut srvs, request, &format!("{srv}Request"), &format!("{srv}_Request"), "srv")?;
                    generate_struct(&mut srvs, response, &format!("{srv}Response"), &format!("{srv}_Response"), "srv")?;
                    let _ = writeln!(
                        srvs,
                        "        /// The `{name}/srv/{srv}` service type.\n        #[derive(Debug, Clone, Copy, Default)]\n        pub struct {srv};\n\
                         impl crate::RosService for {srv} {{\n            type Request = {srv}Request;\n            type Response = {srv}Response;\n\
                         const PACKAGE: &'static str = \"{name}\";\n            const NAME: &'static str = \"{srv}\";\n        }}"
                    );
                    registry.push(format!("{name}, srv, {srv}Request"));
                    registry.push(format!("{name}, srv, {srv}Response"));
                }
                Interface::Action { name: action, goal, result, feedback } => {
                    generate_struct(&mut actions, goal, &format!("{action}Goal"), &format!("{action}_Goal"), "action")?;
                    generate_struct(
                        &mut actions,
                        result,
                        &format!("{action}Result"),
                        &format!("{action}_Result"),
                        "action",
                    )?;
                    generate_struct(
                        &mut actions,
                        feedback,
                        &format!("{action}Feedback"),
                        &format!("{action}_Feedback"),
                        "action",
                    )?;
                    let _ = writeln!(
                        actions,
                        "        /// The `{name}/action/{action}` action type.\n        #[derive(Debug, Clone, Copy, Default)]\n        pub struct {action};\n\
                         impl crate::RosAction for {action} {{\n            type Goal = {action}Goal;\n            type Result = {action}Result;\n\
                         type Feedback = {action}Feedback;\n            const PACKAGE: &'static str = \"{name}\";\n            const NAME: &'static str = \"{action}\";\n        }}"
                    );
                    for part in ["Goal", "Result", "Feedback"] {
                        registry.push(format!("{name}, action, {action}{part}"));
                    }
                }
            }
        }
        for (module, body) in [("msg", msgs), ("srv", srvs), ("action", actions)] {
            if !body.is_empty() {
                let _ = writeln!(out, "    /// `{name}` {module} types.\n    pub mod {module} {{\n{body}    }}");
            }
        }
        out.push_str("}\n");
    }
    out.push_str(
        "/// Calls `$m!(package, kind, RustType)` once for every generated message struct (messages,\n\
         /// service requests/responses, action goals/results/feedbacks). Used by golden tests.\n\
         #[macro_export]\nmacro_rules! for_each_message_type {\n    ($m:ident) => {\n",
    );
    for r in registry {
        let _ = writeln!(out, "        $m!({r});");
    }
    out.push_str("    };\n}\n");
    Ok(out)
}
