//! [`Batch`]: model inputs for a set of demonstrations, gathered from a
//! [`EpisodeTensors`] and moved to the model's device.

use tch::{Device, Kind, Tensor};

use super::cache::EpisodeTensors;
use super::normaliser::Normaliser;
use crate::config::Plan;
use crate::model::ConditionInput;

/// One training or evaluation batch.
#[derive(Debug)]
pub struct Batch {
    /// The conditions.
    pub input: ConditionInput,
    /// Normalised trajectories `[B, T, D]`.
    pub x1: Tensor,
    /// Grounding targets `[B, N, L]` (f32 0/1).
    pub targets: Tensor,
}

/// The condition inputs of record rows `rows` with ego states `ego` `[B, e]`.
pub fn condition_input(
    cache: &EpisodeTensors,
    rows: &Tensor,
    ego: &Tensor,
    device: Device,
) -> ConditionInput {
    let pick = |t: &Tensor| t.index_select(0, rows).to_device(device);
    ConditionInput {
        features: pick(&cache.features),
        oracle: pick(&cache.oracle),
        adjacency: pick(&cache.adjacency),
        node_mask: pick(&cache.node_mask),
        images: pick(&cache.images).to_kind(Kind::Float) / 255.0,
        ego: ego.to_device(device),
    }
}

/// The one-row condition input of record row `row` of `cache` with the
/// initial ego state `ego` (`[e]` or `[1, e]`) on `device`: the one way a
/// single record becomes model input ([`crate::Policy::episode_input`] for
/// an episode, [`crate::Policy::sample`] for a cached row).
pub fn row_input(cache: &EpisodeTensors, row: i64, ego: &Tensor, device: Device) -> ConditionInput {
    condition_input(
        cache,
        &Tensor::from_slice(&[row]),
        &ego.reshape([1, -1]),
        device,
    )
}

/// Grounding targets of record rows `rows`: `[B, N, L]`, row `i` of sample
/// `b` = the token set of the node's object (zeros for nodes without one).
pub fn grounding_targets(cache: &EpisodeTensors, rows: &Tensor, device: Device) -> Tensor {
    let obj = cache.node_object.index_select(0, rows).to_device(device); // [B, N]
    let tokens = cache.object_tokens.index_select(0, rows).to_device(device); // [B, W, L]
    let l = tokens.size()[2];
    let n = obj.size()[1];
    let b = obj.size()[0];
    let valid = obj.ge(0).to_kind(Kind::Float).unsqueeze(-1); // [B, N, 1]
    let idx = obj.clamp_min(0).unsqueeze(-1).expand([b, n, l], false); // [B, N, L]
    tokens.gather(1, &idx, false).to_kind(Kind::Float) * valid
}

impl Batch {
    /// The batch of demonstration rows `demos`.
    pub fn gather(
        cache: &EpisodeTensors,
        norm: &Normaliser,
        demos: &[i64],
        device: Device,
    ) -> Batch {
        Self::gather_plan(cache, norm, demos, device, Plan::States)
    }

    /// [`Self::gather`] with the trajectory channels the model generates
    /// under `plan` ([`plan_traj`]).
    pub fn gather_plan(
        cache: &EpisodeTensors,
        norm: &Normaliser,
        demos: &[i64],
        device: Device,
        plan: Plan,
    ) -> Batch {
        let d = Tensor::from_slice(demos);
        let rows = cache.demo_record.index_select(0, &d);
        let ego = cache.ego.index_select(0, &d);
        Batch {
            input: condition_input(cache, &rows, &ego, device),
            x1: norm.normalise(&plan_traj(&cache.traj.index_select(0, &d), plan).to_device(device)),
            targets: grounding_targets(cache, &rows, device),
        }
    }
}

/// The channels of cached trajectories `traj` `[M, T, D]` the model
/// generates under `plan`: all of them, or (Panda controls) the controls
/// `u_t`, the control channels of the Panda [`super::TrajectoryLayout`]
/// `[q_{t+1}, u_t]`.
pub fn plan_traj(traj: &Tensor, plan: Plan) -> Tensor {
    match plan {
        Plan::States => traj.shallow_clone(),
        Plan::Controls => {
            let u = &super::layout::PANDA.control;
            traj.narrow(2, u.start as i64, u.len() as i64).contiguous()
        }
    }
}
