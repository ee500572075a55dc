//! The built-in learned model, PAVLM-lite: a small point transformer after PAVLM's
//! geometric-guided encoder, trained by `graspbed train` on graspbed's own partial views and
//! run on the CPU with candle. No Python, no GPU, nothing downloaded.
//!
//! Model SPECs: `learned` (the shipped weights, [`SHIPPED_WEIGHTS`]) and `learned:PATH`.
//! Built with `--no-default-features`, the crate leaves candle out and both SPECs give a clear
//! error instead.

use std::path::{Path, PathBuf};

use super::model::{Model, SpecError};

#[cfg(feature = "learned")]
pub mod network;
#[cfg(feature = "learned")]
mod predictor;
#[cfg(feature = "learned")]
pub mod prepare;
#[cfg(feature = "learned")]
pub mod train;
#[cfg(feature = "learned")]
pub mod weights;
#[cfg(feature = "learned")]
pub use predictor::Learned;

/// The shipped weights, relative to the repository root.
pub const SHIPPED_WEIGHTS: &str = "models/pavlm_lite.safetensors";

/// Where the SPEC `learned` finds its weights: `$GRASPBED_LEARNED_WEIGHTS` when set, else
/// [`SHIPPED_WEIGHTS`] in the asset folder (`--assets`, `$GRASPBED_HOME`) or in graspbed's
/// embedded copy (see [`crate::asset::locate`]).
pub fn shipped_weights_path() -> PathBuf {
    match std::env::var_os("GRASPBED_LEARNED_WEIGHTS") {
        Some(p) => PathBuf::from(p),
        None => crate::asset::locate(Path::new(SHIPPED_WEIGHTS), &[], crate::asset::Want::File)
            // Not found anywhere: the loader's error then names the path it was told.
            .unwrap_or_else(|_| PathBuf::from(SHIPPED_WEIGHTS)),
    }
}

/// The model for the SPEC `spec`: `path` is `None` for the shipped weights.
pub fn from_spec(spec: &str, path: Option<&str>) -> Result<Model, SpecError> {
    let path = path.map_or_else(shipped_weights_path, PathBuf::from);
    #[cfg(feature = "learned")]
    {
        let model =
            Learned::load(&path).map_err(|e| SpecError::Start(spec.into(), e.to_string()))?;
        Ok(Model::Blind(std::sync::Arc::new(model)))
    }
    #[cfg(not(feature = "learned"))]
    {
        let _ = path;
        Err(SpecError::Start(
            spec.into(),
            "graspbed was built without the `learned` feature (candle); rebuild with default \
             features to use the learned model"
                .into(),
        ))
    }
}

#[cfg(test)]
mod tests {
    #[cfg(not(feature = "learned"))]
    #[test]
    fn without_the_feature_the_spec_says_so() {
        for spec in ["learned", "learned:models/x.safetensors"] {
            match super::super::model::Model::from_spec(spec) {
                Err(e) => assert!(
                    e.to_string().contains("without the `learned` feature"),
                    "{e}"
                ),
                Ok(_) => panic!("{spec} loaded without the feature"),
            }
        }
    }

    #[test]
    fn the_shipped_path_is_in_the_source_tree() {
        if std::env::var_os("GRASPBED_LEARNED_WEIGHTS").is_none() {
            assert!(super::shipped_weights_path().ends_with(super::SHIPPED_WEIGHTS));
        }
    }
}
