//! [`antmaze_robustness`]: exact robustness of an AntMaze torso path, the one
//! scorer of the generator's calibration (`vtla_datagen::antmaze::calibrate`)
//! and of evaluation.
//!
//! The scored trace is the torso xy at steps `0..512` (the episode's `xy`
//! array; step `t` is the observation before action `t`). Every predicate of
//! the task's [`ApTable`] with an object is the region disc
//! `h = 1 - ||xy - c||^2` ([`ANTMAZE_REGION_RADIUS`] = 1 m, docs/reference.md
//! section 2) around the object's centre.
//!
//! ```
//! use vtla::eval::antmaze_robustness;
//! use vtla::scene::{ObjectRole, SceneObject, Shape};
//! use vtla::stl::{ApInfo, ApTable, ApType, Formula};
//! let goal = SceneObject { id: 0, role: ObjectRole::Target, shape: Shape::Disc,
//!                          centre: [2.0, 0.0, 0.0], size: 1.0 };
//! let aps = ApTable::from([("O0".to_owned(), ApInfo { ap_type: ApType::Reach, object: Some(goal) })]);
//! // Walking from x = 0 to x = 2: at the centre h = 1.
//! let xy: Vec<[f64; 2]> = (0..=20).map(|t| [0.1 * t as f64, 0.0]).collect();
//! let rho = antmaze_robustness(&Formula::eventually(0, 20, Formula::pred("O0")), &aps, &xy);
//! assert!((rho - 1.0).abs() < 1e-12);
//! ```

use std::collections::BTreeMap;

use crate::stl::predicate::disc;
use crate::stl::{ApTable, Formula, Monitor};

/// Radius (m) of an AntMaze region disc (docs/reference.md section 2).
pub const ANTMAZE_REGION_RADIUS: f64 = 1.0;

/// Per-step predicate values of every predicate in `aps` on the torso path
/// `xy`: the disc `1 - ||xy - c||^2` around its object's centre, `-inf` for a
/// predicate without an object.
pub fn antmaze_signals(aps: &ApTable, xy: &[[f64; 2]]) -> BTreeMap<String, Vec<f64>> {
    aps.iter()
        .map(|(name, ap)| {
            let col = match &ap.object {
                Some(o) => xy
                    .iter()
                    .map(|&p| disc(p, [o.centre[0], o.centre[1]], ANTMAZE_REGION_RADIUS))
                    .collect(),
                None => vec![f64::NEG_INFINITY; xy.len()],
            };
            (name.clone(), col)
        })
        .collect()
}

/// Exact robustness at t = 0 of an AntMaze `formula` on the torso path `xy`
/// ([`antmaze_signals`]; success is `> 0`); `-inf` when the formula names a
/// predicate `aps` lacks.
pub fn antmaze_robustness(formula: &Formula, aps: &ApTable, xy: &[[f64; 2]]) -> f64 {
    let monitor = Monitor::<f64>::new(formula);
    match monitor.trace_from_columns(&antmaze_signals(aps, xy)) {
        Ok(trace) => monitor.robustness(&trace),
        Err(_) => f64::NEG_INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{ObjectRole, SceneObject, Shape};
    use crate::stl::{ApInfo, ApType};

    fn region(id: u32, x: f64, y: f64) -> (String, ApInfo) {
        (
            format!("O{id}"),
            ApInfo {
                ap_type: ApType::Reach,
                object: Some(SceneObject {
                    id,
                    role: ObjectRole::Target,
                    shape: Shape::Disc,
                    centre: [x, y, 0.0],
                    size: ANTMAZE_REGION_RADIUS,
                }),
            },
        )
    }

    /// x_t = -5 + 0.02 t on y = 0.5: the disc at the origin reads
    /// `1 - x^2 - 0.25`, largest (0.75) at t = 250.
    #[test]
    fn reach_and_avoid_have_closed_forms() {
        let xy: Vec<[f64; 2]> = (0..512).map(|t| [-5.0 + 0.02 * t as f64, 0.5]).collect();
        let aps: ApTable = [region(0, 0.0, 0.0), region(1, 4.0, 3.0)].into();
        let reach = Formula::eventually(0, 511, Formula::pred("O0"));
        assert!((antmaze_robustness(&reach, &aps, &xy) - 0.75).abs() < 1e-12);
        // Before t = 100 (x <= -3) the best is 1 - 9 - 0.25.
        let early = Formula::eventually(0, 100, Formula::pred("O0"));
        assert!((antmaze_robustness(&early, &aps, &xy) + 8.25).abs() < 1e-12);
        // O1 at (4, 3): nearest at x = 4 (t = 450), distance^2 = 6.25, so
        // G !O1 = -(1 - 6.25) = 5.25.
        let avoid = Formula::always(0, 511, Formula::not(Formula::pred("O1")));
        assert!((antmaze_robustness(&avoid, &aps, &xy) - 5.25).abs() < 1e-12);
        let missing = Formula::eventually(0, 511, Formula::pred("O7"));
        assert_eq!(antmaze_robustness(&missing, &aps, &xy), f64::NEG_INFINITY);
    }
}
