//! [`CollisionModel`]: parry collision shapes of each link, distance and
//! penetration queries against [`Obstacle`]s and between links, and their
//! gradients with respect to `q`.

use nalgebra::DVector;
use parry3d_f64::query;
use parry3d_f64::shape::SharedShape;

use super::chain::Chain;
use super::error::{Result, RobotError};
use super::geometry::Geometry;
use super::math::{Point3, Pose, Real, Vec3, from_parry_vec, to_parry, to_parry_vec};
use super::model::Robot;
use super::obstacle::Obstacle;

/// Options of [`CollisionModel::new`].
#[derive(Debug, Clone)]
pub struct CollisionOptions {
    /// World pose of the robot root frame (default: identity; the Panda
    /// scene uses [`panda_base`](super::panda_base)).
    pub base: Pose,
    /// Link pairs closer than this at the reference configuration are not
    /// checked for self-collision, like MoveIt's "default" pairs
    /// (default: 0.0, i.e. pairs touching or overlapping there).
    pub reference_gap: Real,
    /// Reference configuration for that filter (default: all zeros, clamped
    /// into the limits).
    pub reference_q: Option<Vec<Real>>,
    /// Links never checked against obstacles, e.g. a base that stands on or in
    /// the table (default: none; the Panda scene exempts `panda_link0`).
    pub obstacle_exempt_links: Vec<String>,
}

impl Default for CollisionOptions {
    fn default() -> Self {
        Self {
            base: Pose::identity(),
            reference_gap: 0.0,
            reference_q: None,
            obstacle_exempt_links: Vec::new(),
        }
    }
}

/// The closest approach of the arm to an obstacle. `distance` is signed:
/// negative means penetration by that depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    /// The link (index into the chain's links).
    pub link: usize,
    /// Signed distance (m).
    pub distance: Real,
    /// Witness point on the link (world).
    pub point_on_link: Point3,
    /// Witness point on the obstacle (world).
    pub point_on_other: Point3,
    /// Unit normal (world) along which moving the link point increases the distance.
    pub normal: Vec3,
}

/// The closest approach between two links (self-collision).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfProximity {
    /// The two links.
    pub links: (usize, usize),
    /// Signed distance (m).
    pub distance: Real,
    /// Witness points on each link (world).
    pub points: (Point3, Point3),
    /// Unit normal (world) from the second link toward the first.
    pub normal: Vec3,
}

impl Proximity {
    /// From a parry contact whose first shape is a part of `link`.
    fn from_contact(link: usize, c: &query::Contact) -> Proximity {
        Proximity {
            link,
            distance: c.dist,
            point_on_link: from_parry_vec(c.point1).into(),
            point_on_other: from_parry_vec(c.point2).into(),
            // normal1 points from the link toward the other shape.
            normal: -from_parry_vec(c.normal1),
        }
    }
}

impl SelfProximity {
    /// From a parry contact between a part of `links.0` and one of `links.1`.
    fn from_contact(links: (usize, usize), c: &query::Contact) -> SelfProximity {
        SelfProximity {
            links,
            distance: c.dist,
            points: (
                from_parry_vec(c.point1).into(),
                from_parry_vec(c.point2).into(),
            ),
            normal: -from_parry_vec(c.normal1),
        }
    }
}

#[derive(Debug, Clone)]
struct Part {
    local: Pose,
    shape: SharedShape,
}

/// Collision geometry of a robot: for each link, convex parts (primitives,
/// or the convex hull of each mesh part) in the link frame.
///
/// [`distance`](Self::distance) and [`self_distance`](Self::self_distance)
/// visit part pairs in order of a bounding-sphere lower bound on their signed
/// distance and stop when it exceeds the best found, so they return the exact
/// minimum without testing far-apart parts.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    base: Pose,
    parts: Vec<Vec<Part>>,
    link_radius: Vec<Real>,
    /// Bounding sphere (centre in the link frame, radius) of each part, for pruning.
    spheres: Vec<Vec<(Point3, Real)>>,
    self_pairs: Vec<(usize, usize)>,
    exempt: Vec<bool>,
}

fn convert(g: &Geometry, origin: &Pose) -> Vec<Part> {
    match g {
        Geometry::Box { half_extents: h } => vec![Part {
            local: *origin,
            shape: SharedShape::cuboid(h[0], h[1], h[2]),
        }],
        Geometry::Sphere { radius } => vec![Part {
            local: *origin,
            shape: SharedShape::ball(*radius),
        }],
        Geometry::Capsule { radius, length } => {
            vec![Part {
                local: *origin,
                shape: SharedShape::capsule_z(length / 2.0, *radius),
            }]
        }
        Geometry::Cylinder { radius, length } => {
            // parry cylinders run along y; URDF ones along z.
            let turn = Pose::rotation(Vec3::x() * std::f64::consts::FRAC_PI_2);
            vec![Part {
                local: origin * turn,
                shape: SharedShape::cylinder(length / 2.0, *radius),
            }]
        }
        Geometry::Mesh(m) => m
            .parts
            .iter()
            .filter_map(|p| {
                let pts: Vec<_> = p
                    .vertices
                    .iter()
                    .map(|v| to_parry_vec(&Vec3::from(*v)))
                    .collect();
                SharedShape::convex_hull(&pts).map(|shape| Part {
                    local: *origin,
                    shape,
                })
            })
            .collect(),
    }
}

fn contact(pa: &Pose, a: &SharedShape, pb: &Pose, b: &SharedShape) -> Option<query::Contact> {
    query::contact(&to_parry(pa), &**a, &to_parry(pb), &**b, 1.0e6)
        .ok()
        .flatten()
}

impl CollisionModel {
    /// Builds the model of `robot`'s collision elements; `chain` (of the same
    /// robot) is used for the self-collision filter: links joined by a fixed
    /// joint or by one movable joint (after merging fixed-joint groups) are
    /// never checked, nor pairs within `reference_gap` at the reference
    /// configuration.
    pub fn new(robot: &Robot, chain: &Chain, options: &CollisionOptions) -> Result<Self> {
        let n = robot.links.len();
        let mut parts = Vec::with_capacity(n);
        let mut link_radius = Vec::with_capacity(n);
        let mut spheres = Vec::with_capacity(n);
        for l in &robot.links {
            let p: Vec<Part> = l
                .collisions
                .iter()
                .flat_map(|c| convert(&c.geometry, &c.origin))
                .collect();
            let sph: Vec<(Point3, Real)> = p
                .iter()
                .map(|part| {
                    let bs = part.shape.compute_local_bounding_sphere();
                    (
                        part.local * Point3::from(from_parry_vec(bs.center)),
                        bs.radius,
                    )
                })
                .collect();
            let r = sph
                .iter()
                .map(|(c, r)| c.coords.norm() + r)
                .fold(0.0, Real::max);
            if !l.collisions.is_empty() && p.is_empty() {
                tracing::warn!(link = %l.name, "no convex collision part could be built");
            }
            parts.push(p);
            link_radius.push(r);
            spheres.push(sph);
        }
        // Rigid groups: links joined by fixed joints.
        let mut group: Vec<usize> = (0..n).collect();
        for (i, l) in robot.links.iter().enumerate() {
            if let Some(j) = l.parent_joint
                && !robot.joints[j].kind.is_movable()
            {
                group[i] = group[robot.joints[j].parent];
            }
        }
        let parent_group = |g: usize| {
            robot.links[g]
                .parent_joint
                .map(|j| group[robot.joints[j].parent])
        };
        let adjacent = |a: usize, b: usize| {
            let (ga, gb) = (group[a], group[b]);
            ga == gb || parent_group(ga) == Some(gb) || parent_group(gb) == Some(ga)
        };
        let mut exempt = vec![false; n];
        for name in &options.obstacle_exempt_links {
            exempt[robot.link_index(name)?] = true;
        }
        let mut model = Self {
            base: options.base,
            parts,
            link_radius,
            spheres,
            self_pairs: Vec::new(),
            exempt,
        };
        let mut q = options
            .reference_q
            .clone()
            .unwrap_or_else(|| vec![0.0; chain.dof()]);
        chain.clamp(&mut q);
        let frames = chain.fk(&q)?;
        for a in 0..n {
            for b in (a + 1)..n {
                if model.parts[a].is_empty() || model.parts[b].is_empty() || adjacent(a, b) {
                    continue;
                }
                let d = model.pair_distance(&frames, a, b);
                match d {
                    Some(p) if p.distance <= options.reference_gap => {
                        tracing::debug!(a = %robot.links[a].name, b = %robot.links[b].name, distance = p.distance, "self-collision pair disabled: touching at the reference configuration");
                    }
                    _ => model.self_pairs.push((a, b)),
                }
            }
        }
        Ok(model)
    }

    /// World pose of the robot root frame.
    pub fn base(&self) -> &Pose {
        &self.base
    }

    /// Link pairs checked for self-collision.
    pub fn self_pairs(&self) -> &[(usize, usize)] {
        &self.self_pairs
    }

    /// Radius of a ball about each link origin that holds its collision geometry.
    pub fn link_radius(&self) -> &[Real] {
        &self.link_radius
    }

    /// Signed distance (m) from `point`, given in `link`'s frame, to that
    /// link's collision geometry: negative inside it (by the depth to its
    /// surface), `None` when the link has no geometry.
    pub fn link_point_distance(&self, link: usize, point: &Point3) -> Option<Real> {
        self.parts
            .get(link)?
            .iter()
            .fold(None, |best: Option<Real>, part| {
                let v = to_parry_vec(&(part.local.inverse() * point).coords);
                let proj = part.shape.project_local_point(v, false);
                let d = (v - proj.point).length();
                let d = if proj.is_inside { -d } else { d };
                Some(best.map_or(d, |b| b.min(d)))
            })
    }

    /// Whether a link has collision geometry.
    pub fn has_geometry(&self, link: usize) -> bool {
        self.parts.get(link).is_some_and(|p| !p.is_empty())
    }

    fn link_vs(
        &self,
        frames: &[Pose],
        link: usize,
        op: &Pose,
        os: &SharedShape,
    ) -> Option<Proximity> {
        let world = self.base * frames[link];
        let mut best: Option<Proximity> = None;
        for part in &self.parts[link] {
            let Some(c) = contact(&(world * part.local), &part.shape, op, os) else {
                continue;
            };
            if best.is_none_or(|b| c.dist < b.distance) {
                best = Some(Proximity::from_contact(link, &c));
            }
        }
        best
    }

    /// Closest approach of each link (with geometry, not exempt) to `obstacle`; `frames` from
    /// [`Chain::fk`] (root frame).
    pub fn link_distances(&self, frames: &[Pose], obstacle: &Obstacle) -> Vec<Option<Proximity>> {
        let (op, os) = obstacle.shape();
        (0..self.parts.len())
            .map(|l| {
                if self.exempt[l] {
                    None
                } else {
                    self.link_vs(frames, l, &op, &os)
                }
            })
            .collect()
    }

    /// The entries of [`Self::link_distances`] closer than `limit` (m), in
    /// link order, without the queries that cannot be: a link all of whose
    /// parts' bounding spheres are `limit` or more from the obstacle's is
    /// skipped (its signed distance, penetration included, is at least that
    /// far), which changes neither which links are returned nor their
    /// closest points.
    pub fn link_distances_below(
        &self,
        frames: &[Pose],
        obstacle: &Obstacle,
        limit: Real,
    ) -> Vec<Proximity> {
        let (op, os) = obstacle.shape();
        let obs = os.compute_local_bounding_sphere();
        let oc = op * Point3::from(from_parry_vec(obs.center));
        let near = |l: usize| {
            let w = self.base * frames[l];
            self.spheres[l]
                .iter()
                .any(|(c, r)| (w * c - oc).norm() - r - obs.radius < limit)
        };
        (0..self.parts.len())
            .filter(|&l| !self.exempt[l] && near(l))
            .filter_map(|l| self.link_vs(frames, l, &op, &os))
            .filter(|p| p.distance < limit)
            .collect()
    }

    /// Closest approach of one link to `obstacle` (`None` when the link has no
    /// geometry or is exempt); `frames` from [`Chain::fk`] (root frame).
    pub fn link_distance(
        &self,
        frames: &[Pose],
        link: usize,
        obstacle: &Obstacle,
    ) -> Option<Proximity> {
        if self.exempt[link] {
            return None;
        }
        let (op, os) = obstacle.shape();
        self.link_vs(frames, link, &op, &os)
    }

    /// Closest approach of the whole arm to `obstacle`.
    pub fn distance(&self, frames: &[Pose], obstacle: &Obstacle) -> Result<Proximity> {
        let (op, os) = obstacle.shape();
        let obs = os.compute_local_bounding_sphere();
        let oc = op * Point3::from(from_parry_vec(obs.center));
        // Parts by a lower bound on their signed distance (bounding spheres);
        // stop once the bound exceeds the best distance found.
        let mut cand: Vec<(Real, usize, usize, Pose)> = Vec::new();
        for (l, sph) in self.spheres.iter().enumerate() {
            if self.exempt[l] {
                continue;
            }
            let w = self.base * frames[l];
            for (i, (c, r)) in sph.iter().enumerate() {
                cand.push(((w * c - oc).norm() - r - obs.radius, l, i, w));
            }
        }
        cand.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut best: Option<Proximity> = None;
        for (lb, l, i, w) in cand {
            if best.is_some_and(|b| lb >= b.distance) {
                break;
            }
            let part = &self.parts[l][i];
            let Some(c) = contact(&(w * part.local), &part.shape, &op, &os) else {
                continue;
            };
            if best.is_none_or(|b| c.dist < b.distance) {
                best = Some(Proximity::from_contact(l, &c));
            }
        }
        best.ok_or_else(|| RobotError::Unsupported("no link has collision geometry".to_owned()))
    }

    /// Candidate part pairs of the checked self pairs with a lower bound on
    /// their signed distance below `limit`, sorted by that bound.
    fn self_candidates(
        &self,
        world: &[Pose],
        limit: Real,
    ) -> Vec<(Real, usize, usize, usize, usize)> {
        let mut cand = Vec::new();
        for &(a, b) in &self.self_pairs {
            for (ia, (ca, ra)) in self.spheres[a].iter().enumerate() {
                let ca = world[a] * ca;
                for (ib, (cb, rb)) in self.spheres[b].iter().enumerate() {
                    let lb = (ca - world[b] * cb).norm() - ra - rb;
                    if lb < limit {
                        cand.push((lb, a, ia, b, ib));
                    }
                }
            }
        }
        cand.sort_by(|x, y| x.0.total_cmp(&y.0));
        cand
    }

    fn part_pair(
        &self,
        world: &[Pose],
        a: usize,
        ia: usize,
        b: usize,
        ib: usize,
    ) -> Option<SelfProximity> {
        let (pa, pb) = (&self.parts[a][ia], &self.parts[b][ib]);
        let c = contact(
            &(world[a] * pa.local),
            &pa.shape,
            &(world[b] * pb.local),
            &pb.shape,
        )?;
        Some(SelfProximity::from_contact((a, b), &c))
    }

    fn pair_distance(&self, frames: &[Pose], a: usize, b: usize) -> Option<SelfProximity> {
        let (wa, wb) = (self.base * frames[a], self.base * frames[b]);
        let mut best: Option<SelfProximity> = None;
        for pa in &self.parts[a] {
            for pb in &self.parts[b] {
                let Some(c) = contact(&(wa * pa.local), &pa.shape, &(wb * pb.local), &pb.shape)
                else {
                    continue;
                };
                if best.is_none_or(|x| c.dist < x.distance) {
                    best = Some(SelfProximity::from_contact((a, b), &c));
                }
            }
        }
        best
    }

    /// Closest approach over the checked self-collision pairs (`None` if there are none).
    pub fn self_distance(&self, frames: &[Pose]) -> Option<SelfProximity> {
        let world: Vec<Pose> = frames.iter().map(|f| self.base * f).collect();
        let mut best: Option<SelfProximity> = None;
        for (lb, a, ia, b, ib) in self.self_candidates(&world, Real::INFINITY) {
            if best.is_some_and(|p| lb >= p.distance) {
                break;
            }
            if let Some(p) = self.part_pair(&world, a, ia, b, ib)
                && best.is_none_or(|x| p.distance < x.distance)
            {
                best = Some(p);
            }
        }
        best
    }

    /// Every checked link pair closer than `threshold` (its closest part pair).
    pub fn self_contacts(&self, frames: &[Pose], threshold: Real) -> Vec<SelfProximity> {
        let world: Vec<Pose> = frames.iter().map(|f| self.base * f).collect();
        let mut by_pair: std::collections::BTreeMap<(usize, usize), SelfProximity> =
            Default::default();
        for (_, a, ia, b, ib) in self.self_candidates(&world, threshold) {
            if let Some(p) = self.part_pair(&world, a, ia, b, ib)
                && p.distance < threshold
                && by_pair.get(&(a, b)).is_none_or(|x| p.distance < x.distance)
            {
                by_pair.insert((a, b), p);
            }
        }
        by_pair.into_values().collect()
    }

    /// d distance / d q of an obstacle proximity (first-order: the witness
    /// point moves with its link along the normal).
    pub fn distance_gradient(
        &self,
        chain: &Chain,
        frames: &[Pose],
        p: &Proximity,
    ) -> DVector<Real> {
        let inv = self.base.inverse();
        let j = chain.point_jacobian(frames, p.link, &(inv * p.point_on_link));
        let n = inv.rotation * p.normal;
        j.transpose() * n
    }

    /// d distance / d q of a self proximity.
    pub fn self_distance_gradient(
        &self,
        chain: &Chain,
        frames: &[Pose],
        p: &SelfProximity,
    ) -> DVector<Real> {
        let inv = self.base.inverse();
        let ja = chain.point_jacobian(frames, p.links.0, &(inv * p.points.0));
        let jb = chain.point_jacobian(frames, p.links.1, &(inv * p.points.1));
        let n = inv.rotation * p.normal;
        (ja - jb).transpose() * n
    }
}
