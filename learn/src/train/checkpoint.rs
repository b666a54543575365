//! [`Checkpoint`]: model weights, Adam state, normaliser and step in one
//! safetensors file whose header holds the resolved config as JSON
//! (`__metadata__`: `format`, `config`, `step`, `adam_steps`, `dataset_id`,
//! `git_revision`). Tensor names: `model.<var>` (the VarStore paths, e.g.
//! `model.unet.downs.0.res0.block0.conv.weight`), `adam.m.<var>`,
//! `adam.v.<var>`, `norm` (`[2, *, D]`: min and max).
//!
//! Files live in `RUN/checkpoints/step-NNNNNNNN.safetensors`, written to a
//! temporary name and renamed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use tch::Tensor;

use super::adam::{Adam, AdamState};
use crate::config::RunConfig;
use crate::error::{LearnError, Result};
use crate::tensor_io;

/// Format tag in the header.
pub const FORMAT: &str = "vtla-checkpoint/1";

/// A checkpoint read back.
#[derive(Debug)]
pub struct Checkpoint {
    /// The run's configuration.
    pub config: RunConfig,
    /// Optimiser steps done.
    pub step: u64,
    /// Dataset the run trains on.
    pub dataset_id: String,
    /// Model variables by VarStore name.
    pub model: BTreeMap<String, Tensor>,
    /// Adam state by variable name.
    pub adam: BTreeMap<String, AdamState>,
    /// Normaliser statistics `[2, *, D]`.
    pub norm: Tensor,
}

/// File name of the checkpoint after `step` steps.
pub fn file_name(step: u64) -> String {
    format!("step-{step:08}.safetensors")
}

/// The latest checkpoint in `dir`, if any.
pub fn latest(dir: &Path) -> Option<PathBuf> {
    all(dir).into_iter().next().map(|(_, p)| p)
}

/// Every `step-N.safetensors` in `dir` as `(N, path)`, latest first
/// (temporary `.tmp` files of an interrupted write are not checkpoints).
pub fn all(dir: &Path) -> Vec<(u64, PathBuf)> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return found;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(step) = name
            .strip_prefix("step-")
            .and_then(|s| s.strip_suffix(".safetensors"))
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        found.push((step, e.path()));
    }
    found.sort_by(|a, b| b.cmp(a));
    found
}

/// Writes a checkpoint.
#[allow(clippy::too_many_arguments)]
pub fn save(
    path: &Path,
    config: &RunConfig,
    step: u64,
    dataset_id: &str,
    vars: &BTreeMap<String, Tensor>,
    adam: &Adam,
    norm: &Tensor,
) -> Result<()> {
    let mut t = BTreeMap::new();
    for (name, v) in vars {
        t.insert(format!("model.{name}"), v.shallow_clone());
    }
    let mut steps = BTreeMap::new();
    for (name, s) in &adam.state {
        t.insert(format!("adam.m.{name}"), s.m.shallow_clone());
        t.insert(format!("adam.v.{name}"), s.v.shallow_clone());
        steps.insert(name.clone(), s.step);
    }
    t.insert("norm".into(), norm.shallow_clone());
    let mut m = BTreeMap::new();
    m.insert("format".into(), FORMAT.into());
    m.insert(
        "config".into(),
        serde_json::to_string(config).map_err(|e| ck(path, e))?,
    );
    m.insert("step".into(), step.to_string());
    m.insert(
        "adam_steps".into(),
        serde_json::to_string(&steps).map_err(|e| ck(path, e))?,
    );
    m.insert("dataset_id".into(), dataset_id.into());
    m.insert("git_revision".into(), crate::GIT_REVISION.into());
    tensor_io::write(path, &t, &m)
}

fn ck(path: &Path, reason: impl ToString) -> LearnError {
    LearnError::Checkpoint {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

/// Reads a checkpoint.
pub fn load(path: &Path) -> Result<Checkpoint> {
    let (tensors, meta) = tensor_io::read(path)?;
    let get = |k: &str| {
        meta.get(k)
            .ok_or_else(|| ck(path, format!("header has no {k}")))
    };
    let Some(format) = meta.get("format") else {
        return Err(ck(
            path,
            format!("not a vtla checkpoint: its header has no format (expected {FORMAT:?})"),
        ));
    };
    if format != FORMAT {
        return Err(ck(
            path,
            format!("format {:?}, expected {FORMAT:?}", get("format")?),
        ));
    }
    let config: RunConfig =
        serde_json::from_str(get("config")?).map_err(|e| ck(path, format!("config: {e}")))?;
    let step: u64 = get("step")?
        .parse()
        .map_err(|e| ck(path, format!("step: {e}")))?;
    let steps: BTreeMap<String, u64> = serde_json::from_str(get("adam_steps")?)
        .map_err(|e| ck(path, format!("adam_steps: {e}")))?;
    let mut model = BTreeMap::new();
    let mut m = BTreeMap::new();
    let mut v = BTreeMap::new();
    let mut norm = None;
    for (name, t) in tensors {
        if let Some(n) = name.strip_prefix("model.") {
            model.insert(n.to_owned(), t);
        } else if let Some(n) = name.strip_prefix("adam.m.") {
            m.insert(n.to_owned(), t);
        } else if let Some(n) = name.strip_prefix("adam.v.") {
            v.insert(n.to_owned(), t);
        } else if name == "norm" {
            norm = Some(t);
        }
    }
    let mut adam = BTreeMap::new();
    for (name, mt) in m {
        let vt = v
            .remove(&name)
            .ok_or_else(|| ck(path, format!("adam.v.{name} missing")))?;
        let s = *steps
            .get(&name)
            .ok_or_else(|| ck(path, format!("adam step of {name} missing")))?;
        adam.insert(
            name,
            AdamState {
                m: mt,
                v: vt,
                step: s,
            },
        );
    }
    Ok(Checkpoint {
        config,
        step,
        dataset_id: get("dataset_id")?.clone(),
        model,
        adam,
        norm: norm.ok_or_else(|| ck(path, "norm missing"))?,
    })
}
