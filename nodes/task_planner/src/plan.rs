//! A plan: the ordered sub-goals of one task, as `arm_planner_msgs/SubgoalArray` carries them,
//! and the paper's LLM JSON form of it (parsed strictly: an LLM reply is untrusted input).

use arm_cell::task::{DEFAULT_SPEED_SCALE, DEFAULT_TOLERANCE};
use arm_cell::{ActionType, Subgoal};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use thiserror::Error;

/// The parser refuses longer replies outright, before any geometry is looked at.
pub const MAX_PARSED_STEPS: usize = 64;

/// The ordered sub-goals of one task.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub subgoals: Vec<Subgoal>,
}

impl Plan {
    pub fn new(subgoals: Vec<Subgoal>) -> Self {
        Self { subgoals }
    }

    pub fn len(&self) -> usize {
        self.subgoals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.subgoals.is_empty()
    }

    /// The paper's JSON form, `{"subgoals": [{"action_type", "target_description",
    /// "parameters": {"x", "y", "z"}}, ...]}` (an object rather than a bare list because
    /// JSON-mode chat APIs require an object). Coordinates are rounded to 0.1 mm;
    /// tolerance and speed_scale appear only when they differ from the defaults.
    pub fn to_llm_json(&self) -> Value {
        serde_json::to_value(self.llm_form()).expect("plain data serialises")
    }

    /// [`Plan::to_llm_json`] as compact text with the keys in the paper's order (a `Value`
    /// sorts them), as an assistant turn of the prompt shows it.
    pub fn to_llm_json_string(&self) -> String {
        serde_json::to_string(&self.llm_form()).expect("plain data serialises")
    }

    fn llm_form(&self) -> LlmPlan<'_> {
        let steps = self
            .subgoals
            .iter()
            .map(|s| {
                let cart = s.action_type == ActionType::MoveCart;
                let coord = |i: usize| cart.then(|| round4(s.position[i]));
                LlmStep {
                    action_type: s.action_type.as_str(),
                    target_description: &s.target_description,
                    parameters: LlmParams {
                        x: coord(0),
                        y: coord(1),
                        z: coord(2),
                        tolerance: (cart && s.tolerance != DEFAULT_TOLERANCE)
                            .then(|| round4(s.tolerance)),
                        speed_scale: (cart && s.speed_scale != DEFAULT_SPEED_SCALE)
                            .then(|| round4(s.speed_scale)),
                    },
                }
            })
            .collect();
        LlmPlan { subgoals: steps }
    }

    /// Parses an LLM reply in the paper's format. See [`parse_llm_plan`].
    pub fn from_llm_reply(reply: &str) -> Result<Plan, PlanParseError> {
        parse_llm_plan(reply)
    }
}

#[derive(Serialize)]
struct LlmPlan<'a> {
    subgoals: Vec<LlmStep<'a>>,
}

#[derive(Serialize)]
struct LlmStep<'a> {
    action_type: &'static str,
    target_description: &'a str,
    parameters: LlmParams,
}

#[derive(Serialize)]
struct LlmParams {
    #[serde(skip_serializing_if = "Option::is_none")]
    x: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    y: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    z: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tolerance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speed_scale: Option<f64>,
}

fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// Why an LLM reply is not a plan. Messages name the step as `steps[i]` (0-based), so they can
/// go back to the LLM verbatim in a repair round.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanParseError {
    #[error("the reply is empty; answer with the JSON plan")]
    Empty,
    #[error(
        "the reply has text {where_} the JSON ({snippet:?}); answer with the JSON only, \
         optionally inside one ```json fenced block"
    )]
    TextAroundJson {
        where_: &'static str,
        snippet: String,
    },
    #[error("the reply is not valid JSON (line {line}, column {column}: {reason})")]
    NotJson {
        line: usize,
        column: usize,
        reason: String,
    },
    #[error("the reply contains {0}, which is not a JSON number; every coordinate must be a finite number")]
    NonFiniteLiteral(String),
    #[error("the reply has the wrong shape: {0}")]
    WrongShape(String),
    #[error("the planner declined the task: {0}")]
    Refused(String),
    #[error("the plan has no steps")]
    NoSteps,
    #[error("the plan has {count} steps; at most {max} are allowed")]
    TooManySteps { count: usize, max: usize },
    #[error("steps[{index}] is not a JSON object")]
    StepNotObject { index: usize },
    #[error("steps[{index}] has no {field:?} field")]
    MissingField { index: usize, field: &'static str },
    #[error("steps[{index}]: {field:?} must be a string")]
    NotAString { index: usize, field: &'static str },
    #[error(
        "steps[{index}]: unknown action_type {action:?}; allowed: move_cart, close_gripper, \
         open_gripper, move_home"
    )]
    UnknownAction { index: usize, action: String },
    #[error("steps[{index}] (move_cart): parameters must be an object with numbers x, y, z")]
    ParametersNotObject { index: usize },
    #[error("steps[{index}] (move_cart): parameters.{axis} is missing")]
    MissingCoordinate { index: usize, axis: &'static str },
    #[error("steps[{index}]: parameters.{name} must be a finite number, found {found}")]
    NotANumber {
        index: usize,
        name: &'static str,
        found: String,
    },
}

/// Parses the paper's sub-goal JSON: a list of steps, or an object holding that list under
/// `subgoals` (also `steps`, `plan`, `actions`, or its only field). The whole reply must be
/// the JSON, or one ```json fenced block of it: prose around it is refused rather than
/// guessed at. `{"error": "..."}` is the LLM's way to decline (see the system prompt).
pub fn parse_llm_plan(reply: &str) -> Result<Plan, PlanParseError> {
    let text = extract_json_text(reply)?;
    let value = parse_one_value(text)?;
    let steps = steps_of(&value)?;
    if steps.is_empty() {
        return Err(PlanParseError::NoSteps);
    }
    if steps.len() > MAX_PARSED_STEPS {
        return Err(PlanParseError::TooManySteps {
            count: steps.len(),
            max: MAX_PARSED_STEPS,
        });
    }
    let mut subgoals = Vec::with_capacity(steps.len());
    // Gripper steps carry the tool position they act at, which is the last move_cart target.
    let mut tool_at = [0.0; 3];
    for (index, step) in steps.iter().enumerate() {
        let s = parse_step(index, step, tool_at)?;
        if s.action_type == ActionType::MoveCart {
            tool_at = s.position;
        }
        subgoals.push(s);
    }
    Ok(Plan { subgoals })
}

fn snippet(s: &str) -> String {
    let s = s.trim();
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push('…');
    }
    out
}

fn extract_json_text(reply: &str) -> Result<&str, PlanParseError> {
    let t = reply.trim();
    if t.is_empty() {
        return Err(PlanParseError::Empty);
    }
    if let Some(rest) = t.strip_prefix("```") {
        let (lang, body) = rest.split_once('\n').unwrap_or((rest, ""));
        let lang = lang.trim();
        if !(lang.is_empty() || lang.eq_ignore_ascii_case("json")) {
            return Err(PlanParseError::WrongShape(format!(
                "the fenced block is marked {lang:?}, expected ```json"
            )));
        }
        let Some(close) = body.find("```") else {
            return Err(PlanParseError::WrongShape(
                "the ```json block is not closed".into(),
            ));
        };
        let after = &body[close + 3..];
        if !after.trim().is_empty() {
            return Err(PlanParseError::TextAroundJson {
                where_: "after",
                snippet: snippet(after),
            });
        }
        return Ok(body[..close].trim());
    }
    if t.starts_with('{') || t.starts_with('[') {
        return Ok(t);
    }
    if let Ok(v) = serde_json::from_str::<Value>(t) {
        return Err(PlanParseError::WrongShape(format!(
            "expected {{\"subgoals\": [steps...]}}, found {}",
            kind_of(&v)
        )));
    }
    match t.find(['{', '[']) {
        Some(i) => Err(PlanParseError::TextAroundJson {
            where_: "before",
            snippet: snippet(&t[..i]),
        }),
        None => Err(PlanParseError::NotJson {
            line: 1,
            column: 1,
            reason: format!("no JSON found in {:?}", snippet(t)),
        }),
    }
}

fn parse_one_value(text: &str) -> Result<Value, PlanParseError> {
    let mut stream = serde_json::Deserializer::from_str(text).into_iter::<Value>();
    match stream.next() {
        Some(Ok(v)) => {
            let rest = &text[stream.byte_offset()..];
            if rest.trim().is_empty() {
                Ok(v)
            } else {
                Err(PlanParseError::TextAroundJson {
                    where_: "after",
                    snippet: snippet(rest),
                })
            }
        }
        Some(Err(e)) => {
            // serde_json says "expected value" for NaN; name the real problem instead.
            for lit in ["NaN", "Infinity", "-Infinity"] {
                if contains_bare_word(text, lit) {
                    return Err(PlanParseError::NonFiniteLiteral(lit.into()));
                }
            }
            Err(PlanParseError::NotJson {
                line: e.line(),
                column: e.column(),
                reason: e.to_string(),
            })
        }
        None => Err(PlanParseError::Empty),
    }
}

fn contains_bare_word(text: &str, word: &str) -> bool {
    text.match_indices(word).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + word.len()..].chars().next();
        let quote_or_alnum = |c: Option<char>| c.is_some_and(|c| c == '"' || c.is_alphanumeric());
        !quote_or_alnum(before) && !quote_or_alnum(after)
    })
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

fn steps_of(value: &Value) -> Result<&Vec<Value>, PlanParseError> {
    match value {
        Value::Array(steps) => Ok(steps),
        Value::Object(map) => {
            for key in ["subgoals", "sub_goals", "steps", "plan", "actions"] {
                match map.get(key) {
                    Some(Value::Array(steps)) => return Ok(steps),
                    Some(other) => {
                        return Err(PlanParseError::WrongShape(format!(
                            "\"{key}\" must be a list of steps, found {}",
                            kind_of(other)
                        )))
                    }
                    None => {}
                }
            }
            if let Some(reason) = map.get("error") {
                let reason = reason
                    .as_str()
                    .map_or_else(|| reason.to_string(), str::to_owned);
                return Err(PlanParseError::Refused(reason));
            }
            if map.len() == 1 {
                if let Some(Value::Array(steps)) = map.values().next() {
                    return Ok(steps);
                }
            }
            if map.contains_key("action_type") {
                return Err(PlanParseError::WrongShape(
                    "a single step; put the steps in the \"subgoals\" list".into(),
                ));
            }
            Err(PlanParseError::WrongShape(
                "expected {\"subgoals\": [steps...]} (or a list of steps)".into(),
            ))
        }
        other => Err(PlanParseError::WrongShape(format!(
            "expected {{\"subgoals\": [steps...]}}, found {}",
            kind_of(other)
        ))),
    }
}

fn number(index: usize, name: &'static str, v: &Value) -> Result<f64, PlanParseError> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(PlanParseError::NotANumber {
            index,
            name,
            found: v.to_string(),
        }),
    }
}

fn parse_step(index: usize, step: &Value, tool_at: [f64; 3]) -> Result<Subgoal, PlanParseError> {
    let Value::Object(map) = step else {
        return Err(PlanParseError::StepNotObject { index });
    };
    let action = match map.get("action_type") {
        None => {
            return Err(PlanParseError::MissingField {
                index,
                field: "action_type",
            })
        }
        Some(Value::String(s)) => s,
        Some(_) => {
            return Err(PlanParseError::NotAString {
                index,
                field: "action_type",
            })
        }
    };
    let action_type: ActionType =
        action
            .trim()
            .parse()
            .map_err(|_| PlanParseError::UnknownAction {
                index,
                action: action.clone(),
            })?;
    let target_description = match map.get("target_description") {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(_) => {
            return Err(PlanParseError::NotAString {
                index,
                field: "target_description",
            })
        }
    };
    let params = match map.get("parameters") {
        None | Some(Value::Null) => None,
        Some(Value::Object(p)) => Some(p),
        Some(_) if action_type == ActionType::MoveCart => {
            return Err(PlanParseError::ParametersNotObject { index })
        }
        // Gripper and home steps take no parameters; tolerate junk there.
        Some(_) => None,
    };
    let mut s = match action_type {
        ActionType::MoveCart => {
            let Some(p) = params else {
                return Err(PlanParseError::MissingField {
                    index,
                    field: "parameters",
                });
            };
            let mut pos = [0.0; 3];
            for (slot, axis) in pos.iter_mut().zip(["x", "y", "z"]) {
                let v = p
                    .get(axis)
                    .ok_or(PlanParseError::MissingCoordinate { index, axis })?;
                *slot = number(index, axis, v)?;
            }
            Subgoal::move_cart(target_description, pos)
        }
        ActionType::CloseGripper => Subgoal::close_gripper(target_description, tool_at),
        ActionType::OpenGripper => Subgoal::open_gripper(target_description, tool_at),
        ActionType::MoveHome => Subgoal {
            target_description,
            ..Subgoal::move_home()
        },
    };
    if let Some(p) = params {
        if let Some(v) = p.get("tolerance") {
            s.tolerance = number(index, "tolerance", v)?;
        }
        if let Some(v) = p.get("speed_scale") {
            s.speed_scale = number(index, "speed_scale", v)?;
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const STEPS: &str = r#"[
        {"action_type": "move_cart", "target_description": "above red block", "parameters": {"x": 0.4, "y": 0, "z": 0.2}},
        {"action_type": "move_cart", "target_description": "red block", "parameters": {"x": 0.4, "y": 0.0, "z": 0.02, "speed_scale": 0.25}},
        {"action_type": "close_gripper", "target_description": "red block", "parameters": {}},
        {"action_type": "move_home", "target_description": "home"}
    ]"#;

    #[test]
    fn parses_a_list_and_an_object() {
        let p = parse_llm_plan(STEPS).unwrap();
        assert_eq!(p.len(), 4);
        assert_eq!(p.subgoals[1].position, [0.4, 0.0, 0.02]);
        assert_eq!(p.subgoals[1].speed_scale, 0.25);
        assert_eq!(p.subgoals[0].speed_scale, DEFAULT_SPEED_SCALE);
        // The gripper step is located where the tool is.
        assert_eq!(p.subgoals[2].position, [0.4, 0.0, 0.02]);
        assert_eq!(p.subgoals[3].action_type, ActionType::MoveHome);
        let wrapped = format!("{{\"subgoals\": {STEPS}}}");
        assert_eq!(parse_llm_plan(&wrapped).unwrap(), p);
        let other_key = format!("{{\"sequence\": {STEPS}}}");
        assert_eq!(parse_llm_plan(&other_key).unwrap(), p);
    }

    #[test]
    fn accepts_fenced_json_only() {
        let fenced = format!("```json\n{STEPS}\n```\n");
        assert_eq!(parse_llm_plan(&fenced).unwrap().len(), 4);
        let bare_fence = format!("```\n{STEPS}\n```");
        assert_eq!(parse_llm_plan(&bare_fence).unwrap().len(), 4);
        let prose = format!("Here is the plan:\n{STEPS}");
        assert!(matches!(
            parse_llm_plan(&prose),
            Err(PlanParseError::TextAroundJson {
                where_: "before",
                ..
            })
        ));
        let trailing = format!("{STEPS}\nHope this helps!");
        assert!(matches!(
            parse_llm_plan(&trailing),
            Err(PlanParseError::TextAroundJson {
                where_: "after",
                ..
            })
        ));
        let prose_fence = format!("Sure:\n```json\n{STEPS}\n```");
        assert!(matches!(
            parse_llm_plan(&prose_fence),
            Err(PlanParseError::TextAroundJson { .. })
        ));
        let fence_then_prose = format!("```json\n{STEPS}\n```\nDone.");
        assert!(matches!(
            parse_llm_plan(&fence_then_prose),
            Err(PlanParseError::TextAroundJson {
                where_: "after",
                ..
            })
        ));
        assert!(matches!(
            parse_llm_plan(&format!("```python\n{STEPS}\n```")),
            Err(PlanParseError::WrongShape(_))
        ));
    }

    #[test]
    fn reports_bad_replies_clearly() {
        assert_eq!(parse_llm_plan("  \n"), Err(PlanParseError::Empty));
        assert!(matches!(
            parse_llm_plan("I cannot do that."),
            Err(PlanParseError::NotJson { .. })
        ));
        assert!(matches!(
            parse_llm_plan("[{\"action_type\": \"move_cart\",]"),
            Err(PlanParseError::NotJson { .. })
        ));
        assert_eq!(
            parse_llm_plan(r#"[{"action_type":"move_cart","parameters":{"x":NaN,"y":0,"z":0.2}}]"#),
            Err(PlanParseError::NonFiniteLiteral("NaN".into()))
        );
        assert_eq!(
            parse_llm_plan(r#"[{"action_type":"grasp","target_description":"red"}]"#),
            Err(PlanParseError::UnknownAction {
                index: 0,
                action: "grasp".into()
            })
        );
        assert_eq!(
            parse_llm_plan(
                r#"[{"action_type":"move_home"},{"action_type":"move_cart","parameters":{"x":0.4,"y":0}}]"#
            ),
            Err(PlanParseError::MissingCoordinate {
                index: 1,
                axis: "z"
            })
        );
        assert!(matches!(
            parse_llm_plan(
                r#"[{"action_type":"move_cart","parameters":{"x":"0.4","y":0,"z":0.2}}]"#
            ),
            Err(PlanParseError::NotANumber {
                index: 0,
                name: "x",
                ..
            })
        ));
        assert_eq!(
            parse_llm_plan(r#"[{"action_type":"move_cart"}]"#),
            Err(PlanParseError::MissingField {
                index: 0,
                field: "parameters"
            })
        );
        assert_eq!(
            parse_llm_plan(r#"[{"action_type":"move_cart","parameters":[0.4,0,0.2]}]"#),
            Err(PlanParseError::ParametersNotObject { index: 0 })
        );
        assert_eq!(
            parse_llm_plan("[1]"),
            Err(PlanParseError::StepNotObject { index: 0 })
        );
        assert_eq!(parse_llm_plan("[]"), Err(PlanParseError::NoSteps));
        assert!(matches!(
            parse_llm_plan("\"move_cart\""),
            Err(PlanParseError::WrongShape(_))
        ));
        assert!(matches!(
            parse_llm_plan(r#"{"action_type":"move_home"}"#),
            Err(PlanParseError::WrongShape(_))
        ));
        assert!(matches!(
            parse_llm_plan(r#"{"subgoals": {"action_type":"move_home"}}"#),
            Err(PlanParseError::WrongShape(_))
        ));
        assert_eq!(
            parse_llm_plan(r#"{"error": "there is no purple block"}"#),
            Err(PlanParseError::Refused("there is no purple block".into()))
        );
        let many = format!(
            "[{}]",
            vec![r#"{"action_type":"move_home"}"#; MAX_PARSED_STEPS + 1].join(",")
        );
        assert_eq!(
            parse_llm_plan(&many),
            Err(PlanParseError::TooManySteps {
                count: MAX_PARSED_STEPS + 1,
                max: MAX_PARSED_STEPS
            })
        );
    }

    #[test]
    fn messages_name_the_step() {
        let e = parse_llm_plan(r#"[{"action_type":"move_home"},{"action_type":"fly"}]"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("steps[1]") && e.contains("\"fly\""), "{e}");
    }

    #[test]
    fn llm_json_round_trips() {
        let plan = Plan::new(vec![
            Subgoal::move_cart("above red block", [0.4, -0.1, 0.2]),
            Subgoal::move_cart("red block", [0.4, -0.1, 0.02]).with_speed(0.25),
            Subgoal::close_gripper("red block", [0.4, -0.1, 0.02]),
            Subgoal::move_home(),
        ]);
        let v = plan.to_llm_json();
        assert_eq!(v["subgoals"][0]["parameters"]["z"], json!(0.2));
        assert!(v["subgoals"][0]["parameters"].get("speed_scale").is_none());
        assert_eq!(v["subgoals"][1]["parameters"]["speed_scale"], json!(0.25));
        assert_eq!(v["subgoals"][2]["parameters"], json!({}));
        let back = parse_llm_plan(&v.to_string()).unwrap();
        assert_eq!(back, plan);
        let text = plan.to_llm_json_string();
        assert!(text.starts_with(r#"{"subgoals":[{"action_type":"move_cart","target_description":"above red block","parameters":{"x":0.4,"#), "{text}");
        assert_eq!(serde_json::from_str::<Value>(&text).unwrap(), v);
        let text = serde_json::to_string(&ActionType::CloseGripper).unwrap();
        assert_eq!(text, "\"close_gripper\"");
    }
}
