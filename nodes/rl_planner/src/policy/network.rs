//! The actor-critic network of a sub-goal policy: a Gaussian policy over normalised
//! joint velocities (with a gripper choice for a whole-task policy, [`distribution`]) and a
//! value head, with the observation normaliser stored beside the
//! weights so a saved policy is complete (safetensors, loadable from PyTorch too).

use std::path::Path;

use arm_model::RobotModel;
use serde::{Deserialize, Serialize};
use tch::{nn, nn::Module, Device, Kind, Tensor};

use crate::policy::distribution::{ActionDistribution, GripperAction};
use crate::policy::features::{FeatureMap, InputFeatures};

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("policy file {path}: {source}")]
    Io { path: String, source: tch::TchError },
    #[error("policy card {path}: {message}")]
    Card { path: String, message: String },
    #[error("observation has {got} values, the policy expects {want}")]
    ObservationSize { got: usize, want: usize },
    #[error("observation holds a non-finite value at index {0}")]
    NonFinite(usize),
}

/// Sizes of the network; the defaults are the paper's state (18) and action (6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PolicySpec {
    pub observation: i64,
    pub action: i64,
    pub hidden: i64,
    #[serde(default)]
    pub features: InputFeatures,
    /// How the last action drives the gripper (a card without it: continuous).
    #[serde(default)]
    pub gripper: GripperAction,
}

impl Default for PolicySpec {
    fn default() -> Self {
        PolicySpec {
            observation: 18,
            action: 6,
            hidden: 256,
            features: InputFeatures::default(),
            gripper: GripperAction::Continuous,
        }
    }
}

pub struct ActorCritic {
    pub spec: PolicySpec,
    pub features: FeatureMap,
    pub vs: nn::VarStore,
    actor: nn::Sequential,
    critic: nn::Sequential,
    pub log_std: Tensor,
    pub obs_mean: Tensor,
    pub obs_var: Tensor,
}

fn mlp(p: nn::Path, input: i64, hidden: i64, output: i64, out_gain: f64) -> nn::Sequential {
    let linear = |p: nn::Path, i, o, gain: f64| {
        // Orthogonal init, as PPO implementations use: stable early updates.
        let cfg = nn::LinearConfig {
            ws_init: nn::Init::Orthogonal { gain },
            bs_init: Some(nn::Init::Const(0.0)),
            bias: true,
        };
        nn::linear(p, i, o, cfg)
    };
    let g = 2f64.sqrt();
    nn::seq()
        .add(linear(&p / "l0", input, hidden, g))
        .add_fn(|x| x.tanh())
        .add(linear(&p / "l1", hidden, hidden, g))
        .add_fn(|x| x.tanh())
        .add(linear(&p / "l2", hidden, output, out_gain))
}

impl ActorCritic {
    pub fn new(spec: PolicySpec, model: &RobotModel) -> Self {
        let features = FeatureMap::new(spec.features, model);
        let input = features.size() as i64;
        let vs = nn::VarStore::new(Device::Cpu);
        let root = vs.root();
        let outputs = spec.gripper.actor_outputs(spec.action);
        let actor = mlp(&root / "actor", input, spec.hidden, outputs, 0.01);
        let critic = mlp(&root / "critic", input, spec.hidden, 1, 1.0);
        let gaussian = spec.gripper.gaussian_dimensions(spec.action);
        let log_std = root.var("log_std", &[gaussian], nn::Init::Const(-0.5));
        // Normaliser statistics are not trained by the optimiser but must be saved.
        let obs_mean = root.zeros_no_train("obs_mean", &[input]);
        let obs_var = root.ones_no_train("obs_var", &[input]);
        ActorCritic {
            spec,
            features,
            vs,
            actor,
            critic,
            log_std,
            obs_mean,
            obs_var,
        }
    }

    pub fn normalise(&self, obs: &Tensor) -> Tensor {
        ((obs - &self.obs_mean) / (&self.obs_var + 1e-8).sqrt()).clamp(-10.0, 10.0)
    }

    /// The actor's raw output and the value for a batch of observations already
    /// normalised (training stores them so).
    pub fn forward_normalised(&self, x: &Tensor) -> (Tensor, Tensor) {
        (
            self.actor.forward(x),
            self.critic.forward(x).squeeze_dim(-1),
        )
    }

    /// The action distribution and the value for a batch of normalised observations.
    pub fn distribution(&self, x: &Tensor) -> (ActionDistribution, Tensor) {
        let (output, value) = self.forward_normalised(x);
        (
            ActionDistribution::from_actor(output, &self.log_std, self.spec.gripper),
            value,
        )
    }

    /// The deterministic actions for a batch of raw network inputs ([`FeatureMap`] of the
    /// observations), as a float tensor (batch × action).
    fn mode(&self, input: &Tensor) -> Tensor {
        let (output, _) = self.forward_normalised(&self.normalise(input));
        ActionDistribution::from_actor(output, &self.log_std, self.spec.gripper)
            .mode()
            .to_kind(Kind::Float)
    }

    /// Sets the observation normaliser (saved with the weights).
    pub fn set_normaliser(&self, mean: &[f64], var: &[f64]) {
        let m: Vec<f32> = mean.iter().map(|&v| v as f32).collect();
        let v: Vec<f32> = var.iter().map(|&v| v as f32).collect();
        tch::no_grad(|| {
            self.obs_mean.shallow_clone().copy_(&Tensor::from_slice(&m));
            self.obs_var.shallow_clone().copy_(&Tensor::from_slice(&v));
        });
    }

    /// Sets the initial exploration noise.
    pub fn set_log_std(&self, value: f64) {
        tch::no_grad(|| {
            let _ = self.log_std.shallow_clone().fill_(value);
        });
    }

    /// Deterministic actions (clipped to [-1, 1]) for a batch of observations (n × obs).
    pub fn act_batch(&self, obs: &[f32]) -> Vec<f32> {
        let _guard = tch::no_grad_guard();
        let input = self.features.compute(obs);
        let x = Tensor::from_slice(&input).view([-1, self.features.size() as i64]);
        let action = self.mode(&x).flatten(0, -1);
        Vec::<f32>::try_from(&action).expect("a float tensor converts to Vec<f32>")
    }

    /// The deterministic action for one observation, clipped to [-1, 1].
    pub fn act(&self, obs: &[f32]) -> Result<Vec<f32>, PolicyError> {
        let want = self.spec.observation as usize;
        if obs.len() != want {
            return Err(PolicyError::ObservationSize {
                got: obs.len(),
                want,
            });
        }
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite(i));
        }
        let _guard = tch::no_grad_guard();
        let x = Tensor::from_slice(&self.features.compute(obs)).unsqueeze(0);
        let action = self.mode(&x).squeeze_dim(0);
        Ok(Vec::<f32>::try_from(&action).expect("a float tensor converts to Vec<f32>"))
    }

    pub fn save(&self, path: &Path) -> Result<(), PolicyError> {
        self.vs.save(path).map_err(|source| PolicyError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// The policy card beside a policy file: `reach.safetensors` → `reach.json`.
    pub fn card_path(path: &Path) -> std::path::PathBuf {
        path.with_extension("json")
    }

    /// Loads a policy whose card (written by `train`) gives its spec.
    pub fn load_with_card(model: &RobotModel, path: &Path) -> Result<Self, PolicyError> {
        let card = Self::card_path(path);
        let text = std::fs::read_to_string(&card).map_err(|e| PolicyError::Card {
            path: card.display().to_string(),
            message: e.to_string(),
        })?;
        #[derive(Deserialize)]
        struct Card {
            spec: PolicySpec,
        }
        let c: Card = serde_json::from_str(&text).map_err(|e| PolicyError::Card {
            path: card.display().to_string(),
            message: e.to_string(),
        })?;
        Self::load(c.spec, model, path)
    }

    pub fn load(spec: PolicySpec, model: &RobotModel, path: &Path) -> Result<Self, PolicyError> {
        let mut p = ActorCritic::new(spec, model);
        p.vs.load(path).map_err(|source| PolicyError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> RobotModel {
        RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap()
    }

    fn obs(seed: u64) -> Vec<f32> {
        (0..18)
            .map(|i| ((seed * 31 + i) as f32 * 0.37).sin())
            .collect()
    }

    #[test]
    fn saved_policy_loads_and_gives_identical_actions() {
        tch::manual_seed(7);
        let p = ActorCritic::new(PolicySpec::default(), &model());
        // Non-trivial normaliser so that its saving is checked too.
        tch::no_grad(|| {
            p.obs_mean
                .shallow_clone()
                .copy_(&Tensor::full([21], 0.25, (Kind::Float, Device::Cpu)));
            p.obs_var
                .shallow_clone()
                .copy_(&Tensor::full([21], 4.0, (Kind::Float, Device::Cpu)));
        });
        let dir = std::env::temp_dir().join(format!("rl_planner_policy_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("reach.safetensors");
        p.save(&path).unwrap();
        let q = ActorCritic::load(PolicySpec::default(), &model(), &path).unwrap();
        let fresh = ActorCritic::new(PolicySpec::default(), &model());
        for s in 0..20 {
            assert_eq!(p.act(&obs(s)).unwrap(), q.act(&obs(s)).unwrap());
        }
        assert_ne!(
            p.act(&obs(1)).unwrap(),
            fresh.act(&obs(1)).unwrap(),
            "a fresh net must differ"
        );
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn a_whole_task_policy_acts_on_one_gripper_option_and_its_card_says_so() {
        tch::manual_seed(3);
        let spec = PolicySpec {
            observation: 18,
            action: 7,
            hidden: 32,
            features: InputFeatures::default(),
            gripper: GripperAction::OpenKeepClose,
        };
        let p = ActorCritic::new(spec, &model());
        // Six Gaussian dimensions: the gripper has no standard deviation of its own.
        assert_eq!(p.log_std.size(), vec![6]);
        for s in 0..20 {
            let a = p.act(&obs(s)).unwrap();
            assert_eq!(a.len(), 7);
            assert!([-1.0, 0.0, 1.0].contains(&a[6]), "{a:?}");
        }
        let card = serde_json::to_value(spec).unwrap();
        assert_eq!(card["gripper"], "open_keep_close");
        // Cards written before the choice existed have no `gripper`: continuous.
        let mut old = card.clone();
        old.as_object_mut().unwrap().remove("gripper");
        let old: PolicySpec = serde_json::from_value(old).unwrap();
        assert_eq!(old.gripper, GripperAction::Continuous);
    }

    #[test]
    fn bad_observations_are_refused() {
        let p = ActorCritic::new(PolicySpec::default(), &model());
        assert!(matches!(
            p.act(&[0.0; 17]),
            Err(PolicyError::ObservationSize { got: 17, want: 18 })
        ));
        let mut o = obs(0);
        o[4] = f32::NAN;
        assert!(matches!(p.act(&o), Err(PolicyError::NonFinite(4))));
        let a = p.act(&obs(0)).unwrap();
        assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)));
    }

    #[test]
    fn missing_policy_file_names_the_path() {
        let err = ActorCritic::load(
            PolicySpec::default(),
            &model(),
            Path::new("/nonexistent/reach.safetensors"),
        )
        .err()
        .expect("loading a missing file fails");
        assert!(
            err.to_string().contains("/nonexistent/reach.safetensors"),
            "{err}"
        );
    }
}
