//! The command contract of the arm's drivers (sim_node and the real-arm bridge alike):
//! an incoming joint-velocity command is checked before it can reach a motor — every arm
//! joint named once, nothing unknown, every value finite; over-limit values are clamped
//! to the joint's velocity limit (and reported), anything else is refused whole.

use arm_model::{JointVector, ARM_DOF};

/// A command that passed validation: one velocity per arm joint, in model order (rad/s),
/// within the velocity limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointVelocityCommand {
    pub velocity: JointVector,
    /// Which joints were clamped to their limit.
    pub clamped: [bool; ARM_DOF],
}

impl JointVelocityCommand {
    pub const ZERO: JointVelocityCommand = JointVelocityCommand {
        velocity: [0.0; ARM_DOF],
        clamped: [false; ARM_DOF],
    };

    pub fn any_clamped(&self) -> bool {
        self.clamped.iter().any(|&c| c)
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("{names} joint names but {velocities} velocities")]
    LengthMismatch { names: usize, velocities: usize },
    #[error("without joint names a command needs {ARM_DOF} velocities in joint order, got {0}")]
    WrongCount(usize),
    #[error("unknown joint '{0}'")]
    UnknownJoint(String),
    #[error("joint '{0}' named twice")]
    DuplicateJoint(String),
    #[error("joints missing from the command: {0}")]
    MissingJoints(String),
    #[error("velocity of {joint} is {value}, not a finite number")]
    NonFinite { joint: String, value: f64 },
}

impl CommandError {
    /// A short stable name, for rate-limiting the log per kind of error.
    pub fn kind(&self) -> &'static str {
        match self {
            CommandError::LengthMismatch { .. } => "length_mismatch",
            CommandError::WrongCount(_) => "wrong_count",
            CommandError::UnknownJoint(_) => "unknown_joint",
            CommandError::DuplicateJoint(_) => "duplicate_joint",
            CommandError::MissingJoints(_) => "missing_joints",
            CommandError::NonFinite { .. } => "non_finite",
        }
    }
}

/// Validates `(name, velocity)` as they arrive in an arm_planner_msgs/JointVelocity.
/// `names` may be empty, then `velocity` is taken in model order.
pub fn validate_command(
    names: &[String],
    velocity: &[f64],
    joint_names: &[&str; ARM_DOF],
    velocity_limits: &JointVector,
) -> Result<JointVelocityCommand, CommandError> {
    let mut ordered = [f64::NAN; ARM_DOF];
    if names.is_empty() {
        if velocity.len() != ARM_DOF {
            return Err(CommandError::WrongCount(velocity.len()));
        }
        ordered.copy_from_slice(velocity);
    } else {
        if names.len() != velocity.len() {
            return Err(CommandError::LengthMismatch {
                names: names.len(),
                velocities: velocity.len(),
            });
        }
        let mut seen = [false; ARM_DOF];
        for (name, &v) in names.iter().zip(velocity) {
            let i = joint_names
                .iter()
                .position(|j| j == name)
                .ok_or_else(|| CommandError::UnknownJoint(name.clone()))?;
            if std::mem::replace(&mut seen[i], true) {
                return Err(CommandError::DuplicateJoint(name.clone()));
            }
            ordered[i] = v;
        }
        if seen.iter().any(|s| !s) {
            let missing: Vec<&str> = (0..ARM_DOF)
                .filter(|&i| !seen[i])
                .map(|i| joint_names[i])
                .collect();
            return Err(CommandError::MissingJoints(missing.join(", ")));
        }
    }
    let mut cmd = JointVelocityCommand::ZERO;
    for i in 0..ARM_DOF {
        let v = ordered[i];
        if !v.is_finite() {
            return Err(CommandError::NonFinite {
                joint: joint_names[i].to_string(),
                value: v,
            });
        }
        let limit = velocity_limits[i];
        cmd.velocity[i] = v.clamp(-limit, limit);
        cmd.clamped[i] = v.abs() > limit;
    }
    Ok(cmd)
}

/// Lets one log line per kind of error through per `interval` seconds, counting the rest,
/// so a flood of bad commands cannot flood the log.
#[derive(Debug, Default)]
pub struct ErrorThrottle {
    interval: f64,
    last: Vec<(&'static str, f64, u64)>,
}

impl ErrorThrottle {
    pub fn new(interval: f64) -> Self {
        ErrorThrottle {
            interval,
            last: Vec::new(),
        }
    }

    /// `Some(suppressed since the last line)` when a line for `kind` may be logged at `now`.
    pub fn allow(&mut self, kind: &'static str, now: f64) -> Option<u64> {
        match self.last.iter_mut().find(|(k, _, _)| *k == kind) {
            Some((_, t, suppressed)) if now - *t < self.interval => {
                *suppressed += 1;
                None
            }
            Some((_, t, suppressed)) => {
                *t = now;
                Some(std::mem::take(suppressed))
            }
            None => {
                self.last.push((kind, now, 0));
                Some(0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAMES: [&str; 6] = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"];
    const LIMITS: JointVector = [1.0, 1.0, 1.0, 2.0, 2.0, 2.0];

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn named_commands_are_reordered_and_clamped() {
        let n = names(&["joint6", "joint5", "joint4", "joint3", "joint2", "joint1"]);
        let c = validate_command(&n, &[0.6, 0.5, 3.0, 0.3, 0.2, -1.5], &NAMES, &LIMITS).unwrap();
        assert_eq!(c.velocity, [-1.0, 0.2, 0.3, 2.0, 0.5, 0.6]);
        assert_eq!(c.clamped, [true, false, false, true, false, false]);
    }

    #[test]
    fn unnamed_commands_are_in_model_order() {
        let c = validate_command(&[], &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], &NAMES, &LIMITS).unwrap();
        assert_eq!(c.velocity, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
        assert!(!c.any_clamped());
    }

    #[test]
    fn bad_commands_are_refused_whole() {
        let six = [0.0; 6];
        assert_eq!(
            validate_command(&[], &[0.0; 5], &NAMES, &LIMITS),
            Err(CommandError::WrongCount(5))
        );
        assert_eq!(
            validate_command(&names(&NAMES[..5]), &six, &NAMES, &LIMITS),
            Err(CommandError::LengthMismatch {
                names: 5,
                velocities: 6
            })
        );
        let mut n = names(&NAMES);
        n[2] = "elbow".into();
        assert_eq!(
            validate_command(&n, &six, &NAMES, &LIMITS),
            Err(CommandError::UnknownJoint("elbow".into()))
        );
        let mut n = names(&NAMES);
        n[2] = "joint1".into();
        assert_eq!(
            validate_command(&n, &six, &NAMES, &LIMITS),
            Err(CommandError::DuplicateJoint("joint1".into()))
        );
        assert_eq!(
            validate_command(&names(&NAMES[..4]), &[0.0; 4], &NAMES, &LIMITS),
            Err(CommandError::MissingJoints("joint5, joint6".into()))
        );
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut v = [0.1; 6];
            v[3] = bad;
            assert!(matches!(
                validate_command(&names(&NAMES), &v, &NAMES, &LIMITS),
                Err(CommandError::NonFinite { ref joint, .. }) if joint == "joint4"
            ));
        }
    }

    #[test]
    fn throttle_counts_what_it_suppresses() {
        let mut t = ErrorThrottle::new(1.0);
        assert_eq!(t.allow("nan", 0.0), Some(0));
        assert_eq!(t.allow("nan", 0.1), None);
        assert_eq!(t.allow("nan", 0.2), None);
        assert_eq!(
            t.allow("unknown", 0.3),
            Some(0),
            "kinds are throttled apart"
        );
        assert_eq!(t.allow("nan", 1.05), Some(2));
    }
}
