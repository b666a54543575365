//! Geometric predicates of the reference pipeline (docs/reference.md section 2), each
//! with its gradient with respect to the positions it reads.
//!
//! A predicate holds when its value `h > 0`. Positions are world-frame metres.
//! - [`reach_ball`]: `r^2 - ||p - o||^2` (the paper's generic reach);
//! - [`PandaGoal`]: TeLoGraF's `ap_type 0`, the AND of a reach term
//!   `R = (a^2 - ||ee - (c + [0,0,0.1])||^2) / a` on the flange and a
//!   gripper-down term `V = u_z - 0.9` with `u` the unit vector from link8 to link7;
//! - [`panda_obstacle`]: TeLoGraF's `ap_type 1`, `(3 r^2 - ||ee - o||^2) / (sqrt(3) r)`,
//!   used as `G[0,64] !obstacle`;
//! - [`disc`]: AntMaze region `r^2 - ||xy - c||^2` (r = 1 m in the reference).

use nalgebra::{Vector2, Vector3};

/// `(h, dh/dp)` for `h = r^2 - ||p - o||^2`.
pub fn reach_ball(p: &Vector3<f64>, centre: &Vector3<f64>, radius: f64) -> (f64, Vector3<f64>) {
    let d = p - centre;
    (radius * radius - d.norm_squared(), -2.0 * d)
}

/// `(h, dh/dee)` for the Panda obstacle predicate
/// `h = (3 r^2 - ||ee - o||^2) / (sqrt(3) r)`, positive inside the ball of radius
/// `sqrt(3) r` around the sphere's centre (a margin of `(sqrt 3 - 1) r`).
pub fn panda_obstacle(
    ee: &Vector3<f64>,
    centre: &Vector3<f64>,
    radius: f64,
) -> (f64, Vector3<f64>) {
    let d = ee - centre;
    let scale = 1.0 / (3f64.sqrt() * radius);
    (
        (3.0 * radius * radius - d.norm_squared()) * scale,
        -2.0 * scale * d,
    )
}

/// `(h, dh/dxy)` for an AntMaze region: `r^2 - ||xy - c||^2`.
pub fn disc_with_gradient(xy: [f64; 2], centre: [f64; 2], radius: f64) -> (f64, [f64; 2]) {
    let d = Vector2::from(xy) - Vector2::from(centre);
    (radius * radius - d.norm_squared(), [-2.0 * d.x, -2.0 * d.y])
}

/// AntMaze region value `r^2 - ||xy - c||^2`.
pub fn disc(xy: [f64; 2], centre: [f64; 2], radius: f64) -> f64 {
    disc_with_gradient(xy, centre, radius).0
}

/// The Panda goal predicate of a target cube (TeLoGraF `ap_type 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PandaGoal {
    /// Cube centre `c`.
    pub centre: Vector3<f64>,
    /// Cube half-size `a` (also the reach radius).
    pub half_size: f64,
}

/// Value of one term of [`PandaGoal`] with gradients w.r.t. the flange (link8)
/// and link7 origins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalTerm {
    /// Term value (`> 0` holds).
    pub value: f64,
    /// Derivative with respect to the flange (link8) origin.
    pub d_flange: Vector3<f64>,
    /// Derivative with respect to the link7 origin.
    pub d_link7: Vector3<f64>,
}

impl PandaGoal {
    /// Height of the reach ball's centre above the cube centre (m).
    pub const HEIGHT_OFFSET: f64 = 0.1;
    /// Minimum `u_z` for "gripper down" (cos of about 26 degrees).
    pub const DOWN_THRESHOLD: f64 = 0.9;

    /// Reach term `R = (a^2 - ||flange - (c + [0,0,0.1])||^2) / a`.
    pub fn reach(&self, flange: &Vector3<f64>) -> GoalTerm {
        let goal = self.centre + Vector3::new(0.0, 0.0, Self::HEIGHT_OFFSET);
        let (h, g) = reach_ball(flange, &goal, self.half_size);
        GoalTerm {
            value: h / self.half_size,
            d_flange: g / self.half_size,
            d_link7: Vector3::zeros(),
        }
    }

    /// Gripper-down term `V = u_z - 0.9`, `u = (link7 - flange) / ||link7 - flange||`.
    /// Degenerate (coincident points) gives `-0.9` with zero gradient.
    pub fn down(flange: &Vector3<f64>, link7: &Vector3<f64>) -> GoalTerm {
        let d = link7 - flange;
        let n = d.norm();
        if n == 0.0 {
            return GoalTerm {
                value: -Self::DOWN_THRESHOLD,
                d_flange: Vector3::zeros(),
                d_link7: Vector3::zeros(),
            };
        }
        let u = d / n;
        // d u_z / d link7 = (e_z - u_z u) / n.
        let g = (Vector3::z() - u.z * u) / n;
        GoalTerm {
            value: u.z - Self::DOWN_THRESHOLD,
            d_flange: -g,
            d_link7: g,
        }
    }

    /// Exact value `min(R, V)`.
    pub fn value(&self, flange: &Vector3<f64>, link7: &Vector3<f64>) -> f64 {
        self.reach(flange)
            .value
            .min(Self::down(flange, link7).value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd3(f: impl Fn(&Vector3<f64>) -> f64, p: Vector3<f64>) -> Vector3<f64> {
        let h = 1e-6;
        Vector3::from_fn(|i, _| {
            let mut a = p;
            let mut b = p;
            a[i] += h;
            b[i] -= h;
            (f(&a) - f(&b)) / (2.0 * h)
        })
    }

    #[test]
    fn reach_ball_closed_form_and_gradient() {
        let o = Vector3::new(0.5, 0.0, 0.7);
        let p = Vector3::new(0.53, 0.04, 0.7);
        let (h, g) = reach_ball(&p, &o, 0.1);
        // 0.01 - (0.03^2 + 0.04^2) = 0.01 - 0.0025
        assert!((h - 0.0075).abs() < 1e-15);
        assert!((g - fd3(|q| reach_ball(q, &o, 0.1).0, p)).norm() < 1e-8);
    }

    #[test]
    fn panda_goal_terms() {
        let goal = PandaGoal {
            centre: Vector3::new(0.4, 0.1, 0.66),
            half_size: 0.04,
        };
        // Flange exactly 0.1 above the centre and link7 straight above: R = a, V = 0.1.
        let flange = Vector3::new(0.4, 0.1, 0.76);
        let link7 = flange + Vector3::new(0.0, 0.0, 0.107);
        assert!((goal.reach(&flange).value - 0.04).abs() < 1e-12);
        assert!((PandaGoal::down(&flange, &link7).value - 0.1).abs() < 1e-12);
        assert!((goal.value(&flange, &link7) - 0.04).abs() < 1e-12);
        // Tilted 45 degrees: u_z = cos 45 = 0.7071 < 0.9.
        let tilted = flange + Vector3::new(0.1, 0.0, 0.1);
        assert!((PandaGoal::down(&flange, &tilted).value - (0.5f64.sqrt() - 0.9)).abs() < 1e-12);
        let f7 = Vector3::new(0.43, 0.08, 0.81);
        let f8 = Vector3::new(0.41, 0.12, 0.75);
        let t = PandaGoal::down(&f8, &f7);
        assert!((t.d_link7 - fd3(|q| PandaGoal::down(&f8, q).value, f7)).norm() < 1e-7);
        assert!((t.d_flange - fd3(|q| PandaGoal::down(q, &f7).value, f8)).norm() < 1e-7);
        let r = goal.reach(&f8);
        assert!((r.d_flange - fd3(|q| goal.reach(q).value, f8)).norm() < 1e-7);
    }

    #[test]
    fn obstacle_margin_is_sqrt3_radius() {
        let o = Vector3::new(0.3, -0.2, 0.9);
        let r = 0.07;
        let on_margin = o + Vector3::new(3f64.sqrt() * r, 0.0, 0.0);
        assert!(panda_obstacle(&on_margin, &o, r).0.abs() < 1e-12);
        // At the centre: 3 r^2 / (sqrt3 r) = sqrt3 r.
        assert!((panda_obstacle(&o, &o, r).0 - 3f64.sqrt() * r).abs() < 1e-12);
        let p = Vector3::new(0.35, -0.1, 0.8);
        let g = panda_obstacle(&p, &o, r).1;
        assert!((g - fd3(|q| panda_obstacle(q, &o, r).0, p)).norm() < 1e-7);
    }

    #[test]
    fn disc_value_and_gradient() {
        let (h, g) = disc_with_gradient([2.0, 3.5], [2.0, 3.0], 1.0);
        assert!((h - 0.75).abs() < 1e-15);
        assert_eq!(g, [0.0, -1.0]);
        assert!((disc([4.0, 3.0], [2.0, 3.0], 1.0) + 3.0).abs() < 1e-15);
    }
}
