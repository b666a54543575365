//! [`Obstacle`]: static world geometry the arm is checked against (spheres,
//! cuboids, the table top), in world coordinates.

use parry3d_f64::shape::SharedShape;

use super::math::{Point3, Pose, Real, Vec3};

/// A static obstacle in world coordinates.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Obstacle {
    /// A ball.
    Sphere {
        /// Centre.
        center: Point3,
        /// Radius.
        radius: Real,
    },
    /// A box, `pose` placing its centre and axes.
    Cuboid {
        /// Centre and orientation.
        pose: Pose,
        /// Half extents along the box axes.
        half_extents: Vec3,
    },
}

impl Obstacle {
    /// A sphere.
    pub fn sphere(center: Point3, radius: Real) -> Self {
        Self::Sphere { center, radius }
    }

    /// An axis-aligned cube or box centred at `center`.
    pub fn aabb(center: Point3, half_extents: Vec3) -> Self {
        Self::Cuboid {
            pose: Pose::translation(center.x, center.y, center.z),
            half_extents,
        }
    }

    /// A table top: a slab whose upper face is at `z_top`, spanning `x` and `y`
    /// (min, max), `thickness` deep. The Panda domain table is
    /// `table_top(0.62, [0.0, 0.9], [-0.75, 0.75], 0.05)`.
    pub fn table_top(z_top: Real, x: [Real; 2], y: [Real; 2], thickness: Real) -> Self {
        Self::aabb(
            Point3::new(
                (x[0] + x[1]) / 2.0,
                (y[0] + y[1]) / 2.0,
                z_top - thickness / 2.0,
            ),
            Vec3::new((x[1] - x[0]) / 2.0, (y[1] - y[0]) / 2.0, thickness / 2.0),
        )
    }

    /// The Panda domain table (docs/reference.md section 3): top at z = 0.62
    /// ([`PANDA_TABLE_Z`](super::PANDA_TABLE_Z)),
    /// x in [0, 0.9], y in [-0.75, 0.75], 5 cm thick.
    pub fn panda_table() -> Self {
        Self::table_top(super::PANDA_TABLE_Z, [0.0, 0.9], [-0.75, 0.75], 0.05)
    }

    pub(crate) fn shape(&self) -> (Pose, SharedShape) {
        match self {
            Obstacle::Sphere { center, radius } => (
                Pose::translation(center.x, center.y, center.z),
                SharedShape::ball(*radius),
            ),
            Obstacle::Cuboid {
                pose,
                half_extents: h,
            } => (*pose, SharedShape::cuboid(h.x, h.y, h.z)),
        }
    }
}
