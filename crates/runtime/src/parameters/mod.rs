//! Node parameters: declared with a type, a description, bounds and whether they may change
//! live — from the node's parameter struct ([`schema`]) or one by one ([`ParamSpec`]);
//! overridden from ROS 2 parameter YAML files ([`file`]) and `-p name:=value`; read back
//! typed.

mod declaration;
mod error;
pub mod file;
pub mod schema;
mod set;
mod value;

pub use declaration::ParamSpec;
pub use error::ParamError;
pub use schema::{declarations, description, read, NodeParameters};
pub use set::{ParameterSet, SetCheck, USE_SIM_TIME};
pub use value::{FromParam, ParamType, ParamValue};

#[cfg(test)]
mod tests;
