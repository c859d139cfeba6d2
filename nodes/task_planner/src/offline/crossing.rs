//! How the offline plan's tool gets from one column to the next. Each pick and each place has
//! a vertical column above its grasp or release point, its top the approach depth above it;
//! between two columns the tool takes the shortest path over every object of the cell, kept
//! clear by the clearance with what the tool carries (the open fingers, or the held block).
//!
//! In the vertical plane through the two columns, each object's keep-out box is a wall
//! reaching down from its top, so that shortest path is a taut string: the upper convex hull of
//! the two tops and the walls' upper corners. A transit with nothing in its way is one straight
//! line; one past a pillar climbs to just over the pillar's corner and comes down beyond it;
//! where a wall stands over a column itself, that column rises first.

use arm_cell::planning_scene::FINGER_OPEN;
use arm_cell::SceneObject;

use crate::clearance::{footprint_half_extents, KeepOut};

/// Success radius of the column tops, which the arm passes through rather than stops at
/// (m). The crossing keeps this much more clearance, as cutting the corner at a top may take
/// the tool that much off the straight line.
pub(super) const PASS_TOLERANCE: f64 = 0.02;

/// How far above a block's top the tool centre point starts its vertical descent to the grasp
/// (m): the fingertips, 1 cm below it, 2 cm over the block.
pub(super) const GRASP_APPROACH: f64 = 0.03;

/// How far over a keep-out box's corner the path passes (m), so that it clears it.
const OVER_CORNER: f64 = 0.001;

/// What the tool carries across, as the room it needs around the tool centre point.
#[derive(Debug, Clone, Copy)]
pub(super) struct Carried {
    /// Sideways reach from the tool axis (m).
    sideways: f64,
    /// Reach below the tool centre point (m).
    below: f64,
}

impl Carried {
    /// The open fingers: the pads FINGER_OPEN off the axis, 1 cm thick, their tips 1 cm below
    /// the tool centre point (the URDF's tcp link).
    pub(super) const OPEN_GRIPPER: Carried = Carried {
        sideways: FINGER_OPEN + 0.01,
        below: 0.01,
    };

    /// A block held at its centre, turned as it stands, the closed pads on its faces.
    pub(super) fn block(block: &SceneObject) -> Self {
        let [ex, ey] = footprint_half_extents(block);
        Self {
            sideways: ex.max(ey) + 0.01,
            below: block.half_size()[2],
        }
    }

    /// The keep-out box of `object` at `position` for a tool carrying this.
    pub(super) fn keep_out(
        &self,
        object: &SceneObject,
        position: [f64; 3],
        clearance: f64,
    ) -> KeepOut {
        let margin = clearance + PASS_TOLERANCE;
        KeepOut::around(
            object,
            position,
            self.sideways + margin,
            self.below + margin,
        )
    }
}

/// The path of a crossing: where it leaves its first column, the corners it passes over (each
/// with the object it clears), where it enters its second column.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Crossing {
    pub start: [f64; 3],
    pub via: Vec<([f64; 3], String)>,
    pub end: [f64; 3],
}

/// The shortest crossing from the top of one column (`from`) to the top of another (`to`),
/// both at the lowest their columns allow, over every box of `keep_out`. A column may rise (a
/// box stands over it); `from` may not if `from_rises` is false (the home pose). `None` if the
/// home pose would have to.
pub(super) fn crossing(
    from: [f64; 3],
    from_rises: bool,
    to: [f64; 3],
    keep_out: &[KeepOut],
) -> Option<Crossing> {
    let d = [to[0] - from[0], to[1] - from[1]];
    let len = d[0].hypot(d[1]);
    if len < 1e-9 {
        return Some(Crossing {
            start: from,
            via: Vec::new(),
            end: to,
        });
    }
    // Points of the vertical plane: distance along the way, height, the object of a corner.
    let chord = |s: f64| from[2] + (to[2] - from[2]) * s / len;
    let mut points: Vec<(f64, f64, Option<&str>)> = vec![(0.0, from[2], None), (len, to[2], None)];
    for k in keep_out {
        // Where the horizontal line from → to runs inside the box's footprint (t in 0..1).
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        let mut inside = true;
        for i in 0..2 {
            if d[i].abs() < 1e-12 {
                inside &= from[i] >= k.lo[i] && from[i] <= k.hi[i];
            } else {
                let (ta, tb) = ((k.lo[i] - from[i]) / d[i], (k.hi[i] - from[i]) / d[i]);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        if !inside || t0 > t1 {
            continue;
        }
        let z = k.hi[2] + OVER_CORNER;
        for s in [t0 * len, t1 * len] {
            // A corner under the straight line is passed anyway.
            if z > chord(s) {
                points.push((s, z, Some(k.id.as_str())));
            }
        }
    }
    if !from_rises && points.iter().any(|&(s, z, _)| s < 1e-9 && z > from[2]) {
        return None;
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    // The upper hull, left to right (Andrew's monotone chain).
    let mut hull: Vec<(f64, f64, Option<&str>)> = Vec::new();
    for p in points {
        while hull.len() >= 2 {
            let (o, a) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            let turn = (a.0 - o.0) * (p.1 - o.1) - (a.1 - o.1) * (p.0 - o.0);
            if turn >= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(p);
    }
    // The second column's top may lie under a corner right over it: descend to it from there.
    if hull
        .last()
        .is_some_and(|&(s, z, _)| s >= len - 1e-9 && z > to[2])
    {
        hull.push((len, to[2], None));
    }
    let at = |s: f64, z: f64| [from[0] + d[0] * s / len, from[1] + d[1] * s / len, z];
    let first = hull.iter().rposition(|&(s, _, _)| s < 1e-9).unwrap_or(0);
    let last = hull
        .iter()
        .position(|&(s, _, _)| s >= len - 1e-9)
        .unwrap_or(hull.len() - 1);
    Some(Crossing {
        start: [from[0], from[1], hull[first].1],
        via: hull[first + 1..last]
            .iter()
            .map(|&(s, z, id)| (at(s, z), id.unwrap_or_default().to_owned()))
            .collect(),
        end: [to[0], to[1], hull[last].1],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_cell::ObjectKind;

    fn pillar(x: f64, height: f64) -> SceneObject {
        SceneObject::new(
            "pillar",
            ObjectKind::Obstacle,
            "gray",
            [x, 0.0, height / 2.0],
            [0.04, 0.04, height],
        )
    }

    fn clears(c: &Crossing, keep_out: &[KeepOut]) -> bool {
        let mut path = vec![c.start];
        path.extend(c.via.iter().map(|(p, _)| *p));
        path.push(c.end);
        path.windows(2)
            .all(|w| keep_out.iter().all(|k| !k.hit_by(w[0], w[1])))
    }

    #[test]
    fn a_crossing_with_nothing_in_its_way_is_one_straight_line() {
        let c = crossing([0.3, 0.0, 0.08], true, [0.6, 0.0, 0.18], &[]).unwrap();
        assert_eq!(c.start, [0.3, 0.0, 0.08]);
        assert_eq!(c.end, [0.6, 0.0, 0.18]);
        assert!(c.via.is_empty());
    }

    #[test]
    fn a_crossing_goes_over_a_pillar_in_its_way_just_clear_of_it() {
        let p = pillar(0.45, 0.2);
        let carried = Carried::OPEN_GRIPPER;
        let keep_out = [carried.keep_out(&p, p.position, 0.02)];
        let c = crossing([0.3, 0.0, 0.08], true, [0.6, 0.0, 0.08], &keep_out).unwrap();
        // The columns stay low; the path climbs over the keep-out's two upper corners.
        assert_eq!((c.start[2], c.end[2]), (0.08, 0.08));
        let over = 0.2 + carried.below + 0.02 + PASS_TOLERANCE + OVER_CORNER;
        assert_eq!(c.via.len(), 2, "{c:?}");
        for (v, id) in &c.via {
            assert!((v[2] - over).abs() < 1e-9 && id == "pillar", "{c:?}");
        }
        assert!(clears(&c, &keep_out));
    }

    #[test]
    fn a_column_under_a_keep_out_rises_before_it_crosses() {
        // A bin-like box over the end column: the path comes down into that column from over
        // the box's near corner, the column's top raised to the box's top.
        let mut bin = pillar(0.7, 0.08);
        bin.size = [0.16, 0.16, 0.08];
        let keep_out = [Carried::OPEN_GRIPPER.keep_out(&bin, bin.position, 0.02)];
        let c = crossing([0.2, 0.0, 0.05], true, [0.7, 0.0, 0.10], &keep_out).unwrap();
        assert_eq!(c.start, [0.2, 0.0, 0.05]);
        assert!(
            (c.end[2] - (keep_out[0].hi[2] + OVER_CORNER)).abs() < 1e-9,
            "{c:?}"
        );
        assert_eq!(c.via.len(), 1, "{c:?}");
        assert!(clears(&c, &keep_out));
    }

    #[test]
    fn a_crossing_from_home_may_not_raise_home() {
        let p = pillar(0.5, 0.2);
        let keep_out = [Carried::OPEN_GRIPPER.keep_out(&p, p.position, 0.02)];
        let home = [0.4, 0.0, 0.35];
        let c = crossing(home, false, [0.6, 0.0, 0.08], &keep_out).unwrap();
        assert_eq!(c.start, home);
        assert!(clears(&c, &keep_out), "{c:?}");
        let low = [0.5, 0.0, 0.1];
        assert_eq!(crossing(low, false, [0.6, 0.0, 0.08], &keep_out), None);
    }

    #[test]
    fn the_shortest_way_over_two_pillars_spans_them_in_one_line() {
        // Two pillars of different heights: the string runs from the start over the taller's
        // far corner without touching the lower one's.
        let (near, far) = (pillar(0.35, 0.12), pillar(0.5, 0.25));
        let carried = Carried::OPEN_GRIPPER;
        let keep_out = [
            carried.keep_out(&near, near.position, 0.02),
            carried.keep_out(&far, far.position, 0.02),
        ];
        let c = crossing([0.1, 0.0, 0.3], true, [0.75, 0.0, 0.08], &keep_out).unwrap();
        assert!(c.via.iter().all(|(_, id)| id == "pillar"), "{c:?}");
        assert!(clears(&c, &keep_out));
        let length = |c: &Crossing| {
            let mut path = vec![c.start];
            path.extend(c.via.iter().map(|(p, _)| *p));
            path.push(c.end);
            path.windows(2)
                .map(|w| {
                    (0..3)
                        .map(|i| (w[1][i] - w[0][i]).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .sum::<f64>()
        };
        // No longer than going over both at the taller one's height.
        let top = keep_out[1].hi[2] + OVER_CORNER;
        let flat = Crossing {
            start: [0.1, 0.0, 0.3],
            via: vec![
                ([0.39, 0.0, top], String::new()),
                ([0.61, 0.0, top], String::new()),
            ],
            end: [0.75, 0.0, 0.08],
        };
        assert!(length(&c) <= length(&flat) + 1e-9);
    }
}
