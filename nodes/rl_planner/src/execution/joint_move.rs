//! Joint-space point-to-point moves: Ruckig's (rsruckig) time-optimal, jerk-limited
//! trajectory under per-joint velocity, acceleration and jerk limits, every joint
//! arriving together. The executor's move_home and the pure-LLM baseline's moves are
//! these; a move may start in motion (a blended waypoint) and always ends at rest.

use arm_model::{JointVector, ARM_DOF};
use rsruckig::prelude::{DataArrayOrVec, InputParameter, Ruckig, ThrowErrorHandler, Trajectory};

#[derive(Debug, thiserror::Error)]
#[error("no joint trajectory from {from:?} to {to:?}: {reason}")]
pub struct JointMoveError {
    pub from: JointVector,
    pub to: JointVector,
    pub reason: String,
}

/// A joint move ending at rest; see the module documentation.
#[derive(Clone, Debug)]
pub struct JointMove {
    trajectory: Trajectory<ARM_DOF>,
    /// Duration (s).
    pub duration: f64,
}

impl JointMove {
    /// From rest at `from` to rest at `to`.
    pub fn new(
        from: JointVector,
        to: JointVector,
        max_velocity: &JointVector,
        acceleration: f64,
        jerk: f64,
    ) -> Result<Self, JointMoveError> {
        Self::from_motion(from, [0.0; ARM_DOF], to, max_velocity, acceleration, jerk)
    }

    /// From `from` moving at `velocity` to rest at `to`.
    pub fn from_motion(
        from: JointVector,
        velocity: JointVector,
        to: JointVector,
        max_velocity: &JointVector,
        acceleration: f64,
        jerk: f64,
    ) -> Result<Self, JointMoveError> {
        let mut input = InputParameter::<ARM_DOF>::new(None);
        input.current_position = DataArrayOrVec::Stack(from);
        // Faster than the limit (a scale change between moves) is brought down by Ruckig.
        input.current_velocity = DataArrayOrVec::Stack(velocity);
        input.target_position = DataArrayOrVec::Stack(to);
        input.max_velocity = DataArrayOrVec::Stack(*max_velocity);
        input.max_acceleration = DataArrayOrVec::Stack([acceleration; ARM_DOF]);
        input.max_jerk = DataArrayOrVec::Stack([jerk; ARM_DOF]);
        let mut trajectory = Trajectory::new(None);
        // The cycle time matters to Ruckig only for durations rounded to whole cycles,
        // which these are not.
        Ruckig::<ARM_DOF, ThrowErrorHandler>::new(None, 0.01)
            .calculate(&input, &mut trajectory)
            .map_err(|e| JointMoveError {
                from,
                to,
                reason: e.to_string(),
            })?;
        let duration = trajectory.get_duration();
        Ok(JointMove {
            trajectory,
            duration,
        })
    }

    /// Position and velocity of the reference at time t since the move began.
    pub fn sample(&self, t: f64) -> (JointVector, JointVector) {
        let mut q = DataArrayOrVec::Stack([0.0; ARM_DOF]);
        let mut v = DataArrayOrVec::Stack([0.0; ARM_DOF]);
        self.trajectory.at_time(
            t.clamp(0.0, self.duration),
            &mut Some(&mut q),
            &mut Some(&mut v),
            &mut None,
            &mut None,
            &mut None,
        );
        (std::array::from_fn(|i| q[i]), std::array::from_fn(|i| v[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn derivative_bound(m: &JointMove, dt: f64, f: impl Fn(f64) -> JointVector) -> f64 {
        let steps = (m.duration / dt).ceil() as usize;
        (1..=steps)
            .flat_map(|k| {
                let (a, b) = (f((k - 1) as f64 * dt), f(k as f64 * dt));
                (0..ARM_DOF).map(move |i| ((b[i] - a[i]) / dt).abs())
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_move_starts_and_ends_at_rest_together_and_respects_every_limit() {
        let vmax = [1.0; ARM_DOF];
        let m = JointMove::new(
            [0.0; ARM_DOF],
            [1.5, -0.3, 0.0, 0.01, 0.7, 0.0],
            &vmax,
            10.0,
            100.0,
        )
        .unwrap();
        // 1.5 rad at 1 rad/s, 10 rad/s², 100 rad/s³: the time-optimal profile takes
        // 1.5 + 0.1 + 0.1 s (each acceleration ramp adds a/j / 2 per end).
        assert!((m.duration - 1.7).abs() < 1e-6, "{}", m.duration);
        let (q0, v0) = m.sample(0.0);
        let (q1, v1) = m.sample(m.duration);
        assert!(q0.iter().all(|q| q.abs() < 1e-12));
        assert!((q1[0] - 1.5).abs() < 1e-9 && (q1[4] - 0.7).abs() < 1e-9);
        assert!(v0.iter().chain(&v1).all(|v| v.abs() < 1e-9));
        // Every joint arrives at the end, not before (time synchronisation).
        let (q_mid, _) = m.sample(m.duration * 0.9);
        assert!((q_mid[4] - 0.7).abs() > 1e-3, "{q_mid:?}");
        let dt = 1e-3;
        let speed = derivative_bound(&m, dt, |t| m.sample(t).0);
        let accel = derivative_bound(&m, dt, |t| m.sample(t).1);
        assert!(speed <= 1.0 + 1e-3, "{speed}");
        assert!(accel <= 10.0 + 0.2, "{accel}");
    }

    #[test]
    fn a_short_move_never_reaches_cruise_speed_and_a_bad_limit_is_an_error() {
        let m = JointMove::new(
            [0.0; ARM_DOF],
            [0.04, 0.0, 0.0, 0.0, 0.0, 0.0],
            &[1.0; ARM_DOF],
            10.0,
            100.0,
        )
        .unwrap();
        // Too short to reach full acceleration: the time-optimal jerk-limited move takes
        // (32 d / j)^(1/3), its peak acceleration j·T/4 = 5.8 rad/s² < 10.
        let optimal = (32.0 * 0.04 / 100.0f64).cbrt();
        assert!(
            (m.duration - optimal).abs() < 1e-6,
            "{} vs {optimal}",
            m.duration
        );
        let peak = (0..=100)
            .map(|k| m.sample(m.duration * k as f64 / 100.0).1[0])
            .fold(0.0, f64::max);
        assert!(peak < 1.0, "{peak}");
        let (q, _) = m.sample(m.duration);
        assert!((q[0] - 0.04).abs() < 1e-9);
        assert!(JointMove::new(
            [0.0; ARM_DOF],
            [1.0; ARM_DOF],
            &[-1.0; ARM_DOF],
            10.0,
            100.0
        )
        .is_err());
    }

    #[test]
    fn a_move_that_starts_in_motion_keeps_its_velocity_at_first_and_still_ends_at_rest() {
        let v0 = [0.8, 0.0, -0.5, 0.0, 0.0, 0.0];
        let to = [0.5, 0.2, -0.4, 0.0, 0.1, 0.0];
        let m =
            JointMove::from_motion([0.0; ARM_DOF], v0, to, &[1.0; ARM_DOF], 10.0, 600.0).unwrap();
        let (_, start) = m.sample(0.0);
        assert!(
            (0..ARM_DOF).all(|i| (start[i] - v0[i]).abs() < 1e-9),
            "{start:?}"
        );
        let (q, v) = m.sample(m.duration);
        assert!((0..ARM_DOF).all(|i| (q[i] - to[i]).abs() < 1e-9 && v[i].abs() < 1e-9));
        // Already moving towards the goal, it arrives sooner than from rest.
        let rest = JointMove::new([0.0; ARM_DOF], to, &[1.0; ARM_DOF], 10.0, 600.0).unwrap();
        assert!(
            m.duration < rest.duration,
            "{} vs {}",
            m.duration,
            rest.duration
        );
    }
}
