//! STL engine against an independent, naive evaluator written straight from the
//! paper's definitions (O(T * window) loops), plus parser, JSON and graph checks.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vtla::scene::{ObjectRole, SceneObject, Shape};
use vtla::stl::{
    ApInfo, ApTable, ApType, Formula, Monitor, NodeType, SmoothMonitor, SmoothWorkspace, TaskGraph,
    Trace, add_redundant_branches,
};

/// The paper's robustness, evaluated literally.
fn naive(f: &Formula, sig: &BTreeMap<String, Vec<f64>>, t: usize, n: usize) -> f64 {
    let window = |a: u32, b: u32| -> Vec<usize> {
        let lo = t + a as usize;
        let hi = (t + b as usize).min(n - 1);
        if lo > n - 1 {
            vec![]
        } else {
            (lo..=hi).collect()
        }
    };
    match f {
        Formula::True => f64::INFINITY,
        Formula::False => f64::NEG_INFINITY,
        Formula::Pred { name } => sig[name][t],
        Formula::Not { arg } => -naive(arg, sig, t, n),
        Formula::And { args } => args
            .iter()
            .map(|a| naive(a, sig, t, n))
            .fold(f64::INFINITY, f64::min),
        Formula::Or { args } => args
            .iter()
            .map(|a| naive(a, sig, t, n))
            .fold(f64::NEG_INFINITY, f64::max),
        Formula::Eventually { interval, arg } => window(interval.a(), interval.b())
            .into_iter()
            .map(|s| naive(arg, sig, s, n))
            .fold(f64::NEG_INFINITY, f64::max),
        Formula::Always { interval, arg } => window(interval.a(), interval.b())
            .into_iter()
            .map(|s| naive(arg, sig, s, n))
            .fold(f64::INFINITY, f64::min),
        Formula::Until {
            interval,
            left,
            right,
        } => window(interval.a(), interval.b())
            .into_iter()
            .map(|tp| {
                let lmin = (t..=tp)
                    .map(|s| naive(left, sig, s, n))
                    .fold(f64::INFINITY, f64::min);
                naive(right, sig, tp, n).min(lmin)
            })
            .fold(f64::NEG_INFINITY, f64::max),
    }
}

const NAMES: [&str; 4] = ["a", "b", "c", "d"];

fn arb_formula() -> impl Strategy<Value = Formula> {
    let leaf = prop_oneof![
        8 => (0..NAMES.len()).prop_map(|i| Formula::pred(NAMES[i])),
        1 => Just(Formula::True),
        1 => Just(Formula::False),
    ];
    leaf.prop_recursive(4, 24, 3, |inner| {
        let iv = (0u32..12, 0u32..12).prop_map(|(a, w)| (a, a + w));
        prop_oneof![
            inner.clone().prop_map(Formula::not),
            prop::collection::vec(inner.clone(), 2..4).prop_map(|args| Formula::And { args }),
            prop::collection::vec(inner.clone(), 2..4).prop_map(|args| Formula::Or { args }),
            (iv.clone(), inner.clone()).prop_map(|((a, b), f)| Formula::eventually(a, b, f)),
            (iv.clone(), inner.clone()).prop_map(|((a, b), f)| Formula::always(a, b, f)),
            (iv, inner.clone(), inner).prop_map(|((a, b), l, r)| Formula::until(a, b, l, r)),
        ]
    })
}

fn random_signals(rng: &mut ChaCha8Rng, n: usize) -> BTreeMap<String, Vec<f64>> {
    NAMES
        .iter()
        .map(|name| {
            // Coarse values make ties (and so deque edge cases) frequent.
            let col = (0..n)
                .map(|_| f64::from(rng.random_range(-4i32..=4)) * 0.5)
                .collect();
            (name.to_string(), col)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn text_round_trip(f in arb_formula()) {
        let text = f.to_string();
        let back: Formula = text.parse().map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(&back, &f, "text: {}", text);
    }

    #[test]
    fn json_round_trip(f in arb_formula()) {
        prop_assert_eq!(Formula::from_json(&f.to_json()).unwrap(), f);
    }

    #[test]
    fn exact_matches_definition(f in arb_formula(), seed in any::<u64>(), n in 1usize..30) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sig = random_signals(&mut rng, n);
        let expect: Vec<f64> = (0..n).map(|t| naive(&f, &sig, t, n)).collect();
        let m64 = Monitor::<f64>::new(&f);
        let tr = m64.trace_from_columns(&sig).unwrap();
        prop_assert_eq!(m64.robustness_trace(&tr), expect.clone(), "{}", f);
        // The t = 0 path evaluates only the steps it needs; same value.
        prop_assert_eq!(m64.robustness(&tr), expect[0], "{}", f);
        prop_assert_eq!(m64.robustness_batch(std::slice::from_ref(&tr)), vec![expect[0]]);
        let sig32: BTreeMap<String, Vec<f32>> =
            sig.iter().map(|(k, v)| (k.clone(), v.iter().map(|&x| x as f32).collect())).collect();
        let m32 = Monitor::<f32>::new(&f);
        let got32 = m32.robustness_trace(&m32.trace_from_columns(&sig32).unwrap());
        let expect32: Vec<f32> = expect.iter().map(|&x| x as f32).collect();
        prop_assert_eq!(got32, expect32);
    }

    /// `requires("a")` and `requires_one_of(["a", "b"])` are proofs: with
    /// those predicates false (`<= 0`) at every step, the definition gives
    /// no positive robustness at `t = 0`, whatever the other signals
    /// (several random ones per formula).
    #[test]
    fn requires_is_sound(f in arb_formula(), seed in any::<u64>(), n in 1usize..16) {
        for set in [&["a"][..], &["a", "b"][..]] {
            if !f.requires_one_of(set) {
                continue;
            }
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..16 {
                let mut sig = random_signals(&mut rng, n);
                for name in set {
                    // False: any value <= 0, the boundary 0 included.
                    let v = (0..n).map(|_| f64::from(rng.random_range(-2i32..=0)) * 0.5).collect();
                    sig.insert(name.to_string(), v);
                }
                prop_assert!(naive(&f, &sig, 0, n) <= 0.0, "{} satisfied without {:?}", f, set);
            }
        }
    }

    #[test]
    fn smooth_tends_to_exact(f in arb_formula(), seed in any::<u64>(), n in 1usize..20) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sig: BTreeMap<String, Vec<f64>> = NAMES.iter()
            .map(|k| (k.to_string(), (0..n).map(|_| rng.random_range(-2.0..2.0)).collect()))
            .collect();
        let exact = naive(&f, &sig, 0, n);
        let sm = SmoothMonitor::<f64>::new(&f, 1e6);
        let tr = sm.trace_from_columns(&sig).unwrap();
        let smooth = sm.robustness(&mut SmoothWorkspace::default(), &tr);
        if exact.is_finite() {
            // Each smooth max/min is within ln(#terms)/tau of the exact one.
            prop_assert!((smooth - exact).abs() < 1e-3, "{} smooth {} exact {}", f, smooth, exact);
        } else {
            prop_assert_eq!(smooth, exact);
        }
        let all = sm.robustness_trace(&tr);
        prop_assert_eq!(all[0], smooth);
    }

    #[test]
    fn smooth_gradient_matches_finite_differences(f in arb_formula(), seed in any::<u64>(), n in 2usize..16) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sig: BTreeMap<String, Vec<f64>> = NAMES.iter()
            .map(|k| (k.to_string(), (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()))
            .collect();
        let tau = 3.0;
        let sm = SmoothMonitor::<f64>::new(&f, tau);
        let tr = sm.trace_from_columns(&sig).unwrap();
        let mut ws = SmoothWorkspace::default();
        let mut grad = Trace::zeros(sm.predicates().len(), n);
        let rho = sm.gradient(&mut ws, &tr, &mut grad);
        prop_assume!(rho.is_finite());
        let h = 1e-6;
        for i in 0..tr.values().len() {
            let mut plus = tr.clone();
            plus.values_mut()[i] += h;
            let mut minus = tr.clone();
            minus.values_mut()[i] -= h;
            let fd = (sm.robustness(&mut ws, &plus) - sm.robustness(&mut ws, &minus)) / (2.0 * h);
            prop_assert!((fd - grad.values()[i]).abs() < 1e-5 * (1.0 + fd.abs()),
                "{}: value {} fd {} analytic {}", f, i, fd, grad.values()[i]);
        }
    }

    #[test]
    fn redundant_branches_keep_robustness(f in arb_formula(), seed in any::<u64>(), k in 1usize..5) {
        let wrapped = Formula::and(vec![f, Formula::eventually(0, 3, Formula::pred("a"))]);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let redundant = add_redundant_branches(&wrapped, k, &mut rng).unwrap();
        prop_assert_eq!(redundant.size() > wrapped.size(), true);
        let sig = random_signals(&mut rng, 12);
        let (m1, m2) = (Monitor::<f64>::new(&wrapped), Monitor::<f64>::new(&redundant));
        prop_assert_eq!(
            m1.robustness_trace(&m1.trace_from_columns(&sig).unwrap()),
            m2.robustness_trace(&m2.trace_from_columns(&sig).unwrap())
        );
    }
}

#[test]
fn paper_examples_parse() {
    let f: Formula = "(F[0,50] inA & G[0,63] outO)".parse().unwrap();
    assert_eq!(
        f,
        Formula::and(vec![
            Formula::eventually(0, 50, Formula::pred("inA")),
            Formula::always(0, 63, Formula::pred("outO")),
        ])
    );
    let g: Formula = "(!inB U[5,40] (inA | inC))".parse().unwrap();
    assert_eq!(
        g,
        Formula::until(
            5,
            40,
            Formula::not(Formula::pred("inB")),
            Formula::or(vec![Formula::pred("inA"), Formula::pred("inC")])
        )
    );
    // Precedence: unary > U > & > |.
    let h: Formula = "!a U[0,2] b & c | F[1,2] d".parse().unwrap();
    assert_eq!(
        h,
        Formula::or(vec![
            Formula::and(vec![
                Formula::until(0, 2, Formula::not(Formula::pred("a")), Formula::pred("b")),
                Formula::pred("c"),
            ]),
            Formula::eventually(1, 2, Formula::pred("d")),
        ])
    );
    // Multi-line input is fine.
    let m: Formula = "F[0,5] a\n  & G[0,3]\n  !b".parse().unwrap();
    assert_eq!(m.to_string(), "F[0,5] a & G[0,3] !b");
}

#[test]
fn parse_errors_point_at_the_spot() {
    let e = "F[0,5 inA".parse::<Formula>().unwrap_err();
    assert_eq!((e.line, e.column), (1, 7));
    assert_eq!(e.found, "`inA`");
    assert!(
        e.expected.contains("`,`") || e.expected.contains("`]`"),
        "{}",
        e.expected
    );
    assert_eq!(
        e.to_string(),
        format!(
            "expected {}, found `inA` at line 1, column 7\n  F[0,5 inA\n        ^",
            e.expected
        )
    );

    let e = "a &\n  (b | )".parse::<Formula>().unwrap_err();
    assert_eq!((e.line, e.column), (2, 8));
    assert_eq!(e.found, "`)`");
    assert_eq!(e.line_text, "  (b | )");

    let e = "F[5,2] a".parse::<Formula>().unwrap_err();
    assert_eq!((e.line, e.column), (1, 3));
    assert!(e.expected.contains("a <= b"));

    let e = "a U[0,1] b U[0,1] c".parse::<Formula>().unwrap_err();
    assert!(e.expected.contains("parentheses"), "{e}");
    assert_eq!(e.column, 12);

    let e = "a # b".parse::<Formula>().unwrap_err();
    assert_eq!((e.column, e.found.as_str()), (3, "`#`"));
    let e = "".parse::<Formula>().unwrap_err();
    assert_eq!(e.found, "end of input");
    let e = "F[0,99999999999] a".parse::<Formula>().unwrap_err();
    assert_eq!(e.column, 5);
    let deep = "(".repeat(10_000) + "a" + &")".repeat(10_000);
    assert!(deep.parse::<Formula>().is_err());
    let bangs = "!".repeat(10_000) + "a";
    assert!(bangs.parse::<Formula>().is_err());
}

#[test]
fn json_form_is_documented_shape() {
    let text = r#"{"op": "and", "args": [
        {"op": "F", "interval": [0, 50], "arg": {"op": "pred", "name": "inA"}},
        {"op": "U", "interval": [5, 40],
         "left": {"op": "not", "arg": {"op": "pred", "name": "inB"}},
         "right": {"op": "true"}}]}"#;
    let f = Formula::from_json(text).unwrap();
    assert_eq!(f.to_string(), "F[0,50] inA & !inB U[5,40] true");
    assert!(Formula::from_json(r#"{"op":"F","interval":[3,1],"arg":{"op":"true"}}"#).is_err());
    assert!(Formula::from_json(r#"{"op":"and","args":[{"op":"true"}]}"#).is_err());
    assert!(Formula::from_json(r#"{"op":"pred","name":"F"}"#).is_err());
    assert!(Formula::from_json(r#"{"op":"pred","name":"9x"}"#).is_err());
}

#[test]
fn regress_until_window_past_end() {
    // T = 4; U[2,10]: window [t+2, 3] clipped; empty from t = 2 on.
    let f: Formula = "a U[2,10] b".parse().unwrap();
    let sig = BTreeMap::from([
        ("a".to_string(), vec![5.0, 4.0, 3.0, 2.0]),
        ("b".to_string(), vec![-1.0, -1.0, 1.0, 7.0]),
    ]);
    let m = Monitor::<f64>::new(&f);
    let r = m.robustness_trace(&m.trace_from_columns(&sig).unwrap());
    // t=0: max(min(b2=1, a0..a2 min=3), min(b3=7, a0..a3 min=2)) = 2 (inclusive of t').
    // t=1: window [3,3]: min(7, min(a1..a3) = 2) = 2.
    assert_eq!(r, vec![2.0, 2.0, f64::NEG_INFINITY, f64::NEG_INFINITY]);
    let g: Formula = "G[2,10] a".parse().unwrap();
    let mg = Monitor::<f64>::new(&g);
    let rg = mg.robustness_trace(&mg.trace_from_columns(&sig).unwrap());
    assert_eq!(rg, vec![2.0, 2.0, f64::INFINITY, f64::INFINITY]);
}

#[test]
fn batch_equals_single_and_errors_are_clear() {
    let f: Formula = "F[0,10] (a & !b) & G[0,20] c".parse().unwrap();
    let m = Monitor::<f64>::new(&f);
    assert_eq!(m.predicates(), ["a", "b", "c"]);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let traces: Vec<Trace<f64>> = (0..64)
        .map(|_| m.trace_from_columns(&random_signals(&mut rng, 30)).unwrap())
        .collect();
    let batch = m.robustness_batch(&traces);
    let single: Vec<f64> = traces.iter().map(|t| m.robustness(t)).collect();
    assert_eq!(batch, single);
    let all = m.robustness_trace_batch(&traces);
    assert!(all.iter().zip(&single).all(|(a, s)| a[0] == *s));

    let missing = BTreeMap::from([("a".to_string(), vec![1.0])]);
    let e = m.trace_from_columns(&missing).unwrap_err().to_string();
    assert!(e.contains("`b`") && e.contains("they have: a"), "{e}");
    let uneven = BTreeMap::from([
        ("a".to_string(), vec![1.0, 2.0]),
        ("b".to_string(), vec![1.0]),
        ("c".to_string(), vec![1.0, 2.0]),
    ]);
    assert!(
        m.trace_from_columns(&uneven)
            .unwrap_err()
            .to_string()
            .contains("same length")
    );
}

fn obj(id: u32, role: ObjectRole, shape: Shape, centre: [f64; 3], size: f64) -> SceneObject {
    SceneObject {
        id,
        role,
        shape,
        centre,
        size,
    }
}

fn panda_aps() -> ApTable {
    ApTable::from([
        (
            "goal_O0".to_string(),
            ApInfo {
                ap_type: ApType::Reach,
                object: Some(obj(
                    0,
                    ObjectRole::Target,
                    Shape::Cube,
                    [0.4, 0.1, 0.66],
                    0.04,
                )),
            },
        ),
        (
            "goal_O2".to_string(),
            ApInfo {
                ap_type: ApType::Reach,
                object: Some(obj(
                    2,
                    ObjectRole::Target,
                    Shape::Cube,
                    [0.5, -0.2, 0.65],
                    0.03,
                )),
            },
        ),
        (
            "obs_O1".to_string(),
            ApInfo {
                ap_type: ApType::Obstacle,
                object: Some(obj(
                    1,
                    ObjectRole::Obstacle,
                    Shape::Sphere,
                    [0.3, 0.0, 0.9],
                    0.07,
                )),
            },
        ),
    ])
}

#[test]
fn task_graph_bfs_edges_and_features() {
    let f: Formula = "(!goal_O2 U[0,64] goal_O0) & G[0,64] !obs_O1"
        .parse()
        .unwrap();
    let g = TaskGraph::new(&f, &panda_aps()).unwrap();
    // BFS: 0 and, 1 U, 2 G, 3 not(goal_O2), 4 goal_O0, 5 not(obs), 6 goal_O2, 7 obs_O1.
    let kinds: Vec<NodeType> = g.nodes.iter().map(|n| n.kind).collect();
    use NodeType::*;
    assert_eq!(kinds, [And, Until, Always, Not, Pred, Not, Pred, Pred]);
    assert_eq!(
        g.edges(),
        [[1, 0], [2, 0], [3, 1], [4, 1], [5, 2], [6, 3], [7, 5]]
    );
    let feats = g.features();
    assert_eq!(feats[0], [2.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]);
    assert_eq!(feats[1], [6.0, 0.0, 64.0, -1.0, -1.0, -1.0, -1.0]);
    assert_eq!(feats[3], [1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 1.0]); // Until's left
    assert_eq!(feats[4], [0.0, -1.0, -1.0, 0.0, 0.0, 0.0, -1.0]);
    assert_eq!(feats[6], [0.0, -1.0, -1.0, 0.0, 2.0, 0.0, -1.0]); // under the left branch, not itself left
    assert_eq!(feats[7], [0.0, -1.0, -1.0, 1.0, 1.0, 1.0, -1.0]);
    let oracle = g.oracle_features();
    assert_eq!(oracle[7], [0.0, -1.0, -1.0, 0.3, 0.0, 0.9, 0.07, -1.0]);
    assert_eq!(oracle[0], [2.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
    assert_eq!(g.object_nodes(), [(4, 0), (6, 2), (7, 1)]);

    let swapped = g.swap_object_ids(0, 2);
    assert_eq!(swapped.object_nodes(), [(4, 2), (6, 0), (7, 1)]);
    // Geometry untouched: node 4 still carries O0's cube.
    assert_eq!(swapped.oracle_features()[4], g.oracle_features()[4]);
    assert_eq!(swapped.features()[4][4], 2.0);

    let e = TaskGraph::new(&"F[0,3] nope".parse().unwrap(), &panda_aps()).unwrap_err();
    assert!(e.to_string().contains("`nope`"));
}

#[test]
fn redundant_branches_need_a_site() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let f: Formula = "F[0,3] a".parse().unwrap();
    assert!(add_redundant_branches(&f, 2, &mut rng).is_err());
    let g: Formula = "F[0,3] a | G[1,2] b".parse().unwrap();
    let r = add_redundant_branches(&g, 3, &mut rng).unwrap();
    let Formula::Or { args } = &r else {
        panic!("root stays an or")
    };
    assert_eq!(args.len(), 5);
    assert!(args[2..].iter().all(|a| a == &args[0] || a == &args[1]));
}

/// The documented examples of `Formula::requires`, decided by the definition:
/// over a 6-step trace with `a` false throughout, no Boolean signal `b`
/// satisfies a formula that requires `a`, and some `b` satisfies each of the
/// others, except `G[1,5] a`, which the sound-but-incomplete rule does not
/// count (on a 6-step trace it does need `a`).
#[test]
fn requires_decides_the_documented_examples() {
    let n = 6;
    let satisfiable_without_a = |f: &Formula| {
        (0..1u32 << n).any(|bits| {
            let b = (0..n)
                .map(|t| if bits >> t & 1 == 1 { 1.0 } else { -1.0 })
                .collect();
            let sig = BTreeMap::from([("a".to_owned(), vec![-1.0; n]), ("b".to_owned(), b)]);
            naive(f, &sig, 0, n) > 0.0
        })
    };
    for (text, requires) in [
        ("F[0,5] a", true),
        ("G[0,5] a", true),
        ("a U[0,5] b", true),
        ("(F[0,5] a | F[0,5] b) & F[0,5] a", true),
        ("F[0,3] G[0,2] a & G[0,5] !b", true),
        ("F[0,5] a | F[0,5] b", false),
        ("!a U[0,5] b", false),
        ("G[1,5] a", false),
        ("!a", false),
        ("G[0,5] !a & F[0,5] b", false),
    ] {
        let f: Formula = text.parse().unwrap();
        assert_eq!(f.requires("a"), requires, "{text}");
        let incomplete = text == "G[1,5] a";
        assert_eq!(
            satisfiable_without_a(&f),
            !requires && !incomplete,
            "{text}"
        );
    }
}

/// `requires_one_of` sets several predicates false at once: `(F a | F b) & F c`
/// needs one of `a, b` (no Boolean `c` satisfies it without both, over a
/// 6-step trace) but neither alone (a `b` or an `a` trace does).
#[test]
fn requires_one_of_sets_the_predicates_false_together() {
    let f: Formula = "(F[0,5] a | F[0,5] b) & F[0,5] c".parse().unwrap();
    assert!(f.requires_one_of(&["a", "b"]));
    assert!(!f.requires("a") && !f.requires("b"));
    assert!(f.requires("c"));
    let n = 6;
    let sat = |a: f64, b: f64| {
        (0..1u32 << n).any(|bits| {
            let c = (0..n)
                .map(|t| if bits >> t & 1 == 1 { 1.0 } else { -1.0 })
                .collect();
            let sig = BTreeMap::from([
                ("a".to_owned(), vec![a; n]),
                ("b".to_owned(), vec![b; n]),
                ("c".to_owned(), c),
            ]);
            naive(&f, &sig, 0, n) > 0.0
        })
    };
    assert!(!sat(-1.0, -1.0));
    assert!(sat(1.0, -1.0) && sat(-1.0, 1.0));
}
