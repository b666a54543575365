//! [`TemporalUnet`]: the Janner-style 1-D U-Net over trajectory time that
//! predicts the flow-matching velocity, conditioned on an embedding of the
//! flow time and of the task condition `c`.
//!
//! Layout (docs/reference.md section 5): `levels = mults.len()`; level `i` has
//! `base * mults[i]` channels, two [`ResidualTemporalBlock`]s, a residual
//! pre-normed [`LinearAttention`], and (except the last level) a down-sampling
//! `Conv1d(k3, s2)`. The middle has block, attention, block. The up path
//! mirrors it with skip connections and `ConvTranspose1d(k4, s2)`. Blocks are
//! `Conv1d(k5) + GroupNorm(8) + Mish`, the embedding added after the first.
//! The embedding is `MLP(sinusoidal(1000 s)) + MLP(c)`, `base` wide.

use tch::Tensor;
use tch::nn::{self, Module};

/// Number of GroupNorm groups in every temporal block.
const GROUPS: i64 = 8;

/// `Conv1d(k) -> GroupNorm(8) -> Mish`.
#[derive(Debug)]
struct ConvBlock {
    conv: nn::Conv1D,
    norm: nn::GroupNorm,
}

impl ConvBlock {
    fn new(p: nn::Path, c_in: i64, c_out: i64, k: i64) -> ConvBlock {
        let cfg = nn::ConvConfig {
            padding: k / 2,
            ..Default::default()
        };
        ConvBlock {
            conv: nn::conv1d(&p / "conv", c_in, c_out, k, cfg),
            norm: nn::group_norm(&p / "norm", GROUPS, c_out, Default::default()),
        }
    }

    /// # Shapes
    /// `x`: `[B, c_in, T]` -> `[B, c_out, T]`.
    fn forward(&self, x: &Tensor) -> Tensor {
        self.norm.forward(&self.conv.forward(x)).mish()
    }
}

/// Two [`ConvBlock`]s with the embedding (projected by `Mish -> Linear`)
/// added between them, plus a residual (1x1 conv when the width changes).
#[derive(Debug)]
pub struct ResidualTemporalBlock {
    block0: ConvBlock,
    block1: ConvBlock,
    emb: nn::Linear,
    /// VarStore path of `emb` (a condition/time projection).
    emb_path: String,
    residual: Option<nn::Conv1D>,
}

impl ResidualTemporalBlock {
    fn new(p: nn::Path, c_in: i64, c_out: i64, emb_dim: i64) -> ResidualTemporalBlock {
        ResidualTemporalBlock {
            block0: ConvBlock::new(&p / "block0", c_in, c_out, 5),
            block1: ConvBlock::new(&p / "block1", c_out, c_out, 5),
            emb: nn::linear(&p / "emb", emb_dim, c_out, Default::default()),
            emb_path: path_name(&(&p / "emb")),
            residual: (c_in != c_out)
                .then(|| nn::conv1d(&p / "residual", c_in, c_out, 1, Default::default())),
        }
    }

    /// # Shapes
    /// `x`: `[B, c_in, T]`, `e`: `[B, emb]` -> `[B, c_out, T]`.
    fn forward(&self, x: &Tensor, e: &Tensor) -> Tensor {
        let h = self.block0.forward(x) + self.emb.forward(&e.mish()).unsqueeze(-1); // [B, c_out, T]
        let h = self.block1.forward(&h);
        match &self.residual {
            Some(r) => h + r.forward(x),
            None => h + x,
        }
    }
}

/// Linear attention over time (4 heads of 32), as diffuser's and TeLoGraF's
/// `LinearAttention` (`code/z_diffuser.py`): queries scaled by
/// `dim_head^-1/2` (no softmax), keys softmaxed over time,
/// `context = K V^T`, `out = context^T Q`. Applied as
/// `x + Attn(LayerNorm_channels(x))` (their `Residual(PreNorm(..))`).
#[derive(Debug)]
pub struct LinearAttention {
    norm: nn::LayerNorm,
    qkv: nn::Conv1D,
    out: nn::Conv1D,
    heads: i64,
    dim_head: i64,
}

impl LinearAttention {
    /// Attention over `dim` channels (variables `norm`, `qkv` `[384, dim, 1]`, `out`).
    pub fn new(p: nn::Path, dim: i64) -> LinearAttention {
        let (heads, dim_head) = (4, 32);
        let hidden = heads * dim_head;
        LinearAttention {
            norm: nn::layer_norm(&p / "norm", vec![dim], Default::default()),
            qkv: nn::conv1d(
                &p / "qkv",
                dim,
                3 * hidden,
                1,
                nn::ConvConfig {
                    bias: false,
                    ..Default::default()
                },
            ),
            out: nn::conv1d(&p / "out", hidden, dim, 1, Default::default()),
            heads,
            dim_head,
        }
    }

    /// # Shapes
    /// `x`: `[B, C, T]` -> `[B, C, T]`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let (b, _c, t) = x.size3().unwrap_or((0, 0, 0));
        let h = self.norm.forward(&x.transpose(1, 2)).transpose(1, 2); // [B, C, T]
        let qkv = self.qkv.forward(&h).chunk(3, 1); // 3 x [B, H*dh, T]
        let split = |z: &Tensor| z.reshape([b, self.heads, self.dim_head, t]);
        let q = split(&qkv[0]) * (self.dim_head as f64).powf(-0.5); // [B, H, dh, T]
        let k = split(&qkv[1]).softmax(-1, None); // [B, H, dh, T]
        let v = split(&qkv[2]); // [B, H, dh, T]
        let context = k.matmul(&v.transpose(-1, -2)); // [B, H, dh, dh]
        let out = context.transpose(-1, -2).matmul(&q); // [B, H, dh, T]
        x + self
            .out
            .forward(&out.reshape([b, self.heads * self.dim_head, t]))
    }
}

/// Sinusoidal embedding of a scalar per batch element.
///
/// # Shapes
/// `s`: `[B]` -> `[B, dim]` (`dim` even): `[sin(s w_k), cos(s w_k)]`,
/// `w_k = 10000^(-k / (dim/2 - 1))`.
pub fn sinusoidal(s: &Tensor, dim: i64) -> Tensor {
    let half = dim / 2;
    let scale = (10000f64).ln() / ((half - 1).max(1) as f64);
    let freqs = (Tensor::arange(half, (s.kind(), s.device())) * -scale).exp(); // [half]
    let arg = s.unsqueeze(-1) * freqs.unsqueeze(0); // [B, half]
    Tensor::cat(&[arg.sin(), arg.cos()], -1)
}

/// One level of the down or up path.
#[derive(Debug)]
struct Level {
    res0: ResidualTemporalBlock,
    res1: ResidualTemporalBlock,
    attn: LinearAttention,
    resample: Option<Resample>,
}

#[derive(Debug)]
enum Resample {
    Down(nn::Conv1D),
    Up(nn::ConvTranspose1D),
}

/// The Temporal U-Net velocity field `v(c, s, x)`.
#[derive(Debug)]
pub struct TemporalUnet {
    time_mlp: (nn::Linear, nn::Linear),
    cond_mlp: (nn::Linear, nn::Linear),
    downs: Vec<Level>,
    mid0: ResidualTemporalBlock,
    mid_attn: LinearAttention,
    mid1: ResidualTemporalBlock,
    ups: Vec<Level>,
    final_block: ConvBlock,
    final_conv: nn::Conv1D,
    base: i64,
    /// VarStore paths of the condition/time projections (tagged when built).
    condition_time: Vec<String>,
}

/// The VarStore path of `p` (`a.b.c`), the prefix of its variables' names.
fn path_name(p: &nn::Path<'_>) -> String {
    p.components().collect::<Vec<_>>().join(".")
}

impl TemporalUnet {
    /// A U-Net for trajectories of `dim` channels, conditioned on vectors of
    /// `cond_dim`, `base` channels at the first level, `mults` per level.
    /// The horizon must be divisible by `2^(mults.len() - 1)`.
    pub fn new(p: nn::Path, dim: i64, cond_dim: i64, base: i64, mults: &[i64]) -> TemporalUnet {
        let emb = base;
        let widths: Vec<i64> = std::iter::once(dim)
            .chain(mults.iter().map(|m| base * m))
            .collect();
        let pairs: Vec<(i64, i64)> = widths.windows(2).map(|w| (w[0], w[1])).collect();
        let n = pairs.len();
        let mlp = |q: nn::Path, i: i64| {
            (
                nn::linear(&q / "0", i, 4 * emb, Default::default()),
                nn::linear(&q / "1", 4 * emb, emb, Default::default()),
            )
        };
        let downs: Vec<Level> = pairs
            .iter()
            .enumerate()
            .map(|(i, &(c_in, c_out))| {
                let q = &p / "downs" / i;
                Level {
                    res0: ResidualTemporalBlock::new(&q / "res0", c_in, c_out, emb),
                    res1: ResidualTemporalBlock::new(&q / "res1", c_out, c_out, emb),
                    attn: LinearAttention::new(&q / "attn", c_out),
                    resample: (i + 1 < n).then(|| {
                        Resample::Down(nn::conv1d(
                            &q / "down",
                            c_out,
                            c_out,
                            3,
                            nn::ConvConfig {
                                stride: 2,
                                padding: 1,
                                ..Default::default()
                            },
                        ))
                    }),
                }
            })
            .collect();
        let mid = *widths.last().unwrap_or(&base);
        let first = widths.get(1).copied().unwrap_or(base);
        let ups: Vec<Level> = pairs
            .iter()
            .skip(1)
            .rev()
            .enumerate()
            .map(|(i, &(c_in, c_out))| {
                let q = &p / "ups" / i;
                Level {
                    res0: ResidualTemporalBlock::new(&q / "res0", 2 * c_out, c_in, emb),
                    res1: ResidualTemporalBlock::new(&q / "res1", c_in, c_in, emb),
                    attn: LinearAttention::new(&q / "attn", c_in),
                    resample: Some(Resample::Up(nn::conv_transpose1d(
                        &q / "up",
                        c_in,
                        c_in,
                        4,
                        nn::ConvTransposeConfig {
                            stride: 2,
                            padding: 1,
                            ..Default::default()
                        },
                    ))),
                }
            })
            .collect();
        // Built in this order (the initialisation draws follow it).
        let time_mlp = mlp(&p / "time_mlp", emb);
        let cond_mlp = mlp(&p / "cond_mlp", cond_dim);
        let mid0 = ResidualTemporalBlock::new(&p / "mid0", mid, mid, emb);
        let mid_attn = LinearAttention::new(&p / "mid_attn", mid);
        let mid1 = ResidualTemporalBlock::new(&p / "mid1", mid, mid, emb);
        let final_block = ConvBlock::new(&p / "final_block", first, first, 5);
        let final_conv = nn::conv1d(&p / "final_conv", first, dim, 1, Default::default());
        let mut condition_time = vec![path_name(&(&p / "time_mlp")), path_name(&(&p / "cond_mlp"))];
        let levels = downs.iter().chain(&ups);
        condition_time.extend(
            levels
                .flat_map(|l: &Level| [&l.res0, &l.res1])
                .chain([&mid0, &mid1])
                .map(|b| b.emb_path.clone()),
        );
        TemporalUnet {
            time_mlp,
            cond_mlp,
            downs,
            mid0,
            mid_attn,
            mid1,
            ups,
            final_block,
            final_conv,
            base,
            condition_time,
        }
    }

    /// Whether the variable `name` (its full VarStore name) is one of the
    /// parameters that the condition/time adaptation stage trains: the time
    /// and condition MLPs and every block's embedding projection, tagged by
    /// their paths when the U-Net was built.
    pub fn is_condition_time(&self, name: &str) -> bool {
        self.condition_time.iter().any(|m| {
            name.strip_prefix(m.as_str())
                .is_some_and(|rest| rest.starts_with('.'))
        })
    }

    /// The velocity.
    ///
    /// # Shapes
    /// `x`: `[B, T, D]`, `s`: `[B]` (flow time in [0, 1]), `c`: `[B, cond]` -> `[B, T, D]`.
    pub fn forward(&self, x: &Tensor, s: &Tensor, c: &Tensor) -> Tensor {
        let mlp = |m: &(nn::Linear, nn::Linear), z: &Tensor| m.1.forward(&m.0.forward(z).mish());
        let e = mlp(&self.time_mlp, &sinusoidal(&(s * 1000.0), self.base)) + mlp(&self.cond_mlp, c); // [B, emb]
        let mut h = x.transpose(1, 2); // [B, D, T]
        let mut skips = Vec::with_capacity(self.downs.len());
        for level in &self.downs {
            h = level.res0.forward(&h, &e);
            h = level.res1.forward(&h, &e);
            h = level.attn.forward(&h);
            skips.push(h.shallow_clone());
            if let Some(Resample::Down(d)) = &level.resample {
                h = d.forward(&h); // [B, C, T/2]
            }
        }
        h = self.mid0.forward(&h, &e);
        h = self.mid_attn.forward(&h);
        h = self.mid1.forward(&h, &e);
        // Up levels take the skips deepest first; the first level's skip is unused.
        for level in &self.ups {
            if let Some(skip) = skips.pop() {
                h = Tensor::cat(&[&h, &skip], 1); // [B, 2C, T]
            }
            h = level.res0.forward(&h, &e);
            h = level.res1.forward(&h, &e);
            h = level.attn.forward(&h);
            if let Some(Resample::Up(u)) = &level.resample {
                h = u.forward(&h); // [B, C, 2T]
            }
        }
        let out = self.final_conv.forward(&self.final_block.forward(&h)); // [B, D, T]
        out.transpose(1, 2)
    }
}
