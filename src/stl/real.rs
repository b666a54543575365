//! [`Real`]: the floating-point types the engine runs in (`f32`, `f64`).

use std::fmt::Debug;

use num_traits::Float;

/// A scalar the STL engine evaluates in. Implemented for `f32` and `f64`.
pub trait Real: Float + Debug + Default + Send + Sync + 'static {
    /// Converts an `f64` constant (such as a temperature).
    fn of(x: f64) -> Self;
}

impl Real for f32 {
    fn of(x: f64) -> f32 {
        x as f32
    }
}

impl Real for f64 {
    fn of(x: f64) -> f64 {
        x
    }
}
