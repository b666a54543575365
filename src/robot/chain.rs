//! [`Chain`]: forward kinematics and analytic Jacobians of a [`Robot`]'s link
//! tree in `f64`, for one configuration or many (rayon).

use nalgebra::{Matrix3xX, Matrix6xX, Quaternion, Unit, UnitQuaternion};
use rayon::prelude::*;

use super::error::{Result, RobotError};
use super::math::{Point3, Pose, Real, Vec3};
use super::model::{JointKind, JointLimits, Robot};

/// Where a moving joint's value comes from.
#[derive(Debug, Clone, Copy)]
enum Source {
    /// `multiplier * q[dof] + offset`.
    Dof {
        dof: usize,
        multiplier: Real,
        offset: Real,
    },
    /// A joint that is not a degree of freedom of this chain: held at this value.
    Held(Real),
}

/// A joint axis in the root frame, as the Jacobians use it.
#[derive(Clone, Copy)]
enum MoverAxis {
    /// Unit axis `w` through `origin`.
    Revolute { w: Vec3, origin: Vec3 },
    /// Unit direction `v`.
    Prismatic { v: Vec3 },
}

#[derive(Debug, Clone, Copy)]
enum Motion {
    Fixed,
    Revolute { axis: Unit<Vec3>, src: Source },
    Prismatic { axis: Vec3, src: Source },
}

/// Configurations per parallel task of [`Chain::fk_batch`] (about 50 us of
/// work each).
pub const FK_BATCH_CHUNK: usize = 256;

/// Link frames of many configurations ([`Chain::fk_batch`]), stored flat:
/// configuration `i` owns `frames[i * links..(i + 1) * links]`.
#[derive(Debug, Clone, PartialEq)]
pub struct FkBatch {
    links: usize,
    frames: Vec<Pose>,
}

impl FkBatch {
    /// Number of configurations.
    pub fn len(&self) -> usize {
        self.frames.len().checked_div(self.links).unwrap_or(0)
    }

    /// Whether the batch holds no configuration.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The link frames of configuration `i` (`None` past the end).
    pub fn get(&self, i: usize) -> Option<&[Pose]> {
        self.frames.get(i * self.links..(i + 1) * self.links)
    }

    /// The link frames of each configuration, in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[Pose]> + '_ {
        (0..self.len()).map(|i| &self.frames[i * self.links..(i + 1) * self.links])
    }
}

/// Compiled kinematic tree. Link frames are in the URDF root frame, indexed
/// like [`Robot::links`]; `q` holds one value per degree of freedom
/// ([`Chain::dof_names`]).
///
/// FK of link `i`: `T_i = T_parent(i) * origin_i * motion_i(q)`.
#[derive(Debug, Clone)]
pub struct Chain {
    link_names: Vec<String>,
    parent: Vec<Option<usize>>,
    origin: Vec<Pose>,
    motion: Vec<Motion>,
    /// Links (including itself) whose joints move a given link, root first.
    movers: Vec<Vec<usize>>,
    /// Whether a revolute joint's axis is exactly +z (fast path).
    axis_z: Vec<bool>,
    dof_names: Vec<String>,
    limits: Vec<JointLimits>,
}

impl Chain {
    /// Builds the chain of `robot` whose degrees of freedom are the joints
    /// `dofs` (indices into [`Robot::joints`], movable and not mimic). Other
    /// movable joints are held at 0; mimic joints follow their leader.
    pub fn new(robot: &Robot, dofs: &[usize]) -> Self {
        let n = robot.links.len();
        let dof_of = |joint: usize| dofs.iter().position(|&d| d == joint);
        let mut parent = vec![None; n];
        let mut origin = vec![Pose::identity(); n];
        let mut motion = vec![Motion::Fixed; n];
        for (i, link) in robot.links.iter().enumerate() {
            let Some(ji) = link.parent_joint else {
                continue;
            };
            let j = &robot.joints[ji];
            parent[i] = Some(j.parent);
            origin[i] = j.origin;
            let src = match j.mimic {
                Some(m) => match dof_of(m.leader) {
                    Some(d) => Source::Dof {
                        dof: d,
                        multiplier: m.multiplier,
                        offset: m.offset,
                    },
                    None => Source::Held(m.offset),
                },
                None => match dof_of(ji) {
                    Some(d) => Source::Dof {
                        dof: d,
                        multiplier: 1.0,
                        offset: 0.0,
                    },
                    None => Source::Held(0.0),
                },
            };
            motion[i] = match j.kind {
                JointKind::Revolute | JointKind::Continuous => Motion::Revolute {
                    axis: Unit::new_normalize(j.axis),
                    src,
                },
                JointKind::Prismatic => Motion::Prismatic { axis: j.axis, src },
                JointKind::Fixed => Motion::Fixed,
            };
        }
        let axis_z = (0..n)
            .map(|i| {
                robot.links[i]
                    .parent_joint
                    .is_some_and(|j| robot.joints[j].axis == Vec3::z())
            })
            .collect();
        let mut movers = vec![Vec::new(); n];
        for i in 0..n {
            let mut m = parent[i].map(|p| movers[p].clone()).unwrap_or_default();
            if matches!(
                motion[i],
                Motion::Revolute {
                    src: Source::Dof { .. },
                    ..
                } | Motion::Prismatic {
                    src: Source::Dof { .. },
                    ..
                }
            ) {
                m.push(i);
            }
            movers[i] = m;
        }
        Self {
            link_names: robot.links.iter().map(|l| l.name.clone()).collect(),
            parent,
            origin,
            motion,
            movers,
            axis_z,
            dof_names: dofs.iter().map(|&j| robot.joints[j].name.clone()).collect(),
            limits: dofs.iter().map(|&j| robot.joints[j].limits).collect(),
        }
    }

    /// Number of degrees of freedom.
    pub fn dof(&self) -> usize {
        self.dof_names.len()
    }

    /// Joint names of the degrees of freedom, in `q` order.
    pub fn dof_names(&self) -> &[String] {
        &self.dof_names
    }

    /// Limits of the degrees of freedom, in `q` order.
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Number of links (= length of an FK result).
    pub fn num_links(&self) -> usize {
        self.link_names.len()
    }

    /// Link names, in FK order.
    pub fn link_names(&self) -> &[String] {
        &self.link_names
    }

    /// Index of a link by name.
    pub fn link_index(&self, name: &str) -> Result<usize> {
        self.link_names
            .iter()
            .position(|l| l == name)
            .ok_or_else(|| RobotError::UnknownLink(name.to_owned()))
    }

    /// Parent link of `link` (`None` for the root).
    pub fn parent(&self, link: usize) -> Option<usize> {
        self.parent.get(link).copied().flatten()
    }

    fn check_len(&self, q: &[Real]) -> Result<()> {
        if q.len() == self.dof() {
            Ok(())
        } else {
            Err(RobotError::DofMismatch {
                expected: self.dof(),
                got: q.len(),
            })
        }
    }

    #[inline]
    fn value(src: Source, q: &[Real]) -> Real {
        match src {
            Source::Dof {
                dof,
                multiplier,
                offset,
            } => multiplier * q[dof] + offset,
            Source::Held(v) => v,
        }
    }

    /// Link frames in the root frame (one per link).
    pub fn fk(&self, q: &[Real]) -> Result<Vec<Pose>> {
        let mut out = vec![Pose::identity(); self.num_links()];
        self.fk_into(q, &mut out)?;
        Ok(out)
    }

    /// [`fk`](Self::fk) into a caller-provided buffer of [`num_links`](Self::num_links) poses.
    pub fn fk_into(&self, q: &[Real], out: &mut [Pose]) -> Result<()> {
        self.check_len(q)?;
        if out.len() != self.num_links() {
            return Err(RobotError::DofMismatch {
                expected: self.num_links(),
                got: out.len(),
            });
        }
        for i in 0..out.len() {
            let local = match self.motion[i] {
                Motion::Fixed => self.origin[i],
                Motion::Revolute { src, .. } if self.axis_z[i] => {
                    // origin.rotation * (cos(t/2) + sin(t/2) k): a cheaper product.
                    let o = &self.origin[i];
                    let (s, c) = (0.5 * Self::value(src, q)).sin_cos();
                    let r = o.rotation.quaternion();
                    let (w, x, y, z) = (r.w, r.i, r.j, r.k);
                    let rot = UnitQuaternion::new_unchecked(Quaternion::new(
                        w * c - z * s,
                        x * c + y * s,
                        y * c - x * s,
                        z * c + w * s,
                    ));
                    Pose::from_parts(o.translation, rot)
                }
                Motion::Revolute { axis, src } => {
                    let o = &self.origin[i];
                    Pose::from_parts(
                        o.translation,
                        o.rotation * UnitQuaternion::from_axis_angle(&axis, Self::value(src, q)),
                    )
                }
                Motion::Prismatic { axis, src } => {
                    let o = &self.origin[i];
                    let d = o.rotation * (axis * Self::value(src, q));
                    Pose::from_parts((o.translation.vector + d).into(), o.rotation)
                }
            };
            out[i] = match self.parent[i] {
                Some(p) => out[p] * local,
                None => local,
            };
        }
        Ok(())
    }

    /// FK of many configurations into one flat buffer ([`FkBatch`]; frames of
    /// configuration `i`: `batch.get(i)`). Batches of at least
    /// `2 * FK_BATCH_CHUNK` configurations run in parallel (rayon), in chunks
    /// of `FK_BATCH_CHUNK` so that each task outweighs rayon's scheduling;
    /// smaller ones, and any batch in a one-thread pool, run serially (one
    /// configuration takes ~0.2 us: a task per configuration costs more than
    /// it computes). The frames are those of [`fk`](Self::fk) whatever the
    /// path.
    pub fn fk_batch<Q: AsRef<[Real]> + Sync>(&self, qs: &[Q]) -> Result<FkBatch> {
        for q in qs {
            self.check_len(q.as_ref())?;
        }
        let links = self.num_links();
        let mut frames = vec![Pose::identity(); qs.len() * links];
        if links == 0 {
            return Ok(FkBatch { links, frames });
        }
        let run = |(qs, out): (&[Q], &mut [Pose])| -> Result<()> {
            for (q, f) in qs.iter().zip(out.chunks_exact_mut(links)) {
                self.fk_into(q.as_ref(), f)?;
            }
            Ok(())
        };
        if qs.len() < 2 * FK_BATCH_CHUNK || rayon::current_num_threads() < 2 {
            run((qs, &mut frames))?;
        } else {
            qs.par_chunks(FK_BATCH_CHUNK)
                .zip(frames.par_chunks_mut(FK_BATCH_CHUNK * links))
                .try_for_each(run)?;
        }
        Ok(FkBatch { links, frames })
    }

    /// Jacobian (3 x dof) of the world velocity of a point rigidly attached to
    /// `link`, given as `point` in the root frame, w.r.t. `q`; `frames` from [`fk`](Self::fk).
    pub fn point_jacobian(&self, frames: &[Pose], link: usize, point: &Point3) -> Matrix3xX<Real> {
        let mut cols = vec![Vec3::zeros(); self.dof()];
        self.point_jacobian_into(frames, link, point, &mut cols);
        Matrix3xX::from_columns(&cols)
    }

    /// Allocation-free [`point_jacobian`](Self::point_jacobian): `out[k]` = d point / d q_k.
    /// `out` must have [`dof`](Self::dof) entries.
    pub fn point_jacobian_into(
        &self,
        frames: &[Pose],
        link: usize,
        point: &Point3,
        out: &mut [Vec3],
    ) {
        out.iter_mut().for_each(|c| *c = Vec3::zeros());
        self.for_each_mover(frames, link, |dof, m, axis| match axis {
            MoverAxis::Revolute { w, origin } => {
                out[dof] += m * w.cross(&(point.coords - origin));
            }
            MoverAxis::Prismatic { v } => out[dof] += m * v,
        });
    }

    /// Geometric Jacobian (6 x dof) of `link`'s origin: rows 0..3 linear velocity,
    /// rows 3..6 angular velocity, both in root-frame axes (pinocchio's
    /// `LOCAL_WORLD_ALIGNED`).
    pub fn frame_jacobian(&self, frames: &[Pose], link: usize) -> Matrix6xX<Real> {
        let mut j = Matrix6xX::zeros(self.dof());
        let p = frames[link].translation.vector;
        self.for_each_mover(frames, link, |dof, m, axis| {
            let (v, w) = match axis {
                MoverAxis::Revolute { w, origin } => (w.cross(&(p - origin)), w),
                MoverAxis::Prismatic { v } => (v, Vec3::zeros()),
            };
            for r in 0..3 {
                j[(r, dof)] += m * v[r];
                j[(r + 3, dof)] += m * w[r];
            }
        });
        j
    }

    /// Calls `f(dof, multiplier, axis)` for every joint that moves `link`
    /// and is driven by a degree of freedom, with its axis in the root frame.
    fn for_each_mover(
        &self,
        frames: &[Pose],
        link: usize,
        mut f: impl FnMut(usize, Real, MoverAxis),
    ) {
        for &a in &self.movers[link] {
            let fa = &frames[a];
            match self.motion[a] {
                Motion::Revolute {
                    axis,
                    src:
                        Source::Dof {
                            dof, multiplier, ..
                        },
                } => f(
                    dof,
                    multiplier,
                    MoverAxis::Revolute {
                        w: fa.rotation * axis.into_inner(),
                        origin: fa.translation.vector,
                    },
                ),
                Motion::Prismatic {
                    axis,
                    src:
                        Source::Dof {
                            dof, multiplier, ..
                        },
                } => f(
                    dof,
                    multiplier,
                    MoverAxis::Prismatic {
                        v: fa.rotation * axis,
                    },
                ),
                _ => {}
            }
        }
    }

    /// Errors if a value is outside its position limits.
    pub fn check_limits(&self, q: &[Real]) -> Result<()> {
        self.check_len(q)?;
        for ((v, l), name) in q.iter().zip(&self.limits).zip(&self.dof_names) {
            if !(l.lower..=l.upper).contains(v) {
                return Err(RobotError::JointLimit {
                    joint: name.clone(),
                    value: *v,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        Ok(())
    }

    /// Clamps `q` into the position limits in place.
    pub fn clamp(&self, q: &mut [Real]) {
        for (v, l) in q.iter_mut().zip(&self.limits) {
            *v = v.clamp(l.lower, l.upper);
        }
    }

    /// Errors if a trajectory (`dt` seconds between states) leaves the position
    /// limits or exceeds a velocity limit between consecutive states.
    pub fn check_trajectory<Q: AsRef<[Real]>>(&self, qs: &[Q], dt: Real) -> Result<()> {
        for q in qs {
            self.check_limits(q.as_ref())?;
        }
        for (step, w) in qs.windows(2).enumerate() {
            for (k, (a, b)) in w[0].as_ref().iter().zip(w[1].as_ref()).enumerate() {
                let v = (b - a).abs() / dt;
                if v > self.limits[k].velocity {
                    return Err(RobotError::VelocityLimit {
                        joint: self.dof_names[k].clone(),
                        step,
                        velocity: v,
                        limit: self.limits[k].velocity,
                    });
                }
            }
        }
        Ok(())
    }

    /// Links moved by degree of freedom `dof` (descendants of its joint, and
    /// mimic followers), for motion bounds.
    pub fn moved_by(&self, dof: usize) -> Vec<usize> {
        (0..self.num_links())
            .filter(|&l| {
                self.movers[l].iter().any(|&a| match self.motion[a] {
                    Motion::Revolute {
                        src: Source::Dof { dof: d, .. },
                        ..
                    }
                    | Motion::Prismatic {
                        src: Source::Dof { dof: d, .. },
                        ..
                    } => d == dof,
                    _ => false,
                })
            })
            .collect()
    }

    /// An upper bound, valid in every configuration, on how fast any point of
    /// the links moves per unit change of `q[dof]` (m/rad or m/m): for a
    /// revolute degree of freedom, the largest distance from its joint origin to
    /// a moved link's origin (summing joint offsets and prismatic travel along
    /// the path) plus that link's `link_radius` (radius of a ball about the link
    /// origin that holds its geometry); for a prismatic one, |multiplier|.
    pub fn lever_bound(&self, dof: usize, link_radius: &[Real]) -> Real {
        let mut best: Real = 0.0;
        for l in self.moved_by(dof) {
            for &a in &self.movers[l] {
                let (revolute, d, mult) = match self.motion[a] {
                    Motion::Revolute {
                        src:
                            Source::Dof {
                                dof: d, multiplier, ..
                            },
                        ..
                    } => (true, d, multiplier),
                    Motion::Prismatic {
                        src:
                            Source::Dof {
                                dof: d, multiplier, ..
                            },
                        ..
                    } => (false, d, multiplier),
                    _ => continue,
                };
                if d != dof {
                    continue;
                }
                let lever = if revolute {
                    // path length from joint a's frame to link l's origin
                    let mut len = 0.0;
                    let mut cur = l;
                    while cur != a {
                        len +=
                            self.origin[cur].translation.vector.norm() + self.prismatic_travel(cur);
                        match self.parent[cur] {
                            Some(p) => cur = p,
                            None => break,
                        }
                    }
                    len + link_radius.get(l).copied().unwrap_or(0.0)
                } else {
                    1.0
                };
                best = best.max(mult.abs() * lever);
            }
        }
        best
    }

    fn prismatic_travel(&self, link: usize) -> Real {
        match self.motion[link] {
            Motion::Prismatic {
                src:
                    Source::Dof {
                        dof,
                        multiplier,
                        offset,
                    },
                ..
            } => {
                let l = &self.limits[dof];
                (multiplier * l.lower + offset)
                    .abs()
                    .max((multiplier * l.upper + offset).abs())
            }
            Motion::Prismatic {
                src: Source::Held(v),
                ..
            } => v.abs(),
            _ => 0.0,
        }
    }
}
