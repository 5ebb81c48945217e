//! Errors of reading a spacecraft description.

use std::path::PathBuf;

use thiserror::Error;

/// Errors of reading a spacecraft TOML file. Every variant but [`SpacecraftError::Io`] names the
/// file, the 1-based line and the dotted key (`photodiodes[2].normal_body`) that is wrong.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SpacecraftError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not UTF-8 text.
    #[error("{}:{line}:{column}: not UTF-8 text (save the file as UTF-8)", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// 1-based line of the first invalid byte.
        line: usize,
        /// 1-based column (in bytes).
        column: usize,
    },
    /// The text is not valid TOML.
    #[error("{}:{line}:{column}: invalid TOML: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (in bytes).
        column: usize,
        /// The parser's description.
        message: String,
    },
    /// A key the format does not know (often a typo or a missing unit suffix).
    #[error("{}:{line}: unknown key `{key}`{}", path.display(), expected_suffix(expected))]
    UnknownKey {
        /// The file.
        path: PathBuf,
        /// 1-based line of the key.
        line: usize,
        /// Dotted path of the unknown key.
        key: String,
        /// The keys allowed there, as the decoder lists them (may be empty).
        expected: String,
    },
    /// A required key is absent.
    #[error("{}:{line}: missing required key `{key}`", path.display())]
    MissingKey {
        /// The file.
        path: PathBuf,
        /// 1-based line of the enclosing table's header (1 for the top level).
        line: usize,
        /// Dotted path of the missing key.
        key: String,
    },
    /// A value of the wrong type or shape (a string for a number, two elements for three).
    #[error("{}:{line}: key `{key}`: {message}", path.display())]
    WrongType {
        /// The file.
        path: PathBuf,
        /// 1-based line of the value.
        line: usize,
        /// Dotted path of the key.
        key: String,
        /// The decoder's description, such as `invalid type: string "a", expected f64`.
        message: String,
    },
    /// A well-typed value that is physically or logically wrong.
    #[error("{}:{line}: key `{key}`: {problem}", path.display())]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line of the value.
        line: usize,
        /// Dotted path of the key.
        key: String,
        /// What is wrong with it.
        problem: Problem,
    },
}

/// A number as the user wrote it when short, in exponent form when huge or tiny (1e308, not 309
/// digits).
fn short(value: f64) -> String {
    let a = value.abs();
    if a != 0.0 && !(1e-6..1e9).contains(&a) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

fn expected_suffix(expected: &str) -> String {
    if expected.is_empty() {
        String::new()
    } else {
        format!(", expected {expected}")
    }
}

impl SpacecraftError {
    /// The 1-based line the error points at (`None` for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            Self::Io { .. } => None,
            Self::Syntax { line, .. }
            | Self::NotUtf8 { line, .. }
            | Self::UnknownKey { line, .. }
            | Self::MissingKey { line, .. }
            | Self::WrongType { line, .. }
            | Self::BadValue { line, .. } => Some(*line),
        }
    }

    /// The dotted key the error names (`None` for I/O and syntax errors).
    pub fn key(&self) -> Option<&str> {
        match self {
            Self::Io { .. } | Self::Syntax { .. } | Self::NotUtf8 { .. } => None,
            Self::UnknownKey { key, .. }
            | Self::MissingKey { key, .. }
            | Self::WrongType { key, .. }
            | Self::BadValue { key, .. } => Some(key),
        }
    }
}

/// What is wrong with a well-typed value.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Problem {
    /// A number is NaN or infinite.
    #[error("{value} is not a finite number")]
    NotFinite {
        /// The value.
        value: f64,
    },
    /// A number lies outside its allowed range.
    #[error("{} is outside the allowed range {allowed}", short(*value))]
    OutOfRange {
        /// The value, in the unit of its key.
        value: f64,
        /// The allowed range with its unit, such as `(0, 90] deg`.
        allowed: &'static str,
    },
    /// A direction (axis, normal) of zero or non-finite length.
    #[error("direction has length {norm}, it cannot be normalised")]
    ZeroDirection {
        /// Its Euclidean length.
        norm: f64,
    },
    /// An empty name.
    #[error("name is empty")]
    EmptyName,
    /// The inertia tensor is not symmetric.
    #[error(
        "inertia tensor is not symmetric: |J - J^T| max = {asymmetry_rel:.2e} of the largest element (tolerance {tolerance_rel:.0e})"
    )]
    InertiaNotSymmetric {
        /// Largest |J_ij - J_ji| over the largest |J_ij|.
        asymmetry_rel: f64,
        /// The tolerance.
        tolerance_rel: f64,
    },
    /// The inertia tensor has a non-positive principal moment.
    #[error(
        "inertia tensor is not positive definite: smallest principal moment {min_moment_kg_m2:.3e} kg m^2"
    )]
    InertiaNotPositiveDefinite {
        /// Smallest eigenvalue, kg m^2.
        min_moment_kg_m2: f64,
    },
    /// A principal moment exceeds the sum of the other two, which no rigid body allows.
    #[error(
        "principal moments {moments_kg_m2:?} kg m^2 break the triangle inequality (each <= sum of the other two)"
    )]
    InertiaTriangleInequality {
        /// Principal moments, ascending, kg m^2.
        moments_kg_m2: [f64; 3],
    },
    /// A direction cosine matrix that is not a proper rotation.
    #[error(
        "not a rotation: |R R^T - I| max = {orthonormality_abs:.2e}, det = {determinant:.4} (tolerance {tolerance_abs:.0e})"
    )]
    NotRotation {
        /// Largest element of |R R^T - I|.
        orthonormality_abs: f64,
        /// Determinant.
        determinant: f64,
        /// The tolerance.
        tolerance_abs: f64,
    },
    /// A material whose saturation, remanence and coercive force are out of order.
    #[error(
        "need saturation > remanence > 0: saturation {saturation_t} T, remanence {remanence_t} T"
    )]
    MaterialLoop {
        /// Saturation induction, T.
        saturation_t: f64,
        /// Remanent induction, T.
        remanence_t: f64,
    },
    /// A rod names a material that `[materials]` does not define.
    #[error("material `{name}` is not defined under [materials]")]
    UnknownMaterial {
        /// The name used.
        name: String,
    },
    /// Two photodiodes share a name.
    #[error("photodiode name `{name}` is already used on line {first_line}")]
    DuplicateName {
        /// The repeated name.
        name: String,
        /// 1-based line of its first use.
        first_line: usize,
    },
    /// The IR sensor's Earth level is not above its space level.
    #[error(
        "earth level {earth_level_counts} counts must exceed space level {space_level_counts} counts"
    )]
    IrLevels {
        /// Output on the Earth disk, counts.
        earth_level_counts: f64,
        /// Output on space, counts.
        space_level_counts: f64,
    },
    /// The number of photodiode telemetry columns differs from the number of photodiodes.
    #[error("{columns} photodiode columns for {photodiodes} photodiodes")]
    ColumnCount {
        /// Columns listed.
        columns: usize,
        /// Photodiodes described.
        photodiodes: usize,
    },
    /// A time that does not parse as ISO 8601 UTC.
    #[error("not an ISO 8601 UTC time: {message}")]
    BadTime {
        /// The parser's description.
        message: String,
    },
    /// A key names a photodiode that `[[photodiodes]]` does not define.
    #[error("no photodiode is named `{name}`")]
    UnknownPhotodiode {
        /// The name used.
        name: String,
    },
    /// An empty path.
    #[error("path is empty")]
    EmptyPath,
    /// A magnetometer unit the format does not know.
    #[error("unknown magnetometer unit `{unit}` (nT, uT, G or counts)")]
    UnknownMagUnit {
        /// The unit given.
        unit: String,
    },
    /// `mag_unit = "counts"` without its scale, or a scale with another unit.
    #[error("{message}")]
    MagScale {
        /// What is wrong.
        message: &'static str,
    },
}
