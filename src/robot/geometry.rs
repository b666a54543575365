//! [`Geometry`]: the shape of one visual or collision element, with its
//! [`Visual`] / [`Collision`] wrappers, [`Material`] and triangle meshes
//! ([`MeshData`]).

use std::path::PathBuf;
use std::sync::Arc;

use super::math::{Pose, Real};

/// An RGBA colour, components in [0, 1].
pub type Rgba = [f32; 4];

/// A shape in its element's frame (URDF conventions: cylinders and capsules
/// along local z, centred at the origin).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum Geometry {
    /// Axis-aligned box.
    Box {
        /// Half extents along x, y, z (URDF `size` / 2).
        half_extents: [Real; 3],
    },
    /// Cylinder along z.
    Cylinder {
        /// Radius.
        radius: Real,
        /// Full length along z.
        length: Real,
    },
    /// Capsule along z: a cylinder of `length` capped by two hemispheres.
    Capsule {
        /// Radius.
        radius: Real,
        /// Length of the cylindrical part (between the sphere centres).
        length: Real,
    },
    /// Sphere.
    Sphere {
        /// Radius.
        radius: Real,
    },
    /// Triangle mesh, already scaled.
    Mesh(Arc<MeshData>),
}

impl Geometry {
    /// Short human-readable description (`box 0.1x0.2x0.3`, `mesh link0.stl (3 parts, 1200 triangles)`).
    pub fn describe(&self) -> String {
        match self {
            Geometry::Box { half_extents: h } => {
                format!("box {:.4}x{:.4}x{:.4}", 2.0 * h[0], 2.0 * h[1], 2.0 * h[2])
            }
            Geometry::Cylinder { radius, length } => {
                format!("cylinder r={radius:.4} l={length:.4}")
            }
            Geometry::Capsule { radius, length } => format!("capsule r={radius:.4} l={length:.4}"),
            Geometry::Sphere { radius } => format!("sphere r={radius:.4}"),
            Geometry::Mesh(m) => format!(
                "mesh {} ({} parts, {} triangles)",
                m.source
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                m.parts.len(),
                m.parts.iter().map(|p| p.triangles.len()).sum::<usize>()
            ),
        }
    }
}

/// A triangle mesh read from a file: one or more parts (DAE/OBJ sub-meshes),
/// each with its own colour where the file gives one.
#[derive(Debug, Clone)]
pub struct MeshData {
    /// The file it was read from.
    pub source: PathBuf,
    /// The parts; scale already applied.
    pub parts: Vec<MeshPart>,
}

/// One part of a mesh.
#[derive(Debug, Clone)]
pub struct MeshPart {
    /// Vertex positions in the element frame (metres, scaled).
    pub vertices: Vec<[Real; 3]>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
    /// Diffuse colour from the mesh file, if any.
    pub colour: Option<Rgba>,
}

/// A material: a colour and/or a texture file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Material {
    /// Material name (may be empty).
    pub name: String,
    /// RGBA colour, if given (inline or by reference to a `<robot>`-level material).
    pub colour: Option<Rgba>,
    /// Texture file as written in the URDF, if given (not loaded).
    pub texture: Option<String>,
}

/// A visual element of a link.
#[derive(Debug, Clone)]
pub struct Visual {
    /// Pose of the geometry in the link frame.
    pub origin: Pose,
    /// The shape.
    pub geometry: Geometry,
    /// The material, if any.
    pub material: Option<Material>,
}

impl Visual {
    /// Colour to draw a part with: the mesh part's own colour, else the
    /// material's, else `fallback`.
    pub fn colour_of(&self, part: Option<&MeshPart>, fallback: Rgba) -> Rgba {
        part.and_then(|p| p.colour)
            .or_else(|| self.material.as_ref().and_then(|m| m.colour))
            .unwrap_or(fallback)
    }
}

/// A collision element of a link.
#[derive(Debug, Clone)]
pub struct Collision {
    /// Pose of the geometry in the link frame.
    pub origin: Pose,
    /// The shape.
    pub geometry: Geometry,
}
