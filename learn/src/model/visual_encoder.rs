//! [`VisualEncoder`]: addressable multi-view visual tokens.
//!
//! One CNN backbone shared by all views maps each image to an `n x n`
//! feature grid (`Conv2d(k3, stride 1 or 2) + GroupNorm + ReLU` stages whose
//! total stride brings the image to the grid, e.g. AntMaze 64 px / 4 = the
//! native 16 x 16; a larger map is average-pooled to `n x n`, a smaller one
//! is refused by the config check); a shared linear layer projects each
//! cell to `d`. With `address` on, a zero-initialised linear projection of
//! `s = [xi, eta, nu]` (column, row, view, each in [-1, 1]) is added, as the
//! paper's equation for `z_j`. The paper leaves the backbone open; this small
//! CNN is this project's choice.
//!
//! Token order is view-major: token `j = c * n * n + row * n + col`, which
//! is how the episodes' `tokens[].view_major` indices are numbered.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

/// Backbone + projection + optional address encoding.
#[derive(Debug)]
pub struct VisualEncoder {
    convs: Vec<(nn::Conv2D, nn::GroupNorm)>,
    proj: nn::Linear,
    address: Option<nn::Linear>,
    grid: i64,
}

impl VisualEncoder {
    /// `channels` and `strides` per stage (at least one), `grid` cells per
    /// side, tokens `d` wide; `address` adds the zero-initialised address
    /// projection.
    pub fn new(
        p: nn::Path,
        channels: &[i64],
        strides: &[i64],
        grid: i64,
        d: i64,
        address: bool,
    ) -> VisualEncoder {
        let mut convs = Vec::with_capacity(channels.len());
        let mut c_in = 3;
        for (i, &c) in channels.iter().enumerate() {
            let cfg = nn::ConvConfig {
                stride: strides.get(i).copied().unwrap_or(2),
                padding: 1,
                ..Default::default()
            };
            let q = &p / "backbone" / i;
            convs.push((
                nn::conv2d(&q / "conv", c_in, c, 3, cfg),
                nn::group_norm(&q / "norm", 8.min(c), c, Default::default()),
            ));
            c_in = c;
        }
        let zero = nn::LinearConfig {
            ws_init: nn::Init::Const(0.0),
            bs_init: Some(nn::Init::Const(0.0)),
            bias: true,
        };
        VisualEncoder {
            convs,
            proj: nn::linear(&p / "proj", c_in, d, Default::default()),
            address: address.then(|| nn::linear(&p / "address", 3, d, zero)),
            grid,
        }
    }

    /// Grid side `n`.
    pub fn grid(&self) -> i64 {
        self.grid
    }

    /// The address `s_j` of every token of `views` views.
    ///
    /// # Shapes
    /// -> `[views * n * n, 3]`.
    pub fn addresses(&self, views: i64, device: tch::Device, kind: Kind) -> Tensor {
        let n = self.grid;
        let lin = |k: i64| {
            if k <= 1 {
                Tensor::zeros([k.max(1)], (kind, device))
            } else {
                Tensor::linspace(-1.0, 1.0, k, (kind, device))
            }
        };
        let xi = lin(n).view([1, 1, n]).expand([views, n, n], false); // column
        let eta = lin(n).view([1, n, 1]).expand([views, n, n], false); // row
        let nu = lin(views).view([views, 1, 1]).expand([views, n, n], false);
        Tensor::stack(&[xi, eta, nu], -1).reshape([views * n * n, 3])
    }

    /// # Shapes
    /// `images`: `[B, C, 3, H, W]` (float in [0, 1]) -> tokens `[B, C * n * n, d]`.
    pub fn forward(&self, images: &Tensor) -> Tensor {
        let s = images.size();
        let (b, c) = (s[0], s[1]);
        let mut h = images.reshape([b * c, s[2], s[3], s[4]]); // [B*C, 3, H, W]
        for (conv, norm) in &self.convs {
            h = norm.forward(&conv.forward(&h)).relu();
        }
        let n = self.grid;
        let h = if h.size()[2..] == [n, n] {
            h // native grid: one feature per token
        } else {
            h.adaptive_avg_pool2d([n, n]) // [B*C, F, n, n]
        };
        let f = h.size()[1];
        let h = h
            .reshape([b, c, f, n * n])
            .transpose(2, 3)
            .reshape([b, c * n * n, f]); // view-major
        let z = self.proj.forward(&h); // [B, L, d]
        match &self.address {
            Some(a) => {
                z + a
                    .forward(&self.addresses(c, images.device(), images.kind()))
                    .unsqueeze(0)
            }
            None => z,
        }
    }
}
