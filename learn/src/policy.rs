//! [`Policy`]: a model with its normaliser and config on a device, made
//! fresh from a [`RunConfig`] or loaded from a checkpoint; samples candidate
//! trajectories in the dataset's units. (The name is robot learning's: what a
//! trained run turns into plans, as in "diffusion policy"; it was
//! `Generator`, which clashed with the dataset generator `vtla-datagen`.
//! The trainer holds one too, as the state it optimises.)
//! (a Panda model that generates controls,
//! [`Plan::Controls`], has them integrated from `q_0` into the dataset's
//! `[q_{t+1}, u_t]` rows by [`integrate_controls`]).

use std::collections::BTreeMap;
use std::path::Path;

use tch::{Device, Kind, Tensor, nn};

use crate::config::{Plan, RunConfig};
use crate::data::{EpisodeTensors, Normaliser, row_input};
use crate::error::{LearnError, Result};
use crate::model::{ConditionInput, FlowModel};
use crate::train::checkpoint::{self, Checkpoint};

/// One episode as model input ([`Policy::episode_input`]).
#[derive(Debug)]
pub struct EpisodeInput {
    /// The episode decoded as the model's cache would hold it (one row).
    pub tensors: EpisodeTensors,
    /// Its initial ego state, `[e]` on the CPU.
    pub ego: Tensor,
    /// The one-row condition on the model's device.
    pub input: ConditionInput,
}

/// A model ready to train or sample.
#[derive(Debug)]
pub struct Policy {
    /// Its configuration.
    pub config: RunConfig,
    /// Its variables.
    pub vs: nn::VarStore,
    /// The network.
    pub model: FlowModel,
    /// Trajectory normalisation.
    pub norm: Normaliser,
}

/// 64-bit mix of a seed and a counter (SplitMix64 finaliser), for the
/// per-step and per-chunk libtorch seeds.
pub fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed
        ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// libtorch's generator is process-global: initialisation holds this lock
/// between seeding and drawing, so concurrent threads cannot interleave.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `f` with libtorch's generators (CPU and CUDA) seeded from
/// `(seed, k)`, holding the process-wide lock on them.
pub fn with_torch_seed<T>(seed: u64, k: u64, f: impl FnOnce() -> T) -> T {
    let _guard = TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner());
    tch::manual_seed((mix(seed, k) >> 1) as i64);
    f()
}

/// The random draws of one training step or sampling chunk, from a ChaCha8
/// stream keyed by `(seed, k)`: drawn on the CPU in Rust, so they are the same
/// on every device and for any thread count.
#[derive(Debug)]
pub struct Draws(rand_chacha::ChaCha8Rng);

impl Draws {
    /// The stream of `(seed, k)`.
    pub fn new(seed: u64, k: u64) -> Draws {
        Draws(rand::SeedableRng::seed_from_u64(mix(seed, k)))
    }

    /// Standard-normal values of `shape` on `device`.
    pub fn normal(&mut self, shape: &[i64], device: Device) -> Tensor {
        use rand::Rng as _;
        let n: i64 = shape.iter().product();
        let v: Vec<f32> = (0..n)
            .map(|_| self.0.sample::<f32, _>(rand_distr::StandardNormal))
            .collect();
        Tensor::from_slice(&v).reshape(shape).to_device(device)
    }

    /// Uniform values in `[0, 1)` of `shape` on `device`.
    pub fn uniform(&mut self, shape: &[i64], device: Device) -> Tensor {
        use rand::Rng as _;
        let n: i64 = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| self.0.random::<f32>()).collect();
        Tensor::from_slice(&v).reshape(shape).to_device(device)
    }
}

impl Policy {
    /// A freshly initialised model (initialisation seeded by the config's
    /// seed) with normalisation statistics `norm`.
    pub fn new(config: RunConfig, norm: Normaliser, device: Device) -> Policy {
        let vs = nn::VarStore::new(device);
        let model = with_torch_seed(config.train.seed, u64::MAX, || {
            FlowModel::new(vs.root() / "model", &config.model)
        });
        Policy {
            config,
            vs,
            model,
            norm,
        }
    }

    /// The model's variables by name (sorted), without the `model.` prefix.
    pub fn vars(&self) -> BTreeMap<String, Tensor> {
        self.vs
            .variables()
            .into_iter()
            .map(|(k, v)| (k.strip_prefix("model.").unwrap_or(&k).to_owned(), v))
            .collect()
    }

    /// Whether variable `name` (a key of [`Self::vars`]) is one of the
    /// U-Net's condition/time projections, the parameters a
    /// condition/time-only stage (`adapt`) trains.
    pub fn is_condition_time(&self, name: &str) -> bool {
        self.model.unet.is_condition_time(&format!("model.{name}"))
    }

    /// Copies checkpoint weights into the model (every variable must match
    /// in name and shape).
    pub fn load_weights(&mut self, ck: &Checkpoint, path: &Path) -> Result<()> {
        let vars = self.vars();
        let bad = |reason: String| LearnError::Checkpoint {
            path: path.to_owned(),
            reason,
        };
        if let Some(extra) = ck.model.keys().find(|k| !vars.contains_key(*k)) {
            return Err(bad(format!("variable {extra} is not in the model")));
        }
        let _guard = tch::no_grad_guard();
        for (name, mut v) in vars {
            let src = ck
                .model
                .get(&name)
                .ok_or_else(|| bad(format!("variable {name} missing")))?;
            if src.size() != v.size() {
                return Err(bad(format!(
                    "{name}: shape {:?}, model has {:?}",
                    src.size(),
                    v.size()
                )));
            }
            v.copy_(&src.to_device(v.device()));
        }
        Ok(())
    }

    /// Loads the latest checkpoint of a run directory (or a checkpoint file).
    pub fn load(run_or_file: &Path, device: Device) -> Result<(Policy, Checkpoint)> {
        let path = if run_or_file.is_dir() {
            checkpoint::latest(&run_or_file.join("checkpoints")).ok_or_else(|| LearnError::Run {
                path: run_or_file.to_owned(),
                reason: "no checkpoint in checkpoints/".into(),
            })?
        } else {
            run_or_file.to_owned()
        };
        let ck = checkpoint::load(&path)?;
        let norm = Normaliser::from_tensor(&ck.norm, ck.config.data.norm_scale);
        let mut g = Policy::new(ck.config.clone(), norm, device);
        g.load_weights(&ck, &path)?;
        Ok((g, ck))
    }

    /// The episode `ep` as this model's input: decoded with the run's
    /// [`crate::data::CacheSpec`] (grid, image size, palette) into one row,
    /// the condition of that row with the episode's first initial state.
    pub fn episode_input(&self, ep: vtla::episode::Episode) -> Result<EpisodeInput> {
        let spec = crate::train::cache_spec(&self.config);
        let tensors = EpisodeTensors::from_episodes(vec![ep], &spec)?;
        let ego = tensors.ego.get(0);
        let input = row_input(&tensors, 0, &ego, self.vs.device());
        Ok(EpisodeInput {
            tensors,
            ego,
            input,
        })
    }

    /// `k` candidate trajectories for record row `row` of `cache` with the
    /// initial state `ego` `[e]`, in the dataset's units, `[k, T, D]`; see
    /// [`Self::sample_input`].
    pub fn sample(
        &self,
        cache: &EpisodeTensors,
        row: i64,
        ego: &Tensor,
        k: i64,
        seed: u64,
        steps: i64,
    ) -> Tensor {
        let one = row_input(cache, row, ego, self.vs.device());
        self.sample_input(&one, k, seed, steps)
    }

    /// `k` candidate trajectories for the one condition `one` (batch 1, on
    /// the model's device), in the dataset's units, `[k, T, D]` on the CPU.
    /// Candidates come in chunks of `sample_batch`; chunk `j` integrates the
    /// noise of [`Draws`] `(seed, j)` as a full chunk (a last partial chunk is
    /// computed whole and cut), so the first `k'` candidates of a call with
    /// `k > k'` equal those of a call with `k'` (nested prefixes), bitwise.
    pub fn sample_input(&self, one: &ConditionInput, k: i64, seed: u64, steps: i64) -> Tensor {
        self.sample_input_with_progress(one, k, seed, steps, &mut |_| {})
    }

    /// [`Self::sample_input`], calling `progress(done)` after each chunk
    /// (`done` of the `k` candidates sampled so far).
    pub fn sample_input_with_progress(
        &self,
        one: &ConditionInput,
        k: i64,
        seed: u64,
        steps: i64,
        progress: &mut dyn FnMut(i64),
    ) -> Tensor {
        let device = self.vs.device();
        let (t, d) = self.model.shape();
        let batch = self.config.train.sample_batch.max(1);
        let repeated = one.repeat_each(batch);
        let mut out = Vec::new();
        let mut done = 0;
        let mut chunk = 0u64;
        while done < k {
            let n = batch.min(k - done);
            let x0 = Draws::new(seed, chunk).normal(&[batch, t, d], device);
            let x = self.model.sample(&repeated, &x0, steps).narrow(0, 0, n);
            let x = self.norm.denormalise(&x).to_device(Device::Cpu);
            out.push(match self.config.data.plan {
                Plan::States => x,
                Plan::Controls => integrate_controls(&x, &one.ego.to_device(Device::Cpu)),
            });
            done += n;
            chunk += 1;
            progress(done);
        }
        Tensor::cat(&out, 0)
    }
}

/// The Panda rows `[k, T, 14]` = `[q_{t+1}, u_t]` (the
/// [`crate::data::TrajectoryLayout`]) of generated controls
/// `u` `[k, T, 7]` (dataset units) from the start `q0` `[1, 7]` or `[7]`:
/// `u` clamped to `|u| <= PANDA_MAX_CONTROL` (bounded by construction),
/// `q_{t+1} = q_t + u_t dt` summed in `f64` from `q_0`, returned as `f32`.
/// Joint limits are left to the projection the scorer applies.
pub fn integrate_controls(u: &Tensor, q0: &Tensor) -> Tensor {
    use vtla::eval::{PANDA_DT, PANDA_MAX_CONTROL};
    let u = u
        .to_kind(Kind::Double)
        .clamp(-PANDA_MAX_CONTROL, PANDA_MAX_CONTROL); // [k, T, 7]
    let q0 =
        q0.to_kind(Kind::Double)
            .reshape([1, 1, crate::data::layout::PANDA.state_width() as i64]); // [1, 1, 7]
    let q = q0 + (&u * PANDA_DT).cumsum(1, Kind::Double); // [k, T, 7]
    Tensor::cat(&[q, u], 2).to_kind(Kind::Float) // [k, T, 14]
}
