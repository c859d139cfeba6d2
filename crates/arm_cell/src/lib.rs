//! arm_cell: the work cell around the arm, as every node of the graph sees it.
//!
//! - [`scene`]: the table, blocks, bins and obstacles ([`Scene`], one [`ObjectKind`]),
//!   loaded from YAML and carried on /scene;
//! - [`collision_guard`]: the drivers' last line of defence, a command scaled so the motion
//!   it implies keeps every link its margin from the cell's solids;
//! - [`collision_scene`]: the scene as solid boxes (a bin's floor and walls), for the
//!   simulator's colliders and the arm's collision model alike;
//! - [`planning_scene`]: the cell as a motion is checked against it step by step: the
//!   solids, the held block, the contacts a pick and place needs;
//! - [`workspace`]: the box every tool target must lie in;
//! - [`poses`]: the [`HOME`] configuration;
//! - [`command`]: the drivers' command contract (a joint-velocity command checked before
//!   it reaches a motor);
//! - [`task`]: a sub-goal, its kinds and the task states the messages carry;
//! - [`assets`]: where the URDF, scenes, prompts and policies are at run time.

pub mod assets;
pub mod collision_guard;
pub mod collision_scene;
pub mod command;
pub mod planning_scene;
pub mod poses;
pub mod scene;
pub mod task;
pub mod workspace;

pub use assets::{AssetError, AssetRoot, ASSETS_ENV};
pub use collision_guard::{CollisionGuard, GuardConfig, GuardVerdict};
pub use collision_scene::{
    collision_checker, collision_objects, update_collision_checker, SolidBox, BIN_WALL_THICKNESS,
};
pub use command::{validate_command, CommandError, ErrorThrottle, JointVelocityCommand};
pub use planning_scene::PlanningScene;
pub use poses::{HOME, HOME_TCP};
pub use scene::{
    canonical_color, cell_table, ObjectKind, Scene, SceneError, SceneObject, UnknownKind,
    DEFAULT_BLOCK_SIZE,
};
pub use task::{ActionType, Subgoal, TaskState, UnknownAction};
pub use workspace::Workspace;
