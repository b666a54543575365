//! [`DrawItem`]: one thing to draw (geometry, world pose, colour), the
//! renderer's input format. Scene builders (`TableScene`, the robot adapter)
//! turn their objects into lists of these.

use nalgebra::{Isometry3, Matrix3, Matrix4, Translation3, UnitQuaternion, Vector3};
use vtla::palette::Rgb;

use super::MeshId;

/// What to draw, in the item's local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Geometry {
    /// Box centred at the origin with these half-sizes (metres).
    Cuboid {
        /// Half-sizes along x, y, z.
        half: [f64; 3],
    },
    /// Sphere centred at the origin.
    Sphere {
        /// Radius (metres).
        radius: f64,
    },
    /// Closed cylinder along local z, centred at the origin.
    Cylinder {
        /// Radius (metres).
        radius: f64,
        /// Full length (metres).
        length: f64,
    },
    /// A mesh previously added with [`super::Renderer::add_mesh`], scaled per axis.
    Mesh {
        /// Handle returned by `add_mesh`.
        id: MeshId,
        /// Scale per local axis (default: 1, 1, 1).
        scale: [f64; 3],
    },
}

/// One draw: geometry placed in the world with a colour.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawItem {
    /// Shape and size in the local frame.
    pub geometry: Geometry,
    /// Pose of the local frame in the world.
    pub pose: Isometry3<f64>,
    /// Albedo.
    pub colour: Rgb,
    /// Lambert-shaded when true (default); flat `colour` when false (markers).
    pub lit: bool,
    /// Tessellation of spheres and cylinders (default: fine).
    pub detail: Detail,
}

/// Tessellation level of the built-in sphere and cylinder meshes. Lavapipe's
/// cost is dominated by triangles, so parts that are small in the image (the
/// robot's capsules, ~4 px radius at 128 x 128) use the coarse meshes, whose
/// silhouettes still stay within ~0.2 px of the true circle there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Detail {
    /// Spheres 12 x 20, cylinders 20 segments (objects).
    #[default]
    Fine,
    /// Spheres 6 x 10, cylinders 10 segments (robot links).
    Coarse,
}

impl DrawItem {
    /// A lit item.
    pub fn new(geometry: Geometry, pose: Isometry3<f64>, colour: Rgb) -> Self {
        Self {
            geometry,
            pose,
            colour,
            lit: true,
            detail: Detail::Fine,
        }
    }

    /// An axis-aligned box at `centre`.
    pub fn cuboid(centre: [f64; 3], half: [f64; 3], colour: Rgb) -> Self {
        Self::new(Geometry::Cuboid { half }, translation(centre), colour)
    }

    /// A sphere at `centre`.
    pub fn sphere(centre: [f64; 3], radius: f64, colour: Rgb) -> Self {
        Self::new(Geometry::Sphere { radius }, translation(centre), colour)
    }

    /// A capsule along the local z axis of `pose` (segment of `length`
    /// between the two hemisphere centres), as a cylinder and two spheres.
    pub fn capsule(pose: Isometry3<f64>, radius: f64, length: f64, colour: Rgb) -> [Self; 3] {
        let end = |z: f64| pose * Translation3::new(0.0, 0.0, z);
        [
            Self::new(Geometry::Cylinder { radius, length }, pose, colour),
            Self::new(Geometry::Sphere { radius }, end(length / 2.0), colour),
            Self::new(Geometry::Sphere { radius }, end(-length / 2.0), colour),
        ]
    }

    /// Coarse-tessellation variant (see [`Detail`]).
    pub fn coarse(mut self) -> Self {
        self.detail = Detail::Coarse;
        self
    }

    /// Unlit (flat colour) variant, for markers.
    pub fn unlit(mut self) -> Self {
        self.lit = false;
        self
    }

    /// Local scale of the unit mesh this item draws.
    pub(crate) fn scale(&self) -> [f64; 3] {
        match self.geometry {
            Geometry::Cuboid { half } => half,
            Geometry::Sphere { radius } => [radius; 3],
            Geometry::Cylinder { radius, length } => [radius, radius, length],
            Geometry::Mesh { scale, .. } => scale,
        }
    }

    /// `(world_from_local incl. scale, normal matrix)` as column-major `f32`.
    pub(crate) fn matrices(&self) -> ([[f32; 4]; 4], [[f32; 4]; 3]) {
        let s = self.scale();
        let model: Matrix4<f64> = self.pose.to_homogeneous()
            * Matrix4::new_nonuniform_scaling(&Vector3::new(s[0], s[1], s[2]));
        // Inverse transpose of R S is R S^-1 (R orthonormal, S diagonal).
        let inv = |x: f64| if x.abs() > 1e-12 { 1.0 / x } else { 0.0 };
        let r = self.pose.rotation.to_rotation_matrix().into_inner();
        let normal: Matrix3<f64> =
            r * Matrix3::from_diagonal(&Vector3::new(inv(s[0]), inv(s[1]), inv(s[2])));
        let mut m = [[0f32; 4]; 4];
        for (c, col) in m.iter_mut().enumerate() {
            for (r, v) in col.iter_mut().enumerate() {
                *v = model[(r, c)] as f32;
            }
        }
        let mut n = [[0f32; 4]; 3];
        for (c, col) in n.iter_mut().enumerate() {
            for r in 0..3 {
                col[r] = normal[(r, c)] as f32;
            }
        }
        (m, n)
    }
}

/// A pure translation.
pub fn translation(centre: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(centre[0], centre[1], centre[2]),
        UnitQuaternion::identity(),
    )
}
