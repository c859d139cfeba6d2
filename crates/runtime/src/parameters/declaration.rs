//! What a node declares about one parameter: its name, default (which fixes its type),
//! description, whether it may change live, and its bounds.

use crate::parameters::{ParamType, ParamValue};

/// A parameter a node declares: its default fixes its type.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    pub name: String,
    pub default: ParamValue,
    pub description: String,
    /// Set at start-up only: changing it live would be unsafe or meaningless.
    pub read_only: bool,
    /// Inclusive bounds for integer and double parameters.
    pub range: Option<(f64, f64)>,
    /// The number of elements an array parameter must have.
    pub length: Option<usize>,
}

impl ParamSpec {
    pub fn new(name: &str, default: impl Into<ParamValue>, description: &str) -> Self {
        ParamSpec {
            name: name.to_string(),
            default: default.into(),
            description: description.to_string(),
            read_only: false,
            range: None,
            length: None,
        }
    }
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
    pub fn length(mut self, n: usize) -> Self {
        self.length = Some(n);
        self
    }
    pub fn param_type(&self) -> ParamType {
        self.default.param_type()
    }
}
