//! Where the project's assets (the URDF, scenes, prompts, policies) are at run time, so an
//! installed binary or a Docker image finds them without the source tree.
//!
//! In order: a folder given explicitly (a parameter or a command-line flag), the
//! environment variable [`ASSETS_ENV`], then near the executable — an `assets/` folder in
//! the executable's folder or one of its parents (the build tree's `target/debug/x`, the
//! image's `/opt/arm_planner/bin/x`), or `share/arm_planner/assets` beside a `bin/` folder
//! (`cargo install --root <prefix>`, then copy `assets/` to `<prefix>/share/arm_planner/`).

use std::path::{Path, PathBuf};

use thiserror::Error;

/// The environment variable that names the assets folder.
pub const ASSETS_ENV: &str = "ARM_PLANNER_ASSETS";

/// A file every asset folder has: how a folder is recognised as one.
const MARKER: &str = "urdf/gbt_c5a.urdf";

/// How far up from the executable's folder to look.
const MAX_PARENTS: usize = 6;

#[derive(Debug, Error, PartialEq)]
pub enum AssetError {
    #[error("{dir} is not an arm_planner assets folder (it has no {MARKER}); given by {origin}")]
    NotAnAssetFolder { dir: PathBuf, origin: String },
    #[error(
        "cannot find the arm_planner assets folder (looked for {MARKER} in {looked}); set \
         {ASSETS_ENV} to the repository's assets/ folder"
    )]
    NotFound { looked: String },
}

/// The assets folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AssetRoot {
    dir: PathBuf,
}

impl AssetRoot {
    /// `dir`, which must hold the assets; `origin` says who named it, for the error.
    pub fn at(dir: impl Into<PathBuf>, origin: &str) -> Result<Self, AssetError> {
        let dir = dir.into();
        if dir.join(MARKER).is_file() {
            Ok(AssetRoot { dir })
        } else {
            Err(AssetError::NotAnAssetFolder {
                dir,
                origin: origin.to_owned(),
            })
        }
    }

    /// The environment variable, then the executable's location.
    pub fn locate() -> Result<Self, AssetError> {
        Self::locate_with(None)
    }

    /// `explicit` first (a parameter or flag), then as [`AssetRoot::locate`].
    pub fn locate_with(explicit: Option<&Path>) -> Result<Self, AssetError> {
        if let Some(dir) = explicit {
            return Self::at(dir, "the command line or a parameter");
        }
        if let Some(dir) = std::env::var_os(ASSETS_ENV).filter(|d| !d.is_empty()) {
            return Self::at(PathBuf::from(dir), ASSETS_ENV);
        }
        let exe = std::env::current_exe().ok();
        let start = exe.as_deref().and_then(Path::parent);
        Self::near(start).map_err(|looked| AssetError::NotFound {
            looked: looked
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    /// Looks in `start` and its parents; the folders looked in on failure.
    fn near(start: Option<&Path>) -> Result<Self, Vec<PathBuf>> {
        let mut looked = Vec::new();
        for dir in start
            .into_iter()
            .flat_map(Path::ancestors)
            .take(MAX_PARENTS)
        {
            for candidate in [dir.join("assets"), dir.join("share/arm_planner/assets")] {
                if candidate.join(MARKER).is_file() {
                    return Ok(AssetRoot { dir: candidate });
                }
                looked.push(candidate);
            }
        }
        Err(looked)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The GBT-C5A's URDF.
    pub fn urdf(&self) -> PathBuf {
        self.dir.join(MARKER)
    }

    pub fn scenes_dir(&self) -> PathBuf {
        self.dir.join("scenes")
    }

    /// `scenes/<name>.yaml`.
    pub fn scene(&self, name: &str) -> PathBuf {
        self.scenes_dir().join(format!("{name}.yaml"))
    }

    /// The scene the graph starts with unless told otherwise.
    pub fn default_scene(&self) -> PathBuf {
        self.scene("default")
    }

    /// `policies/<name>.safetensors` (its card is `policies/<name>.json`).
    pub fn policy(&self, name: &str) -> PathBuf {
        self.dir
            .join("policies")
            .join(format!("{name}.safetensors"))
    }

    /// The LLM prompt's templates.
    pub fn prompts_dir(&self) -> PathBuf {
        self.dir.join("prompts")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source_tree_assets() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
    }

    #[test]
    fn the_folder_is_found_from_an_executable_below_it() {
        let assets = source_tree_assets().canonicalize().unwrap();
        let exe_dir = assets.parent().unwrap().join("target/debug/deps");
        let found = AssetRoot::near(Some(&exe_dir)).unwrap();
        assert_eq!(found.dir().canonicalize().unwrap(), assets);
        assert!(found.urdf().is_file() && found.default_scene().is_file());
        assert!(found.policy("reach").is_file() && found.prompts_dir().is_dir());
    }

    #[test]
    fn an_installed_layout_is_found_under_share() {
        let prefix = std::env::temp_dir().join(format!("arm_cell_assets_{}", std::process::id()));
        let share = prefix.join("share/arm_planner/assets/urdf");
        std::fs::create_dir_all(&share).unwrap();
        std::fs::write(share.join("gbt_c5a.urdf"), "<robot/>").unwrap();
        std::fs::create_dir_all(prefix.join("bin")).unwrap();
        let found = AssetRoot::near(Some(&prefix.join("bin"))).unwrap();
        assert_eq!(found.dir(), prefix.join("share/arm_planner/assets"));
        std::fs::remove_dir_all(prefix).ok();
    }

    #[test]
    fn a_folder_without_the_urdf_is_refused_naming_who_gave_it() {
        let err = AssetRoot::at("/nonexistent", "the test").unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("/nonexistent") && text.contains("the test"),
            "{text}"
        );
        assert!(AssetRoot::near(Some(Path::new("/nonexistent/bin"))).is_err());
    }
}
