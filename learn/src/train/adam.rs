//! [`Adam`]: Adam with its state in plain named tensors, so checkpoints hold
//! the moments and a resumed run continues bit for bit (tch's optimiser does
//! not expose its state). The update is PyTorch's `torch.optim.Adam`
//! (no weight decay, no amsgrad) with the in-place operations of its
//! single-tensor path (`torch/optim/adam.py`, `_single_tensor_adam`), so the
//! step touches each tensor as few times as PyTorch's does, i.e.
//! `m <- b1 m + (1-b1) g`, `v <- b2 v + (1-b2) g^2`,
//! `p <- p - lr/(1-b1^k) * m / (sqrt(v)/sqrt(1-b2^k) + eps)`.

use std::collections::BTreeMap;

use tch::Tensor;

/// Per-parameter Adam state.
#[derive(Debug)]
pub struct AdamState {
    /// First moment.
    pub m: Tensor,
    /// Second moment.
    pub v: Tensor,
    /// Updates applied so far.
    pub step: u64,
}

/// Adam over named parameters.
#[derive(Debug)]
pub struct Adam {
    /// `(b1, b2)`.
    pub betas: [f64; 2],
    /// Epsilon.
    pub eps: f64,
    /// State by parameter name.
    pub state: BTreeMap<String, AdamState>,
}

impl Adam {
    /// Fresh state (moments created on first update).
    pub fn new(betas: [f64; 2], eps: f64) -> Adam {
        Adam {
            betas,
            eps,
            state: BTreeMap::new(),
        }
    }

    /// Global L2 norm of the gradients of `params`.
    pub fn grad_norm(params: &[(String, Tensor)]) -> f64 {
        // One read-back for all parameters (a sync per parameter is slow on a GPU).
        let squares: Vec<Tensor> = params
            .iter()
            .map(|(_, p)| p.grad())
            .filter(|g| g.defined())
            .map(|g| g.square().sum(tch::Kind::Double))
            .collect();
        if squares.is_empty() {
            return 0.0;
        }
        Tensor::stack(&squares, 0)
            .sum(tch::Kind::Double)
            .double_value(&[])
            .sqrt()
    }

    /// One update of every parameter in `params` that has a gradient, after
    /// scaling all gradients by `clip / norm` when their norm exceeds `clip`
    /// (`clip` 0: no clipping). Each gradient is zeroed right after its
    /// moments are updated (no second pass over the gradients). A zero
    /// learning rate updates the moments only.
    pub fn step(&mut self, params: &[(String, Tensor)], lr: f64, clip: f64) {
        let _guard = tch::no_grad_guard();
        let scale = if clip > 0.0 {
            let n = Self::grad_norm(params);
            if n > clip { clip / (n + 1e-6) } else { 1.0 }
        } else {
            1.0
        };
        let [b1, b2] = self.betas;
        for (name, p) in params {
            let mut g = p.grad();
            if !g.defined() {
                continue;
            }
            if scale != 1.0 {
                let _ = g.g_mul_scalar_(scale);
            }
            let st = self.state.entry(name.clone()).or_insert_with(|| AdamState {
                m: p.zeros_like(),
                v: p.zeros_like(),
                step: 0,
            });
            st.step += 1;
            let k = st.step as f64;
            // torch.optim.Adam's single-tensor update, in place, with no
            // temporary but the denominator: tch's addcmul_/addcdiv_ take no
            // `value`, so g is scaled by sqrt(1-b2) for the second moment
            // (it is not needed afterwards) and the step size is folded into
            // the denominator (adam.py's capturable branch does the same).
            let _ = st.m.lerp_(&g, 1.0 - b1);
            let _ = g.g_mul_scalar_((1.0 - b2).sqrt());
            let _ = st.v.g_mul_scalar_(b2).addcmul_(&g, &g);
            let _ = g.zero_();
            let bc1 = 1.0 - b1.powf(k);
            let bc2 = 1.0 - b2.powf(k);
            let step_size_neg = -lr / bc1;
            if step_size_neg == 0.0 {
                continue;
            }
            let mut denom = st.v.sqrt();
            let _ = denom
                .g_div_scalar_(bc2.sqrt() * step_size_neg)
                .g_add_scalar_(self.eps / step_size_neg);
            let mut p = p.shallow_clone();
            let _ = p.addcdiv_(&st.m, &denom);
        }
    }
}

#[cfg(test)]
#[path = "adam_tests.rs"]
mod tests;
