//! The `paper` preset as the paper and TeLoGraF: native 16 x 16 AntMaze
//! tokens, the config check on the backbone's stride, parameter counts per
//! part (computed here by hand from the architecture), PyG's GCN layer,
//! diffuser's linear attention, TeLoGraF's oracle features and AntMaze loss
//! weights, against values computed independently in the test.

use std::collections::BTreeMap;
use std::process::Command;

use tch::nn;
use tch::{Device, Kind, Tensor};
use vtla::episode::Domain;
use vtla_learn::config::{ModelKind, Preset, RunConfig};
use vtla_learn::model::{
    ConditionInput, FlowModel, Gcn, LinearAttention, OracleGraphEncoder, VisualEncoder,
};

use crate::fixture;

fn f64s(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(&t.to_kind(Kind::Double).flatten(0, -1)).unwrap()
}

#[test]
fn antmaze_paper_tokens_are_256_distinct_features_per_view() {
    let cfg = RunConfig::preset(Preset::Paper, Domain::Antmaze, ModelKind::Vtla);
    assert_eq!(cfg.model.grid, 16);
    assert_eq!(cfg.data.image_size, 64);
    vtla_learn::with_torch_seed(3, 0, || {
        let vs = nn::VarStore::new(Device::Cpu);
        let m = &cfg.model;
        let enc = VisualEncoder::new(
            vs.root(),
            &m.cnn_channels,
            &m.backbone_strides(),
            m.grid,
            16,
            false,
        );
        let img = Tensor::rand([1, 2, 3, 64, 64], (Kind::Float, Device::Cpu));
        let z = enc.forward(&img); // [1, 512, 16]
        assert_eq!(z.size(), vec![1, 2 * 256, 16]);
        let v = f64s(&z);
        for view in 0..2 {
            let rows: Vec<&[f64]> = (0..256)
                .map(|j| &v[(view * 256 + j) * 16..][..16])
                .collect();
            let mut distinct = 0;
            for (i, a) in rows.iter().enumerate() {
                let dup = rows[..i]
                    .iter()
                    .any(|b| a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() < 1e-7));
                distinct += usize::from(!dup);
            }
            assert_eq!(distinct, 256, "view {view}: {distinct} distinct tokens");
        }
    });
}

#[test]
fn the_config_check_refuses_a_grid_finer_than_the_backbone() {
    let mut cfg = RunConfig::preset(Preset::Paper, Domain::Antmaze, ModelKind::Vtla);
    cfg.validate("paper").unwrap();
    cfg.model.cnn_strides = vec![2, 2, 2, 2]; // 64 px / 16 = 4 < 16
    let e = cfg.validate("test").unwrap_err().to_string();
    assert!(e.contains("model.grid = 16"), "{e}");
    assert!(e.contains("64 / 16 = 4"), "{e}");
    cfg.model.cnn_strides = vec![2, 2, 1]; // one per stage
    let e = cfg.validate("test").unwrap_err().to_string();
    assert!(e.contains("model.cnn_strides"), "{e}");
    let panda = RunConfig::preset(Preset::Paper, Domain::Panda, ModelKind::Vtla);
    assert_eq!(panda.data.image_size / 16, panda.model.grid as u32);
    panda.validate("paper").unwrap();
}

// Parameter counts by hand, from the architecture (paper section "Model";
// TeLoGraF `code/z_models.py` GCN; diffuser's Temporal U-Net).
fn lin(i: i64, o: i64) -> i64 {
    i * o + o
}
fn conv(i: i64, o: i64, k: i64) -> i64 {
    i * o * k + o
}
fn norm(c: i64) -> i64 {
    2 * c
}

/// GCN `input -> 256 x 4 -> 256`: TeLoGraF's `hiddens` [256; 4] + output.
fn gcn(input: i64) -> i64 {
    lin(input, 256) + 3 * lin(256, 256) + lin(256, 256)
}

fn unet(dim: i64, cond: i64, mults: &[i64]) -> i64 {
    let emb = 64;
    let block = |i, o| conv(i, o, 5) + norm(o);
    let res = |i: i64, o: i64| {
        block(i, o) + block(o, o) + lin(emb, o) + if i != o { conv(i, o, 1) } else { 0 }
    };
    // LayerNorm, qkv (no bias) to 3 x 4 heads x 32, out back to c.
    let attn = |c: i64| norm(c) + c * 3 * 128 + conv(128, c, 1);
    let w: Vec<i64> = std::iter::once(dim)
        .chain(mults.iter().map(|m| 64 * m))
        .collect();
    let n = mults.len();
    let mut total = lin(64, 256) + lin(256, emb) + lin(cond, 256) + lin(256, emb);
    for i in 0..n {
        let (a, b) = (w[i], w[i + 1]);
        total += res(a, b) + res(b, b) + attn(b);
        if i + 1 < n {
            total += conv(b, b, 3);
        }
    }
    let mid = w[n];
    total += 2 * res(mid, mid) + attn(mid);
    for i in (1..n).rev() {
        let (a, b) = (w[i], w[i + 1]);
        total += res(2 * b, a) + res(a, a) + attn(a) + a * a * 4 + a;
    }
    total + block(64, 64) + conv(64, dim, 1)
}

fn hand_counts(domain: Domain, kind: ModelKind) -> BTreeMap<String, i64> {
    // (The backbone strides change no parameter count.)
    let (dim, ego, mults) = match domain {
        Domain::Panda => (14, 7, vec![1, 2, 4, 8]),
        Domain::Antmaze => (10, 29, vec![1, 2, 4, 16]),
    };
    let mut c = BTreeMap::new();
    if kind == ModelKind::Oracle {
        c.insert("cond.graph".to_owned(), gcn(8));
    } else {
        // type 9 x 16, ap_type 3 x 8, object 17 x 32, shape 4 x 8; then
        // [type 16, ts, te, ap 8, object 32, shape 8, left] = 67 wide.
        c.insert(
            "cond.graph".to_owned(),
            9 * 16 + 3 * 8 + 17 * 32 + 4 * 8 + gcn(67),
        );
        let stages = [(3, 32), (32, 64), (64, 128), (128, 256)];
        let backbone: i64 = stages.iter().map(|&(i, o)| conv(i, o, 9) + norm(o)).sum();
        let address = if kind == ModelKind::Vtla {
            lin(3, 256)
        } else {
            0
        };
        c.insert("cond.visual".to_owned(), backbone + lin(256, 256) + address);
        c.insert(
            "cond.fusion".to_owned(),
            2 * (8 * lin(256, 256) + 2 * norm(256)),
        );
        c.insert("cond.out".to_owned(), lin(256, 256));
    }
    c.insert(
        "cond.ego".to_owned(),
        lin(ego, 64) + lin(64, 64) + lin(64, ego),
    );
    c.insert("unet".to_owned(), unet(dim, 256 + ego, &mults));
    let total = c.values().sum();
    c.insert("total".to_owned(), total);
    c
}

fn dry_run(data: &std::path::Path, kind: &str) -> BTreeMap<String, i64> {
    let o = Command::new(env!("CARGO_BIN_EXE_vtla-train"))
        .args(["--dry-run", "--preset", "paper", "--model", kind, "--data"])
        .arg(data)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    serde_json::from_value(doc["parameters"].clone()).unwrap()
}

#[test]
fn dry_run_parameter_counts_match_the_hand_counts() {
    for (domain, data) in [
        (Domain::Panda, fixture::panda()),
        (Domain::Antmaze, fixture::antmaze()),
    ] {
        for (kind, name) in [
            (ModelKind::Vtla, "vtla"),
            (ModelKind::Fusion, "fusion"),
            (ModelKind::Oracle, "oracle"),
        ] {
            assert_eq!(
                dry_run(data, name),
                hand_counts(domain, kind),
                "{domain:?} {name}"
            );
        }
    }
}

#[test]
fn gcn_layer_is_pygs_gcnconv_bias_after_aggregation() {
    // Root 0 with children 1 and 2 (edges child -> parent), one feature.
    let vs = nn::VarStore::new(Device::Cpu);
    let g = Gcn::new(vs.root(), 1, 1, 1, 1);
    tch::no_grad(|| {
        for (name, t) in vs.variables() {
            let v = if name.ends_with("weight") { 2.0 } else { 0.5 };
            let _ = t.shallow_clone().fill_(v);
        }
    });
    let adj = Tensor::from_slice(&[0f32, 1., 1., 0., 0., 0., 0., 0., 0.]).reshape([1, 3, 3]);
    let mask = Tensor::ones([1, 3], (Kind::Float, Device::Cpu));
    let a_hat = vtla_learn::model::normalised_adjacency(&adj, &mask);
    let x = Tensor::from_slice(&[1f32, 3., 5.]).reshape([1, 3, 1]);
    let y = f64s(&g.forward(&x, &a_hat));
    // deg = in-degree + 1 = [3, 1, 1]; y_i = sum_j x_j W / sqrt(d_i d_j) + b.
    let s3 = 3f64.sqrt();
    let want = [
        2.0 * (1.0 / 3.0 + 3.0 / s3 + 5.0 / s3) + 0.5,
        2.0 * 3.0 + 0.5,
        2.0 * 5.0 + 0.5,
    ];
    for (a, b) in y.iter().zip(want) {
        assert!((a - b).abs() < 1e-5, "{y:?} vs {want:?}");
    }
}

#[test]
fn linear_attention_is_diffusers() {
    let (c, t) = (3i64, 4i64);
    vtla_learn::with_torch_seed(5, 0, || {
        let vs = nn::VarStore::new(Device::Cpu);
        let attn = LinearAttention::new(vs.root(), c);
        let x = Tensor::randn([1, c, t], (Kind::Double, Device::Cpu));
        let vars = vs.variables();
        let get = |n: &str| f64s(&vars[n]);
        let (qkv, out_w, out_b) = (get("qkv.weight"), get("out.weight"), get("out.bias"));
        let (g, bta) = (get("norm.weight"), get("norm.bias"));
        let y = f64s(&attn.forward(&x.to_kind(Kind::Float)));
        let xv = f64s(&x);
        let xs = |ch: usize, n: usize| xv[ch * t as usize + n];
        let (c, t) = (c as usize, t as usize);
        // LayerNorm over channels at each time.
        let mut h = vec![0.0; c * t];
        for n in 0..t {
            let mean = (0..c).map(|ch| xs(ch, n)).sum::<f64>() / c as f64;
            let var = (0..c).map(|ch| (xs(ch, n) - mean).powi(2)).sum::<f64>() / c as f64;
            for ch in 0..c {
                h[ch * t + n] = (xs(ch, n) - mean) / (var + 1e-5).sqrt() * g[ch] + bta[ch];
            }
        }
        // 1x1 conv to q, k, v: 3 x 4 heads x 32 rows.
        let proj = |row: usize, n: usize| {
            (0..c)
                .map(|ch| qkv[row * c + ch] * h[ch * t + n])
                .sum::<f64>()
        };
        let mut out = vec![0.0; 128 * t];
        for head in 0..4 {
            let q = |d: usize, n: usize| proj(head * 32 + d, n) / 32f64.sqrt();
            let kraw = |d: usize, n: usize| proj(128 + head * 32 + d, n);
            let v = |e: usize, n: usize| proj(256 + head * 32 + e, n);
            // keys softmaxed over time
            let k = |d: usize, n: usize| {
                let z: f64 = (0..t).map(|m| kraw(d, m).exp()).sum();
                kraw(d, n).exp() / z
            };
            for e in 0..32 {
                for n in 0..t {
                    // out[e, n] = sum_d context[d, e] q[d, n], context[d, e] = sum_m k[d, m] v[e, m]
                    let mut acc = 0.0;
                    for d in 0..32 {
                        let ctx: f64 = (0..t).map(|m| k(d, m) * v(e, m)).sum();
                        acc += ctx * q(d, n);
                    }
                    out[(head * 32 + e) * t + n] = acc;
                }
            }
        }
        for ch in 0..c {
            for n in 0..t {
                let o: f64 = (0..128)
                    .map(|r| out_w[ch * 128 + r] * out[r * t + n])
                    .sum::<f64>()
                    + out_b[ch];
                let want = xs(ch, n) + o;
                let got = y[ch * t + n];
                assert!((got - want).abs() < 1e-4, "[{ch}, {n}]: {got} vs {want}");
            }
        }
    });
}

#[test]
fn oracle_features_are_telografs_raw_eight() {
    let vs = nn::VarStore::new(Device::Cpu);
    // Stored rows: Eventually[0, 10] (this crate's code 4), a predicate on an
    // object at (6, 8, 0.3) of size 0.5 that is Until's left argument, And (2).
    let rows = Tensor::from_slice(&[
        4f32, 0., 10., 0., 0., 0., 0., -1., //
        0., -1., -1., 6., 8., 0.3, 0.5, 1., //
        2., -1., -1., 0., 0., 0., 0., -1.,
    ])
    .reshape([1, 3, 8]);
    let raw = OracleGraphEncoder::new(vs.root() / "a", 512, 16, 16, 5, false);
    let want_raw = [
        5., 0., 10., -1., -1., -1., -1., -1., //
        8., -1., -1., 6., 8., 0.3, 0.5, 1., //
        0., -1., -1., -1., -1., -1., -1., -1.,
    ];
    let got = f64s(&raw.features(&rows));
    for (a, b) in got.iter().zip(want_raw) {
        assert!((a - b).abs() < 1e-6, "{got:?}");
    }
    let scaled = OracleGraphEncoder::new(vs.root() / "b", 512, 16, 16, 5, true);
    let want = [
        5. / 8.,
        0.,
        10. / 512.,
        -1. / 24.,
        -1. / 16.,
        -1.,
        -1.,
        -1., //
        1.,
        -1. / 512.,
        -1. / 512.,
        6. / 24.,
        8. / 16.,
        0.3,
        0.5,
        1., //
        0.,
        -1. / 512.,
        -1. / 512.,
        -1. / 24.,
        -1. / 16.,
        -1.,
        -1.,
        -1.,
    ];
    let got = f64s(&scaled.features(&rows));
    for (a, b) in got.iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{got:?}");
    }
}

#[test]
fn antmaze_flow_loss_weighs_xy_1_and_actions_0_05() {
    let mut cfg = fixture::tiny(Domain::Antmaze, ModelKind::Oracle, 1);
    let paper = RunConfig::preset(Preset::Paper, Domain::Antmaze, ModelKind::Vtla);
    assert_eq!(
        paper.model.loss_channel_weights,
        [1.0, 1.0, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
    );
    cfg.model.loss_channel_weights = paper.model.loss_channel_weights.clone();
    vtla_learn::with_torch_seed(9, 0, || {
        let vs = nn::VarStore::new(Device::Cpu);
        let model = FlowModel::new(vs.root(), &cfg.model);
        let (b, t, d, n) = (2i64, 512i64, 10i64, 3i64);
        let f = || Tensor::zeros([b, n, 8], (Kind::Float, Device::Cpu));
        let input = ConditionInput {
            features: Tensor::zeros([b, n, 7], (Kind::Float, Device::Cpu)),
            oracle: f(),
            adjacency: Tensor::zeros([b, n, n], (Kind::Float, Device::Cpu)),
            node_mask: Tensor::ones([b, n], (Kind::Float, Device::Cpu)),
            images: Tensor::zeros([b, 2, 3, 8, 8], (Kind::Float, Device::Cpu)),
            ego: Tensor::randn([b, 29], (Kind::Float, Device::Cpu)),
        };
        let x1 = Tensor::randn([b, t, d], (Kind::Float, Device::Cpu));
        let x0 = Tensor::randn([b, t, d], (Kind::Float, Device::Cpu));
        let s = Tensor::from_slice(&[0.25f32, 0.75]);
        let loss = model
            .flow_loss(&input, &x1, &x0, &s, None)
            .flow
            .double_value(&[]);
        // The same velocity by hand, then TeLoGraF's weighting.
        let c = model.conditioner.forward(&input).c;
        let sv = s.view([-1, 1, 1]);
        let xs = &sv * &x1 + (1.0 - &sv) * &x0;
        let v = f64s(&model.unet.forward(&xs, &s, &c));
        let u = f64s(&(&x1 - &x0));
        let w = [1.0, 1.0, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05];
        let mean_w = 2.4 / 10.0;
        let want = v
            .iter()
            .zip(&u)
            .enumerate()
            .map(|(i, (a, b))| (a - b).powi(2) * w[i % 10] / mean_w)
            .sum::<f64>()
            / v.len() as f64;
        assert!((loss - want).abs() < 1e-5 * want.abs(), "{loss} vs {want}");
    });
}

#[test]
fn paper_optimiser_is_telografs_adam_without_clipping() {
    for domain in [Domain::Panda, Domain::Antmaze] {
        let t = RunConfig::preset(Preset::Paper, domain, ModelKind::Vtla).train;
        // TeLoGraF code/train_gstl_v1.py: --lr 5e-4, --decay_lr 5e-5; torch.optim.Adam defaults.
        assert_eq!((t.lr, t.lr_min), (5e-4, 5e-5));
        assert_eq!((t.betas, t.adam_eps), ([0.9, 0.999], 1e-8));
        assert_eq!(t.grad_clip, 0.0);
    }
}
