//! URDF import: [`Robot::from_urdf_file`] / [`Robot::from_urdf_str`], built on
//! `urdf-rs`. See the module docs of [`crate::robot`] for the **Limitations**.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::error::{Result, RobotError};
use super::geometry::{Collision, Geometry, Material, MeshData, Visual};
use super::math::{Pose, Real, Vec3, pose_from_xyz_rpy};
use super::mesh::{MeshFormat, read_mesh};
use super::model::{Joint, JointKind, JointLimits, Link, Mimic, Robot};
use super::package::PackageMap;

impl Robot {
    /// Loads a URDF file; meshes are resolved with `packages` (see [`PackageMap`]).
    pub fn from_urdf_file(path: impl AsRef<Path>, packages: &PackageMap) -> Result<Self> {
        let path = path.as_ref();
        let xml = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut robot = Self::load(&xml, path, &dir, packages)?;
        robot.source = Some(path.to_path_buf());
        Ok(robot)
    }

    /// Loads URDF text; relative mesh paths resolve against `base_dir`.
    pub fn from_urdf_str(xml: &str, base_dir: &Path, packages: &PackageMap) -> Result<Self> {
        Self::load(xml, Path::new("<string>"), base_dir, packages)
    }

    fn load(xml: &str, file: &Path, dir: &Path, packages: &PackageMap) -> Result<Self> {
        let u = urdf_rs::read_from_string(xml).map_err(|e| RobotError::Parse {
            path: file.to_path_buf(),
            message: e.to_string(),
        })?;
        Importer {
            file,
            dir,
            packages,
            meshes: HashMap::new(),
            warned_dae: false,
        }
        .import(u)
    }
}

struct Importer<'a> {
    file: &'a Path,
    dir: &'a Path,
    packages: &'a PackageMap,
    meshes: HashMap<(PathBuf, [u64; 3]), Arc<MeshData>>,
    warned_dae: bool,
}

impl Importer<'_> {
    fn invalid(&self, element: &'static str, name: &str, message: impl Into<String>) -> RobotError {
        RobotError::Invalid {
            path: self.file.to_path_buf(),
            element,
            name: name.to_owned(),
            message: message.into(),
        }
    }

    fn import(mut self, u: urdf_rs::Robot) -> Result<Robot> {
        // Link names -> document index.
        let mut by_name: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, l) in u.links.iter().enumerate() {
            if by_name.insert(l.name.as_str(), i).is_some() {
                return Err(self.invalid("link", &l.name, "defined twice"));
            }
        }
        if u.links.is_empty() {
            return Err(self.invalid("robot", &u.name, "has no links"));
        }
        let mut joint_names: BTreeMap<&str, usize> = BTreeMap::new();
        let mut parent_of: Vec<Option<usize>> = vec![None; u.links.len()]; // link -> joint (doc index)
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); u.links.len()]; // link -> joints
        for (ji, j) in u.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), ji).is_some() {
                return Err(self.invalid("joint", &j.name, "defined twice"));
            }
            let p = *by_name.get(j.parent.link.as_str()).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!("parent link '{}' does not exist", j.parent.link),
                )
            })?;
            let c = *by_name.get(j.child.link.as_str()).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!("child link '{}' does not exist", j.child.link),
                )
            })?;
            if p == c {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!("link '{}' is its own parent (cycle)", j.parent.link),
                ));
            }
            if let Some(other) = parent_of[c] {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "child link '{}' already has parent joint '{}' (cycle or second parent)",
                        j.child.link, u.joints[other].name
                    ),
                ));
            }
            parent_of[c] = Some(ji);
            children[p].push(ji);
        }
        let roots: Vec<usize> = (0..u.links.len())
            .filter(|&l| parent_of[l].is_none())
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => {
                return Err(self.invalid(
                    "link",
                    &u.links[0].name,
                    "every link has a parent: the joints form a cycle",
                ));
            }
            many => {
                let names: Vec<&str> = many.iter().map(|&l| u.links[l].name.as_str()).collect();
                return Err(self.invalid(
                    "link",
                    names[0],
                    format!("several root links {names:?}: the tree is not connected"),
                ));
            }
        };
        // Depth-first order from the root, children in document order.
        let mut link_order = Vec::with_capacity(u.links.len());
        let mut joint_order = Vec::with_capacity(u.joints.len());
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            link_order.push(l);
            if let Some(j) = parent_of[l] {
                joint_order.push(j);
            }
            for &j in children[l].iter().rev() {
                stack.push(*by_name.get(u.joints[j].child.link.as_str()).unwrap_or(&0));
            }
        }
        if link_order.len() != u.links.len() {
            let lost = (0..u.links.len())
                .find(|l| !link_order.contains(l))
                .unwrap_or(0);
            let jn = parent_of[lost]
                .map(|j| u.joints[j].name.clone())
                .unwrap_or_default();
            return Err(self.invalid(
                "joint",
                &jn,
                format!(
                    "closes a kinematic cycle through link '{}'",
                    u.links[lost].name
                ),
            ));
        }
        let mut new_link = vec![0usize; u.links.len()];
        for (n, &l) in link_order.iter().enumerate() {
            new_link[l] = n;
        }
        let mut new_joint = vec![0usize; u.joints.len()];
        for (n, &j) in joint_order.iter().enumerate() {
            new_joint[j] = n;
        }

        let mut joints = Vec::with_capacity(u.joints.len());
        for &ji in &joint_order {
            joints.push(self.joint(&u.joints[ji], &by_name, &new_link)?);
        }
        // Mimic joints, resolved to a non-mimic leader.
        for &ji in &joint_order {
            let j = &u.joints[ji];
            let Some(m) = &j.mimic else { continue };
            let leader = *joint_names.get(m.joint.as_str()).ok_or_else(|| {
                self.invalid(
                    "mimic",
                    &j.name,
                    format!("mimicked joint '{}' does not exist", m.joint),
                )
            })?;
            let (mut leader, mut mult, mut off) = (
                new_joint[leader],
                m.multiplier.unwrap_or(1.0),
                m.offset.unwrap_or(0.0),
            );
            let mut hops = 0;
            while let Some(lm) = joints[leader].mimic {
                // q = mult * (lm.mult * q_l + lm.off) + off
                off += mult * lm.offset;
                mult *= lm.multiplier;
                leader = lm.leader;
                hops += 1;
                if hops > joints.len() {
                    return Err(self.invalid("mimic", &j.name, "mimic relations form a cycle"));
                }
            }
            if !joints[leader].kind.is_movable() || !joints[new_joint[ji]].kind.is_movable() {
                return Err(self.invalid(
                    "mimic",
                    &j.name,
                    format!("mimic between '{}' and a fixed joint", m.joint),
                ));
            }
            if leader == new_joint[ji] {
                return Err(self.invalid("mimic", &j.name, "joint mimics itself"));
            }
            joints[new_joint[ji]].mimic = Some(Mimic {
                leader,
                multiplier: mult,
                offset: off,
            });
        }

        let materials: BTreeMap<&str, &urdf_rs::Material> =
            u.materials.iter().map(|m| (m.name.as_str(), m)).collect();
        let mut links = Vec::with_capacity(u.links.len());
        for &li in &link_order {
            let l = &u.links[li];
            let collisions = l
                .collision
                .iter()
                .map(|c| {
                    Ok(Collision {
                        origin: pose(&c.origin),
                        geometry: self.geometry(&c.geometry, &l.name, "collision")?,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let mut visuals = Vec::with_capacity(l.visual.len());
            for (vi, v) in l.visual.iter().enumerate() {
                let geometry = match self.geometry(&v.geometry, &l.name, "visual") {
                    Ok(g) => g,
                    Err(RobotError::Mesh { message, mesh, .. })
                        if MeshFormat::of(&mesh) == Some(MeshFormat::Collada) =>
                    {
                        // Fall back to the collision geometry of the same index (or the first).
                        let Some(c) = collisions.get(vi).or(collisions.first()) else {
                            return Err(RobotError::Mesh {
                                link: l.name.clone(),
                                element: "visual",
                                mesh,
                                message,
                            });
                        };
                        if !self.warned_dae {
                            tracing::warn!(link = %l.name, mesh = %mesh.display(), %message, "cannot read Collada visual; drawing collision geometry instead (logged once)");
                            self.warned_dae = true;
                        }
                        c.geometry.clone()
                    }
                    Err(e) => return Err(e),
                };
                let material = v.material.as_ref().map(|m| {
                    let named = materials.get(m.name.as_str());
                    Material {
                        name: m.name.clone(),
                        colour: m
                            .color
                            .as_ref()
                            .or_else(|| named.and_then(|n| n.color.as_ref()))
                            .map(|c| c.rgba.0.map(|x| x as f32)),
                        texture: m
                            .texture
                            .as_ref()
                            .or_else(|| named.and_then(|n| n.texture.as_ref()))
                            .map(|t| t.filename.clone()),
                    }
                });
                visuals.push(Visual {
                    origin: pose(&v.origin),
                    geometry,
                    material,
                });
            }
            links.push(Link {
                name: l.name.clone(),
                parent_joint: parent_of[li].map(|j| new_joint[j]),
                visuals,
                collisions,
            });
        }
        tracing::debug!(robot = %u.name, links = links.len(), joints = joints.len(), "loaded URDF");
        Ok(Robot {
            name: u.name,
            links,
            joints,
            source: None,
        })
    }

    fn joint(
        &self,
        j: &urdf_rs::Joint,
        by_name: &BTreeMap<&str, usize>,
        new_link: &[usize],
    ) -> Result<Joint> {
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!("unsupported joint type {other:?}"),
                ));
            }
        };
        let a = Vec3::from(j.axis.xyz.0);
        let n = a.norm();
        if kind.is_movable() && !(n.is_finite() && n > 1e-12) {
            return Err(self.invalid("joint", &j.name, "axis is zero"));
        }
        let axis = if n > 1e-12 { a / n } else { Vec3::x() };
        let inf_if_zero = |x: Real| {
            if x > 0.0 && x.is_finite() {
                x
            } else {
                Real::INFINITY
            }
        };
        let (lower, upper) = match kind {
            JointKind::Continuous | JointKind::Fixed => (Real::NEG_INFINITY, Real::INFINITY),
            _ => (j.limit.lower, j.limit.upper),
        };
        if lower > upper {
            return Err(self.invalid(
                "joint",
                &j.name,
                format!("lower limit {lower} above upper limit {upper}"),
            ));
        }
        let parent = by_name
            .get(j.parent.link.as_str())
            .map(|&i| new_link[i])
            .unwrap_or(0);
        let child = by_name
            .get(j.child.link.as_str())
            .map(|&i| new_link[i])
            .unwrap_or(0);
        Ok(Joint {
            name: j.name.clone(),
            kind,
            parent,
            child,
            origin: pose(&j.origin),
            axis,
            limits: JointLimits {
                lower,
                upper,
                velocity: inf_if_zero(j.limit.velocity),
                effort: inf_if_zero(j.limit.effort),
            },
            mimic: None,
        })
    }

    fn geometry(
        &mut self,
        g: &urdf_rs::Geometry,
        link: &str,
        element: &'static str,
    ) -> Result<Geometry> {
        let positive = |x: Real, what: &str| {
            if x > 0.0 && x.is_finite() {
                Ok(x)
            } else {
                Err(self.invalid(element, link, format!("{what} must be positive, got {x}")))
            }
        };
        Ok(match g {
            urdf_rs::Geometry::Box { size } => {
                let s = size.0;
                Geometry::Box {
                    half_extents: [
                        positive(s[0], "box size")? / 2.0,
                        positive(s[1], "box size")? / 2.0,
                        positive(s[2], "box size")? / 2.0,
                    ],
                }
            }
            urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                radius: positive(*radius, "radius")?,
                length: positive(*length, "length")?,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                radius: positive(*radius, "radius")?,
                length: length.max(0.0),
            },
            urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
                radius: positive(*radius, "radius")?,
            },
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                let path = self
                    .packages
                    .resolve(filename, self.dir)
                    .map_err(|searched| RobotError::MeshNotFound {
                        path: self.file.to_path_buf(),
                        link: link.to_owned(),
                        element,
                        uri: filename.clone(),
                        searched,
                    })?;
                let key = (path.clone(), scale.map(f64::to_bits));
                if let Some(m) = self.meshes.get(&key) {
                    return Ok(Geometry::Mesh(m.clone()));
                }
                let data = read_mesh(&path, scale).map_err(|message| RobotError::Mesh {
                    link: link.to_owned(),
                    element,
                    mesh: path.clone(),
                    message,
                })?;
                let data = Arc::new(data);
                self.meshes.insert(key, data.clone());
                Geometry::Mesh(data)
            }
        })
    }
}

fn pose(p: &urdf_rs::Pose) -> Pose {
    pose_from_xyz_rpy(p.xyz.0, p.rpy.0)
}
