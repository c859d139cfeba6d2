//! The offline planner: deterministic, no network. It reads English and Chinese pick-and-place
//! instructions that name blocks and destinations by colour, number, id or position
//! (left/right/nearest/farthest), resolves them against the scene, and writes the same kind of
//! sub-goal sequence the LLM is asked for. It is the default when no LLM key is set, and the
//! generator of the prompt's few-shot examples.
//!
//! The reading is a small hand-written grammar, not a language model: a lexer turns the text
//! (both scripts, no word segmentation needed) into tokens, mentions ("the red and green
//! blocks", "bin 2", "蓝色箱子") are built from modifier runs ending in a noun, and every run
//! of objects is paired with the destination that follows it.

use std::fmt;

use thiserror::Error;

use arm_cell::Subgoal;

use crate::clearance::KeepOut;
use crate::plan::Plan;
use crate::safety::{validate, PlanViolation, SafetyLimits};
use arm_cell::{ObjectKind, Scene, SceneObject, HOME_TCP};

mod crossing;
mod lexer;
mod lexicon;
mod mentions;
mod planner;
mod resolve;
#[cfg(test)]
mod tests;

use crossing::*;
use lexer::*;
use lexicon::*;
use mentions::*;
use resolve::*;

pub use planner::OfflinePlanner;

/// Longer instructions are refused: nobody dictates a page to a pick-and-place cell, and the
/// bound keeps the parser's work trivially small.
pub const MAX_INSTRUCTION_CHARS: usize = 500;

/// Where a block goes.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Destination {
    /// Into the bin with this id.
    Bin(String),
    /// Onto a free spot of the table.
    Table,
}

impl fmt::Display for Destination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bin(id) => f.write_str(id),
            Self::Table => f.write_str("table"),
        }
    }
}

/// One "move this block there" of an instruction.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Assignment {
    pub object_id: String,
    pub destination: Destination,
}

/// Why an instruction yields no plan; the message is meant for the user (on /task_status).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InstructionError {
    #[error("the instruction is empty")]
    Empty,
    #[error("the instruction is {len} characters long; at most {max} are accepted")]
    TooLong { len: usize, max: usize },
    #[error("the scene is invalid: {0}")]
    InvalidScene(String),
    #[error(
        "could not understand {0:?}: name the block to move (e.g. \"the red block\") and \
         where to put it (e.g. \"in the blue bin\", \"on the table\")"
    )]
    NotUnderstood(String),
    #[error(
        "there is no {what} in the scene; {kinds}: {}",
        list_or_none(available)
    )]
    NoSuchObject {
        what: String,
        kinds: &'static str,
        available: Vec<String>,
    },
    #[error(
        "\"{what}\" is ambiguous: it could be {}; name it by id or say left/right/nearest/farthest",
        candidates.join(" or ")
    )]
    Ambiguous {
        what: String,
        candidates: Vec<String>,
    },
    #[error(
        "\"{}\" is followed by a word that names no block, bin or table; say e.g. \"the {} block\"",
        colors.join(" "),
        colors.join(" ")
    )]
    UnknownObject { colors: Vec<String> },
    #[error("no destination for the {object}; say where to put it (e.g. \"in the blue bin\")")]
    MissingDestination { object: String },
    #[error("nothing to put into the {destination}; name the block to move")]
    MissingObject { destination: String },
    #[error("{0} is mentioned twice; each block is moved once per instruction")]
    Repeated(String),
    #[error("{0} cannot be moved; only blocks can")]
    NotMovable(String),
    #[error("the {0} cannot be a destination; put blocks in a bin or on the table")]
    BadDestination(String),
    #[error("no free spot on the table for {0}")]
    NoFreeSpot(String),
    #[error("an object stands too close over the home pose for the arm to leave it for {0}")]
    HomeBlocked(String),
    #[error("the plan for this instruction would be unsafe: {}", join_violations(.0))]
    Unsafe(Vec<PlanViolation>),
}

fn list_or_none(v: &[String]) -> String {
    if v.is_empty() {
        "none".to_owned()
    } else {
        v.join(", ")
    }
}

fn join_violations(v: &[PlanViolation]) -> String {
    v.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
