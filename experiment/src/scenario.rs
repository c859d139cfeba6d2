//! Seeded, randomised pick-and-place scenes with static obstacles, each with the instruction
//! that asks for it. Every scenario is one the planner accepts and the arm can reach, so a
//! method's failure on it is the method's, not the scene's. The scenes themselves come from
//! rl_training's cluttered cells, the distribution the whole-task policy is trained on.

use arm_cell::{Scene, SceneObject};
use rl_training::pick_place::scenes::{draw_scene, ClutteredScenes, COLORS};
use rl_training::Rng;
use serde::{Deserialize, Serialize};

/// The colours of [`COLORS`] in Chinese.
const COLORS_ZH: [&str; 3] = ["红色", "绿色", "蓝色"];

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScenarioConfig {
    /// Where and how many objects each scene has.
    pub scenes: ClutteredScenes,
    /// Chance that the instruction is in Chinese.
    pub chinese: f64,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        ScenarioConfig {
            scenes: ClutteredScenes::default(),
            chinese: 0.3,
        }
    }
}

/// One experiment case: the scene, what to say, and what must end where.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Scenario {
    pub index: usize,
    /// The seed this scene was drawn with (reproduces it alone).
    pub seed: u64,
    pub scene: Scene,
    pub instruction: String,
    pub block: String,
    pub bin: String,
}

impl Scenario {
    pub fn object(&self, id: &str) -> &SceneObject {
        self.scene
            .object(id)
            .expect("scenario objects come from its own scene")
    }

    /// The scene as a sim_node scene file (to rerun one case on the graph).
    pub fn scene_yaml(&self) -> String {
        serde_yaml::to_string(&self.scene).unwrap_or_default()
    }
}

/// Draws scene `seed` and its instruction: `None` when the draw could not place every
/// object (the caller tries the next seed).
pub fn draw(seed: u64, config: &ScenarioConfig) -> Option<(Scene, String, String, String)> {
    let mut rng = Rng::new(seed);
    let cell = draw_scene(&mut rng, &config.scenes)?;
    let (block_c, bin_c) = (cell.block_color, cell.bin_color);
    let instruction = if rng.uniform() < config.chinese {
        format!("把{}方块放进{}箱子里", COLORS_ZH[block_c], COLORS_ZH[bin_c])
    } else {
        format!(
            "put the {} block in the {} bin",
            COLORS[block_c], COLORS[bin_c]
        )
    };
    Some((cell.scene, instruction, cell.block, cell.bin))
}

/// Seed of scenario `index` of an experiment seeded `seed`, attempt `attempt`.
pub fn scenario_seed(seed: u64, index: usize, attempt: u32) -> u64 {
    seed.wrapping_mul(1_000_003)
        .wrapping_add(index as u64 * 1_009)
        .wrapping_add(attempt as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_reproducible_with_their_instruction() {
        let config = ScenarioConfig::default();
        let mut languages = [0; 2];
        for seed in 0..50 {
            let Some((scene, instruction, block, bin)) = draw(seed, &config) else {
                continue;
            };
            assert_eq!(draw(seed, &config).unwrap().1, instruction);
            assert!(scene.object(&block).is_some() && scene.object(&bin).is_some());
            languages[usize::from(instruction.is_ascii())] += 1;
        }
        assert!(languages[0] > 0 && languages[1] > 0, "{languages:?}");
    }
}
