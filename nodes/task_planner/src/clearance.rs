//! The cell's objects as keep-out boxes for the tool centre point, and the straight-segment test
//! against them. The validator keeps every move of a plan outside them (grown by the clearance
//! and what the gripper holds); the offline planner uses the same boxes, grown by the open
//! gripper's width, to find how low each sideways move may go.
//!
//! This is the tool point's check, for plans from anyone (an LLM included). rl_planner checks
//! the whole arm, every link against the planning scene, before it moves.

use arm_cell::SceneObject;

/// Where the tool centre point must not go near one object: an axis-aligned box.
#[derive(Debug, Clone, PartialEq)]
pub struct KeepOut {
    /// The object's id.
    pub id: String,
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl KeepOut {
    /// The axis-aligned bounds of `object` standing at `position` (its yaw taken into account),
    /// grown by `sideways` in x and y and by `above` over its top. Below, it reaches down
    /// without end: objects stand on the table, and nothing passes under them.
    pub fn around(object: &SceneObject, position: [f64; 3], sideways: f64, above: f64) -> Self {
        let h = object.half_size();
        let [ex, ey] = footprint_half_extents(object).map(|e| e + sideways);
        Self {
            id: object.id.clone(),
            lo: [position[0] - ex, position[1] - ey, f64::NEG_INFINITY],
            hi: [
                position[0] + ex,
                position[1] + ey,
                position[2] + h[2] + above,
            ],
        }
    }

    /// Whether the point's (x, y) lies within the box's footprint.
    pub fn covers_xy(&self, p: [f64; 3]) -> bool {
        (0..2).all(|i| p[i] >= self.lo[i] && p[i] <= self.hi[i])
    }

    /// Whether the segment a → b meets the box (slab method).
    pub fn hit_by(&self, a: [f64; 3], b: [f64; 3]) -> bool {
        segment_hits_box(a, b, self.lo, self.hi)
    }
}

/// The half extents in x and y of the object's footprint turned by its yaw: the axis-aligned
/// box around it.
pub fn footprint_half_extents(object: &SceneObject) -> [f64; 2] {
    let h = object.half_size();
    let (s, c) = object.yaw.sin_cos();
    [
        c.abs() * h[0] + s.abs() * h[1],
        s.abs() * h[0] + c.abs() * h[1],
    ]
}

/// Whether the segment a→b meets the box [lo, hi] (slab method).
fn segment_hits_box(a: [f64; 3], b: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for i in 0..3 {
        let d = b[i] - a[i];
        if d.abs() < 1e-12 {
            if a[i] < lo[i] || a[i] > hi[i] {
                return false;
            }
        } else {
            let (ta, tb) = ((lo[i] - a[i]) / d, (hi[i] - a[i]) / d);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_cell::ObjectKind;

    #[test]
    fn segment_box() {
        let lo = [0.0; 3];
        let hi = [1.0; 3];
        assert!(segment_hits_box([-1.0, 0.5, 0.5], [2.0, 0.5, 0.5], lo, hi));
        assert!(!segment_hits_box([-1.0, 1.5, 0.5], [2.0, 1.5, 0.5], lo, hi));
        assert!(segment_hits_box([0.5, 0.5, 0.5], [0.5, 0.5, 0.5], lo, hi));
        assert!(!segment_hits_box(
            [-1.0, 0.5, 0.5],
            [-0.5, 0.5, 0.5],
            lo,
            hi
        ));
    }

    #[test]
    fn a_turned_object_keeps_out_its_corners() {
        let post = SceneObject::new(
            "post",
            ObjectKind::Obstacle,
            "gray",
            [0.5, 0.0, 0.1],
            [0.1, 0.1, 0.2],
        );
        // Along the diagonal of the square turned by 45°: 0.0707 m from its centre.
        let square = KeepOut::around(&post, post.position, 0.0, 0.0);
        let turned = KeepOut::around(
            &post.clone().with_yaw(std::f64::consts::FRAC_PI_4),
            post.position,
            0.0,
            0.0,
        );
        let p = [0.5, 0.065, 0.1];
        assert!(!square.hit_by(p, p));
        assert!(turned.hit_by(p, p));
        assert!((turned.hi[2] - 0.2).abs() < 1e-12);
    }
}
