//! [`Normaliser`]: per-dimension min-max scaling of trajectories to
//! `[-s, s]`, with statistics from the training split (per channel, or per
//! time step and channel). Stored in checkpoints.

use tch::{Kind, Tensor};

/// Min-max statistics and the half-range `s`.
#[derive(Debug)]
pub struct Normaliser {
    /// Minimum, `[1, D]` or `[T, D]`.
    pub min: Tensor,
    /// Maximum, same shape.
    pub max: Tensor,
    /// Half-range `s`.
    pub scale: f64,
}

impl Normaliser {
    /// Statistics of `traj` `[M, T, D]`: over demos (and time unless `per_step`).
    pub fn fit(traj: &Tensor, scale: f64, per_step: bool) -> Normaliser {
        let (min, max) = if per_step {
            (
                traj.amin([0].as_slice(), false),
                traj.amax([0].as_slice(), false),
            ) // [T, D]
        } else {
            (
                traj.amin([0, 1].as_slice(), false).unsqueeze(0),
                traj.amax([0, 1].as_slice(), false).unsqueeze(0),
            ) // [1, D]
        };
        Normaliser { min, max, scale }
    }

    fn range(&self) -> Tensor {
        // A constant dimension maps to 0 (and back to its value).
        let r = &self.max - &self.min;
        r.where_self(&r.gt(1e-12), &r.ones_like())
    }

    /// `[-s, s]`-scaled copy of `x` `[B, T, D]`.
    pub fn normalise(&self, x: &Tensor) -> Tensor {
        let dev = x.device();
        ((x - self.min.to_device(dev)) / self.range().to_device(dev) * 2.0 - 1.0) * self.scale
    }

    /// Inverse of [`Normaliser::normalise`].
    pub fn denormalise(&self, x: &Tensor) -> Tensor {
        let dev = x.device();
        ((x / self.scale + 1.0) / 2.0) * self.range().to_device(dev) + self.min.to_device(dev)
    }

    /// Per channel, the largest `|normalise(x)| / s` over `traj` `[M, T, D]`:
    /// at most 1 inside the fitted range; trajectories outside it (validation
    /// demos on a small training split) give more, and their flow loss is
    /// then not comparable with the training loss (the targets are that many
    /// times larger).
    pub fn excursion(&self, traj: &Tensor) -> Vec<f64> {
        let z = (self.normalise(traj) / self.scale).abs(); // [M, T, D]
        let m = z.amax([0, 1].as_slice(), false).to_kind(Kind::Double);
        Vec::<f64>::try_from(&m).unwrap_or_default()
    }

    /// Both statistics in one `[2, *, D]` tensor (for checkpoints).
    pub fn to_tensor(&self) -> Tensor {
        Tensor::stack(&[&self.min, &self.max], 0).to_kind(Kind::Float)
    }

    /// From [`Normaliser::to_tensor`]'s layout.
    pub fn from_tensor(t: &Tensor, scale: f64) -> Normaliser {
        Normaliser {
            min: t.get(0),
            max: t.get(1),
            scale,
        }
    }
}
