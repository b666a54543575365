//! Mesh file reading: STL ([`stl_io`]), OBJ ([`tobj`]) and Collada `.dae`
//! ([`mesh_loader`], which applies the file's node transforms and `<unit>`).
//! Produces [`MeshData`] with the URDF `scale` applied.

use std::path::Path;

use super::geometry::{MeshData, MeshPart};
use super::math::Real;

/// Mesh formats the importer reads, by file extension (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// `.stl`, ASCII or binary.
    Stl,
    /// `.obj` (+ `.mtl` diffuse colours).
    Obj,
    /// `.dae` Collada.
    Collada,
}

impl MeshFormat {
    /// The format of `path`, from its extension.
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(Self::Stl),
            "obj" => Some(Self::Obj),
            "dae" => Some(Self::Collada),
            _ => None,
        }
    }
}

/// Reads a mesh file and applies `scale`. The error is a plain message; the
/// caller adds the link and file.
pub fn read_mesh(path: &Path, scale: [Real; 3]) -> std::result::Result<MeshData, String> {
    let mut parts = match MeshFormat::of(path) {
        Some(MeshFormat::Stl) => read_stl(path)?,
        Some(MeshFormat::Obj) => read_obj(path)?,
        Some(MeshFormat::Collada) => read_dae(path)?,
        None => return Err("unsupported mesh format (read: .stl, .obj, .dae)".to_owned()),
    };
    parts.retain(|p| !p.triangles.is_empty());
    if parts.is_empty() {
        return Err("mesh has no triangles".to_owned());
    }
    for p in &mut parts {
        for v in &mut p.vertices {
            for (c, s) in v.iter_mut().zip(scale) {
                *c *= s;
            }
        }
    }
    Ok(MeshData {
        source: path.to_path_buf(),
        parts,
    })
}

fn to_u32(i: usize, n: usize) -> std::result::Result<u32, String> {
    if i >= n {
        return Err(format!("triangle index {i} out of range ({n} vertices)"));
    }
    u32::try_from(i).map_err(|_| format!("vertex index {i} too large"))
}

fn read_stl(path: &Path) -> std::result::Result<Vec<MeshPart>, String> {
    let mut file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mesh = stl_io::read_stl(&mut file).map_err(|e| e.to_string())?;
    let vertices: Vec<[Real; 3]> = mesh
        .vertices
        .iter()
        .map(|v| [Real::from(v.0[0]), Real::from(v.0[1]), Real::from(v.0[2])])
        .collect();
    let n = vertices.len();
    let triangles = mesh
        .faces
        .iter()
        .map(|f| {
            Ok([
                to_u32(f.vertices[0], n)?,
                to_u32(f.vertices[1], n)?,
                to_u32(f.vertices[2], n)?,
            ])
        })
        .collect::<std::result::Result<Vec<_>, String>>()?;
    Ok(vec![MeshPart {
        vertices,
        triangles,
        colour: None,
    }])
}

fn read_obj(path: &Path) -> std::result::Result<Vec<MeshPart>, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, materials) = tobj::load_obj(path, &opts).map_err(|e| e.to_string())?;
    // A missing or broken .mtl only loses colours.
    let materials = materials.unwrap_or_default();
    models
        .into_iter()
        .map(|m| {
            let pos = &m.mesh.positions;
            let vertices: Vec<[Real; 3]> = pos
                .chunks_exact(3)
                .map(|c| [Real::from(c[0]), Real::from(c[1]), Real::from(c[2])])
                .collect();
            let n = vertices.len();
            let triangles = m
                .mesh
                .indices
                .chunks_exact(3)
                .map(|t| {
                    Ok([
                        to_u32(t[0] as usize, n)?,
                        to_u32(t[1] as usize, n)?,
                        to_u32(t[2] as usize, n)?,
                    ])
                })
                .collect::<std::result::Result<Vec<_>, String>>()?;
            let colour = m
                .mesh
                .material_id
                .and_then(|i| materials.get(i))
                .and_then(|mat| {
                    mat.diffuse
                        .map(|d| [d[0], d[1], d[2], mat.dissolve.unwrap_or(1.0)])
                });
            Ok(MeshPart {
                vertices,
                triangles,
                colour,
            })
        })
        .collect()
}

fn read_dae(path: &Path) -> std::result::Result<Vec<MeshPart>, String> {
    let scene = mesh_loader::Loader::default()
        .load_collada(path)
        .map_err(|e| e.to_string())?;
    scene
        .meshes
        .iter()
        .zip(
            scene
                .materials
                .iter()
                .map(Some)
                .chain(std::iter::repeat(None)),
        )
        .map(|(m, mat)| {
            let vertices: Vec<[Real; 3]> = m
                .vertices
                .iter()
                .map(|v| [Real::from(v[0]), Real::from(v[1]), Real::from(v[2])])
                .collect();
            let n = vertices.len();
            let triangles = m
                .faces
                .iter()
                .map(|f| {
                    Ok([
                        to_u32(f[0] as usize, n)?,
                        to_u32(f[1] as usize, n)?,
                        to_u32(f[2] as usize, n)?,
                    ])
                })
                .collect::<std::result::Result<Vec<_>, String>>()?;
            let colour = mat.and_then(|m| m.color.diffuse);
            Ok(MeshPart {
                vertices,
                triangles,
                colour,
            })
        })
        .collect()
}
