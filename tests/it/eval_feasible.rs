//! `vtla::eval::project_panda` / `PandaScorer::project`: raw samples of any
//! size (wild ones included) come back as motions that satisfy every
//! kinematic constraint of the task, checked here against Franka's published
//! joint limits written out by hand (not read from the URDF), and a feasible
//! motion comes back unchanged.

use proptest::prelude::*;
use vtla::eval::{PANDA_DT, PandaScorer};
use vtla::robot::PANDA_Q0;

/// Franka Emika Panda joint position limits (rad), from Franka's robot
/// datasheet (FCI "Limits for Panda").
const LOWER: [f64; 7] = [
    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
];
const UPPER: [f64; 7] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];

fn scorer() -> &'static PandaScorer {
    static S: std::sync::OnceLock<PandaScorer> = std::sync::OnceLock::new();
    S.get_or_init(|| PandaScorer::new().unwrap())
}

/// Every constraint, written out: start, `q_{t+1} = q_t + u_t dt` within
/// 1e-6, `|u| <= 1`, the limits.
fn assert_feasible(start: &[f64; 7], q: &[[f64; 7]], u: &[[f64; 7]]) {
    assert_eq!(q.len(), u.len() + 1);
    assert_eq!(&q[0], start);
    for (t, ut) in u.iter().enumerate() {
        for j in 0..7 {
            assert!(ut[j].abs() <= 1.0, "u_{t}[{j}] = {}", ut[j]);
            let e = q[t + 1][j] - q[t][j] - ut[j] * 0.05;
            assert!(e.abs() <= 1e-6, "step {t} joint {j}: {e}");
        }
    }
    for (t, qt) in q.iter().enumerate() {
        for j in 0..7 {
            assert!(
                (LOWER[j]..=UPPER[j]).contains(&qt[j]),
                "q_{t}[{j}] = {}",
                qt[j]
            );
        }
    }
}

/// A value of one joint: mostly near the arm's range, sometimes huge, or not
/// finite.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -4.0..4.0f64,
        1 => -1e12..1e12f64,
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ]
}

fn raw() -> impl Strategy<Value = Vec<[f64; 7]>> {
    prop::collection::vec(prop::array::uniform7(wild()), 0..=64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn projected_raw_samples_satisfy_every_constraint(raw in raw()) {
        let m = scorer().project(&PANDA_Q0, &raw);
        assert_eq!(m.q.len(), raw.len() + 1);
        assert_feasible(&PANDA_Q0, &m.q, &m.u);
        // The verdict agrees (nothing but a collision can fail).
        assert!(scorer()
            .motion_reasons(&PANDA_Q0, &m.q, &m.u, &[])
            .iter()
            .all(|r| matches!(r.key(), "collision" | "self_collision")));
    }

    /// A motion built from controls within the bound, integrated from the
    /// start and kept inside the limits, is left as it is.
    #[test]
    fn a_feasible_motion_is_unchanged(
        u in prop::collection::vec(prop::array::uniform7(-1.0..=1.0f64), 1..=64)
    ) {
        let mut q = vec![PANDA_Q0];
        let mut us = Vec::new();
        for ut in &u {
            let last = q[q.len() - 1];
            // Reverse a control that would leave the limits (0.05 rad from
            // any state inside: the range of each joint is wider than 0.1).
            let ut: [f64; 7] = std::array::from_fn(|j| {
                let n = last[j] + ut[j] * PANDA_DT;
                if (LOWER[j]..=UPPER[j]).contains(&n) { ut[j] } else { -ut[j] }
            });
            q.push(std::array::from_fn(|j| last[j] + ut[j] * PANDA_DT));
            us.push(ut);
        }
        assert_feasible(&PANDA_Q0, &q, &us);
        let m = scorer().project(&PANDA_Q0, &q[1..]);
        prop_assert_eq!(&m.q, &q);
        for (a, b) in m.u.iter().zip(&us) {
            for j in 0..7 {
                prop_assert!((a[j] - b[j]).abs() < 1e-12, "{} vs {}", a[j], b[j]);
            }
        }
    }
}
