//! Why a parameter file, override or change was refused.

use std::path::PathBuf;

use crate::parameters::ParamType;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParamError {
    #[error("parameter file {file}: {reason}")]
    File { file: PathBuf, reason: String },
    #[error("{origin}: parameter '{key}' expects {expected}, got {got} ({value})")]
    WrongType {
        origin: String,
        key: String,
        expected: ParamType,
        got: ParamType,
        value: String,
    },
    #[error("{origin}: parameter '{key}': {reason}")]
    BadValue {
        origin: String,
        key: String,
        reason: String,
    },
    #[error("{origin}: node '{node}' has no parameter '{key}' (known: {known})")]
    Unknown {
        origin: String,
        node: String,
        key: String,
        known: String,
    },
    #[error("wrong parameter type: parameter '{key}' is of type {declared}, setting it to {given} is not allowed")]
    TypeChange {
        key: String,
        declared: ParamType,
        given: ParamType,
    },
    #[error("parameter '{key}' is read-only; it is set at start-up (params file or -p)")]
    ReadOnly { key: String },
    #[error("parameter '{key}' was not declared")]
    NotDeclared { key: String },
    #[error("parameter '{key}' is a {actual}, not a {asked}")]
    Access {
        key: String,
        asked: ParamType,
        actual: ParamType,
    },
    #[error("parameter '{0}' is declared twice")]
    Duplicate(String),
    #[error("{origin}: {reason}")]
    Invalid { origin: String, reason: String },
    #[error("the parameter struct's schema: {0}")]
    Schema(String),
}
