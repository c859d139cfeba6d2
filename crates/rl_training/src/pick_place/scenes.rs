//! Seeded cluttered cells: blocks, bins and pillars on the table around the arm, one block
//! to put in one bin, the obstacles now and then right between them. The experiment's
//! scenes and the whole-task policy's training scenes come from here, so the policy is
//! trained on the distribution it is measured on (on other seeds).

use arm_cell::{ObjectKind, Scene, SceneObject, DEFAULT_BLOCK_SIZE};
use serde::{Deserialize, Serialize};

use crate::rng::Rng;

/// The colours blocks and bins come in (the offline planner knows them in EN and ZH).
pub const COLORS: [&str; 3] = ["red", "green", "blue"];

/// Where and how many objects a cluttered cell has.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClutteredScenes {
    /// Objects are placed at this distance from the base axis (m) ...
    pub min_radius: f64,
    pub max_radius: f64,
    /// ... and within this angle of the +x axis (rad).
    pub max_angle: f64,
    /// Free gap between any two footprints (m): room for the open fingers.
    pub gap: f64,
    pub blocks: usize,
    pub bins: usize,
    /// Obstacles per scene, drawn uniformly from this range (inclusive).
    pub obstacles: (usize, usize),
    /// Pillar footprint side and height ranges (m).
    pub obstacle_side: (f64, f64),
    pub obstacle_height: (f64, f64),
    /// Chance that one obstacle stands between the block and its bin (the case where an
    /// obstacle shapes the path).
    pub obstacle_in_the_way: f64,
}

impl Default for ClutteredScenes {
    fn default() -> Self {
        ClutteredScenes {
            min_radius: 0.30,
            max_radius: 0.60,
            max_angle: 65f64.to_radians(),
            gap: 0.05,
            blocks: 3,
            bins: 2,
            obstacles: (1, 2),
            obstacle_side: (0.04, 0.07),
            obstacle_height: (0.08, 0.22),
            obstacle_in_the_way: 0.5,
        }
    }
}

impl ClutteredScenes {
    /// The first thing wrong with the distribution, if any.
    pub fn problem(&self) -> Option<String> {
        let ok = self.min_radius.is_finite()
            && self.max_radius.is_finite()
            && 0.0 <= self.min_radius
            && self.min_radius < self.max_radius
            && self.max_angle.is_finite()
            && self.gap.is_finite()
            && self.gap >= 0.0
            && self.blocks >= 1
            && self.blocks <= COLORS.len()
            && self.bins >= 1
            && self.bins <= COLORS.len()
            && self.obstacles.0 <= self.obstacles.1
            && self.obstacle_side.0 > 0.0
            && self.obstacle_side.0 <= self.obstacle_side.1
            && self.obstacle_height.0 > 0.0
            && self.obstacle_height.0 <= self.obstacle_height.1
            && (0.0..=1.0).contains(&self.obstacle_in_the_way);
        (!ok).then(|| {
            "clutter: radii must be ordered, 1–3 blocks and bins, ordered positive obstacle sizes, a probability in [0, 1]".into()
        })
    }
}

/// One drawn cell and its task: put `block` in `bin` (ids in `scene`).
#[derive(Clone, Debug, PartialEq)]
pub struct ClutteredScene {
    pub scene: Scene,
    pub block: String,
    pub bin: String,
    /// Indices of the block's and the bin's colours in [`COLORS`].
    pub block_color: usize,
    pub bin_color: usize,
}

/// Axis-aligned footprint (x, y centre; half sides) for overlap tests.
#[derive(Clone, Copy)]
struct Footprint {
    x: f64,
    y: f64,
    hx: f64,
    hy: f64,
}

impl Footprint {
    #[cfg(test)]
    fn of(o: &SceneObject) -> Self {
        // A yawed block's footprint is bounded by its half-diagonal.
        let (hx, hy) = if o.yaw != 0.0 {
            let r = 0.5 * o.size[0].hypot(o.size[1]);
            (r, r)
        } else {
            (0.5 * o.size[0], 0.5 * o.size[1])
        };
        Footprint {
            x: o.position[0],
            y: o.position[1],
            hx,
            hy,
        }
    }

    fn clear_of(&self, other: &Footprint, gap: f64) -> bool {
        (self.x - other.x).abs() >= self.hx + other.hx + gap
            || (self.y - other.y).abs() >= self.hy + other.hy + gap
    }
}

/// Draws one scene from `rng`: `None` when the draw could not place every object (the
/// caller draws again).
pub fn draw_scene(rng: &mut Rng, config: &ClutteredScenes) -> Option<ClutteredScene> {
    let mut objects = vec![arm_cell::cell_table()];
    let mut placed: Vec<Footprint> = Vec::new();
    let place = |rng: &mut Rng,
                 half: (f64, f64),
                 margin: f64,
                 placed: &mut Vec<Footprint>|
     -> Option<(f64, f64)> {
        for _ in 0..200 {
            let r = rng.range(config.min_radius + margin, config.max_radius - margin);
            let a = rng.range(-config.max_angle, config.max_angle);
            let f = Footprint {
                x: r * a.cos(),
                y: r * a.sin(),
                hx: half.0,
                hy: half.1,
            };
            if placed.iter().all(|p| p.clear_of(&f, config.gap)) {
                placed.push(f);
                return Some((f.x, f.y));
            }
        }
        None
    };
    let mut bin_colors: Vec<usize> = (0..COLORS.len()).collect();
    for i in (1..bin_colors.len()).rev() {
        bin_colors.swap(i, rng.index(i + 1));
    }
    let bin_size = [0.16, 0.16, 0.08];
    for &c in bin_colors.iter().take(config.bins) {
        // Bins keep their whole footprint inside the radius band.
        let (x, y) = place(rng, (0.08, 0.08), 0.06, &mut placed)?;
        objects.push(SceneObject {
            id: format!("{}_bin", COLORS[c]),
            kind: ObjectKind::Bin,
            color: COLORS[c].into(),
            position: [x, y, 0.5 * bin_size[2]],
            size: bin_size,
            yaw: 0.0,
        });
    }
    let half_block = 0.5 * DEFAULT_BLOCK_SIZE * std::f64::consts::SQRT_2;
    for color in COLORS.iter().take(config.blocks) {
        let (x, y) = place(rng, (half_block, half_block), 0.0, &mut placed)?;
        objects.push(SceneObject {
            id: format!("{}_block", color),
            kind: ObjectKind::Block,
            color: (*color).into(),
            position: [x, y, 0.5 * DEFAULT_BLOCK_SIZE],
            size: [DEFAULT_BLOCK_SIZE; 3],
            yaw: rng.range(-0.5, 0.5),
        });
    }
    let block_c = rng.index(config.blocks.min(COLORS.len()));
    let bin_c = bin_colors[rng.index(config.bins)];
    let block = format!("{}_block", COLORS[block_c]);
    let bin = format!("{}_bin", COLORS[bin_c]);

    let (lo, hi) = config.obstacles;
    let n_obstacles = lo + rng.index(hi - lo + 1);
    let find = |objects: &[SceneObject], id: &str| {
        objects
            .iter()
            .find(|o| o.id == id)
            .map(|o| (o.position[0], o.position[1]))
            .expect("placed above")
    };
    let (bx, by) = find(&objects, &block);
    let (nx, ny) = find(&objects, &bin);
    for k in 0..n_obstacles {
        let side = rng.range(config.obstacle_side.0, config.obstacle_side.1);
        let height = rng.range(config.obstacle_height.0, config.obstacle_height.1);
        let spot = if k == 0 && rng.uniform() < config.obstacle_in_the_way {
            // Somewhere on the middle third of the block-to-bin segment, if free.
            let t = rng.range(0.35, 0.65);
            let f = Footprint {
                x: bx + t * (nx - bx),
                y: by + t * (ny - by),
                hx: 0.5 * side,
                hy: 0.5 * side,
            };
            if placed.iter().all(|p| p.clear_of(&f, config.gap)) {
                placed.push(f);
                Some((f.x, f.y))
            } else {
                place(rng, (0.5 * side, 0.5 * side), 0.0, &mut placed)
            }
        } else {
            place(rng, (0.5 * side, 0.5 * side), 0.0, &mut placed)
        };
        let (x, y) = spot?;
        objects.push(SceneObject {
            id: format!("pillar_{}", k + 1),
            kind: ObjectKind::Obstacle,
            color: "grey".into(),
            position: [x, y, 0.5 * height],
            size: [side, side, height],
            yaw: 0.0,
        });
    }
    Some(ClutteredScene {
        scene: Scene { objects },
        block,
        bin,
        block_color: block_c,
        bin_color: bin_c,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_reproducible_and_keep_their_gaps() {
        let config = ClutteredScenes::default();
        let mut drawn = 0;
        for seed in 0..50 {
            let Some(cell) = draw_scene(&mut Rng::new(seed), &config) else {
                continue;
            };
            drawn += 1;
            let again = draw_scene(&mut Rng::new(seed), &config).unwrap();
            assert_eq!(cell, again);
            let scene = &cell.scene;
            assert!(scene.object(&cell.block).is_some() && scene.object(&cell.bin).is_some());
            let feet: Vec<Footprint> = scene
                .objects
                .iter()
                .filter(|o| o.kind != ObjectKind::Table)
                .map(Footprint::of)
                .collect();
            for (i, a) in feet.iter().enumerate() {
                for b in &feet[i + 1..] {
                    assert!(a.clear_of(b, config.gap - 1e-9), "seed {seed}: overlap");
                }
            }
            assert!(scene.objects_of_kind(ObjectKind::Obstacle).count() >= 1);
        }
        assert!(drawn >= 40, "only {drawn} of 50 draws placed every object");
        assert_eq!(config.problem(), None);
        let bad = ClutteredScenes {
            min_radius: 0.7,
            ..config
        };
        assert!(bad.problem().is_some());
    }
}
