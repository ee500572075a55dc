//! The error type of asset loading: every message names the file and, where known, the
//! element or field, so a user can go straight to the line that is wrong.

use std::path::Path;

crate::error::file_error!(
    /// Why an asset (gripper, object, mesh, URDF) could not be loaded.
    AssetError
);

/// Reads a whole file as UTF-8 text, mapping failures to [`AssetError`].
pub(crate) fn read_text(path: &Path) -> Result<String, AssetError> {
    std::fs::read_to_string(path).map_err(|e| AssetError::io(path, e))
}

/// Parses a TOML file into `T`, turning serde's message (which carries the line, the column
/// and, for `deny_unknown_fields`, the list of valid fields) into an [`AssetError::Parse`].
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, AssetError> {
    let text = read_text(path)?;
    toml::from_str(&text).map_err(|e| AssetError::parse(path, e.to_string().trim_end().to_string()))
}
