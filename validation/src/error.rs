//! The one error type of the crate.

/// Everything that can go wrong in `krossa-validation`.
#[derive(Debug, thiserror::Error)]
pub enum ValidationError {
    /// A configuration value is out of range; `key` is its configuration key.
    #[error("{key} = {value} is out of range: {expected}")]
    InvalidParameter {
        /// The configuration key (with its unit).
        key: &'static str,
        /// The value given.
        value: f64,
        /// What is expected, with the reason.
        expected: String,
    },
    /// The bond material is invalid (the key is named inside).
    #[error("bond.{0}")]
    Bond(#[from] krossa_fracture::FractureError),
    /// The DEM engine refused or failed.
    #[error(transparent)]
    Dem(#[from] krossa_dem::DemError),
    /// The disc mesh cannot be dilated.
    #[error(transparent)]
    Geometry(#[from] krossa_geometry::GeometryError),
    /// The contact layer refused a wall.
    #[error(transparent)]
    Contact(#[from] krossa_contact::ContactError),
    /// A calibration target lies outside the strengths the parameter can reach.
    #[error("calibration target {target_pa:.4e} Pa is out of reach: {found}")]
    OutOfReach {
        /// The target tensile strength, Pa.
        target_pa: f64,
        /// What the search found: every run and the bracket.
        found: String,
    },
    /// The run never reached a peak (no platen force), or a calibration did not converge.
    #[error("{0}")]
    NoResult(String),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, ValidationError>;
