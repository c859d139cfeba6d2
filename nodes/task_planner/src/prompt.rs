//! The LLM prompt of the paper: a system message (role, strict JSON format, safety constraints),
//! few-shot examples as user/assistant turns, and the user message with the scene injected.
//! Pure string work; the node sends the messages over HTTP.
//!
//! Templates live in `assets/prompts/` (`system.md`, `scene_template.md`, `few_shot.json`) and
//! use `{{name}}` placeholders, all filled from the scene and the [`SafetyLimits`] the plan will
//! be validated with, so that the numbers the LLM sees are the numbers that are enforced.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::offline::OfflinePlanner;
use crate::safety::{fmt_point, SafetyLimits};
use arm_cell::{Scene, SceneObject};

const BUILTIN_SYSTEM: &str = include_str!("../../../assets/prompts/system.md");
const BUILTIN_SCENE: &str = include_str!("../../../assets/prompts/scene_template.md");
const BUILTIN_FEW_SHOT: &str = include_str!("../../../assets/prompts/few_shot.json");

/// Every placeholder a template may use.
pub const PLACEHOLDERS: &[&str] = &[
    "blocks",
    "bins",
    "obstacles",
    "table_z",
    "workspace",
    "reach",
    "min_z",
    "approach_depth",
    "travel_height",
    "grasp_tolerance",
    "max_tolerance",
    "max_drop_height",
    "obstacle_clearance",
    "max_steps",
    "instruction",
];

/// Chat roles, serialised as the OpenAI-compatible API spells them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    System,
    User,
    Assistant,
}

/// One chat message; serialises to `{"role": "...", "content": "..."}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChatMessage {
    pub role: Role,
    pub content: String,
}

/// An instruction, the scene it was written for, and the reply the LLM should give.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FewShotExample {
    pub instruction: String,
    pub scene: Scene,
    /// `{"subgoals": [...]}` or `{"error": "..."}`.
    pub reply: serde_json::Value,
}

#[derive(Debug, Deserialize)]
struct FewShotFile {
    examples: Vec<FewShotExample>,
}

#[derive(Debug, Error)]
pub enum PromptError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("few_shot.json is not valid: {0}")]
    FewShot(#[from] serde_json::Error),
    #[error("{file}: unknown placeholder {{{{{name}}}}} (known: {})", PLACEHOLDERS.join(", "))]
    UnknownPlaceholder { file: &'static str, name: String },
    #[error("{file}: a {{{{ is not closed by }}}}")]
    Unclosed { file: &'static str },
}

/// The three prompt files, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct PromptTemplates {
    pub system: String,
    pub scene_template: String,
    pub few_shot: Vec<FewShotExample>,
}

impl PromptTemplates {
    /// The prompt files as compiled in from `assets/prompts/`.
    pub fn builtin() -> Result<Self, PromptError> {
        Self::from_strings(BUILTIN_SYSTEM, BUILTIN_SCENE, BUILTIN_FEW_SHOT)
    }

    /// Loads `system.md`, `scene_template.md` and `few_shot.json` from a directory (a
    /// deployment's own prompts).
    pub fn load(dir: &Path) -> Result<Self, PromptError> {
        let read = |name: &str| {
            let path = dir.join(name);
            std::fs::read_to_string(&path).map_err(|source| PromptError::Io { path, source })
        };
        Self::from_strings(
            &read("system.md")?,
            &read("scene_template.md")?,
            &read("few_shot.json")?,
        )
    }

    pub fn from_strings(
        system: &str,
        scene_template: &str,
        few_shot_json: &str,
    ) -> Result<Self, PromptError> {
        check_placeholders("system.md", system)?;
        check_placeholders("scene_template.md", scene_template)?;
        let file: FewShotFile = serde_json::from_str(few_shot_json)?;
        Ok(Self {
            system: system.to_owned(),
            scene_template: scene_template.to_owned(),
            few_shot: file.examples,
        })
    }

    /// The system message for these limits.
    pub fn render_system(&self, limits: &SafetyLimits) -> String {
        fill(&self.system, &|name| {
            limit_value(name, limits).unwrap_or_default()
        })
    }

    /// The user message: the scene, its limits and the instruction.
    pub fn render_user(&self, scene: &Scene, limits: &SafetyLimits, instruction: &str) -> String {
        fill(&self.scene_template, &|name| {
            scene_value(name, scene, limits, instruction)
        })
    }

    /// System, then each few-shot example as a user/assistant pair, then the instruction.
    pub fn render(
        &self,
        scene: &Scene,
        limits: &SafetyLimits,
        instruction: &str,
    ) -> Vec<ChatMessage> {
        let mut out = vec![ChatMessage {
            role: Role::System,
            content: self.render_system(limits),
        }];
        for ex in &self.few_shot {
            out.push(ChatMessage {
                role: Role::User,
                content: self.render_user(&ex.scene, limits, &ex.instruction),
            });
            // A plan is shown with its keys in the documented order; a refusal as it is.
            let content = match crate::plan::parse_llm_plan(&ex.reply.to_string()) {
                Ok(plan) => plan.to_llm_json_string(),
                Err(_) => ex.reply.to_string(),
            };
            out.push(ChatMessage {
                role: Role::Assistant,
                content,
            });
        }
        out.push(ChatMessage {
            role: Role::User,
            content: self.render_user(scene, limits, instruction.trim()),
        });
        out
    }
}

/// Names of the `{{...}}` placeholders in a template, in order.
fn placeholders(template: &str) -> Result<Vec<&str>, ()> {
    let mut out = Vec::new();
    let mut rest = template;
    while let Some(i) = rest.find("{{") {
        let after = &rest[i + 2..];
        let j = after.find("}}").ok_or(())?;
        out.push(after[..j].trim());
        rest = &after[j + 2..];
    }
    Ok(out)
}

fn check_placeholders(file: &'static str, template: &str) -> Result<(), PromptError> {
    let names = placeholders(template).map_err(|()| PromptError::Unclosed { file })?;
    match names.into_iter().find(|n| !PLACEHOLDERS.contains(n)) {
        Some(name) => Err(PromptError::UnknownPlaceholder {
            file,
            name: name.to_owned(),
        }),
        None => Ok(()),
    }
}

fn fill(template: &str, value: &dyn Fn(&str) -> String) -> String {
    let mut out = String::with_capacity(template.len() * 2);
    let mut rest = template;
    while let Some(i) = rest.find("{{") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        // Templates were checked when loaded: every {{ is closed.
        let j = after.find("}}").unwrap_or(after.len());
        out.push_str(&value(after[..j].trim()));
        rest = after.get(j + 2..).unwrap_or("");
    }
    out.push_str(rest);
    out
}

fn m(v: f64) -> String {
    format!("{v:.3}")
}

fn limit_value(name: &str, l: &SafetyLimits) -> Option<String> {
    Some(match name {
        "workspace" => format!(
            "x {:.2}..{:.2} m, y {:.2}..{:.2} m, z {:.2}..{:.2} m",
            l.workspace.min[0],
            l.workspace.max[0],
            l.workspace.min[1],
            l.workspace.max[1],
            l.workspace.min[2],
            l.workspace.max[2]
        ),
        "reach" => format!("{:.2}..{:.2} m", l.min_radius, l.max_reach),
        "min_z" => m(l.min_z()),
        "approach_depth" => m(l.approach_depth),
        "grasp_tolerance" => m(l.grasp_tolerance),
        "max_tolerance" => m(l.max_tolerance),
        "max_drop_height" => m(l.max_drop_height),
        "obstacle_clearance" => m(l.obstacle_clearance),
        "max_steps" => l.max_steps.to_string(),
        "table_z" => m(l.table_z),
        _ => return None,
    })
}

fn size(o: &SceneObject) -> String {
    format!("{:.3} x {:.3} x {:.3} m", o.size[0], o.size[1], o.size[2])
}

fn lines(items: Vec<String>) -> String {
    if items.is_empty() {
        "- (none)".to_owned()
    } else {
        items.join("\n")
    }
}

fn scene_value(name: &str, scene: &Scene, l: &SafetyLimits, instruction: &str) -> String {
    match name {
        "instruction" => instruction.to_owned(),
        "table_z" => m(scene.table_top().unwrap_or(l.table_z)),
        "travel_height" => m(OfflinePlanner::new(l.clone()).travel_height(scene)),
        "blocks" => lines(
            scene
                .blocks()
                .map(|b| {
                    let grasp = [b.position[0], b.position[1], b.position[2].max(l.min_z())];
                    let mut s = format!(
                        "- {}: {}, centre {}, size {}; grasp at {}",
                        b.id,
                        b.describe(),
                        fmt_point(b.position),
                        size(b),
                        fmt_point(grasp)
                    );
                    if let Some(bin) = scene.bin_at(b.position) {
                        let _ = write!(s, " (inside {})", bin.id);
                    }
                    s
                })
                .collect(),
        ),
        "bins" => {
            let half_block = scene.blocks().map(|b| b.size[2] / 2.0).fold(0.0, f64::max);
            lines(
                scene
                    .bins()
                    .enumerate()
                    .map(|(i, b)| {
                        let number = b.id_number().unwrap_or(i as u32 + 1);
                        format!(
                            "- {}: bin {number}, {}, centre {}, size {}, rim at z = {} m; \
                             release blocks at z = {} m",
                            b.id,
                            b.describe(),
                            fmt_point(b.position),
                            size(b),
                            m(b.top_z()),
                            m(b.top_z() + half_block + 0.02)
                        )
                    })
                    .collect(),
            )
        }
        "obstacles" => lines(
            scene
                .obstacles()
                .map(|o| {
                    format!(
                        "- {}: {}, centre {}, size {}, top at z = {} m",
                        o.id,
                        o.describe(),
                        fmt_point(o.position),
                        size(o),
                        m(o.top_z())
                    )
                })
                .collect(),
        ),
        other => limit_value(other, l).unwrap_or_default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_checked() {
        assert!(PromptTemplates::from_strings(
            "{{min_z}}",
            "{{instruction}}",
            r#"{"examples": []}"#
        )
        .is_ok());
        assert!(matches!(
            PromptTemplates::from_strings("{{nope}}", "", r#"{"examples": []}"#),
            Err(PromptError::UnknownPlaceholder {
                file: "system.md",
                ..
            })
        ));
        assert!(matches!(
            PromptTemplates::from_strings("", "{{instruction", r#"{"examples": []}"#),
            Err(PromptError::Unclosed { .. })
        ));
        assert!(matches!(
            PromptTemplates::from_strings("", "", "[]"),
            Err(PromptError::FewShot(_))
        ));
        assert_eq!(fill("a {{ x }} b {{y}}", &|n| n.to_uppercase()), "a X b Y");
    }
}
