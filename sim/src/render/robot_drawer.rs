//! [`RobotDrawer`]: turns a `vtla::robot::Robot`'s URDF visuals plus forward
//! kinematics into [`DrawItem`]s (the adapter between the robot module and
//! the renderer).

use vtla::palette::{Rgb, scene_colours};
use vtla::robot::{Chain, Geometry as RobotGeometry, Pose, Robot};

use super::{DrawItem, Geometry, MeshId, Renderer, Result, TriMesh};

/// One visual element, resolved once.
#[derive(Clone, Debug)]
struct Part {
    link: usize,
    /// Pose of the element in its link frame.
    origin: Pose,
    shape: Shape,
    colour: Rgb,
}

#[derive(Clone, Copy, Debug)]
enum Shape {
    Draw(Geometry),
    Capsule { radius: f64, length: f64 },
}

/// The drawable visuals of a robot: primitives as renderer primitives, mesh
/// parts uploaded once to the renderer. [`RobotDrawer::items`] poses them
/// for a configuration.
///
/// Colours: the mesh part's own colour, else the URDF material's, else
/// [`scene_colours::ROBOT`]. Spheres and cylinders use the coarse
/// tessellation ([`super::Detail::Coarse`]). Limitations: textures are ignored; visual
/// geometry kinds the robot module adds later are skipped (logged at DEBUG).
#[derive(Clone, Debug)]
pub struct RobotDrawer {
    chain: Chain,
    base: Pose,
    parts: Vec<Part>,
}

impl RobotDrawer {
    /// Resolves `robot`'s visuals, uploading its meshes to `renderer`;
    /// `chain` is the kinematic chain whose `q` [`RobotDrawer::items`] takes,
    /// and `base` the world pose of the robot's root frame.
    pub fn new(renderer: &mut Renderer, robot: &Robot, chain: Chain, base: Pose) -> Self {
        let fallback = scene_colours::ROBOT.map(|c| f32::from(c) / 255.0);
        let fallback = [fallback[0], fallback[1], fallback[2], 1.0];
        let mut parts = Vec::new();
        for (link, l) in robot.links.iter().enumerate() {
            for v in &l.visuals {
                let colour = to_rgb(v.colour_of(None, fallback));
                let shape = match &v.geometry {
                    RobotGeometry::Box { half_extents } => Shape::Draw(Geometry::Cuboid {
                        half: *half_extents,
                    }),
                    RobotGeometry::Sphere { radius } => {
                        Shape::Draw(Geometry::Sphere { radius: *radius })
                    }
                    RobotGeometry::Cylinder { radius, length } => Shape::Draw(Geometry::Cylinder {
                        radius: *radius,
                        length: *length,
                    }),
                    RobotGeometry::Capsule { radius, length } => Shape::Capsule {
                        radius: *radius,
                        length: *length,
                    },
                    RobotGeometry::Mesh(data) => {
                        for part in &data.parts {
                            let id = upload_part(renderer, &part.vertices, &part.triangles);
                            parts.push(Part {
                                link,
                                origin: v.origin,
                                shape: Shape::Draw(Geometry::Mesh {
                                    id,
                                    scale: [1.0; 3],
                                }),
                                colour: to_rgb(v.colour_of(Some(part), fallback)),
                            });
                        }
                        continue;
                    }
                    other => {
                        tracing::debug!(link = %l.name, geometry = %other.describe(), "visual skipped");
                        continue;
                    }
                };
                parts.push(Part {
                    link,
                    origin: v.origin,
                    shape,
                    colour,
                });
            }
        }
        Self { chain, base, parts }
    }

    /// The Panda of `vtla::robot` (embedded URDF), its 7-dof arm chain and
    /// the scene's base pose.
    pub fn panda(renderer: &mut Renderer) -> std::result::Result<Self, vtla::robot::RobotError> {
        let robot = Robot::panda()?;
        let chain = robot.panda_arm_chain()?;
        Ok(Self::new(
            renderer,
            &robot,
            chain,
            vtla::robot::panda_base(),
        ))
    }

    /// Number of visual parts.
    pub fn part_count(&self) -> usize {
        self.parts.len()
    }

    /// Draw items of the robot at configuration `q` (one value per chain dof).
    pub fn items(&self, q: &[f64]) -> Result<Vec<DrawItem>> {
        let frames = self
            .chain
            .fk(q)
            .map_err(|e| super::RenderError::Robot(e.to_string()))?;
        let mut items = Vec::with_capacity(self.parts.len() + 8);
        for p in &self.parts {
            let Some(frame) = frames.get(p.link) else {
                continue;
            };
            let pose = self.base * frame * p.origin;
            match p.shape {
                Shape::Draw(geometry) => {
                    items.push(DrawItem::new(geometry, pose, p.colour).coarse())
                }
                Shape::Capsule { radius, length } => items.extend(
                    DrawItem::capsule(pose, radius, length, p.colour).map(DrawItem::coarse),
                ),
            }
        }
        Ok(items)
    }
}

fn to_rgb(c: [f32; 4]) -> Rgb {
    c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)[..3]
        .try_into()
        .unwrap_or(scene_colours::ROBOT)
}

fn upload_part(renderer: &mut Renderer, vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> MeshId {
    let tris: Vec<[[f32; 3]; 3]> = triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < vertices.len()))
        .map(|t| t.map(|i| vertices[i as usize].map(|x| x as f32)))
        .collect();
    renderer.add_mesh(&TriMesh::from_triangles(&tris))
}
