//! [`CameraError`]: invalid camera parameters.

/// Errors of the camera module.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum CameraError {
    /// Image width or height is zero.
    #[error("image size must be positive, got {width} x {height}")]
    EmptyImage {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
    },
    /// The field of view is not in `(0, 180)` degrees.
    #[error("vertical field of view must be in (0, 180) degrees, got {0}")]
    InvalidFov(f64),
    /// Eye and target coincide, or the up vector is parallel to the view direction.
    #[error("degenerate look-at: eye {eye:?}, target {target:?}, up {up:?}")]
    DegenerateLookAt {
        /// Camera position.
        eye: [f64; 3],
        /// Point looked at.
        target: [f64; 3],
        /// Up hint.
        up: [f64; 3],
    },
    /// A token grid dimension is zero.
    #[error("token grid must be at least 1 x 1, got {rows} x {cols}")]
    EmptyGrid {
        /// Rows `h`.
        rows: u32,
        /// Columns `w`.
        cols: u32,
    },
    /// A raster frame's world rectangle is empty.
    #[error(
        "raster frame needs x_min < x_max and y_min < y_max, got x [{x_min}, {x_max}], y [{y_min}, {y_max}]"
    )]
    EmptyFrame {
        /// Left edge (m).
        x_min: f64,
        /// Right edge (m).
        x_max: f64,
        /// Bottom edge (m).
        y_min: f64,
        /// Top edge (m).
        y_max: f64,
    },
}

/// Result alias of the camera module.
pub type Result<T> = std::result::Result<T, CameraError>;
