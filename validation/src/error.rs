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
    /// The run made energy: the disc's kinetic and bond elastic energy exceeded the work the
    /// platens had done on it (by more than the 25 % the sampled work may be off), which
    /// no physical process allows: an unstable time step.
    #[error(
        "the disc's kinetic energy, {kinetic_j:.3e} J, with its bonds' elastic energy exceeds \
         the work the platens have done on it, {work_j:.3e} J, by more than 25 % at {approach_mm:.3} mm of platen approach: the time step \
         {time_step_s:.3e} s is unstable for this run's contacts; lower time_step_fraction \
         (or time_step_s)"
    )]
    EnergyCreated {
        /// Kinetic energy of the elements, J.
        kinetic_j: f64,
        /// Work of the platens on the disc so far, J.
        work_j: f64,
        /// Platen approach there, mm.
        approach_mm: f64,
        /// The time step, s.
        time_step_s: f64,
    },
    /// The run never reached a peak (no platen force), or a calibration did not converge.
    #[error("{0}")]
    NoResult(String),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, ValidationError>;
