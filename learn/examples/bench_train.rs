//! Training-step and sampling benchmark of the Vision-TL-Action model on
//! libtorch (the Rust half of `tools/bench-train`; the PyTorch half is
//! `tools/bench_train_torch.py`).
//!
//! Builds the model of a preset (Panda domain, `vtla` kind), draws a
//! synthetic but realistic batch (random STL-like trees of about 20 nodes,
//! random images, grounding targets on 2 x 2 token blocks of each object in
//! both views), writes the fresh weights (`model.<VarStore path>`, as in
//! checkpoints) and the batch (`batch.*`) to one safetensors file whose
//! header holds the config and the benchmark's settings, then times
//! training steps (forward, backward, the crate's `Adam::step` with gradient
//! clipping) and Euler sampling of K candidates for one condition. Prints
//! one JSON object per line; the last one (`"event": "result"`) holds the
//! medians, the first losses and the peak resident memory.
//!
//! ```sh
//! cargo run --release -p vtla-learn --example bench_train -- --out bench.safetensors
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use rand::{Rng, SeedableRng};
use serde_json::json;
use tch::{Device, Kind, Tensor};
use vtla::episode::Domain;
use vtla_learn::Policy;
use vtla_learn::config::{ModelKind, Preset, RunConfig};
use vtla_learn::data::Normaliser;
use vtla_learn::model::ConditionInput;
use vtla_learn::train::Adam;

/// Command line.
#[derive(Debug, Parser)]
#[command(name = "bench_train")]
struct Cli {
    /// Model sizes: small (default) or paper.
    #[arg(long, value_enum, default_value = "small")]
    preset: Preset,
    /// Safetensors file to write (fresh weights + the batch + settings).
    #[arg(long)]
    out: PathBuf,
    /// Batch size.
    #[arg(long, default_value_t = 64)]
    batch: i64,
    /// Padded graph size (real graphs have 16..=24 nodes, at most this).
    #[arg(long, default_value_t = 24)]
    nodes: i64,
    /// libtorch intra-op threads.
    #[arg(long, default_value_t = 2)]
    threads: i32,
    /// Untimed steps first.
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// Timed steps (their median is reported).
    #[arg(long, default_value_t = 10)]
    steps: usize,
    /// Candidates to sample for one condition (0 skips sampling).
    #[arg(long, default_value_t = 1024)]
    k: i64,
    /// Euler steps per sample.
    #[arg(long, default_value_t = 100)]
    sample_steps: i64,
    /// Candidates per forward pass (default: the preset's `train.sample_batch`).
    #[arg(long)]
    sample_batch: Option<i64>,
    /// Grounding-loss weight (default: the preset's Panda `lambda_g`, 0.003).
    #[arg(long, default_value_t = 0.003)]
    grounding_weight: f64,
    /// Seed of the weights and of the synthetic batch.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Peak resident set size of this process in MiB (`VmHWM`).
fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// A synthetic batch of conditions, trajectories, noise, flow times and
/// grounding targets.
struct SynthBatch {
    input: ConditionInput,
    x1: Tensor,
    x0: Tensor,
    s: Tensor,
    targets: Tensor,
    /// Real nodes per graph.
    sizes: Vec<i64>,
}

/// Random STL-like trees in BFS order (node 0 the root, every parent before
/// its children): inner nodes are Not/F/G (one child) or And/Or/U (two or
/// more; U has exactly two), leaves are predicates, most of them on one of
/// the scene objects O0..O10.
fn synth_batch(cfg: &RunConfig, b: i64, n_max: i64, seed: u64) -> SynthBatch {
    let m = &cfg.model;
    let (t, d, views, grid) = (m.horizon, m.traj_dim, m.views, m.grid);
    let size = i64::from(cfg.data.image_size);
    let l = views * grid * grid;
    let n = n_max as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x0ba7_c4e5);
    let mut features = vec![0f32; (b * n_max * 7) as usize];
    let mut oracle = vec![0f32; (b * n_max * 8) as usize];
    let mut adjacency = vec![0f32; (b * n_max * n_max) as usize];
    let mut mask = vec![0f32; (b * n_max) as usize];
    let mut targets = vec![0f32; (b * n_max * l) as usize];
    let mut sizes = Vec::with_capacity(b as usize);
    for bi in 0..b as usize {
        let lo = 16.min(n);
        let count = rng.random_range(lo..=n);
        // BFS growth: expand a queue of open nodes until `count` nodes exist.
        let mut parent = vec![usize::MAX; count];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); count];
        let mut next = 1usize;
        let mut frontier = std::collections::VecDeque::from([0usize]);
        while let Some(p) = frontier.pop_front() {
            if next >= count {
                break;
            }
            let k = rng.random_range(1..=3usize).min(count - next);
            for _ in 0..k {
                parent[next] = p;
                children[p].push(next);
                frontier.push_back(next);
                next += 1;
            }
        }
        let count = next; // all nodes placed
        sizes.push(count as i64);
        // Object token sets of this sample: a 2 x 2 block per view.
        let objects: Vec<Vec<i64>> = (0..11)
            .map(|_| {
                let mut toks = Vec::new();
                for v in 0..views {
                    let (r0, c0) = (rng.random_range(0..grid - 1), rng.random_range(0..grid - 1));
                    for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        toks.push(v * grid * grid + (r0 + dr) * grid + (c0 + dc));
                    }
                }
                toks
            })
            .collect();
        for i in 0..count {
            let kids = children[i].len();
            // Parents come first (BFS order), so their type code is set.
            let until_left = parent[i] != usize::MAX
                && features[(bi * n + parent[i]) * 7] == 6.0
                && children[parent[i]].first() == Some(&i);
            let code: f32 = match kids {
                0 => 0.0,
                1 => [1.0, 4.0, 5.0][rng.random_range(0..3usize)],
                2 => [2.0, 3.0, 6.0][rng.random_range(0..3usize)],
                _ => [2.0, 3.0][rng.random_range(0..2usize)],
            };
            let (ts, te) = if matches!(code as i32, 4..=6) {
                let a = rng.random_range(0..t - 8);
                (a as f32, rng.random_range(a + 4..t) as f32)
            } else {
                (-1.0, -1.0)
            };
            let (ap, obj, shape) = if kids == 0 {
                let ap = rng.random_range(0..2) as f32;
                if rng.random_bool(0.8) {
                    let o = rng.random_range(0..11usize);
                    (ap, o as f32, rng.random_range(0..3) as f32)
                } else {
                    (ap, -1.0, -1.0)
                }
            } else {
                (-1.0, -1.0, -1.0)
            };
            features[(bi * n + i) * 7..(bi * n + i + 1) * 7].copy_from_slice(&[
                code,
                ts,
                te,
                ap,
                obj,
                shape,
                if until_left { 1.0 } else { -1.0 },
            ]);
            let o = &mut oracle[(bi * n + i) * 8..(bi * n + i + 1) * 8];
            o[0] = code;
            o[1] = ts;
            o[2] = te;
            o[7] = if until_left { 1.0 } else { -1.0 };
            if obj >= 0.0 {
                for v in &mut o[3..7] {
                    *v = rng.random_range(-0.5..0.5);
                }
                for &tok in &objects[obj as usize] {
                    targets[(bi * n + i) * l as usize + tok as usize] = 1.0;
                }
            }
            mask[bi * n + i] = 1.0;
            if parent[i] != usize::MAX {
                adjacency[bi * n * n + parent[i] * n + i] = 1.0; // [parent, child]
            }
        }
    }
    tch::manual_seed((seed ^ 0x5a17) as i64 & i64::MAX);
    let opts = (Kind::Float, Device::Cpu);
    let input = ConditionInput {
        features: Tensor::from_slice(&features).view([b, n_max, 7]),
        oracle: Tensor::from_slice(&oracle).view([b, n_max, 8]),
        adjacency: Tensor::from_slice(&adjacency).view([b, n_max, n_max]),
        node_mask: Tensor::from_slice(&mask).view([b, n_max]),
        images: Tensor::rand([b, views, 3, size, size], opts),
        ego: Tensor::randn([b, m.ego_dim], opts) * 0.5,
    };
    // Smooth normalised trajectories in [-0.9, 0.9]: random walks, rescaled.
    let walk = Tensor::randn([b, t, d], opts).cumsum(1, Kind::Float);
    let lo = walk.amin([1].as_slice(), true);
    let hi = walk.amax([1].as_slice(), true);
    let x1 = (&walk - &lo) / (hi - &lo).clamp_min(1e-6) * 1.8 - 0.9;
    SynthBatch {
        input,
        x1,
        x0: Tensor::randn([b, t, d], opts),
        s: Tensor::rand([b], opts),
        targets: Tensor::from_slice(&targets).view([b, n_max, l]),
        sizes,
    }
}

fn main() -> Result<()> {
    vtla_learn::allocator::tune_for_tensors(); // before libtorch allocates
    let cli = Cli::parse();
    if cli.steps == 0 {
        bail!("--steps must be > 0");
    }
    tch::set_num_threads(cli.threads);
    let mut cfg = RunConfig::preset(cli.preset, Domain::Panda, ModelKind::Vtla);
    cfg.train.batch_size = cli.batch;
    cfg.train.sample_steps = cli.sample_steps;
    if let Some(sb) = cli.sample_batch {
        cfg.train.sample_batch = sb;
    }
    cfg.train.threads = cli.threads;
    cfg.train.seed = cli.seed;
    cfg.validate("bench_train")?;
    let (lr, clip) = (cfg.train.lr, cfg.train.grad_clip);
    let t_start = Instant::now();

    let d = cfg.model.traj_dim;
    let norm = Normaliser {
        min: Tensor::zeros([1, d], (Kind::Float, Device::Cpu)),
        max: Tensor::ones([1, d], (Kind::Float, Device::Cpu)),
        scale: cfg.data.norm_scale,
    };
    let generator = Policy::new(cfg.clone(), norm, Device::Cpu);
    let batch = synth_batch(&cfg, cli.batch, cli.nodes, cli.seed);
    let vars: Vec<(String, Tensor)> = generator.vars().into_iter().collect();
    let n_params: i64 = vars.iter().map(|(_, v)| v.numel() as i64).sum();

    // Weights + batch + settings for the PyTorch peer.
    let mut tensors = BTreeMap::new();
    for (name, v) in &vars {
        tensors.insert(format!("model.{name}"), v.detach().copy());
    }
    let i = &batch.input;
    for (name, t) in [
        ("features", &i.features),
        ("oracle", &i.oracle),
        ("adjacency", &i.adjacency),
        ("node_mask", &i.node_mask),
        ("images", &i.images),
        ("ego", &i.ego),
        ("x1", &batch.x1),
        ("x0", &batch.x0),
        ("s", &batch.s),
        ("targets", &batch.targets),
    ] {
        tensors.insert(format!("batch.{name}"), t.shallow_clone());
    }
    let settings = json!({
        "grounding_weight": cli.grounding_weight,
        "lr": lr,
        "grad_clip": clip,
        "betas": cfg.train.betas,
        "adam_eps": cfg.train.adam_eps,
        "threads": cli.threads,
        "warmup": cli.warmup,
        "steps": cli.steps,
        "k": cli.k,
        "sample_steps": cli.sample_steps,
        "sample_batch": cfg.train.sample_batch,
    });
    let mut meta = BTreeMap::new();
    meta.insert("format".to_owned(), "vtla-bench-train/1".to_owned());
    meta.insert("config".to_owned(), serde_json::to_string(&cfg)?);
    meta.insert("bench".to_owned(), settings.to_string());
    vtla_learn::tensor_io::write(&cli.out, &tensors, &meta)
        .with_context(|| format!("writing {}", cli.out.display()))?;
    let graph_nodes = batch.sizes.iter().sum::<i64>() as f64 / batch.sizes.len().max(1) as f64;
    println!(
        "{}",
        json!({
            "event": "setup",
            "impl": "tch",
            "preset": format!("{:?}", cli.preset).to_lowercase(),
            "params": n_params,
            "tensors": vars.len(),
            "batch": cli.batch,
            "mean_graph_nodes": graph_nodes,
            "threads": tch::get_num_threads(),
            "file": cli.out.display().to_string(),
            "setup_s": t_start.elapsed().as_secs_f64(),
        })
    );

    // Training steps.
    let mut adam = Adam::new(cfg.train.betas, cfg.train.adam_eps);
    let w = cli.grounding_weight;
    let model = &generator.model;
    let (mut fwd, mut bwd, mut opt, mut total) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut losses = Vec::new();
    for step in 0..cli.warmup + cli.steps {
        let t0 = Instant::now();
        let l = model.flow_loss(
            &batch.input,
            &batch.x1,
            &batch.x0,
            &batch.s,
            Some(&batch.targets),
        );
        let loss = &l.flow + &l.grounding * w;
        let (flow, ground, tot) = (
            l.flow.double_value(&[]),
            l.grounding.double_value(&[]),
            loss.double_value(&[]),
        );
        let t1 = Instant::now();
        loss.backward();
        let t2 = Instant::now();
        adam.step(&vars, lr, clip);
        let t3 = Instant::now();
        if !tot.is_finite() {
            bail!(
                "non-finite loss at step {}: flow {flow}, grounding {ground}",
                step + 1
            );
        }
        losses.push(json!({"step": step + 1, "flow": flow, "grounding": ground, "loss": tot}));
        if step >= cli.warmup {
            fwd.push((t1 - t0).as_secs_f64() * 1e3);
            bwd.push((t2 - t1).as_secs_f64() * 1e3);
            opt.push((t3 - t2).as_secs_f64() * 1e3);
            total.push((t3 - t0).as_secs_f64() * 1e3);
        }
    }
    let rss_train = peak_rss_mib();

    // Sampling: K candidates of condition 0 in chunks, as Policy::sample.
    let mut sample_ms = None;
    if cli.k > 0 {
        let (t, dim) = model.shape();
        let one_rows = Tensor::from_slice(&[0i64]);
        let one = i.map(|x| x.index_select(0, &one_rows));
        let chunk = cfg.train.sample_batch.max(1);
        let t0 = Instant::now();
        let mut done = 0;
        let mut out = Vec::new();
        while done < cli.k {
            let n = chunk.min(cli.k - done);
            let x0 = Tensor::randn([n, t, dim], (Kind::Float, Device::Cpu));
            out.push(model.sample(&one.repeat_each(n), &x0, cli.sample_steps));
            done += n;
        }
        let x = Tensor::cat(&out, 0);
        let finite = x.isfinite().all().int64_value(&[]) == 1;
        sample_ms = Some(t0.elapsed().as_secs_f64() * 1e3);
        if !finite {
            bail!("sampling produced non-finite values");
        }
    }
    println!(
        "{}",
        json!({
            "event": "result",
            "impl": "tch",
            "losses": losses,
            "step_ms": total,
            "step_ms_median": median(&total),
            "forward_ms_median": median(&fwd),
            "backward_ms_median": median(&bwd),
            "adam_ms_median": median(&opt),
            "sample_ms": sample_ms,
            "sample_k": cli.k,
            "sample_steps": cli.sample_steps,
            "sample_batch": cfg.train.sample_batch,
            "peak_rss_train_mib": rss_train,
            "peak_rss_mib": peak_rss_mib(),
            "threads": tch::get_num_threads(),
        })
    );
    Ok(())
}
