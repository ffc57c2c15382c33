//! Errors of the crusher crate.

/// What can go wrong setting up or running a crusher.
#[derive(Debug, thiserror::Error)]
pub enum CrusherError {
    /// A scenario key has an invalid value; `key` is its TOML path.
    #[error("key `{key}`: {reason}")]
    InvalidKey {
        /// TOML path of the key (e.g. `chamber.css_m`).
        key: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// The scenario text is not valid TOML for a crusher scenario (unknown key, wrong
    /// type); the message names the line.
    #[error("{0}")]
    Toml(String),
    /// A liner profile file (CSV) is malformed; `line` is 1-based.
    #[error("profile line {line}: {reason}")]
    Profile {
        /// Line of the file.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The liners leave no gap, cross each other, or the set-up cannot be solved.
    #[error("chamber: {0}")]
    Chamber(String),
    /// An engine error.
    #[error(transparent)]
    Dem(#[from] krossa_dem::DemError),
    /// A geometry error (rock generation, meshing).
    #[error(transparent)]
    Geometry(#[from] krossa_geometry::GeometryError),
    /// A bond-model error.
    #[error(transparent)]
    Fracture(#[from] krossa_fracture::FractureError),
    /// A crusher checkpoint that cannot be read.
    #[error("crusher checkpoint: {0}")]
    Checkpoint(String),
}

/// Result with [`CrusherError`].
pub type Result<T> = std::result::Result<T, CrusherError>;

/// An [`CrusherError::InvalidKey`].
pub(crate) fn bad_key(key: &str, reason: impl Into<String>) -> CrusherError {
    CrusherError::InvalidKey {
        key: key.to_string(),
        reason: reason.into(),
    }
}
