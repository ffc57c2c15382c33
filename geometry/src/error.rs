//! The one error type of the crate.

use std::path::PathBuf;

/// Everything that can go wrong in `krossa-geometry`.
///
/// File errors name the file, the place in it (line or byte offset) and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// The file could not be opened, read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error (shown in the message, so not chained as a source).
        error: std::io::Error,
    },
    /// A file's content does not follow its format.
    #[error("{path}: {place}: expected {expected}, found {found}")]
    Parse {
        /// The file (or `<memory>` for in-memory data).
        path: PathBuf,
        /// Where in the file: `line N` or `byte offset N`.
        place: String,
        /// What the format requires there.
        expected: String,
        /// What was there instead.
        found: String,
    },
    /// The file extension does not name a supported format.
    #[error("{path}: unsupported file format (expected one of {expected})")]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
        /// The supported extensions.
        expected: String,
    },
    /// A coordinate is NaN or infinite.
    #[error("{context}: coordinate {index} is not finite ({value:?})")]
    NonFiniteCoordinate {
        /// What the points are (file name or function).
        context: String,
        /// Index of the point.
        index: usize,
        /// The offending point.
        value: [f64; 3],
    },
    /// Fewer than 4 distinct, non-coplanar points: no solid can be built.
    #[error("{context}: {reason}; a solid needs at least 4 non-coplanar points")]
    Degenerate {
        /// What the points are (file name or function).
        context: String,
        /// Why the points span no volume.
        reason: String,
    },
    /// A parameter is out of its valid range.
    #[error("{name} = {value} is out of range: expected {expected}")]
    InvalidParameter {
        /// The parameter name, with its unit.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range.
        expected: &'static str,
    },
    /// No mesh of the hull met the element count asked of [`crate::mesh_convex_to_count`]
    /// within ±10 %: the count is outside what the hull can be meshed to (too few for its
    /// vertices, or too many for the finest lattice), or the search found no count near it.
    #[error(
        "elements = {requested} is not reachable for this rock within ±10 %: the nearest mesh has {nearest} elements (relative element size {relative_element_size:.4}, {tries} meshes tried)"
    )]
    ElementCountUnreachable {
        /// The element count asked for.
        requested: usize,
        /// The element count of the nearest mesh found.
        nearest: usize,
        /// The relative element size that gave the nearest mesh.
        relative_element_size: f64,
        /// Meshes tried.
        tries: usize,
    },
    /// A surface is not closed or not consistently oriented (its signed volume is not positive).
    #[error("surface is not a closed, outward-oriented solid: signed volume {volume_m3:e} m^3")]
    NotASolid {
        /// The signed volume found.
        volume_m3: f64,
    },
    /// An element's inradius does not exceed the dilation radius, so its core would vanish.
    #[error(
        "element {element}: inradius {inradius_m:e} m is not larger than the dilation radius {dilation_m:e} m; refine less (larger element size) or use a smaller dilation"
    )]
    ElementTooThin {
        /// Index of the element.
        element: usize,
        /// Its inradius.
        inradius_m: f64,
        /// The dilation radius asked for.
        dilation_m: f64,
    },
    /// A mesh references a node that does not exist, or is otherwise inconsistent.
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// The mesher could not produce a valid mesh (a bug or a pathological input).
    #[error("meshing failed: {0}")]
    Meshing(String),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, GeometryError>;
