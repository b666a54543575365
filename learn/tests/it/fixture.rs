//! Small datasets generated once per test binary with the real generator,
//! and tiny model configurations.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use vtla::episode::Domain;
use vtla_datagen::episode::{self, DatasetConfig, PaletteChoice, Shard};
use vtla_learn::config::{ModelKind, Preset, RunConfig, Stage};

fn generate(dir: &Path, cfg: &DatasetConfig) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let r = pool
        .install(|| episode::generate(dir, cfg, Shard::default(), &|_| {}))
        .unwrap();
    assert!(r.complete);
}

/// A Panda dataset of 16 records (64 px views), made once.
pub fn panda() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let cfg = DatasetConfig {
            domain: Domain::Panda,
            records: 16,
            seed: 11,
            records_per_file: 8,
            resolution: 64,
            palette: PaletteChoice::Unique,
            ..DatasetConfig::default()
        };
        generate(tmp.path(), &cfg);
        tmp
    })
    .path()
}

/// An AntMaze dataset of 4 records, made once.
pub fn antmaze() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let cfg = DatasetConfig {
            domain: Domain::Antmaze,
            records: 4,
            seed: 5,
            records_per_file: 4,
            palette: PaletteChoice::Unique,
            ..DatasetConfig::default()
        };
        generate(tmp.path(), &cfg);
        tmp
    })
    .path()
}

/// Training options on the CPU: `cfg` on `data` into `out`, stopping after
/// `stop` steps in total when given.
pub fn train_opts(
    data: &Path,
    out: &Path,
    cfg: RunConfig,
    stop: Option<u64>,
) -> vtla_learn::train::TrainOptions {
    vtla_learn::train::TrainOptions {
        data: data.to_owned(),
        out: out.to_owned(),
        config: cfg,
        device: tch::Device::Cpu,
        stop_after: stop,
    }
}

/// A fresh run directory.
pub fn run_dir() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("run");
    (tmp, p)
}

/// A tiny model and schedule: one `main` stage of `steps` steps.
pub fn tiny(domain: Domain, kind: ModelKind, steps: u64) -> RunConfig {
    let mut c = RunConfig::preset(Preset::Small, domain, kind);
    // The dataset's rows (the paper's parameterisation), not the small
    // preset's Panda default of controls: the tests that train through
    // this fixture keep the 14-channel path covered; the controls path has
    // its own test (training.rs) and the CLI tests run the preset as it is.
    c.data.plan = vtla_learn::config::Plan::States;
    c.model.traj_dim = vtla_learn::config::Plan::States.traj_dim(domain);
    c.model.d_model = 32;
    c.model.gcn_width = 32;
    c.model.d_obj = 8;
    c.model.grid = 4;
    c.model.cnn_channels = vec![8, 16];
    c.model.cnn_strides = vec![2, 2];
    c.model.unet_base = 16;
    c.model.unet_mults = vec![1, 2];
    c.train.batch_size = 8;
    c.train.lr = 2e-3;
    c.train.lr_min = 2e-4;
    c.train.eval_every = 1000;
    c.train.checkpoint_every = 1000;
    c.train.sample_steps = 10;
    c.train.sample_batch = 8;
    c.train.threads = 2;
    c.train.stages = vec![Stage {
        name: "main".into(),
        epochs: None,
        steps: Some(steps),
        grounding_weight: if domain == Domain::Panda {
            0.003
        } else {
            0.002
        },
        condition_time_only: false,
    }];
    c.validate("test").unwrap();
    c
}
