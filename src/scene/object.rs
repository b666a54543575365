//! [`SceneObject`]: one identified object of a scene.

use serde::{Deserialize, Serialize};

/// The number of object identities a scene may use (`O0`..`O10`).
pub const MAX_OBJECTS: usize = 11;

/// What an object is for in its task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectRole {
    /// A region to reach (Panda cube, AntMaze goal disc).
    Target,
    /// A region to avoid (Panda sphere).
    Obstacle,
    /// AntMaze key-door tasks: the region to visit before its door.
    Key,
    /// AntMaze key-door tasks: the region not to enter before its key.
    Door,
}

/// Geometric shape of an object. The numeric code is the `shape` node feature
/// of the task graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// Axis-aligned cube; `size` is its half-size `a`.
    Cube,
    /// Sphere; `size` is its radius.
    Sphere,
    /// Horizontal disc (AntMaze regions); `size` is its radius.
    Disc,
}

impl Shape {
    /// The categorical code used in graph features: cube 0, sphere 1, disc 2.
    pub fn code(self) -> i32 {
        match self {
            Shape::Cube => 0,
            Shape::Sphere => 1,
            Shape::Disc => 2,
        }
    }
}

/// One object of a scene, with the identity the coordinate-free graph refers to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    /// Identity `O<id>`, `0..MAX_OBJECTS`.
    pub id: u32,
    /// Role in the task.
    pub role: ObjectRole,
    /// Shape.
    pub shape: Shape,
    /// Centre in the world frame (metres; AntMaze uses z = 0).
    pub centre: [f64; 3],
    /// Half-size for cubes, radius for spheres and discs (metres).
    pub size: f64,
}

impl SceneObject {
    /// The object's label as written in formulas and images, `O<id>`.
    pub fn label(&self) -> String {
        format!("O{}", self.id)
    }
}
