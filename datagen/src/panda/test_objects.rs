//! Scene objects for the unit tests of this module.

use vtla::scene::{ObjectRole, SceneObject, Shape};

/// Target cube `O<id>` with half-size `a`.
pub(super) fn cube(id: u32, centre: [f64; 3], a: f64) -> SceneObject {
    SceneObject {
        id,
        role: ObjectRole::Target,
        shape: Shape::Cube,
        centre,
        size: a,
    }
}

/// Obstacle sphere `O<id>` with radius `r`.
pub(super) fn sphere(id: u32, centre: [f64; 3], r: f64) -> SceneObject {
    SceneObject {
        id,
        role: ObjectRole::Obstacle,
        shape: Shape::Sphere,
        centre,
        size: r,
    }
}
