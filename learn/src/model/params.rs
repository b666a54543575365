//! [`parameter_counts`]: the number of trainable values of each part of a
//! model, as `vtla-train --dry-run` prints them.

use std::collections::BTreeMap;

use tch::{Device, nn};

use super::flow::FlowModel;
use crate::config::ModelConfig;

/// Parameters per part of the model `cfg` describes: `cond.graph`,
/// `cond.visual`, `cond.fusion`, `cond.out`, `cond.ego` (those the model
/// kind has) and `unet`, plus `total`.
pub fn parameter_counts(cfg: &ModelConfig) -> BTreeMap<String, i64> {
    let vs = nn::VarStore::new(Device::Cpu);
    let _model = FlowModel::new(vs.root(), cfg);
    let mut counts = BTreeMap::new();
    let mut total = 0;
    for (name, t) in vs.variables() {
        let n: i64 = t.size().iter().product();
        let mut parts = name.split('.');
        let part = match (parts.next(), parts.next()) {
            (Some("cond"), Some(sub)) => format!("cond.{sub}"),
            (Some(top), _) => top.to_owned(),
            (None, _) => String::new(),
        };
        *counts.entry(part).or_insert(0) += n;
        total += n;
    }
    counts.insert("total".into(), total);
    counts
}
