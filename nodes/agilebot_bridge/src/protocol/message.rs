//! The messages, as serde types; `validate` is the range check every incoming frame passes.

use serde::{Deserialize, Serialize};

use arm_model::ARM_DOF;

/// Samples in one streamed segment (10 × 1 ms, as the SDK's real-time trajectory takes them).
pub const SEGMENT_SAMPLES: usize = 10;

/// One trajectory sample: joint positions (rad) and velocities (rad/s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointSample {
    pub position: [f64; ARM_DOF],
    pub velocity: [f64; ARM_DOF],
}

/// 10 consecutive 1 ms samples; `seq` counts segments from the start of a stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub seq: u64,
    pub samples: Vec<JointSample>,
}

/// Node → sidecar.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ToSidecar {
    Welcome {
        version: u32,
    },
    Reject {
        reason: String,
    },
    ServoOn,
    ServoReset,
    ResetAlarms,
    /// Speed override (the SDK's OVC), a fraction in (0, 1].
    SpeedOverride {
        fraction: f64,
    },
    EnterTrajectory,
    Segment(Segment),
    ExitTrajectory,
    /// Stop the motion now (the SDK's execution stop) and leave trajectory control.
    Stop {
        reason: String,
    },
    Gripper {
        close: bool,
    },
    /// A frame from the sidecar was refused (it changed nothing).
    Error {
        message: String,
    },
}

impl ToSidecar {
    /// The request name a `reply` refers to.
    pub fn request_name(&self) -> &'static str {
        match self {
            ToSidecar::Welcome { .. } => "welcome",
            ToSidecar::Reject { .. } => "reject",
            ToSidecar::ServoOn => "servo_on",
            ToSidecar::ServoReset => "servo_reset",
            ToSidecar::ResetAlarms => "reset_alarms",
            ToSidecar::SpeedOverride { .. } => "speed_override",
            ToSidecar::EnterTrajectory => "enter_trajectory",
            ToSidecar::Segment(_) => "segment",
            ToSidecar::ExitTrajectory => "exit_trajectory",
            ToSidecar::Stop { .. } => "stop",
            ToSidecar::Gripper { .. } => "gripper",
            ToSidecar::Error { .. } => "error",
        }
    }
}

/// An active controller alarm, as the SDK lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Alarm {
    pub code: i64,
    pub message: String,
    #[serde(default)]
    pub level: String,
}

/// What the controller says about itself. Enum values are the SDK's names verbatim
/// (e.g. servo `SERVO_IDLE`, op mode `AUTO`); which ones allow motion is the node's
/// configuration, not the sidecar's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerStatus {
    /// The SDK's is_connected().
    pub connected: bool,
    pub controller_version: String,
    pub model: String,
    pub controller: String,
    pub servo: String,
    pub op_mode: String,
    pub alarms: Vec<Alarm>,
    /// Whether trajectory control is entered.
    pub trajectory_active: bool,
    /// The speed override in force, a fraction.
    pub speed_override: f64,
    /// get_current_pose's joints (degrees), when the sidecar read them.
    #[serde(default)]
    pub joint_deg: Option<[f64; ARM_DOF]>,
    /// get_current_pose's TCP: x, y, z (mm), a, b, c (degrees).
    #[serde(default)]
    pub tcp_mm_deg: Option<[f64; 6]>,
}

/// One joint sample of the controller's subscription (rad), stamped in the sidecar's
/// monotonic clock (s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Feedback {
    pub time: f64,
    pub position: [f64; ARM_DOF],
}

/// Sidecar → node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum FromSidecar {
    Hello {
        protocol: String,
        version: u32,
        sidecar: String,
        sdk: String,
    },
    Status(ControllerStatus),
    Feedback(Feedback),
    /// The outcome of one request (`request` is its type).
    Reply {
        request: String,
        ok: bool,
        message: String,
    },
    /// The gripper's digital output as read back after a write.
    Gripper {
        closed: bool,
    },
    /// Something the sidecar or SDK noticed (e.g. a refused segment), for the log.
    Event {
        level: String,
        message: String,
    },
}

fn finite(values: &[f64], what: &str) -> Result<(), String> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(format!("{what}[{i}] is {}, not a finite number", values[i])),
        None => Ok(()),
    }
}

const MAX_TEXT: usize = 4096;
const MAX_ALARMS: usize = 64;

fn text(s: &str, what: &str) -> Result<(), String> {
    if s.len() > MAX_TEXT {
        Err(format!("{what} is {} bytes, more than {MAX_TEXT}", s.len()))
    } else {
        Ok(())
    }
}

impl FromSidecar {
    /// Range checks serde cannot express. Joint counts are fixed by the array types.
    pub fn validate(&self) -> Result<(), String> {
        match self {
            FromSidecar::Hello {
                protocol,
                sidecar,
                sdk,
                ..
            } => {
                text(protocol, "protocol")?;
                text(sidecar, "sidecar")?;
                text(sdk, "sdk")
            }
            FromSidecar::Status(s) => {
                for (v, w) in [
                    (&s.controller_version, "controller_version"),
                    (&s.model, "model"),
                    (&s.controller, "controller"),
                    (&s.servo, "servo"),
                    (&s.op_mode, "op_mode"),
                ] {
                    text(v, w)?;
                }
                if s.alarms.len() > MAX_ALARMS {
                    return Err(format!("{} alarms, more than {MAX_ALARMS}", s.alarms.len()));
                }
                for a in &s.alarms {
                    text(&a.message, "alarm message")?;
                }
                if !(s.speed_override.is_finite() && (0.0..=1.0).contains(&s.speed_override)) {
                    return Err(format!(
                        "speed_override {} is not a fraction",
                        s.speed_override
                    ));
                }
                if let Some(j) = &s.joint_deg {
                    finite(j, "joint_deg")?;
                }
                if let Some(p) = &s.tcp_mm_deg {
                    finite(p, "tcp_mm_deg")?;
                }
                Ok(())
            }
            FromSidecar::Feedback(f) => {
                finite(&[f.time], "time")?;
                finite(&f.position, "position")
            }
            FromSidecar::Reply {
                request, message, ..
            } => {
                text(request, "request")?;
                text(message, "message")
            }
            FromSidecar::Gripper { .. } => Ok(()),
            FromSidecar::Event { level, message } => {
                text(level, "level")?;
                text(message, "message")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_serialise_with_their_type_tag() {
        let seg = ToSidecar::Segment(Segment {
            seq: 3,
            samples: vec![
                JointSample {
                    position: [0.1; 6],
                    velocity: [0.0; 6]
                };
                SEGMENT_SAMPLES
            ],
        });
        let v = serde_json::to_value(&seg).unwrap();
        assert_eq!(v["type"], "segment");
        assert_eq!(v["seq"], 3);
        assert_eq!(v["samples"].as_array().unwrap().len(), 10);
        assert_eq!(
            serde_json::to_value(ToSidecar::ServoOn).unwrap()["type"],
            "servo_on"
        );
    }

    #[test]
    fn unknown_fields_and_types_are_refused() {
        for bad in [
            r#"{"type":"gripper","closed":true,"extra":1}"#,
            r#"{"type":"teleport","where":"moon"}"#,
            r#"{"closed":true}"#,
        ] {
            assert!(serde_json::from_str::<FromSidecar>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn out_of_range_values_are_refused() {
        let status = |f: &dyn Fn(&mut ControllerStatus)| {
            let mut s = ControllerStatus {
                connected: true,
                controller_version: "7.7.0".into(),
                model: "GBT-C5A".into(),
                controller: "CTRL_ENGAGED".into(),
                servo: "SERVO_IDLE".into(),
                op_mode: "AUTO".into(),
                alarms: vec![],
                trajectory_active: false,
                speed_override: 1.0,
                joint_deg: None,
                tcp_mm_deg: None,
            };
            f(&mut s);
            FromSidecar::Status(s).validate()
        };
        assert!(status(&|_| {}).is_ok());
        assert!(status(&|s| s.speed_override = 1.5).is_err());
        assert!(status(&|s| s.joint_deg = Some([0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0])).is_err());
        assert!(status(&|s| s.model = "x".repeat(5000)).is_err());
        let fb = FromSidecar::Feedback(Feedback {
            time: 0.0,
            position: [0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0],
        });
        assert!(fb.validate().unwrap_err().contains("position[2]"));
    }
}
