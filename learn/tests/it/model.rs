//! Module shapes, the grounding loss against hand-computed values,
//! finite-difference gradient checks of the custom pieces, and the
//! geometry-blindness of the coordinate-free models.

use tch::nn;
use tch::{Device, Kind, Tensor};
use vtla::episode::{Dataset, Domain};
use vtla_learn::config::{ModelKind, RunConfig};
use vtla_learn::data::{Batch, EpisodeTensors, Normaliser};
use vtla_learn::model::{
    ConditionInput, Conditioner, Fusion, GraphEncoder, MultiHeadAttention, TemporalUnet,
    VisualEncoder, grounding_loss, hit_at_k, normalised_adjacency,
};
use vtla_learn::train::cache_spec;

use crate::fixture;

fn f64s(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(&t.to_kind(Kind::Double).flatten(0, -1)).unwrap()
}

#[test]
fn temporal_unet_keeps_the_trajectory_shape_in_both_domains() {
    vtla_learn::with_torch_seed(1, 0, || {
        for (t, d, mults) in [(64, 14, vec![1, 2, 4, 8]), (512, 10, vec![1, 2, 4, 16])] {
            let vs = nn::VarStore::new(Device::Cpu);
            let unet = TemporalUnet::new(vs.root(), d, 40, 16, &mults);
            let x = Tensor::randn([2, t, d], (Kind::Float, Device::Cpu));
            let s = Tensor::rand([2], (Kind::Float, Device::Cpu));
            let c = Tensor::randn([2, 40], (Kind::Float, Device::Cpu));
            let v = unet.forward(&x, &s, &c);
            assert_eq!(v.size(), vec![2, t, d]);
            assert!(f64s(&v).iter().all(|x| x.is_finite()));
        }
    })
}

#[test]
fn visual_tokens_are_view_major_with_zero_initialised_addresses() {
    vtla_learn::with_torch_seed(2, 0, || {
        let vs = nn::VarStore::new(Device::Cpu);
        let enc = VisualEncoder::new(vs.root(), &[8, 16], &[2, 2], 4, 32, true);
        let img = Tensor::rand([3, 2, 3, 64, 64], (Kind::Float, Device::Cpu));
        let z = enc.forward(&img);
        assert_eq!(z.size(), vec![3, 2 * 16, 32]);
        // Address of token j = c*16 + row*4 + col: (xi, eta, nu) = (col, row, view) in [-1, 1].
        let a = enc.addresses(2, Device::Cpu, Kind::Float);
        let a = f64s(&a);
        let j = 16 + 2 * 4 + 3; // view 1, row 2, col 3
        let lin = |k: f64| -1.0 + 2.0 * k / 3.0;
        assert!((a[3 * j] - lin(3.0)).abs() < 1e-6);
        assert!((a[3 * j + 1] - lin(2.0)).abs() < 1e-6);
        assert!((a[3 * j + 2] - 1.0).abs() < 1e-6);
        // Zero-initialised address projection: the same content in another view gives the same token.
        let same = Tensor::cat(&[img.narrow(1, 0, 1), img.narrow(1, 0, 1)], 1);
        let z = enc.forward(&same);
        let diff = (z.narrow(1, 0, 16) - z.narrow(1, 16, 16))
            .abs()
            .max()
            .double_value(&[]);
        assert_eq!(diff, 0.0);
        // Without address encoding the layer does not exist.
        let vs2 = nn::VarStore::new(Device::Cpu);
        let _ = VisualEncoder::new(vs2.root(), &[8], &[2], 4, 32, false);
        assert!(!vs2.variables().keys().any(|k| k.contains("address")));
        assert!(vs.variables().keys().any(|k| k.contains("address")));
    })
}

#[test]
fn normalised_adjacency_matches_the_closed_form_on_a_tree() {
    // Root 0 with children 1 and 2; node 3 is padding.
    let mut adj = vec![0f32; 16];
    adj[1] = 1.0; // [parent 0, child 1]
    adj[2] = 1.0; // [parent 0, child 2]
    let adj = Tensor::from_slice(&adj).reshape([1, 4, 4]);
    let mask = Tensor::from_slice(&[1f32, 1.0, 1.0, 0.0]).reshape([1, 4]);
    let a = f64s(&normalised_adjacency(&adj, &mask));
    // Row sums of A + I: d0 = 3, d1 = d2 = 1.
    let expect = [
        [1.0 / 3.0, 1.0 / 3f64.sqrt(), 1.0 / 3f64.sqrt(), 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
    ];
    for i in 0..4 {
        for j in 0..4 {
            assert!(
                (a[i * 4 + j] - expect[i][j]).abs() < 1e-6,
                "A_hat[{i},{j}] = {}",
                a[i * 4 + j]
            );
        }
    }
}

#[test]
fn graph_tokens_one_per_node_and_padding_does_not_leak() {
    let vs = nn::VarStore::new(Device::Cpu);
    let enc = GraphEncoder::new(vs.root(), 16, 8, 64, 32, 24, 2);
    // Two graphs; the second is the first padded with one extra row of garbage.
    let f = Tensor::from_slice(&[
        2f32, -1., -1., -1., -1., -1., -1., 0., -1., -1., 0., 3., 0., -1.,
    ])
    .reshape([1, 2, 7]);
    let garbage = Tensor::from_slice(&[5f32, 3., 9., 1., 7., 2., 1.]).reshape([1, 1, 7]);
    let f2 = Tensor::cat(&[&f, &garbage], 1);
    let adj = Tensor::from_slice(&[0f32, 1., 0., 0.]).reshape([1, 2, 2]);
    let adj2 = Tensor::zeros([1, 3, 3], (Kind::Float, Device::Cpu));
    adj2.narrow(1, 0, 2).narrow(2, 0, 2).copy_(&adj);
    let m = Tensor::ones([1, 2], (Kind::Float, Device::Cpu));
    let m2 = Tensor::from_slice(&[1f32, 1., 0.]).reshape([1, 3]);
    let x = enc.forward(&f, &normalised_adjacency(&adj, &m));
    let x2 = enc.forward(&f2, &normalised_adjacency(&adj2, &m2));
    assert_eq!(x.size(), vec![1, 2, 24]);
    let d = (x - x2.narrow(1, 0, 2)).abs().max().double_value(&[]);
    assert!(d < 1e-6, "padding changed real node tokens by {d}");
}

#[test]
fn fusion_attention_is_a_distribution_and_masked_nodes_get_none() {
    vtla_learn::with_torch_seed(5, 0, || {
        let vs = nn::VarStore::new(Device::Cpu);
        let fusion = Fusion::new(vs.root(), 32, 4, 2);
        let x = Tensor::randn([2, 5, 32], (Kind::Float, Device::Cpu));
        let z = Tensor::randn([2, 7, 32], (Kind::Float, Device::Cpu));
        let mask = Tensor::from_slice(&[1f32, 1., 1., 0., 0., 1., 1., 1., 1., 1.]).reshape([2, 5]);
        let out = fusion.forward(&x, &z, &mask);
        assert_eq!(out.x.size(), vec![2, 5, 32]);
        assert_eq!(out.z.size(), vec![2, 7, 32]);
        assert_eq!(out.attention.len(), 2);
        let a = &out.attention[1];
        assert_eq!(a.size(), vec![2, 4, 5, 7]);
        let sums = f64s(&a.sum_dim_intlist(-1, false, None));
        assert!(sums.iter().all(|s| (s - 1.0).abs() < 1e-5));
        // Visual tokens never attend to padded nodes: changing them leaves Z unchanged.
        let x2 = x.copy();
        let _ = x2.get(0).narrow(0, 3, 2).fill_(100.0);
        let out2 = fusion.forward(&x2, &z, &mask);
        let d = (&out.z.get(0) - out2.z.get(0))
            .abs()
            .max()
            .double_value(&[]);
        assert!(d < 1e-5, "padded nodes reached the visual tokens ({d})");
    })
}

#[test]
fn grounding_loss_equals_the_hand_computed_value() {
    // Two heads, two nodes, three tokens; head means: node0 [0.3, 0.5, 0.2], node1 [0.2, 0.2, 0.6].
    let head0 = [0.5f32, 0.3, 0.2, 0.1, 0.1, 0.8];
    let head1 = [0.1f32, 0.7, 0.2, 0.3, 0.3, 0.4];
    let one: Vec<f32> = head0.iter().chain(head1.iter()).copied().collect();
    let a = Tensor::from_slice(&one)
        .reshape([1, 2, 2, 3])
        .repeat([3, 1, 1, 1]);
    // Sample 0: node0 -> tokens {1, 2}, node1 no object.
    // Sample 1: node0 -> {0}, node1 -> {2}.   Sample 2: no object node.
    let t = Tensor::from_slice(&[
        0f32, 1., 1., 0., 0., 0., //
        1., 0., 0., 0., 0., 1., //
        0., 0., 0., 0., 0., 0.,
    ])
    .reshape([3, 2, 3]);
    let got = grounding_loss(&a, &t).double_value(&[]);
    let s0 = -(0.7f64).ln();
    let s1 = -((0.3f64).ln() + (0.6f64).ln()) / 2.0;
    let expect = (s0 + s1 + 0.0) / 3.0;
    assert!((got - expect).abs() < 1e-6, "{got} vs {expect}");
    // No object node anywhere: exactly zero.
    let z = grounding_loss(&a, &t.zeros_like()).double_value(&[]);
    assert_eq!(z, 0.0);
    // Zero mass is bounded by epsilon = 1e-8.
    let t0 = Tensor::from_slice(&[0f32, 0., 0., 0., 0., 0.]).reshape([1, 2, 3]);
    let _ = t0.get(0).get(0).fill_(0.0);
    let a0 = Tensor::from_slice(&[1f32, 0., 0., 1., 0., 0.]).reshape([1, 1, 2, 3]);
    let t1 = Tensor::from_slice(&[0f32, 1., 0., 0., 0., 0.]).reshape([1, 2, 3]);
    let got = grounding_loss(&a0, &t1).double_value(&[]);
    assert!((got - (-(1e-8f64).ln())).abs() < 1e-3, "{got}");
    // hit@1 of sample 0/1 above: node0 argmax token 1 (in {1,2}: hit), sample 1 node0 argmax 1 (not {0}: miss),
    // node1 argmax 2 (in {2}: hit) -> 2 of 3.
    let (h, n) = hit_at_k(&a, &t, 1).unwrap();
    assert_eq!(n, 3);
    assert!((h - 2.0 / 3.0).abs() < 1e-9);
}

/// Central differences of `f` at `x` (double precision) against autograd.
fn check_gradient(x: &Tensor, f: &dyn Fn(&Tensor) -> Tensor) {
    let x = x.to_kind(Kind::Double).detach().set_requires_grad(true);
    let y = f(&x);
    y.backward();
    let g = f64s(&x.grad());
    let base = f64s(&x);
    let shape = x.size();
    let h = 1e-6;
    for i in 0..base.len() {
        let mut p = base.clone();
        p[i] += h;
        let mut m = base.clone();
        m[i] -= h;
        let fp = f(&Tensor::from_slice(&p).reshape(&shape)).double_value(&[]);
        let fm = f(&Tensor::from_slice(&m).reshape(&shape)).double_value(&[]);
        let fd = (fp - fm) / (2.0 * h);
        assert!(
            (fd - g[i]).abs() <= 1e-6 + 1e-5 * fd.abs(),
            "d/dx[{i}]: autograd {} vs finite difference {fd}",
            g[i]
        );
    }
}

#[test]
fn grounding_loss_gradient_matches_finite_differences() {
    vtla_learn::with_torch_seed(7, 0, || {
        let logits = Tensor::randn([2, 2, 3, 5], (Kind::Double, Device::Cpu));
        let t = Tensor::from_slice(&[
            1f64, 1., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 1., 0., //
            0., 0., 0., 0., 0., 0., 1., 0., 1., 1., 1., 0., 0., 0., 0.,
        ])
        .reshape([2, 3, 5]);
        check_gradient(&logits, &|l: &Tensor| {
            grounding_loss(&l.softmax(-1, None), &t)
        });
    })
}

#[test]
fn attention_layers_gradients_match_finite_differences() {
    vtla_learn::with_torch_seed(8, 0, || {
        let mut vs = nn::VarStore::new(Device::Cpu);
        let mha = MultiHeadAttention::new(vs.root() / "mha", 8, 2);
        let unet = TemporalUnet::new(vs.root() / "unet", 3, 4, 8, &[1, 2]);
        vs.double();
        let kv = Tensor::randn([1, 4, 8], (Kind::Double, Device::Cpu));
        let mask = Tensor::from_slice(&[1f64, 1., 0., 1.]).reshape([1, 4]);
        let w = Tensor::randn([1, 3, 8], (Kind::Double, Device::Cpu));
        let q = Tensor::randn([1, 3, 8], (Kind::Double, Device::Cpu));
        check_gradient(&q, &|q: &Tensor| {
            (mha.forward(q, &kv, Some(&mask)).0 * &w).sum(None)
        });
        // The U-Net (linear attention, group norm, resampling) with respect to its input.
        let c = Tensor::randn([1, 4], (Kind::Double, Device::Cpu));
        let s = Tensor::from_slice(&[0.3f64]);
        let wx = Tensor::randn([1, 8, 3], (Kind::Double, Device::Cpu));
        let x = Tensor::randn([1, 8, 3], (Kind::Double, Device::Cpu));
        check_gradient(&x, &|x: &Tensor| (unet.forward(x, &s, &c) * &wx).sum(None));
    })
}

/// The condition `c` of record row 0 of `cache` under a model.
fn condition(cond: &Conditioner, cache: &EpisodeTensors) -> Vec<f64> {
    let rows = Tensor::from_slice(&[0i64]);
    let d = Tensor::from_slice(&[0i64]);
    let ego = cache.ego.index_select(0, &d);
    let input: ConditionInput = vtla_learn::data::condition_input(cache, &rows, &ego, Device::Cpu);
    f64s(&cond.forward(&input).c)
}

#[test]
fn coordinate_free_models_never_see_object_geometry() {
    vtla_learn::with_torch_seed(9, 0, || {
        let dir = fixture::panda();
        let ds = Dataset::open(dir).unwrap();
        let episodes: Vec<_> = (0..ds.len().min(4)).map(|k| ds.get(k).unwrap()).collect();
        // Every object moved and resized, in the objects list and in the predicate table alike;
        // images (and so the visual input) stay the same.
        let mut moved = episodes.clone();
        for ep in &mut moved {
            for o in &mut ep.record.objects {
                o.centre = [o.centre[0] + 0.31, o.centre[1] - 0.17, o.centre[2] + 0.05];
                o.size *= 1.7;
            }
            for ap in ep.record.aps.values_mut() {
                if let Some(o) = &mut ap.object {
                    o.centre = [o.centre[0] + 0.31, o.centre[1] - 0.17, o.centre[2] + 0.05];
                    o.size *= 1.7;
                }
            }
        }
        for kind in [ModelKind::Vtla, ModelKind::Fusion, ModelKind::Oracle] {
            let cfg = fixture::tiny(Domain::Panda, kind, 1);
            let spec = cache_spec(&cfg);
            let a = EpisodeTensors::from_episodes(episodes.clone(), &spec).unwrap();
            let b = EpisodeTensors::from_episodes(moved.clone(), &spec).unwrap();
            tch::manual_seed(3);
            let vs = nn::VarStore::new(Device::Cpu);
            let cond = Conditioner::new(vs.root(), &cfg.model);
            let (ca, cb) = (condition(&cond, &a), condition(&cond, &b));
            let diff = ca
                .iter()
                .zip(&cb)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            match kind {
                ModelKind::Oracle => {
                    assert!(diff > 1e-4, "the oracle model must read the geometry")
                }
                _ => assert_eq!(diff, 0.0, "{kind:?} condition changed with object geometry"),
            }
        }
    })
}

#[test]
fn batches_carry_the_episodes_trajectories_and_token_sets() {
    let dir = fixture::panda();
    let cfg: RunConfig = fixture::tiny(Domain::Panda, ModelKind::Vtla, 1);
    let cache = EpisodeTensors::build(dir, &cache_spec(&cfg), &|_, _| {}).unwrap();
    let ds = Dataset::open(dir).unwrap();
    let ep = ds.get(0).unwrap();
    let q = ep.demos[0].q().unwrap();
    let u = ep.demos[0].u().unwrap();
    // Row t of the trajectory is [q_{t+1}, u_t]; ego is q_0.
    let traj = f64s(&cache.traj.get(0));
    for t in [0usize, 17, 63] {
        for k in 0..7 {
            assert!((traj[t * 14 + k] - q[t + 1][k]).abs() < 1e-6);
            assert!((traj[t * 14 + 7 + k] - u[t][k]).abs() < 1e-6);
        }
    }
    let ego = f64s(&cache.ego.get(0));
    assert!(ego.iter().zip(q[0]).all(|(a, b)| (a - b).abs() < 1e-6));
    // Grounding targets: exactly the episode's view-major token indices of each object node.
    let norm = Normaliser::fit(&cache.traj, 0.9, false);
    let batch = Batch::gather(&cache, &norm, &[0], Device::Cpu);
    let targets = f64s(&batch.targets.get(0));
    let l = cache.tokens() as usize;
    for &(node, id) in &ep.record.graph.object_nodes {
        let want: Vec<usize> = ep
            .record
            .tokens
            .iter()
            .find(|t| t.id == id && t.grid == 4)
            .map(|t| t.view_major.clone())
            .unwrap_or_default();
        let got: Vec<usize> = (0..l).filter(|&j| targets[node * l + j] > 0.5).collect();
        assert_eq!(got, want, "node {node} object O{id}");
    }
    // Normalised trajectories span [-0.9, 0.9] over the data they were fitted on.
    let all = Batch::gather(
        &cache,
        &norm,
        &(0..cache.traj.size()[0]).collect::<Vec<_>>(),
        Device::Cpu,
    );
    let v = f64s(&all.x1);
    let (lo, hi) = v
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(
        (lo + 0.9).abs() < 1e-5 && (hi - 0.9).abs() < 1e-5,
        "{lo} {hi}"
    );
    let back = f64s(&norm.denormalise(&all.x1));
    let orig = f64s(&cache.traj);
    assert!(back.iter().zip(&orig).all(|(a, b)| (a - b).abs() < 1e-4));
}
