//! [`PandaScorer`]: exact robustness of a Panda joint trajectory against a
//! task, from forward kinematics and the reference predicates (REFERENCE
//! section 2): goal `ap_type 0` = [`PandaGoal`] on the flange (link8) and the
//! link8 -> link7 axis, obstacle `ap_type 1` = [`panda_obstacle`] on the
//! flange. The predicates come from the task's [`ApTable`] (name -> kind and
//! object), so the scorer needs nothing but what an episode stores.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use crate::robot::{Chain, Pose, Robot, RobotError, panda_base};
use crate::stl::predicate::{PandaGoal, panda_obstacle};
use crate::stl::{ApTable, ApType, Formula, Monitor};

/// FK + predicates + exact STL robustness for the Panda.
#[derive(Debug)]
pub struct PandaScorer {
    chain: Chain,
    base: Pose,
    link7: usize,
    link8: usize,
}

impl PandaScorer {
    /// The scorer of the embedded Panda URDF.
    pub fn new() -> Result<PandaScorer, RobotError> {
        let robot = Robot::panda()?;
        let chain = robot.panda_arm_chain()?;
        Ok(PandaScorer {
            link7: chain.link_index("panda_link7")?,
            link8: chain.link_index("panda_link8")?,
            base: panda_base(),
            chain,
        })
    }

    /// Per-step predicate values `h(q_t)` of every predicate in `aps`.
    /// A predicate without an object (or a configuration FK rejects) reads
    /// `-inf` at that step.
    pub fn signals(&self, aps: &ApTable, q: &[[f64; 7]]) -> BTreeMap<String, Vec<f64>> {
        let mut frames = vec![Pose::identity(); self.chain.num_links()];
        let mut cols: BTreeMap<String, Vec<f64>> = aps
            .keys()
            .map(|k| (k.clone(), Vec::with_capacity(q.len())))
            .collect();
        for qt in q {
            let ok = self.chain.fk_into(qt, &mut frames).is_ok();
            let flange = (self.base * frames[self.link8]).translation.vector;
            let link7 = (self.base * frames[self.link7]).translation.vector;
            for (name, ap) in aps {
                let h = match (&ap.object, ok) {
                    (Some(o), true) => {
                        let c = Vector3::from(o.centre);
                        match ap.ap_type {
                            ApType::Obstacle => panda_obstacle(&flange, &c, o.size).0,
                            ApType::Reach => PandaGoal {
                                centre: c,
                                half_size: o.size,
                            }
                            .value(&flange, &link7),
                        }
                    }
                    _ => f64::NEG_INFINITY,
                };
                if let Some(col) = cols.get_mut(name) {
                    col.push(h);
                }
            }
        }
        cols
    }

    /// Exact robustness at t = 0 of `formula` on the states `q` (success is
    /// `> 0`); `-inf` when the formula names a predicate `aps` lacks.
    pub fn robustness(&self, formula: &Formula, aps: &ApTable, q: &[[f64; 7]]) -> f64 {
        let monitor = Monitor::<f64>::new(formula);
        match monitor.trace_from_columns(&self.signals(aps, q)) {
            Ok(trace) => monitor.robustness(&trace),
            Err(_) => f64::NEG_INFINITY,
        }
    }
}

/// Radius (m) of an AntMaze region disc (REFERENCE section 2).
pub const ANTMAZE_REGION_RADIUS: f64 = 1.0;

/// Exact robustness at t = 0 of an AntMaze `formula` on the torso path `xy`:
/// every predicate of `aps` with an object is the disc
/// `1 - ||xy - c||^2` around the object's centre (`-inf` for a predicate
/// without an object or missing from `aps`).
pub fn antmaze_robustness(formula: &Formula, aps: &ApTable, xy: &[[f64; 2]]) -> f64 {
    let cols: BTreeMap<String, Vec<f64>> = aps
        .iter()
        .map(|(name, ap)| {
            let col = match &ap.object {
                Some(o) => xy
                    .iter()
                    .map(|&p| {
                        crate::stl::predicate::disc(
                            p,
                            [o.centre[0], o.centre[1]],
                            ANTMAZE_REGION_RADIUS,
                        )
                    })
                    .collect(),
                None => vec![f64::NEG_INFINITY; xy.len()],
            };
            (name.clone(), col)
        })
        .collect();
    let monitor = Monitor::<f64>::new(formula);
    match monitor.trace_from_columns(&cols) {
        Ok(trace) => monitor.robustness(&trace),
        Err(_) => f64::NEG_INFINITY,
    }
}
