//! The one error type of the crate.

use krossa_geometry::GeometryError;

/// Everything that can go wrong in `krossa-fracture`.
#[derive(Debug, thiserror::Error)]
pub enum FractureError {
    /// A material or model parameter is out of its valid range; `key` is the
    /// configuration key (with its unit).
    #[error("{key} = {value} is out of range: expected {expected}")]
    InvalidParameter {
        /// The configuration key, e.g. `normal_strength_pa`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// The valid range.
        expected: &'static str,
    },
    /// A per-element state slice is shorter than the number of elements the bonds refer to.
    #[error("{name} has {got} entries but the bond set refers to {expected} elements")]
    StateLength {
        /// Which slice (e.g. `positions`).
        name: &'static str,
        /// Entries needed.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// Inconsistent input (overlapping element ranges, a frame count that does not match
    /// the mesh, ...), with a sentence saying what.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The element mesh itself is invalid.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, FractureError>;
