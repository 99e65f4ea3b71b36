//! Parser for the ROS 2 interface definition language (`.msg`, `.srv`, `.action`).
//!
//! Follows the grammar of `rosidl_adapter.parser` (ROS 2 design article "Interface definition
//! and language mapping"): one field or constant per line, `#` comments, `---` separating the
//! parts of services (request / response) and actions (goal / result / feedback).
//!
//! Supported: all primitive types, `string` and bounded `string<=N`, unbounded `T[]`, fixed
//! `T[N]` and bounded `T[<=N]` arrays, nested `pkg/Type` and same-package `Type` references,
//! `Header` as `std_msgs/Header`, constants `TYPE NAME=value` and field defaults `TYPE name value`.
//! `wstring` is rejected: its CDR encoding differs and no interface of this project uses it.

use crate::CodegenError;

/// A primitive ROS 2 type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    Bool,
    Byte,
    Char,
    Int8,
    Uint8,
    Int16,
    Uint16,
    Int32,
    Uint32,
    Int64,
    Uint64,
    Float32,
    Float64,
    String,
}

impl Primitive {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "bool" => Self::Bool,
            "byte" => Self::Byte,
            "char" => Self::Char,
            "int8" => Self::Int8,
            "uint8" => Self::Uint8,
            "int16" => Self::Int16,
            "uint16" => Self::Uint16,
            "int32" => Self::Int32,
            "uint32" => Self::Uint32,
            "int64" => Self::Int64,
            "uint64" => Self::Uint64,
            "float32" => Self::Float32,
            "float64" => Self::Float64,
            "string" => Self::String,
            _ => return None,
        })
    }

    /// The Rust type with the same CDR encoding.
    pub fn rust_type(self) -> &'static str {
        match self {
            Self::Bool => "bool",
            Self::Byte | Self::Char | Self::Uint8 => "u8",
            Self::Int8 => "i8",
            Self::Int16 => "i16",
            Self::Uint16 => "u16",
            Self::Int32 => "i32",
            Self::Uint32 => "u32",
            Self::Int64 => "i64",
            Self::Uint64 => "u64",
            Self::Float32 => "f32",
            Self::Float64 => "f64",
            Self::String => "::std::string::String",
        }
    }

    pub fn is_float(self) -> bool {
        matches!(self, Self::Float32 | Self::Float64)
    }
}

/// The element type of a field, before any array suffix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BaseType {
    Primitive(Primitive),
    /// A message type: package and name.
    Nested {
        package: String,
        name: String,
    },
}

/// Array-ness of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    Single,
    /// `T[]`
    Unbounded,
    /// `T[<=N]`: encoded like `T[]`; the bound is documented, not enforced.
    Bounded(usize),
    /// `T[N]`
    Fixed(usize),
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldType {
    pub base: BaseType,
    pub array: ArrayKind,
    /// `string<=N`: the bound, documented only.
    pub string_bound: Option<usize>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub ty: FieldType,
    /// Default value as written in the file (primitives only), e.g. `1.5`, `[1, 2]`, `"abc"`.
    pub default: Option<String>,
    /// The comment lines directly above the field and the trailing comment on its line.
    pub doc: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub ty: Primitive,
    pub value: String,
    pub doc: Vec<String>,
}

/// One message: a `.msg` file, or one part of a `.srv` / `.action`.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageSpec {
    pub package: String,
    pub name: String,
    pub fields: Vec<Field>,
    pub constants: Vec<Constant>,
    /// Leading comment block of the file or part.
    pub doc: Vec<String>,
}

/// Parse the text of one `.msg` file.
pub fn parse_message(package: &str, name: &str, text: &str) -> Result<MessageSpec, CodegenError> {
    let parts = parse_parts(package, &[name], text)?;
    parts.into_iter().next().ok_or_else(|| CodegenError::Syntax {
        file: format!("{package}/{name}"),
        line: 0,
        reason: "empty".into(),
    })
}

/// Parse a file made of `---`-separated parts, naming them `names` in order.
pub fn parse_parts(package: &str, names: &[&str], text: &str) -> Result<Vec<MessageSpec>, CodegenError> {
    let file = format!("{package}/{}", names.first().copied().unwrap_or(""));
    let mut parts: Vec<MessageSpec> = Vec::new();
    let mut current =
        MessageSpec { package: package.into(), name: names[0].into(), fields: vec![], constants: vec![], doc: vec![] };
    let mut pending_doc: Vec<String> = Vec::new();
    let mut seen_item = false;
    for (index, raw_line) in text.lines().enumerate() {
        let line_no = index + 1;
        let syntax = |reason: String| CodegenError::Syntax { file: file.clone(), line: line_no, reason };
        let trimmed = raw_line.trim();
        if trimmed == "---" {
            if !seen_item && current.doc.is_empty() {
                current.doc = std::mem::take(&mut pending_doc);
            }
            pending_doc.clear();
            parts.push(current);
            let Some(next_name) = names.get(parts.len()) else {
                return Err(syntax(format!("more than {} parts", names.len())));
            };
            current = MessageSpec {
                package: package.into(),
                name: (*next_name).into(),
                fields: vec![],
                constants: vec![],
                doc: vec![],
            };
            seen_item = false;
            continue;
        }
        let (content, comment) = split_comment(raw_line);
        let content = content.trim();
        if content.is_empty() {
            match comment {
                Some(c) => pending_doc.push(c.trim().to_string()),
                None => {
                    // A blank line ends a leading comment block.
                    if !seen_item && current.doc.is_empty() && !pending_doc.is_empty() {
                        current.doc = std::mem::take(&mut pending_doc);
                    }
                    pending_doc.clear();
                }
            }
            continue;
        }
        seen_item = true;
        let mut doc = std::mem::take(&mut pending_doc);
        if let Some(c) = comment {
            let c = c.trim();
            if !c.is_empty() {
                doc.push(c.to_string());
            }
        }
        let (type_token, rest) = split_first_token(content).ok_or_else(|| syntax("expected `TYPE name`".into()))?;
        let ty = parse_type(package, type_token).map_err(syntax)?;
        // Constant: `TYPE NAME=value` (spaces allowed around '=').
        if let Some(eq) = rest.find('=') {
            let name = rest[..eq].trim();
            let value = rest[eq + 1..].trim();
            let BaseType::Primitive(p) = ty.base else {
                return Err(syntax("constants must be primitive".into()));
            };
            if ty.array != ArrayKind::Single {
                return Err(syntax("array constants are not supported".into()));
            }
            check_identifier(name, true).map_err(syntax)?;
            current.constants.push(Constant { name: name.into(), ty: p, value: value.into(), doc });
            continue;
        }
        let (name, default) = match split_first_token(rest) {
            Some((n, d)) => (n, if d.trim().is_empty() { None } else { Some(d.trim().to_string()) }),
            None => return Err(syntax("missing field name".into())),
        };
        check_identifier(name, false).map_err(syntax)?;
        if default.is_some() && !matches!(ty.base, BaseType::Primitive(_)) {
            return Err(syntax("defaults are only allowed for primitive fields".into()));
        }
        current.fields.push(Field { name: name.into(), ty, default, doc });
    }
    if !seen_item && current.doc.is_empty() {
        current.doc = pending_doc;
    }
    parts.push(current);
    if parts.len() != names.len() {
        return Err(CodegenError::Syntax {
            file,
            line: 0,
            reason: format!("expected {} parts separated by ---, found {}", names.len(), parts.len()),
        });
    }
    Ok(parts)
}

/// Split off a `#` comment, ignoring `#` inside quoted strings.
fn split_comment(line: &str) -> (&str, Option<&str>) {
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"') | (None, '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') => return (&line[..i], Some(&line[i + 1..])),
            _ => {}
        }
    }
    (line, None)
}

fn split_first_token(s: &str) -> Option<(&str, &str)> {
    let s = s.trim_start();
    if s.is_empty() {
        return None;
    }
    match s.find(char::is_whitespace) {
        Some(i) => Some((&s[..i], s[i..].trim_start())),
        None => Some((s, "")),
    }
}

fn check_identifier(name: &str, constant: bool) -> Result<(), String> {
    let ok_first =
        name.chars().next().is_some_and(|c| if constant { c.is_ascii_uppercase() } else { c.is_ascii_lowercase() });
    let ok_rest = name.chars().all(|c| {
        c == '_' || c.is_ascii_digit() || if constant { c.is_ascii_uppercase() } else { c.is_ascii_lowercase() }
    });
    if ok_first && ok_rest && !name.ends_with('_') && !name.contains("__") {
        Ok(())
    } else if constant {
        Err(format!("`{name}` is not a valid constant name (UPPER_CASE)"))
    } else {
        Err(format!("`{name}` is not a valid field name (lower_snake_case)"))
    }
}

fn parse_type(package: &str, token: &str) -> Result<FieldType, String> {
    let (element, array) = match token.find('[') {
        Some(open) => {
            let close = token
                .rfind(']')
                .filter(|&c| c == token.len() - 1)
                .ok_or_else(|| format!("bad array type `{token}`"))?;
            let inner = &token[open + 1..close];
            let array = if inner.is_empty() {
                ArrayKind::Unbounded
            } else if let Some(bound) = inner.strip_prefix("<=") {
                ArrayKind::Bounded(bound.parse().map_err(|_| format!("bad bound in `{token}`"))?)
            } else {
                ArrayKind::Fixed(inner.parse().map_err(|_| format!("bad size in `{token}`"))?)
            };
            (&token[..open], array)
        }
        None => (token, ArrayKind::Single),
    };
    let (element, string_bound) = match element.split_once("<=") {
        Some((base, bound)) if base == "string" => {
            (base, Some(bound.parse().map_err(|_| format!("bad string bound in `{token}`"))?))
        }
        Some(_) => return Err(format!("only strings can be bounded: `{token}`")),
        None => (element, None),
    };
    if element == "wstring" {
        return Err("wstring is not supported".into());
    }
    let base = if let Some(p) = Primitive::from_name(element) {
        BaseType::Primitive(p)
    } else if element == "Header" {
        BaseType::Nested { package: "std_msgs".into(), name: "Header".into() }
    } else if let Some((pkg, name)) = element.split_once('/') {
        check_type_name(name)?;
        BaseType::Nested { package: pkg.into(), name: name.into() }
    } else {
        check_type_name(element)?;
        BaseType::Nested { package: package.into(), name: element.into() }
    };
    Ok(FieldType { base, array, string_bound })
}

fn check_type_name(name: &str) -> Result<(), String> {
    if name.chars().next().is_some_and(|c| c.is_ascii_uppercase()) && name.chars().all(|c| c.is_ascii_alphanumeric()) {
        Ok(())
    } else {
        Err(format!("unknown type `{name}`"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_fields_constants_defaults_and_arrays() {
        let text = "# Leading doc\n\nuint8 KIND_A=1 # first\nstring NAME = \"x # y\"\nHeader header\n\
                    float64[36] covariance\ngeometry_msgs/Point[] points # the points\nint32 n 5\nstring<=8 s\nuint8[<=4] b\n";
        let m = parse_message("pkg", "Msg", text).unwrap();
        assert_eq!(m.doc, vec!["Leading doc"]);
        assert_eq!(m.constants.len(), 2);
        assert_eq!(m.constants[0].value, "1");
        assert_eq!(m.constants[1].value, "\"x # y\"");
        assert_eq!(m.fields.len(), 6);
        assert_eq!(m.fields[0].ty.base, BaseType::Nested { package: "std_msgs".into(), name: "Header".into() });
        assert_eq!(m.fields[1].ty.array, ArrayKind::Fixed(36));
        assert_eq!(m.fields[2].ty.array, ArrayKind::Unbounded);
        assert_eq!(m.fields[2].doc, vec!["the points"]);
        assert_eq!(m.fields[3].default.as_deref(), Some("5"));
        assert_eq!(m.fields[4].ty.string_bound, Some(8));
        assert_eq!(m.fields[5].ty.array, ArrayKind::Bounded(4));
    }

    #[test]
    fn splits_service_and_action_parts() {
        let parts = parse_parts("p", &["Goal", "Result", "Feedback"], "int32 a\n---\nbool ok\n---\n").unwrap();
        assert_eq!(parts.len(), 3);
        assert_eq!(parts[1].fields[0].name, "ok");
        assert!(parts[2].fields.is_empty());
        assert!(parse_parts("p", &["Request", "Response"], "int32 a\n").is_err());
    }

    #[test]
    fn rejects_bad_names_and_types() {
        assert!(parse_message("p", "M", "int32 BadName\n").is_err());
        assert!(parse_message("p", "M", "wstring w\n").is_err());
        assert!(parse_message("p", "M", "lowercase_type x\n").is_err());
        assert!(parse_message("p", "M", "float64[x] y\n").is_err());
        assert!(parse_message("p", "M", "geometry_msgs/Point p 3\n").is_err());
    }
}
