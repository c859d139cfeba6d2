//! Velocity commands integrated into position setpoints: 1 ms samples, sent as segments
//! of 10, each joint within [`MotionLimits`]. A stop ramps every joint to rest in the
//! same time (`ramp_time`), so the arm slows down along the path it was on.

use arm_model::ARM_DOF;

use crate::limits::{step_joint, Limited, MotionLimits};
use crate::protocol::{JointSample, Segment, SAMPLE_PERIOD, SEGMENT_SAMPLES};

/// What the setpoints should do next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// Follow this velocity (rad/s, already validated).
    Velocity([f64; ARM_DOF]),
    /// Commands stopped: ramp to rest.
    Rest,
}

#[derive(Clone, Debug)]
pub struct SetpointStreamer {
    limits: MotionLimits,
    ramp_time: f64,
    q: [f64; ARM_DOF],
    v: [f64; ARM_DOF],
    /// Per-joint deceleration of the ramp in progress, fixed when it starts.
    ramp: Option<[f64; ARM_DOF]>,
    seq: u64,
}

/// Which joints were held back in a segment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SegmentLimits {
    pub soft_limit: [bool; ARM_DOF],
    pub velocity: [bool; ARM_DOF],
}

impl SegmentLimits {
    pub fn any_soft_limit(&self) -> bool {
        self.soft_limit.iter().any(|&b| b)
    }
}

impl SetpointStreamer {
    /// A stream starting at rest at `q` (the controller's feedback).
    pub fn new(limits: MotionLimits, ramp_time: f64, q: [f64; ARM_DOF]) -> Self {
        SetpointStreamer {
            limits,
            ramp_time,
            q,
            v: [0.0; ARM_DOF],
            ramp: None,
            seq: 0,
        }
    }

    pub fn position(&self) -> &[f64; ARM_DOF] {
        &self.q
    }

    pub fn velocity(&self) -> &[f64; ARM_DOF] {
        &self.v
    }

    pub fn at_rest(&self) -> bool {
        self.v.iter().all(|v| *v == 0.0)
    }

    pub fn limits(&self) -> &MotionLimits {
        &self.limits
    }

    /// The next 10 samples.
    pub fn next_segment(&mut self, target: Target) -> (Segment, SegmentLimits) {
        let mut samples = Vec::with_capacity(SEGMENT_SAMPLES);
        let mut held = SegmentLimits::default();
        for _ in 0..SEGMENT_SAMPLES {
            let flags = self.step(target);
            for (i, f) in flags.iter().enumerate() {
                held.soft_limit[i] |= f.soft_limit;
                held.velocity[i] |= f.velocity;
            }
            samples.push(JointSample {
                position: self.q,
                velocity: self.v,
            });
        }
        let seg = Segment {
            seq: self.seq,
            samples,
        };
        self.seq += 1;
        (seg, held)
    }

    fn step(&mut self, target: Target) -> [Limited; ARM_DOF] {
        let dt = SAMPLE_PERIOD;
        let (v_target, accel) = match target {
            Target::Velocity(v) => {
                self.ramp = None;
                (v, self.limits.acceleration)
            }
            Target::Rest => {
                // One duration for all joints (so the arm stays on its path): what the
                // acceleration limit needs, but never longer than ramp_time.
                let (v, a, ramp_time) = (self.v, self.limits.acceleration, self.ramp_time);
                let decel = *self.ramp.get_or_insert_with(|| {
                    let t = (0..ARM_DOF)
                        .map(|i| v[i].abs() / a[i])
                        .fold(0.0, f64::max)
                        .min(ramp_time);
                    std::array::from_fn(|i| if t > 0.0 { v[i].abs() / t } else { a[i] })
                });
                ([0.0; ARM_DOF], decel)
            }
        };
        let mut flags = [Limited::default(); ARM_DOF];
        for i in 0..ARM_DOF {
            let (q, v, f) = step_joint(
                &self.limits,
                i,
                self.q[i],
                self.v[i],
                v_target[i],
                dt,
                accel[i],
            );
            self.q[i] = q;
            // Snap tiny residues so "at rest" is exact.
            self.v[i] = if v.abs() < 1e-12 { 0.0 } else { v };
            flags[i] = f;
        }
        flags
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_model::JointLimits;

    fn streamer() -> SetpointStreamer {
        let j = JointLimits {
            lower: -3.0,
            upper: 3.0,
            velocity: 1.0,
            effort: 100.0,
        };
        let l = MotionLimits::new(&[j; ARM_DOF], 0.5, [4.0; ARM_DOF], 0.05).unwrap();
        SetpointStreamer::new(l, 0.1, [0.0; ARM_DOF])
    }

    #[test]
    fn a_segment_is_ten_consistent_1ms_samples() {
        let mut s = streamer();
        let (seg, _) = s.next_segment(Target::Velocity([0.2; ARM_DOF]));
        assert_eq!(seg.samples.len(), 10);
        assert_eq!(seg.seq, 0);
        for w in seg.samples.windows(2) {
            for i in 0..ARM_DOF {
                let dq = w[1].position[i] - w[0].position[i];
                let mean_v = 0.5 * (w[0].velocity[i] + w[1].velocity[i]);
                assert!((dq - mean_v * 0.001).abs() < 1e-12);
            }
        }
        assert_eq!(s.next_segment(Target::Rest).0.seq, 1);
    }

    #[test]
    fn integrates_velocity_into_position() {
        let mut s = streamer();
        for _ in 0..100 {
            s.next_segment(Target::Velocity([0.2, -0.2, 0.0, 0.1, 0.0, 0.0]));
        }
        // 1 s at 0.2 rad/s after a 50 ms ramp-up at 4 rad/s²: 0.2 − 0.005.
        assert!((s.position()[0] - 0.195).abs() < 1e-3, "{:?}", s.position());
        assert!((s.position()[1] + 0.195).abs() < 1e-3);
        assert_eq!(s.position()[2], 0.0);
    }

    #[test]
    fn rest_ramps_all_joints_down_together_within_the_ramp_time() {
        let mut s = streamer();
        for _ in 0..50 {
            s.next_segment(Target::Velocity([0.5, 0.25, 0.0, 0.0, 0.0, -0.5]));
        }
        assert!((s.velocity()[0] - 0.5).abs() < 1e-9);
        let mut segments = 0;
        while !s.at_rest() {
            let (seg, _) = s.next_segment(Target::Rest);
            segments += 1;
            let last = seg.samples.last().unwrap();
            // Joints keep their velocity ratio while ramping down.
            if last.velocity[0] != 0.0 {
                assert!((last.velocity[1] / last.velocity[0] - 0.5).abs() < 1e-6);
            }
            assert!(
                segments <= 10,
                "still moving after 100 ms: {:?}",
                s.velocity()
            );
        }
        assert!(segments >= 9, "the ramp is not a jump: {segments} segments");
    }
}
