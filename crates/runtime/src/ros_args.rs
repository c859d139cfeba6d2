//! The `--ros-args` command line, as ROS 2 nodes take it.
//!
//! Supported inside `--ros-args ... [--]` (several blocks are allowed):
//! `-p/--param name:=value`, `--params-file FILE`, `-r/--remap [node:]from:=to`
//! (including `__node:=` and `__ns:=`), `--log-level [logger:=]level`,
//! `--enable-rosout-logs`, `--disable-rosout-logs`, `--enable-stdout-logs`,
//! `--disable-stdout-logs`. Anything outside the blocks is left to the program.

use std::path::PathBuf;

use crate::parameters::ParamValue;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RosArgsError {
    #[error("--ros-args: {flag} needs a value")]
    MissingValue { flag: String },
    #[error("--ros-args: '{arg}' is not name:=value (after {flag})")]
    NotAssignment { flag: String, arg: String },
    #[error("--ros-args: unknown argument '{0}' (expected -p, --params-file, -r, --log-level, --enable/--disable-rosout-logs or --)")]
    UnknownFlag(String),
    #[error("--ros-args: parameter value for '{name}' is not valid: {reason}")]
    BadParamValue { name: String, reason: String },
    #[error("--ros-args: invalid {what} '{value}': {reason}")]
    BadName {
        what: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("--ros-args: unknown log level '{0}' (debug, info, warn, error, fatal)")]
    BadLogLevel(String),
}

/// A topic or service remapping rule, optionally limited to one node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    Debug,
    Info,
    Warn,
    Error,
    Fatal,
}

impl std::str::FromStr for LogLevel {
    type Err = RosArgsError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "debug" => Ok(Self::Debug),
            "info" => Ok(Self::Info),
            "warn" | "warning" => Ok(Self::Warn),
            "error" => Ok(Self::Error),
            "fatal" => Ok(Self::Fatal),
            _ => Err(RosArgsError::BadLogLevel(s.to_string())),
        }
    }
}

/// What `--ros-args` said, in the order given (later entries override earlier ones).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-p name:=value`, each optionally `node:name:=value`.
    pub params: Vec<(Option<String>, String, ParamValue)>,
    pub params_files: Vec<PathBuf>,
    pub remaps: Vec<Remap>,
    pub node_name: Option<String>,
    pub namespace: Option<String>,
    pub log_level: Option<LogLevel>,
    pub rosout_logs: Option<bool>,
    pub stdout_logs: Option<bool>,
    /// Arguments outside `--ros-args` blocks, for the program itself (argv[0] excluded).
    pub user_args: Vec<String>,
}

impl RosArgs {
    /// Whether `-h` or `--help` was given (before, after or inside `--ros-args`).
    pub fn wants_help(&self) -> bool {
        self.user_args.iter().any(|a| a == "-h" || a == "--help")
    }

    /// Parse a full argv (argv[0] first).
    pub fn parse<I, S>(argv: I) -> Result<Self, RosArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut it = argv.into_iter().map(Into::into).skip(1).peekable();
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if !in_ros {
                if arg == "--ros-args" {
                    in_ros = true;
                } else {
                    out.user_args.push(arg);
                }
                continue;
            }
            let mut value_of = |flag: &str| {
                it.next().ok_or_else(|| RosArgsError::MissingValue {
                    flag: flag.to_string(),
                })
            };
            match arg.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                // Asked for inside the block too, as `rcl` accepts it there.
                "-h" | "--help" => out.user_args.push("--help".to_string()),
                "-p" | "--param" => {
                    let v = value_of(&arg)?;
                    let (node, name, value) = split_assignment(&arg, &v)?;
                    let parsed = ParamValue::from_yaml_str(&value).map_err(|reason| {
                        RosArgsError::BadParamValue {
                            name: name.clone(),
                            reason,
                        }
                    })?;
                    out.params.push((node, name, parsed));
                }
                "--params-file" => out.params_files.push(PathBuf::from(value_of(&arg)?)),
                "-r" | "--remap" => {
                    let v = value_of(&arg)?;
                    let (node, from, to) = split_assignment(&arg, &v)?;
                    match from.as_str() {
                        "__node" | "__name" => {
                            check_base_name("node name", &to)?;
                            out.node_name = Some(to);
                        }
                        "__ns" => {
                            out.namespace = Some(normalise_namespace(&to)?);
                        }
                        _ => {
                            check_topic_name(&from)?;
                            check_topic_name(&to)?;
                            out.remaps.push(Remap { node, from, to });
                        }
                    }
                }
                "--log-level" => {
                    let v = value_of(&arg)?;
                    // `logger:=level` sets one logger; we only have the node's, so take the level.
                    let level = v.rsplit(":=").next().unwrap_or(&v);
                    out.log_level = Some(level.parse()?);
                }
                "--enable-rosout-logs" => out.rosout_logs = Some(true),
                "--disable-rosout-logs" => out.rosout_logs = Some(false),
                "--enable-stdout-logs" => out.stdout_logs = Some(true),
                "--disable-stdout-logs" => out.stdout_logs = Some(false),
                // Accepted and ignored: security enclaves are not used by this graph yet.
                "-e" | "--enclave" => {
                    value_of(&arg)?;
                }
                other => return Err(RosArgsError::UnknownFlag(other.to_string())),
            }
        }
        Ok(out)
    }
}

/// `[node:]name:=value` → (node, name, value).
fn split_assignment(
    flag: &str,
    arg: &str,
) -> Result<(Option<String>, String, String), RosArgsError> {
    let not_assignment = || RosArgsError::NotAssignment {
        flag: flag.to_string(),
        arg: arg.to_string(),
    };
    let (lhs, value) = arg.split_once(":=").ok_or_else(not_assignment)?;
    // A node prefix is `node:` before the name; names themselves never contain ':'.
    let (node, name) = match lhs.split_once(':') {
        Some((node, name)) => (Some(node.to_string()), name.to_string()),
        None => (None, lhs.to_string()),
    };
    if name.is_empty() || node.as_deref() == Some("") {
        return Err(not_assignment());
    }
    Ok((node, name, value.to_string()))
}

fn name_chars_ok(s: &str) -> bool {
    s.chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/' || c == '~')
}

pub(crate) fn check_base_name(what: &'static str, s: &str) -> Result<(), RosArgsError> {
    let bad = |reason| {
        Err(RosArgsError::BadName {
            what,
            value: s.to_string(),
            reason,
        })
    };
    if s.is_empty() {
        return bad("empty");
    }
    if s.starts_with(|c: char| c.is_ascii_digit()) {
        return bad("must not start with a digit");
    }
    if !s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return bad("only letters, digits and '_' are allowed");
    }
    Ok(())
}

pub(crate) fn check_topic_name(s: &str) -> Result<(), RosArgsError> {
    let bad = |reason| {
        Err(RosArgsError::BadName {
            what: "topic name",
            value: s.to_string(),
            reason,
        })
    };
    if s.is_empty() {
        return bad("empty");
    }
    if !name_chars_ok(s) {
        return bad("only letters, digits, '_', '/' and '~' are allowed");
    }
    if s.contains("//") || (s.len() > 1 && s.ends_with('/')) {
        return bad("empty path segment");
    }
    if s.split('/')
        .any(|seg| seg.starts_with(|c: char| c.is_ascii_digit()))
    {
        return bad("a segment must not start with a digit");
    }
    Ok(())
}

/// `ns`, `/ns`, `/ns/` → `/ns`; `/` stays `/`.
pub(crate) fn normalise_namespace(s: &str) -> Result<String, RosArgsError> {
    let trimmed = s.trim_end_matches('/');
    let ns = if trimmed.starts_with('/') {
        trimmed.to_string()
    } else {
        format!("/{trimmed}")
    };
    if ns != "/" {
        for seg in ns[1..].split('/') {
            check_base_name("namespace", seg).map_err(|_| RosArgsError::BadName {
                what: "namespace",
                value: s.to_string(),
                reason: "segments are letters, digits and '_', not starting with a digit",
            })?;
        }
    }
    Ok(ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<RosArgs, RosArgsError> {
        RosArgs::parse(std::iter::once("prog").chain(args.iter().copied()))
    }

    #[test]
    fn parses_the_usual_flags() {
        let a = parse(&[
            "--user",
            "--ros-args",
            "-p",
            "rate:=60",
            "-p",
            "name:=hello",
            "--params-file",
            "x.yaml",
            "-r",
            "__node:=probe",
            "-r",
            "__ns:=/robots/left",
            "-r",
            "joint_states:=/arm/joint_states",
            "--log-level",
            "debug",
            "--",
            "tail",
        ])
        .unwrap();
        assert_eq!(a.user_args, vec!["--user", "tail"]);
        assert_eq!(a.params[0], (None, "rate".into(), ParamValue::Integer(60)));
        assert_eq!(
            a.params[1],
            (None, "name".into(), ParamValue::String("hello".into()))
        );
        assert_eq!(a.params_files, vec![PathBuf::from("x.yaml")]);
        assert_eq!(a.node_name.as_deref(), Some("probe"));
        assert_eq!(a.namespace.as_deref(), Some("/robots/left"));
        assert_eq!(
            a.remaps,
            vec![Remap {
                node: None,
                from: "joint_states".into(),
                to: "/arm/joint_states".into()
            }]
        );
        assert_eq!(a.log_level, Some(LogLevel::Debug));
    }

    #[test]
    fn node_prefixed_rules_keep_the_node() {
        let a = parse(&["--ros-args", "-p", "sim:rate:=1.5", "-r", "sim:a:=b"]).unwrap();
        assert_eq!(
            a.params[0],
            (Some("sim".into()), "rate".into(), ParamValue::Double(1.5))
        );
        assert_eq!(a.remaps[0].node.as_deref(), Some("sim"));
    }

    #[test]
    fn malformed_arguments_are_errors() {
        assert!(matches!(
            parse(&["--ros-args", "-p"]),
            Err(RosArgsError::MissingValue { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "-p", "rate=60"]),
            Err(RosArgsError::NotAssignment { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "--bogus"]),
            Err(RosArgsError::UnknownFlag(_))
        ));
        assert!(matches!(
            parse(&["--ros-args", "-r", "__node:=9lives"]),
            Err(RosArgsError::BadName { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "-r", "__ns:=/a//b"]),
            Err(RosArgsError::BadName { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "-r", "a b:=c"]),
            Err(RosArgsError::BadName { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "--log-level", "loud"]),
            Err(RosArgsError::BadLogLevel(_))
        ));
    }

    #[test]
    fn namespaces_are_normalised() {
        assert_eq!(normalise_namespace("ns").unwrap(), "/ns");
        assert_eq!(normalise_namespace("/ns/").unwrap(), "/ns");
        assert_eq!(normalise_namespace("/").unwrap(), "/");
    }
}
