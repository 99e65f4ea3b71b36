//! ROS 2 command-line arguments, as rcl parses them (ROS 2 design article "Command line
//! arguments"): everything between `--ros-args` and `--` (or the end) is for ROS; there may be
//! several such sections. Supported: `-r/--remap [node:]from:=to` (with `__ns`, `__node`,
//! `__name`), `-p/--param [node:]name:=value` (value in YAML syntax), `--params-file FILE`,
//! `--log-level [name:=]LEVEL`, `-e/--enclave` (accepted, unused). Anything else inside a ROS
//! section is an error, as in rcl.

use std::path::PathBuf;

use crate::params::ParamValue;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ArgsError {
    #[error("--ros-args: `{flag}` needs a value")]
    MissingValue { flag: String },
    #[error("--ros-args: unknown argument `{arg}` (supported: -r, -p, --params-file, --log-level, -e)")]
    Unknown { arg: String },
    #[error("--ros-args: `{rule}` is not a rule of the form [node:]from:=to")]
    BadRule { rule: String },
    #[error("--ros-args: parameter `{name}`: {reason}")]
    BadParam { name: String, reason: String },
    #[error("--ros-args: unknown log level `{level}` (debug, info, warn, error, fatal)")]
    BadLogLevel { level: String },
    #[error("--ros-args: namespace `{ns}` must be absolute (start with '/')")]
    RelativeNamespace { ns: String },
}

/// A remapping rule `[node:]from:=to`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only applies to the node of this name, if given.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// A `-p [node:]name:=value` override.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    pub node: Option<String>,
    pub name: String,
    pub value: ParamValue,
}

/// Log severity, ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    Debug,
    Info,
    Warn,
    Error,
    Fatal,
}

impl std::str::FromStr for LogLevel {
    type Err = ArgsError;
    fn from_str(s: &str) -> Result<Self, ArgsError> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "debug" => Self::Debug,
            "info" => Self::Info,
            "warn" | "warning" => Self::Warn,
            "error" => Self::Error,
            "fatal" => Self::Fatal,
            _ => return Err(ArgsError::BadLogLevel { level: s.into() }),
        })
    }
}

/// The ROS part of a command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `__node:=` / `__name:=`, possibly for a named node.
    pub node_name: Vec<(Option<String>, String)>,
    /// `__ns:=`, possibly for a named node.
    pub namespace: Vec<(Option<String>, String)>,
    pub remaps: Vec<Remap>,
    pub params: Vec<ParamOverride>,
    pub params_files: Vec<PathBuf>,
    /// `--log-level LEVEL`.
    pub log_level: Option<LogLevel>,
    /// `--log-level logger:=LEVEL`, for named loggers.
    pub logger_levels: Vec<(String, LogLevel)>,
}

impl RosArgs {
    /// Split `args` (without the program name) into the ROS arguments and the rest.
    pub fn parse<S: AsRef<str>>(args: &[S]) -> Result<(RosArgs, Vec<String>), ArgsError> {
        let mut ros = RosArgs::default();
        let mut rest = Vec::new();
        let mut in_ros = false;
        let mut i = 0;
        let value = |i: &mut usize, flag: &str| -> Result<String, ArgsError> {
            *i += 1;
            args.get(*i).map(|s| s.as_ref().to_string()).ok_or(ArgsError::MissingValue { flag: flag.into() })
        };
        while i < args.len() {
            let arg = args[i].as_ref();
            if arg == "--ros-args" {
                in_ros = true;
            } else if !in_ros {
                rest.push(arg.to_string());
            } else {
                match arg {
                    "--" => in_ros = false,
                    "-r" | "--remap" => {
                        let rule = value(&mut i, arg)?;
                        ros.add_remap(&rule)?;
                    }
                    "-p" | "--param" => {
                        let rule = value(&mut i, arg)?;
                        let (node, name, text) = split_rule(&rule).ok_or(ArgsError::BadRule { rule: rule.clone() })?;
                        let value = ParamValue::from_yaml_str(text)
                            .map_err(|reason| ArgsError::BadParam { name: name.into(), reason })?;
                        ros.params.push(ParamOverride { node: node.map(String::from), name: name.into(), value });
                    }
                    "--params-file" => ros.params_files.push(PathBuf::from(value(&mut i, arg)?)),
                    "--log-level" => {
                        let level = value(&mut i, arg)?;
                        match level.split_once(":=") {
                            Some((logger, l)) => ros.logger_levels.push((logger.to_string(), l.parse()?)),
                            None => ros.log_level = Some(level.parse()?),
                        }
                    }
                    "-e" | "--enclave" => {
                        value(&mut i, arg)?;
                    }
                    "--disable-rosout-logs"
                    | "--disable-stdout-logs"
                    | "--enable-rosout-logs"
                    | "--enable-stdout-logs" => {}
                    _ => return Err(ArgsError::Unknown { arg: arg.into() }),
                }
            }
            i += 1;
        }
        Ok((ros, rest))
    }

    fn add_remap(&mut self, rule: &str) -> Result<(), ArgsError> {
        // `rostopic://` and `rosservice://` restrict a rule to topics or services in rcl; here a
        // rule applies to every name it matches.
        let stripped: String = rule.replacen("rostopic://", "", 1).replacen("rosservice://", "", 1);
        let (node, from, to) = split_rule(&stripped).ok_or(ArgsError::BadRule { rule: rule.into() })?;
        let node = node.map(String::from);
        match from {
            "__ns" if !to.starts_with('/') => return Err(ArgsError::RelativeNamespace { ns: to.into() }),
            "__ns" => self.namespace.push((node, to.into())),
            "__node" | "__name" => self.node_name.push((node, to.into())),
            _ => self.remaps.push(Remap { node, from: from.into(), to: to.into() }),
        }
        Ok(())
    }

    /// The node name after `__node:=` rules: the first rule that applies wins, as in rcl (a
    /// rule for a named node applies to that name only).
    pub fn resolved_node_name(&self, default: &str) -> String {
        self.node_name
            .iter()
            .find(|(node, _)| node.as_deref().is_none_or(|n| n == default))
            .map(|(_, to)| to.clone())
            .unwrap_or_else(|| default.to_string())
    }

    /// The log level for the node `node_name`: a `--log-level` naming its logger, else the
    /// unnamed one.
    pub fn resolved_log_level(&self, node_name: &str) -> Option<LogLevel> {
        self.logger_levels.iter().find(|(l, _)| l == node_name).map(|(_, v)| *v).or(self.log_level)
    }

    /// The namespace after `__ns:=` rules, always absolute.
    pub fn resolved_namespace(&self, default_node_name: &str, default: &str) -> String {
        let mut ns = self
            .namespace
            .iter()
            .find(|(node, _)| node.as_deref().is_none_or(|n| n == default_node_name))
            .map(|(_, to)| to.clone())
            .unwrap_or_else(|| default.to_string());
        if !ns.starts_with('/') {
            ns.insert(0, '/');
        }
        if ns.len() > 1 {
            ns = ns.trim_end_matches('/').to_string();
        }
        ns
    }
}

/// Split `[node:]lhs:=rhs`. The node prefix is the part before a single ':' that is not
/// part of ':='.
fn split_rule(rule: &str) -> Option<(Option<&str>, &str, &str)> {
    let (lhs, rhs) = rule.split_once(":=")?;
    if lhs.is_empty() {
        return None;
    }
    match lhs.split_once(':') {
        Some((node, name)) if !node.is_empty() && !name.is_empty() => Some((Some(node), name, rhs)),
        Some(_) => None,
        None => Some((None, lhs, rhs)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<(RosArgs, Vec<String>), ArgsError> {
        let v: Vec<&str> = s.split_whitespace().collect();
        RosArgs::parse(&v)
    }

    #[test]
    fn parses_remaps_namespace_params_and_files_in_several_sections() {
        let (ros, rest) = parse(
            "--mine 1 --ros-args -r __ns:=/robot -r __node:=arm -r joint_states:=/hw/joint_states \
             -p gain:=2.5 -p other:names:=[a,b] --params-file f.yaml -- --more --ros-args --log-level warn",
        )
        .unwrap();
        assert_eq!(rest, vec!["--mine", "1", "--more"]);
        assert_eq!(ros.resolved_namespace("x", "/"), "/robot");
        assert_eq!(ros.resolved_node_name("x"), "arm");
        assert_eq!(ros.remaps, vec![Remap { node: None, from: "joint_states".into(), to: "/hw/joint_states".into() }]);
        assert_eq!(ros.params[0].value, ParamValue::Double(2.5));
        assert_eq!(ros.params[1].node.as_deref(), Some("other"));
        assert_eq!(ros.params[1].value, ParamValue::StringArray(vec!["a".into(), "b".into()]));
        assert_eq!(ros.params_files, vec![PathBuf::from("f.yaml")]);
        assert_eq!(ros.log_level, Some(LogLevel::Warn));
    }

    #[test]
    fn node_specific_rules_apply_only_to_that_node() {
        let (ros, _) = parse("--ros-args -r other:__node:=renamed -r echo:__ns:=/a").unwrap();
        assert_eq!(ros.resolved_node_name("echo"), "echo");
        assert_eq!(ros.resolved_node_name("other"), "renamed");
        assert_eq!(ros.resolved_namespace("echo", "/"), "/a");
        assert_eq!(ros.resolved_namespace("other", "/"), "/");
    }

    #[test]
    fn first_matching_name_rule_wins_and_relative_namespaces_are_refused() {
        let (ros, _) =
            parse("--ros-args -r echo:__node:=a -r __node:=b -r rostopic://x:=y --log-level rcl:=debug").unwrap();
        assert_eq!(ros.resolved_node_name("echo"), "a");
        assert_eq!(ros.resolved_node_name("other"), "b");
        assert_eq!(ros.remaps[0].from, "x");
        assert_eq!(ros.resolved_log_level("echo"), None, "a named logger does not set the node's level");
        assert!(matches!(parse("--ros-args -r __ns:=robot").unwrap_err(), ArgsError::RelativeNamespace { .. }));
    }

    #[test]
    fn rejects_malformed_arguments_with_a_reason() {
        assert_eq!(parse("--ros-args -r").unwrap_err(), ArgsError::MissingValue { flag: "-r".into() });
        assert!(matches!(parse("--ros-args -r nonsense").unwrap_err(), ArgsError::BadRule { .. }));
        assert!(matches!(parse("--ros-args --bogus").unwrap_err(), ArgsError::Unknown { .. }));
        assert!(matches!(parse("--ros-args -p x:=[1,").unwrap_err(), ArgsError::BadParam { .. }));
        assert!(matches!(parse("--ros-args --log-level loud").unwrap_err(), ArgsError::BadLogLevel { .. }));
    }
}
