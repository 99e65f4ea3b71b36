//! Parameters: declared once per node with default, unit, description and range
//! ([`ParamSpec`]); loaded at start from params files in the standard ROS 2 format
//! (`node_name: ros__parameters: {...}`, with `/**` and `/ns/node` keys) and `-p` overrides;
//! validated as a whole by the node's parameter struct ([`NodeParams::from_values`]) so that a
//! set that would make the node inconsistent is refused with the reason; published to the node
//! as an immutable snapshot (`Arc<P>`) that control loops read once per cycle.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, RwLock};

use tokio::sync::watch;

/// A parameter value, with ROS 2's parameter types.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    ByteArray(Vec<u8>),
    BoolArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

/// rcl_interfaces/msg/ParameterType constants.
pub mod param_type {
    pub const NOT_SET: u8 = 0;
    pub const BOOL: u8 = 1;
    pub const INTEGER: u8 = 2;
    pub const DOUBLE: u8 = 3;
    pub const STRING: u8 = 4;
    pub const BYTE_ARRAY: u8 = 5;
    pub const BOOL_ARRAY: u8 = 6;
    pub const INTEGER_ARRAY: u8 = 7;
    pub const DOUBLE_ARRAY: u8 = 8;
    pub const STRING_ARRAY: u8 = 9;
}

impl ParamValue {
    /// rcl_interfaces ParameterType of this value.
    pub fn type_id(&self) -> u8 {
        use param_type::*;
        match self {
            Self::Bool(_) => BOOL,
            Self::Integer(_) => INTEGER,
            Self::Double(_) => DOUBLE,
            Self::String(_) => STRING,
            Self::ByteArray(_) => BYTE_ARRAY,
            Self::BoolArray(_) => BOOL_ARRAY,
            Self::IntegerArray(_) => INTEGER_ARRAY,
            Self::DoubleArray(_) => DOUBLE_ARRAY,
            Self::StringArray(_) => STRING_ARRAY,
        }
    }

    pub fn type_name(&self) -> &'static str {
        match self {
            Self::Bool(_) => "bool",
            Self::Integer(_) => "integer",
            Self::Double(_) => "double",
            Self::String(_) => "string",
            Self::ByteArray(_) => "byte array",
            Self::BoolArray(_) => "bool array",
            Self::IntegerArray(_) => "integer array",
            Self::DoubleArray(_) => "double array",
            Self::StringArray(_) => "string array",
        }
    }

    /// Parse a value written in YAML, as `-p name:=value` and params files do.
    pub fn from_yaml_str(text: &str) -> Result<Self, String> {
        let yaml: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| format!("`{text}` is not valid YAML: {e}"))?;
        Self::from_yaml(&yaml)
    }

    pub fn from_yaml(yaml: &serde_yaml::Value) -> Result<Self, String> {
        use serde_yaml::Value as Y;
        Ok(match yaml {
            Y::Bool(b) => Self::Bool(*b),
            Y::Number(n) if n.is_i64() => Self::Integer(n.as_i64().unwrap_or_default()),
            Y::Number(n) => Self::Double(n.as_f64().ok_or_else(|| format!("{n} is out of range"))?),
            Y::String(s) => Self::String(s.clone()),
            Y::Sequence(items) if items.is_empty() => {
                return Err("an empty list has no type; give at least one element".into())
            }
            Y::Sequence(items) => {
                let values: Result<Vec<ParamValue>, String> = items.iter().map(Self::from_yaml).collect();
                let values = values?;
                let all = |f: fn(&ParamValue) -> bool| values.iter().all(f);
                if all(|v| matches!(v, Self::Bool(_))) {
                    Self::BoolArray(
                        values.iter().filter_map(|v| if let Self::Bool(b) = v { Some(*b) } else { None }).collect(),
                    )
                } else if all(|v| matches!(v, Self::Integer(_))) {
                    Self::IntegerArray(
                        values.iter().filter_map(|v| if let Self::Integer(i) = v { Some(*i) } else { None }).collect(),
                    )
                } else if all(|v| matches!(v, Self::Integer(_) | Self::Double(_))) {
                    Self::DoubleArray(
                        values
                            .iter()
                            .filter_map(|v| match v {
                                Self::Integer(i) => Some(*i as f64),
                                Self::Double(d) => Some(*d),
                                _ => None,
                            })
                            .collect(),
                    )
                } else if all(|v| matches!(v, Self::String(_))) {
                    Self::StringArray(
                        values
                            .iter()
                            .filter_map(|v| if let Self::String(s) = v { Some(s.clone()) } else { None })
                            .collect(),
                    )
                } else {
                    return Err("list elements must all have the same type".into());
                }
            }
            Y::Null => return Err("empty value".into()),
            Y::Mapping(_) => return Err("a mapping is not a parameter value".into()),
            Y::Tagged(t) => Self::from_yaml(&t.value)?,
        })
    }

    /// Convert `self` to the declared type of `like`, accepting integers for doubles (and
    /// integer arrays for double arrays), as a user typing `-p gain:=2` means 2.0.
    fn coerce_to(self, like: &ParamValue) -> Result<ParamValue, String> {
        match (self, like) {
            (Self::Integer(i), Self::Double(_)) => Ok(Self::Double(i as f64)),
            (Self::IntegerArray(v), Self::DoubleArray(_)) => {
                Ok(Self::DoubleArray(v.into_iter().map(|i| i as f64).collect()))
            }
            (v, like) if v.type_id() == like.type_id() => Ok(v),
            (v, like) => Err(format!("expected a {}, got a {} ({v:?})", like.type_name(), v.type_name())),
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(v) => write!(f, "{v}"),
            Self::Integer(v) => write!(f, "{v}"),
            Self::Double(v) => write!(f, "{v}"),
            Self::String(v) => write!(f, "{v:?}"),
            Self::ByteArray(v) => write!(f, "{v:?}"),
            Self::BoolArray(v) => write!(f, "{v:?}"),
            Self::IntegerArray(v) => write!(f, "{v:?}"),
            Self::DoubleArray(v) => write!(f, "{v:?}"),
            Self::StringArray(v) => write!(f, "{v:?}"),
        }
    }
}

/// A numeric range, inclusive, as rcl_interfaces' FloatingPointRange / IntegerRange.
#[derive(Debug, Clone, PartialEq)]
pub enum Range {
    Double { min: f64, max: f64 },
    Integer { min: i64, max: i64 },
}

/// The declaration of one parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    pub name: String,
    pub default: ParamValue,
    /// Unit, e.g. `Nm/rad`, `s`, `m`; empty for none.
    pub unit: String,
    pub description: String,
    /// Checked on every set; applied to each element of arrays.
    pub range: Option<Range>,
    /// Settable only at start (command line, params file), not at run time.
    pub read_only: bool,
}

impl ParamSpec {
    pub fn new(name: &str, default: ParamValue, unit: &str, description: &str) -> Self {
        Self {
            name: name.into(),
            default,
            unit: unit.into(),
            description: description.into(),
            range: None,
            read_only: false,
        }
    }
    pub fn double(name: &str, default: f64, unit: &str, description: &str) -> Self {
        Self::new(name, ParamValue::Double(default), unit, description)
    }
    pub fn integer(name: &str, default: i64, unit: &str, description: &str) -> Self {
        Self::new(name, ParamValue::Integer(default), unit, description)
    }
    pub fn bool(name: &str, default: bool, description: &str) -> Self {
        Self::new(name, ParamValue::Bool(default), "", description)
    }
    pub fn string(name: &str, default: &str, description: &str) -> Self {
        Self::new(name, ParamValue::String(default.into()), "", description)
    }
    pub fn double_array(name: &str, default: &[f64], unit: &str, description: &str) -> Self {
        Self::new(name, ParamValue::DoubleArray(default.to_vec()), unit, description)
    }
    pub fn range(mut self, min: f64, max: f64) -> Self {
        self.range = Some(match self.default {
            ParamValue::Integer(_) | ParamValue::IntegerArray(_) => Range::Integer { min: min as i64, max: max as i64 },
            _ => Range::Double { min, max },
        });
        self
    }
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }

    /// Check type (with int-to-double coercion) and range; return the value to store.
    pub fn check(&self, value: ParamValue) -> Result<ParamValue, String> {
        let value = value.coerce_to(&self.default)?;
        let out_of = |v: String| Err(format!("{v} is outside [{}]", self.range_text()));
        match (&self.range, &value) {
            (Some(Range::Double { min, max }), ParamValue::Double(v)) if !(v >= min && v <= max) => {
                out_of(v.to_string())
            }
            (Some(Range::Double { min, max }), ParamValue::DoubleArray(vs)) => {
                match vs.iter().find(|v| !(*v >= min && *v <= max)) {
                    Some(v) => out_of(v.to_string()),
                    None => Ok(value),
                }
            }
            (Some(Range::Integer { min, max }), ParamValue::Integer(v)) if !(v >= min && v <= max) => {
                out_of(v.to_string())
            }
            (Some(Range::Integer { min, max }), ParamValue::IntegerArray(vs)) => {
                match vs.iter().find(|v| !(*v >= min && *v <= max)) {
                    Some(v) => out_of(v.to_string()),
                    None => Ok(value),
                }
            }
            (_, ParamValue::Double(v)) if !v.is_finite() => Err(format!("{v} is not finite")),
            (_, ParamValue::DoubleArray(vs)) if vs.iter().any(|v| !v.is_finite()) => Err("non-finite element".into()),
            _ => Ok(value),
        }
    }

    fn range_text(&self) -> String {
        match &self.range {
            Some(Range::Double { min, max }) => format!("{min}, {max}"),
            Some(Range::Integer { min, max }) => format!("{min}, {max}"),
            None => String::new(),
        }
    }

    /// The description as the ROS 2 parameter services show it: `[unit] text`.
    pub fn full_description(&self) -> String {
        if self.unit.is_empty() {
            self.description.clone()
        } else {
            format!("[{}] {}", self.unit, self.description)
        }
    }
}

/// A complete set of parameter values, keyed by name, with typed accessors that name the
/// parameter in their errors.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamValues(pub BTreeMap<String, ParamValue>);

impl ParamValues {
    pub fn get(&self, name: &str) -> Result<&ParamValue, String> {
        self.0.get(name).ok_or_else(|| format!("parameter `{name}` is not declared"))
    }
    pub fn f64(&self, name: &str) -> Result<f64, String> {
        match self.get(name)? {
            ParamValue::Double(v) => Ok(*v),
            ParamValue::Integer(v) => Ok(*v as f64),
            v => Err(format!("`{name}` must be a double, is a {}", v.type_name())),
        }
    }
    pub fn i64(&self, name: &str) -> Result<i64, String> {
        match self.get(name)? {
            ParamValue::Integer(v) => Ok(*v),
            v => Err(format!("`{name}` must be an integer, is a {}", v.type_name())),
        }
    }
    pub fn bool(&self, name: &str) -> Result<bool, String> {
        match self.get(name)? {
            ParamValue::Bool(v) => Ok(*v),
            v => Err(format!("`{name}` must be a bool, is a {}", v.type_name())),
        }
    }
    pub fn string(&self, name: &str) -> Result<String, String> {
        match self.get(name)? {
            ParamValue::String(v) => Ok(v.clone()),
            v => Err(format!("`{name}` must be a string, is a {}", v.type_name())),
        }
    }
    pub fn f64_array(&self, name: &str) -> Result<Vec<f64>, String> {
        match self.get(name)? {
            ParamValue::DoubleArray(v) => Ok(v.clone()),
            v => Err(format!("`{name}` must be a double array, is a {}", v.type_name())),
        }
    }
    /// A double array of exactly `N` elements.
    pub fn f64_n<const N: usize>(&self, name: &str) -> Result<[f64; N], String> {
        let v = self.f64_array(name)?;
        v.as_slice().try_into().map_err(|_| format!("`{name}` must have {N} elements, has {}", v.len()))
    }
}

/// A node's parameter struct: one per node, with its declarations and a constructor that
/// validates a complete set of values (cross-field rules included).
pub trait NodeParams: Clone + Send + Sync + std::fmt::Debug + 'static {
    /// Every parameter of the node, declared once.
    fn declare() -> Vec<ParamSpec>;
    /// Build the typed struct from a complete set of values, or say what is wrong.
    fn from_values(values: &ParamValues) -> Result<Self, String>;
}

/// A node without parameters of its own.
#[derive(Debug, Clone, Default)]
pub struct NoParams;

impl NodeParams for NoParams {
    fn declare() -> Vec<ParamSpec> {
        vec![]
    }
    fn from_values(_: &ParamValues) -> Result<Self, String> {
        Ok(Self)
    }
}

/// Errors loading parameters at start.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    #[error("params file {path}: {reason}")]
    File { path: String, reason: String },
    #[error("parameter `{name}`: {reason}")]
    Invalid { name: String, reason: String },
    #[error("parameters: {0}")]
    Inconsistent(String),
}

/// The parameter `use_sim_time`, declared by the node layer for every node.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// The parameters the node layer declares for every node (`use_sim_time`).
fn builtin_specs() -> Vec<ParamSpec> {
    vec![ParamSpec::bool(USE_SIM_TIME, false, "Follow /clock (rosgraph_msgs/Clock) instead of the wall clock.")]
}

/// The reference table of a node's parameters, generated from its declarations (`docs/nodes/*.md`
/// carry it; `cargo run -p docgen` writes it, a test checks it): one row per parameter, the node's
/// own in declaration order, then the node layer's.
pub fn markdown_table<P: NodeParams>() -> String {
    let mut out = String::from(
        "| parameter | type | default | unit | range | set at run time | meaning |\n|---|---|---|---|---|---|---|\n",
    );
    for s in P::declare().iter().chain(builtin_specs().iter()) {
        let range = match &s.range {
            Some(Range::Double { min, max }) => format!("{min} .. {max}"),
            Some(Range::Integer { min, max }) => format!("{min} .. {max}"),
            None => String::new(),
        };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {range} | {} | {} |\n",
            s.name,
            s.default.type_name(),
            doc_value(&s.default),
            s.unit,
            if s.read_only { "no (read-only)" } else { "yes" },
            s.description.replace('|', "\\|")
        ));
    }
    out
}

/// A default value as the reference tables show it (`[20, 50]`, `"lockstep"`, `""`).
fn doc_value(v: &ParamValue) -> String {
    let list = |items: Vec<String>| format!("[{}]", items.join(", "));
    match v {
        ParamValue::DoubleArray(xs) => list(xs.iter().map(|x| x.to_string()).collect()),
        ParamValue::IntegerArray(xs) => list(xs.iter().map(|x| x.to_string()).collect()),
        ParamValue::BoolArray(xs) => list(xs.iter().map(|x| x.to_string()).collect()),
        ParamValue::StringArray(xs) => list(xs.iter().map(|x| format!("{x:?}")).collect()),
        other => other.to_string(),
    }
}

/// Read the parameters for the node `fully_qualified_name` (`/ns/name`) from a params file.
/// Node keys match as rclcpp matches them: a relative key is made absolute (`arm` means `/arm`),
/// `*` stands for one namespace token and `**` for any number, nested keys join with `/`
/// (`robot: {arm: {ros__parameters: ...}}` is `/robot/arm`). Entries under a key naming this node
/// exactly must be declared parameters; entries under wildcard keys (`/**`) for parameters the
/// node does not have are ignored: they are meant for other nodes.
pub fn read_params_file(
    path: &Path,
    fully_qualified_name: &str,
) -> Result<Vec<(String, ParamValue, bool)>, ParamError> {
    let file_err = |reason: String| ParamError::File { path: path.display().to_string(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| file_err(e.to_string()))?;
    let yaml: serde_yaml::Value = serde_yaml::from_str(&text).map_err(|e| file_err(format!("not valid YAML: {e}")))?;
    if !matches!(yaml, serde_yaml::Value::Mapping(_)) {
        return Err(file_err("the top level must map node names to `ros__parameters`".into()));
    }
    let mut blocks = Vec::new();
    node_blocks(&yaml, String::new(), &mut blocks).map_err(file_err)?;
    let mut out = Vec::new();
    for (key, params) in blocks {
        if !node_key_matches(&key, fully_qualified_name) {
            continue;
        }
        let wildcard = key.contains('*');
        flatten(params, "", &mut |name, value| match ParamValue::from_yaml(value) {
            Ok(v) => {
                out.push((name.to_string(), v, wildcard));
                Ok(())
            }
            Err(reason) => Err(file_err(format!("`{key}.ros__parameters.{name}`: {reason}"))),
        })?;
    }
    Ok(out)
}

/// Collect (absolute node key, ros__parameters body) from nested mappings.
fn node_blocks<'a>(
    value: &'a serde_yaml::Value,
    path: String,
    out: &mut Vec<(String, &'a serde_yaml::Value)>,
) -> Result<(), String> {
    let serde_yaml::Value::Mapping(map) = value else {
        return Err(format!("`{path}` must be a mapping of node names or `ros__parameters`"));
    };
    for (k, v) in map {
        let k = k.as_str().ok_or_else(|| format!("under `{path}`: node keys must be strings"))?;
        if k == "ros__parameters" {
            if path.is_empty() {
                return Err("`ros__parameters` needs a node name above it".into());
            }
            out.push((path.clone(), v));
            continue;
        }
        let key = if path.is_empty() {
            format!("/{}", k.trim_matches('/'))
        } else {
            format!("{}/{}", path, k.trim_matches('/'))
        };
        node_blocks(v, key, out)?;
    }
    Ok(())
}

/// rclcpp's node-key matching: `*` is one name token, `**` any number (including none).
fn node_key_matches(key: &str, fqn: &str) -> bool {
    fn tokens(s: &str) -> Vec<&str> {
        s.split('/').filter(|t| !t.is_empty()).collect()
    }
    fn m(pattern: &[&str], name: &[&str]) -> bool {
        match pattern.split_first() {
            None => name.is_empty(),
            Some((&"**", rest)) => (0..=name.len()).any(|i| m(rest, &name[i..])),
            Some((&"*", rest)) => !name.is_empty() && m(rest, &name[1..]),
            Some((p, rest)) => name.first() == Some(p) && m(rest, &name[1..]),
        }
    }
    m(&tokens(key), &tokens(fqn))
}

fn flatten(
    value: &serde_yaml::Value,
    prefix: &str,
    f: &mut dyn FnMut(&str, &serde_yaml::Value) -> Result<(), ParamError>,
) -> Result<(), ParamError> {
    match value {
        serde_yaml::Value::Mapping(map) => {
            for (k, v) in map {
                let k = match k {
                    serde_yaml::Value::String(s) => s.clone(),
                    other => format!("{other:?}"),
                };
                let name = if prefix.is_empty() { k } else { format!("{prefix}.{k}") };
                flatten(v, &name, f)?;
            }
            Ok(())
        }
        _ => f(prefix, value),
    }
}

/// What a successful set changed.
#[derive(Debug, Clone, Default)]
pub struct Changes {
    pub changed: Vec<(String, ParamValue)>,
}

struct StoreState<P> {
    values: ParamValues,
    typed: Arc<P>,
}

impl<P: NodeParams> std::fmt::Debug for ParamStore<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParamStore").field("values", &self.read().values).finish()
    }
}

/// The node's parameters: declarations, current values, and the typed snapshot.
pub struct ParamStore<P: NodeParams> {
    specs: BTreeMap<String, ParamSpec>,
    state: RwLock<StoreState<P>>,
    snapshot_tx: watch::Sender<Arc<P>>,
    use_sim_time_tx: watch::Sender<bool>,
}

impl<P: NodeParams> ParamStore<P> {
    /// Defaults, then params files (in order), then `-p` overrides (in order); validated.
    pub fn load(
        fully_qualified_name: &str,
        node_name: &str,
        files: &[std::path::PathBuf],
        overrides: &[crate::args::ParamOverride],
    ) -> Result<Self, ParamError> {
        let mut specs = BTreeMap::new();
        for spec in builtin_specs().into_iter().chain(P::declare()) {
            if specs.insert(spec.name.clone(), spec.clone()).is_some() {
                return Err(ParamError::Inconsistent(format!("`{}` is declared twice", spec.name)));
            }
        }
        let mut values: BTreeMap<String, ParamValue> =
            specs.values().map(|s| (s.name.clone(), s.default.clone())).collect();
        let mut set = |name: &str, value: ParamValue, ignore_unknown: bool| -> Result<(), ParamError> {
            match specs.get(name) {
                Some(spec) => {
                    let v = spec.check(value).map_err(|reason| ParamError::Invalid { name: name.into(), reason })?;
                    values.insert(name.into(), v);
                    Ok(())
                }
                None if ignore_unknown => Ok(()),
                None => Err(ParamError::Invalid {
                    name: name.into(),
                    reason: format!(
                        "not a parameter of this node (it has: {})",
                        specs.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                }),
            }
        };
        for path in files {
            for (name, value, wildcard) in read_params_file(path, fully_qualified_name)? {
                set(&name, value, wildcard)
                    .map_err(|e| ParamError::File { path: path.display().to_string(), reason: e.to_string() })?;
            }
        }
        for o in overrides {
            match &o.node {
                Some(n) if n != node_name => continue,
                _ => set(&o.name, o.value.clone(), false)?,
            }
        }
        let values = ParamValues(values);
        let typed = Arc::new(P::from_values(&values).map_err(ParamError::Inconsistent)?);
        let use_sim = values.bool(USE_SIM_TIME).unwrap_or(false);
        let (snapshot_tx, _) = watch::channel(Arc::clone(&typed));
        let (use_sim_time_tx, _) = watch::channel(use_sim);
        Ok(Self { specs, state: RwLock::new(StoreState { values, typed }), snapshot_tx, use_sim_time_tx })
    }

    /// The current typed parameters: cheap (an `Arc` clone); read once per cycle.
    pub fn snapshot(&self) -> Arc<P> {
        Arc::clone(&self.read().typed)
    }

    /// A receiver that sees each new snapshot.
    pub fn watch(&self) -> watch::Receiver<Arc<P>> {
        self.snapshot_tx.subscribe()
    }

    pub fn snapshot_use_sim_time(&self) -> bool {
        *self.use_sim_time_tx.borrow()
    }

    pub fn watch_use_sim_time(&self) -> watch::Receiver<bool> {
        self.use_sim_time_tx.subscribe()
    }

    pub fn specs(&self) -> impl Iterator<Item = &ParamSpec> {
        self.specs.values()
    }

    pub fn spec(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.get(name)
    }

    pub fn value(&self, name: &str) -> Option<ParamValue> {
        self.read().values.0.get(name).cloned()
    }

    pub fn values(&self) -> ParamValues {
        self.read().values.clone()
    }

    fn read(&self) -> std::sync::RwLockReadGuard<'_, StoreState<P>> {
        // A poisoned lock means a panic while holding it; the data is still a complete,
        // validated state (writes replace it whole), so keep serving it.
        self.state.read().unwrap_or_else(|e| e.into_inner())
    }

    /// Set several parameters at once: all are applied or none. Type, range, read-only and the
    /// node's own validation are checked; the error says which parameter and why.
    pub fn set_all(&self, updates: &[(String, ParamValue)]) -> Result<Changes, String> {
        let mut state = self.state.write().unwrap_or_else(|e| e.into_inner());
        let mut candidate = state.values.clone();
        let mut changes = Changes::default();
        for (name, value) in updates {
            let spec = self.specs.get(name).ok_or_else(|| format!("parameter `{name}` is not declared"))?;
            if spec.read_only {
                return Err(format!("parameter `{name}` is read-only (set it at start with -p or a params file)"));
            }
            let value = spec.check(value.clone()).map_err(|reason| format!("parameter `{name}`: {reason}"))?;
            candidate.0.insert(name.clone(), value.clone());
            changes.changed.push((name.clone(), value));
        }
        let typed = Arc::new(P::from_values(&candidate)?);
        let use_sim = candidate.bool(USE_SIM_TIME).unwrap_or(false);
        *state = StoreState { values: candidate, typed: Arc::clone(&typed) };
        // Publish while holding the lock, so concurrent sets reach watchers in the order they
        // were applied; the time base first, so a loop rebuilt on the new snapshot sees it.
        self.use_sim_time_tx.send_if_modified(|v| std::mem::replace(v, use_sim) != use_sim);
        self.snapshot_tx.send_replace(typed);
        drop(state);
        Ok(changes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::args::ParamOverride;

    #[derive(Debug, Clone)]
    struct Gains {
        kp: f64,
        kd: f64,
        joints: i64,
    }

    impl NodeParams for Gains {
        fn declare() -> Vec<ParamSpec> {
            vec![
                ParamSpec::double("kp", 20.0, "Nm/rad", "stiffness").range(0.0, 100.0),
                ParamSpec::double("kd", 1.0, "Nms/rad", "damping").range(0.0, 10.0),
                ParamSpec::integer("joints", 5, "", "number of joints").read_only(),
            ]
        }
        fn from_values(v: &ParamValues) -> Result<Self, String> {
            let g = Gains { kp: v.f64("kp")?, kd: v.f64("kd")?, joints: v.i64("joints")? };
            if g.kd > g.kp {
                return Err(format!("kd ({}) must not exceed kp ({})", g.kd, g.kp));
            }
            Ok(g)
        }
    }

    fn write(text: &str) -> std::path::PathBuf {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("epc_params_{}_{n}.yaml", std::process::id()));
        std::fs::write(&path, text).unwrap();
        path
    }

    fn ov(name: &str, value: ParamValue) -> ParamOverride {
        ParamOverride { node: None, name: name.into(), value }
    }

    #[test]
    fn defaults_then_file_then_overrides_in_order() {
        let f = write("/**:\n  ros__parameters:\n    kp: 30.0\n    other_nodes_param: 1\n/robot/arm:\n  ros__parameters:\n    kd: 2\n");
        let store = ParamStore::<Gains>::load("/robot/arm", "arm", &[f], &[ov("kp", ParamValue::Integer(40))]).unwrap();
        let p = store.snapshot();
        assert_eq!((p.kp, p.kd, p.joints), (40.0, 2.0, 5));
        assert_eq!(store.value("use_sim_time"), Some(ParamValue::Bool(false)));
    }

    #[test]
    fn nested_params_file_keys_flatten_with_dots() {
        let f = write("arm:\n  ros__parameters:\n    gains:\n      a: 1.5\n");
        let got = read_params_file(&f, "/arm").unwrap();
        assert_eq!(got, vec![("gains.a".to_string(), ParamValue::Double(1.5), false)]);
    }

    #[test]
    fn malformed_or_unknown_file_entries_are_refused_with_the_reason() {
        let bad_yaml = write("arm: [ros__parameters\n");
        let e = ParamStore::<Gains>::load("/arm", "arm", &[bad_yaml], &[]).unwrap_err().to_string();
        assert!(e.contains("not valid YAML"), "{e}");
        let unknown = write("arm:\n  ros__parameters:\n    kpp: 1.0\n");
        let e = ParamStore::<Gains>::load("/arm", "arm", &[unknown], &[]).unwrap_err().to_string();
        assert!(e.contains("kpp") && e.contains("not a parameter"), "{e}");
        let no_section = write("arm:\n  kp: 1.0\n");
        let e = ParamStore::<Gains>::load("/arm", "arm", &[no_section], &[]).unwrap_err().to_string();
        assert!(e.contains("ros__parameters"), "{e}");
        let e = ParamStore::<Gains>::load("/arm", "arm", &[], &[ov("kp", ParamValue::String("x".into()))]).unwrap_err();
        assert!(e.to_string().contains("expected a double"), "{e}");
    }

    #[test]
    fn a_set_that_fails_validation_is_refused_and_changes_nothing() {
        let store = ParamStore::<Gains>::load("/arm", "arm", &[], &[]).unwrap();
        let mut watch = store.watch();
        let e = store.set_all(&[("kp".into(), ParamValue::Double(500.0))]).unwrap_err();
        assert!(e.contains("outside [0, 100]"), "{e}");
        let e = store
            .set_all(&[("kd".into(), ParamValue::Double(5.0)), ("kp".into(), ParamValue::Double(2.0))])
            .unwrap_err();
        assert!(e.contains("must not exceed"), "{e}");
        let e = store.set_all(&[("joints".into(), ParamValue::Integer(7))]).unwrap_err();
        assert!(e.contains("read-only"), "{e}");
        let e = store.set_all(&[("kp".into(), ParamValue::Double(f64::NAN))]).unwrap_err();
        assert!(e.contains("outside"), "{e}");
        assert_eq!(store.snapshot().kp, 20.0);
        assert!(!watch.has_changed().unwrap());
        store.set_all(&[("kp".into(), ParamValue::Double(25.0))]).unwrap();
        assert!(watch.has_changed().unwrap());
        assert_eq!(watch.borrow_and_update().kp, 25.0);
    }

    #[test]
    fn node_keys_match_as_rclcpp_matches_them() {
        assert!(node_key_matches("/**", "/a/b/arm"));
        assert!(node_key_matches("arm", "/arm"));
        assert!(!node_key_matches("arm", "/left/arm"), "a relative key is absolute");
        assert!(node_key_matches("/**/arm", "/left/arm"));
        assert!(node_key_matches("/**/arm", "/arm"));
        assert!(node_key_matches("/*/arm", "/left/arm"));
        assert!(!node_key_matches("/*/arm", "/a/b/arm"));
        assert!(!node_key_matches("/*", "/left/arm"));
        assert!(node_key_matches("/left/**", "/left/arm"));
    }

    #[test]
    fn nested_node_keys_join_with_slashes() {
        let f =
            write("robot:\n  arm:\n    ros__parameters:\n      kp: 33.0\n/other:\n  ros__parameters:\n    kp: 1.0\n");
        let got = read_params_file(&f, "/robot/arm").unwrap();
        assert_eq!(got, vec![("kp".to_string(), ParamValue::Double(33.0), false)]);
    }

    #[test]
    fn yaml_values_map_to_ros_parameter_types() {
        assert_eq!(ParamValue::from_yaml_str("true").unwrap(), ParamValue::Bool(true));
        assert_eq!(ParamValue::from_yaml_str("3").unwrap(), ParamValue::Integer(3));
        assert_eq!(ParamValue::from_yaml_str("[1, 2.5]").unwrap(), ParamValue::DoubleArray(vec![1.0, 2.5]));
        assert_eq!(ParamValue::from_yaml_str("hello").unwrap(), ParamValue::String("hello".into()));
        assert!(ParamValue::from_yaml_str("[1, a]").is_err());
        assert!(ParamValue::from_yaml_str("[]").is_err());
    }
}
