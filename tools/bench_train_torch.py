#!/usr/bin/env python3
"""PyTorch peer of the Rust training-step benchmark (tools/bench-train).

`run FILE`: reads the safetensors file that `learn/examples/bench_train.rs`
wrote (the fresh weights as `model.<VarStore path>`, the batch as `batch.*`,
the resolved config and the benchmark settings in the header), rebuilds the
same Vision-TL-Action model in plain PyTorch (module names = the VarStore
paths, so `load_state_dict(strict=True)` takes the Rust weights), times the
same training step (flow-matching MSE + grounding weight x grounding loss,
backward, gradient-norm clip, `torch.optim.Adam` with the same
hyper-parameters) and the same Euler sampling, and prints one JSON object per
line like the Rust side.

`report RUST.jsonl TORCH.jsonl`: the side-by-side table, the Rust/PyTorch
ratios, and the check that both first-step losses agree (exit status 1 when
they do not).

The modules mirror learn/src/model/*.rs line by line; keep them in step.
"""

import argparse
import json
import math
import statistics
import sys
import time

import torch
import torch.nn.functional as F
from torch import nn

NODE_TYPES = 9
EPS = 1e-8


def peak_rss_mib():
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# --- graph encoder (graph_encoder.rs) ---------------------------------------


def normalised_adjacency(adj, mask):
    n = adj.shape[1]
    eye = torch.eye(n, dtype=adj.dtype).unsqueeze(0)
    m = mask.to(adj.dtype)
    a = (adj + eye * m.unsqueeze(-1)) * m.unsqueeze(-1) * m.unsqueeze(1)
    deg = a.sum(-1)
    inv = deg.clamp_min(1.0).pow(-0.5) * m
    return inv.unsqueeze(-1) * a * inv.unsqueeze(1)


def masked_mean(x, mask):
    m = mask.to(x.dtype).unsqueeze(-1)
    return (x * m).sum(1) / m.sum(1).clamp_min(1.0)


class Gcn(nn.ModuleList):
    """Layers are children `0..layers` (VarStore `gcn.<i>.weight`)."""

    def __init__(self, inp, width, out, layers):
        layers = max(layers, 1)
        dims = [inp] + [width] * (layers - 1) + [out]
        super().__init__(nn.Linear(dims[i], dims[i + 1]) for i in range(layers))

    def forward(self, h, a_hat):
        # PyG GCNConv order: aggregate H W, then add the bias.
        for i, lin in enumerate(self):
            h = a_hat @ (h @ lin.weight.T) + lin.bias
            if i + 1 < len(self):
                h = h.relu()
        return h


class NodeEmbedding(nn.Module):
    def __init__(self, max_objects, d_obj, horizon):
        super().__init__()
        # `type` is taken by nn.Module.type() (add_module refuses it); register it directly.
        self._modules["type"] = nn.Embedding(NODE_TYPES, 16)
        self.ap_type = nn.Embedding(3, 8)
        self.object = nn.Embedding(max_objects + 1, d_obj)
        self.shape = nn.Embedding(4, 8)
        self.horizon = float(max(horizon, 1))

    def forward(self, f):
        col = lambda i: f[..., i]  # noqa: E731
        cat = lambda i: (col(i) + 1.0).clamp_min(0.0).long()  # noqa: E731

        def time_(i):
            t = col(i)
            return (t >= 0).to(t.dtype) * (t / self.horizon + 1.0) - 1.0

        node_type = col(0).clamp_min(0.0).long()
        return torch.cat(
            [
                self._modules["type"](node_type),
                time_(1).unsqueeze(-1),
                time_(2).unsqueeze(-1),
                self.ap_type(cat(3)),
                self.object(cat(4)),
                self.shape(cat(5)),
                col(6).unsqueeze(-1),
            ],
            -1,
        )


class GraphEncoder(nn.Module):
    def __init__(self, max_objects, d_obj, horizon, width, d, layers):
        super().__init__()
        self.embed = NodeEmbedding(max_objects, d_obj, horizon)
        self.gcn = Gcn(16 + 2 + 8 + d_obj + 8 + 1, width, d, layers)

    def forward(self, features, a_hat):
        return self.gcn(self.embed(features), a_hat)


# --- visual encoder (visual_encoder.rs) -------------------------------------


class ConvNorm2d(nn.Module):
    def __init__(self, c_in, c, stride):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c, 3, stride=stride, padding=1)
        self.norm = nn.GroupNorm(min(8, c), c)


class VisualEncoder(nn.Module):
    def __init__(self, channels, strides, grid, d, address):
        super().__init__()
        stages, c_in = [], 3
        for c, st in zip(channels, strides):
            stages.append(ConvNorm2d(c_in, c, st))
            c_in = c
        self.backbone = nn.ModuleList(stages)
        self.proj = nn.Linear(c_in, d)
        self.address = nn.Linear(3, d) if address else None
        self.grid = grid

    def addresses(self, views, dtype):
        n = self.grid

        def lin(k):
            return torch.zeros(max(k, 1), dtype=dtype) if k <= 1 else torch.linspace(-1.0, 1.0, k, dtype=dtype)

        xi = lin(n).view(1, 1, n).expand(views, n, n)
        eta = lin(n).view(1, n, 1).expand(views, n, n)
        nu = lin(views).view(views, 1, 1).expand(views, n, n)
        return torch.stack([xi, eta, nu], -1).reshape(views * n * n, 3)

    def forward(self, images):
        b, c = images.shape[:2]
        h = images.reshape(b * c, *images.shape[2:])
        for st in self.backbone:
            h = st.norm(st.conv(h)).relu()
        n = self.grid
        if tuple(h.shape[2:]) != (n, n):
            h = F.adaptive_avg_pool2d(h, (n, n))
        f = h.shape[1]
        h = h.reshape(b, c, f, n * n).transpose(2, 3).reshape(b, c * n * n, f)
        z = self.proj(h)
        if self.address is not None:
            z = z + self.address(self.addresses(c, images.dtype)).unsqueeze(0)
        return z


# --- fusion (fusion.rs) -----------------------------------------------------


class MultiHeadAttention(nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.q = nn.Linear(d, d)
        self.k = nn.Linear(d, d)
        self.v = nn.Linear(d, d)
        self.o = nn.Linear(d, d)
        self.heads = heads

    def forward(self, query, kv, key_mask=None):
        b, nq, d = query.shape
        nk = kv.shape[1]
        dh = d // self.heads

        def split(t, n):
            return t.reshape(b, n, self.heads, dh).transpose(1, 2)

        q = split(self.q(query), nq)
        k = split(self.k(kv), nk)
        v = split(self.v(kv), nk)
        scores = q @ k.transpose(-1, -2) / math.sqrt(dh)
        if key_mask is not None:
            scores = scores.masked_fill((key_mask <= 0.5).view(b, 1, 1, nk), float("-inf"))
        attn = scores.softmax(-1)
        out = (attn @ v).transpose(1, 2).reshape(b, nq, d)
        return self.o(out), attn


class FusionLayer(nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.g_from_v = MultiHeadAttention(d, heads)
        self.v_from_g = MultiHeadAttention(d, heads)
        self.ln_x = nn.LayerNorm(d)
        self.ln_z = nn.LayerNorm(d)


class Fusion(nn.ModuleList):
    def __init__(self, d, heads, layers):
        super().__init__(FusionLayer(d, heads) for _ in range(layers))

    def forward(self, x, z, node_mask):
        attention = []
        for layer in self:
            dx, a = layer.g_from_v(x, z, None)
            x = layer.ln_x(x + dx)
            dz, _ = layer.v_from_g(z, x, node_mask)
            z = layer.ln_z(z + dz)
            attention.append(a)
        return x, z, attention


# --- conditioner (conditioner.rs) -------------------------------------------


class Conditioner(nn.Module):
    def __init__(self, m):
        super().__init__()
        if m["kind"] not in ("vtla", "fusion"):
            raise SystemExit(f"bench_train_torch: model kind {m['kind']!r} is not mirrored here (vtla, fusion)")
        d = m["d_model"]
        self.graph = GraphEncoder(m["max_objects"], m["d_obj"], m["horizon"], m["gcn_width"], d, m["gcn_layers"])
        strides = m.get("cnn_strides") or [2] * len(m["cnn_channels"])
        self.visual = VisualEncoder(m["cnn_channels"], strides, m["grid"], d, m["kind"] == "vtla")
        self.fusion = Fusion(d, m["heads"], m["fusion_layers"])
        self.out = nn.Linear(d, d)
        e = m["ego_dim"]
        self.ego = nn.ModuleList([nn.Linear(e, 64), nn.Linear(64, 64), nn.Linear(64, e)])

    def forward(self, inp):
        a_hat = normalised_adjacency(inp["adjacency"], inp["node_mask"])
        x = self.graph(inp["features"], a_hat)
        z = self.visual(inp["images"])
        fx, fz, attention = self.fusion(x, z, inp["node_mask"])
        pooled = masked_mean(fx, inp["node_mask"]) + fz.mean(1)
        f = self.out(pooled)
        l0, l1, l2 = self.ego
        e = l2(l1(l0(inp["ego"]).relu()).relu())
        return torch.cat([f, e], -1), attention


# --- temporal U-Net (unet.rs) -----------------------------------------------

GROUPS = 8


class ConvBlock(nn.Module):
    def __init__(self, c_in, c_out, k):
        super().__init__()
        self.conv = nn.Conv1d(c_in, c_out, k, padding=k // 2)
        self.norm = nn.GroupNorm(GROUPS, c_out)

    def forward(self, x):
        return F.mish(self.norm(self.conv(x)))


class ResidualTemporalBlock(nn.Module):
    def __init__(self, c_in, c_out, emb_dim):
        super().__init__()
        self.block0 = ConvBlock(c_in, c_out, 5)
        self.block1 = ConvBlock(c_out, c_out, 5)
        self.emb = nn.Linear(emb_dim, c_out)
        self.residual = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else None

    def forward(self, x, e):
        h = self.block0(x) + self.emb(F.mish(e)).unsqueeze(-1)
        h = self.block1(h)
        return h + (self.residual(x) if self.residual is not None else x)


class LinearAttention(nn.Module):
    def __init__(self, dim, heads=4, dim_head=32):
        super().__init__()
        hidden = heads * dim_head
        self.norm = nn.LayerNorm(dim)
        self.qkv = nn.Conv1d(dim, 3 * hidden, 1, bias=False)
        self.out = nn.Conv1d(hidden, dim, 1)
        self.heads, self.dim_head = heads, dim_head

    def forward(self, x):
        b, _, t = x.shape
        h = self.norm(x.transpose(1, 2)).transpose(1, 2)
        q, k, v = self.qkv(h).chunk(3, 1)

        def split(z):
            return z.reshape(b, self.heads, self.dim_head, t)

        q = split(q) * self.dim_head ** -0.5  # diffuser's LinearAttention
        k = split(k).softmax(-1)
        v = split(v)
        context = k @ v.transpose(-1, -2)
        out = context.transpose(-1, -2) @ q
        return x + self.out(out.reshape(b, self.heads * self.dim_head, t))


def sinusoidal(s, dim):
    half = dim // 2
    scale = math.log(10000.0) / max(half - 1, 1)
    freqs = (torch.arange(half, dtype=s.dtype) * -scale).exp()
    arg = s.unsqueeze(-1) * freqs.unsqueeze(0)
    return torch.cat([arg.sin(), arg.cos()], -1)


class Level(nn.Module):
    def __init__(self, res_in, res_out, emb, resample=None):
        super().__init__()
        self.res0 = ResidualTemporalBlock(res_in, res_out, emb)
        self.res1 = ResidualTemporalBlock(res_out, res_out, emb)
        self.attn = LinearAttention(res_out)
        if resample == "down":
            self.down = nn.Conv1d(res_out, res_out, 3, stride=2, padding=1)
        elif resample == "up":
            self.up = nn.ConvTranspose1d(res_out, res_out, 4, stride=2, padding=1)


class TemporalUnet(nn.Module):
    def __init__(self, dim, cond_dim, base, mults):
        super().__init__()
        emb = base
        widths = [dim] + [base * m for m in mults]
        pairs = list(zip(widths[:-1], widths[1:]))
        n = len(pairs)

        def mlp(i):
            return nn.ModuleList([nn.Linear(i, 4 * emb), nn.Linear(4 * emb, emb)])

        self.time_mlp = mlp(emb)
        self.cond_mlp = mlp(cond_dim)
        self.downs = nn.ModuleList(
            Level(c_in, c_out, emb, "down" if i + 1 < n else None) for i, (c_in, c_out) in enumerate(pairs)
        )
        mid = widths[-1]
        first = widths[1] if len(widths) > 1 else base
        self.mid0 = ResidualTemporalBlock(mid, mid, emb)
        self.mid_attn = LinearAttention(mid)
        self.mid1 = ResidualTemporalBlock(mid, mid, emb)
        self.ups = nn.ModuleList(Level(2 * c_out, c_in, emb, "up") for (c_in, c_out) in reversed(pairs[1:]))
        self.final_block = ConvBlock(first, first, 5)
        self.final_conv = nn.Conv1d(first, dim, 1)
        self.base = base

    def forward(self, x, s, c):
        def mlp(m, z):
            return m[1](F.mish(m[0](z)))

        e = mlp(self.time_mlp, sinusoidal(s * 1000.0, self.base)) + mlp(self.cond_mlp, c)
        h = x.transpose(1, 2)
        skips = []
        for level in self.downs:
            h = level.res0(h, e)
            h = level.res1(h, e)
            h = level.attn(h)
            skips.append(h)
            if hasattr(level, "down"):
                h = level.down(h)
        h = self.mid0(h, e)
        h = self.mid_attn(h)
        h = self.mid1(h, e)
        for level in self.ups:
            if skips:
                h = torch.cat([h, skips.pop()], 1)
            h = level.res0(h, e)
            h = level.res1(h, e)
            h = level.attn(h)
            h = level.up(h)
        return self.final_conv(self.final_block(h)).transpose(1, 2)


# --- flow model (flow.rs, grounding.rs) -------------------------------------


def grounding_loss(attention, targets):
    a = attention.mean(1)
    t = targets.to(attention.dtype)
    mass = (a * t).sum(-1)
    q = (t.sum(-1) > 0).to(attention.dtype)
    nll = -mass.clamp_min(EPS).log() * q
    per_sample = nll.sum(-1) / q.sum(-1).clamp_min(1.0)
    return per_sample.mean()


class FlowModel(nn.Module):
    def __init__(self, m):
        super().__init__()
        self.cond = Conditioner(m)
        self.unet = TemporalUnet(m["traj_dim"], m["d_model"] + m["ego_dim"], m["unet_base"], m["unet_mults"])
        w = m.get("loss_channel_weights") or []
        self.channel_weights = torch.tensor(w, dtype=torch.float32) / (sum(w) / len(w)) if w else None

    def flow_loss(self, inp, x1, x0, s, targets):
        c, attention = self.cond(inp)
        sv = s.view(-1, 1, 1)
        xs = sv * x1 + (1.0 - sv) * x0
        v = self.unet(xs, s, c)
        sq = (v - (x1 - x0)).square()
        flow = (sq * self.channel_weights.to(sq.dtype)).mean() if self.channel_weights is not None else sq.mean()
        if attention and targets is not None:
            ground = grounding_loss(attention[-1], targets)
        else:
            ground = torch.zeros((), dtype=x1.dtype)
        return flow, ground

    @torch.no_grad()
    def sample(self, inp, x0, steps):
        c, _ = self.cond(inp)
        b = x0.shape[0]
        x = x0
        n = max(steps, 1)
        for k in range(n):
            s = torch.full((b,), k / n, dtype=x0.dtype)
            x = x + self.unet(x, s, c) / n
        return x


# --- run --------------------------------------------------------------------

INPUTS = ("features", "oracle", "adjacency", "node_mask", "images", "ego")


def load_weights(model, weights, path):
    """Strict load with a readable list of every name or shape mismatch."""
    own = model.state_dict()
    missing = sorted(set(own) - set(weights))
    extra = sorted(set(weights) - set(own))
    shapes = sorted(
        f"{k}: file {tuple(weights[k].shape)}, model {tuple(own[k].shape)}"
        for k in set(own) & set(weights)
        if tuple(own[k].shape) != tuple(weights[k].shape)
    )
    if missing or extra or shapes:
        lines = [f"bench_train_torch: the weights in {path} do not match the PyTorch model:"]
        lines += [f"  missing in file: {k} {tuple(own[k].shape)}" for k in missing]
        lines += [f"  not in model:    {k} {tuple(weights[k].shape)}" for k in extra]
        lines += [f"  shape mismatch:  {s}" for s in shapes]
        print("\n".join(lines), file=sys.stderr)
        raise SystemExit(2)
    model.load_state_dict(weights, strict=True)


def run(args):
    from safetensors import safe_open
    from safetensors.torch import load_file

    torch.set_num_threads(args.threads)
    t_start = time.perf_counter()
    with safe_open(args.file, framework="pt") as f:
        meta = f.metadata() or {}
    if meta.get("format") != "vtla-bench-train/1":
        raise SystemExit(f"bench_train_torch: {args.file} is not a bench_train file (format {meta.get('format')!r})")
    cfg = json.loads(meta["config"])
    bench = json.loads(meta["bench"])
    tensors = load_file(args.file)
    weights = {k[len("model.") :]: v for k, v in tensors.items() if k.startswith("model.")}
    batch = {k[len("batch.") :]: v for k, v in tensors.items() if k.startswith("batch.")}
    model = FlowModel(cfg["model"])
    load_weights(model, weights, args.file)
    inp = {k: batch[k] for k in INPUTS}
    x1, x0, s, targets = batch["x1"], batch["x0"], batch["s"], batch["targets"]
    w = bench["grounding_weight"]
    params = list(model.parameters())
    opt = torch.optim.Adam(params, lr=bench["lr"], betas=tuple(bench["betas"]), eps=bench["adam_eps"])
    clip = bench["grad_clip"]
    warmup = bench["warmup"] if args.warmup is None else args.warmup
    steps = bench["steps"] if args.steps is None else args.steps
    print(
        json.dumps(
            {
                "event": "setup",
                "impl": "pytorch",
                "torch": torch.__version__,
                "params": sum(p.numel() for p in params),
                "tensors": len(params),
                "batch": int(x1.shape[0]),
                "threads": torch.get_num_threads(),
                "setup_s": time.perf_counter() - t_start,
            }
        ),
        flush=True,
    )

    fwd, bwd, upd, total, losses = [], [], [], [], []
    for step in range(warmup + steps):
        t0 = time.perf_counter()
        flow, ground = model.flow_loss(inp, x1, x0, s, targets)
        loss = flow + ground * w
        fl, gl, tl = flow.item(), ground.item(), loss.item()
        t1 = time.perf_counter()
        loss.backward()
        t2 = time.perf_counter()
        if clip > 0:
            torch.nn.utils.clip_grad_norm_(params, clip)
        opt.step()
        opt.zero_grad()
        t3 = time.perf_counter()
        if not math.isfinite(tl):
            raise SystemExit(f"bench_train_torch: non-finite loss at step {step + 1}: flow {fl}, grounding {gl}")
        losses.append({"step": step + 1, "flow": fl, "grounding": gl, "loss": tl})
        if step >= warmup:
            fwd.append((t1 - t0) * 1e3)
            bwd.append((t2 - t1) * 1e3)
            upd.append((t3 - t2) * 1e3)
            total.append((t3 - t0) * 1e3)
    rss_train = peak_rss_mib()

    sample_ms = None
    k = bench["k"] if args.k is None else args.k
    n_steps = bench["sample_steps"]
    chunk = max(bench["sample_batch"], 1)
    if k > 0:
        one = {name: v[:1] for name, v in inp.items()}
        t0 = time.perf_counter()
        done, out = 0, []
        while done < k:
            n = min(chunk, k - done)
            x0s = torch.randn(n, *x1.shape[1:])
            rep = {name: v.repeat_interleave(n, 0) for name, v in one.items()}
            out.append(model.sample(rep, x0s, n_steps))
            done += n
        x = torch.cat(out, 0)
        finite = bool(torch.isfinite(x).all())
        sample_ms = (time.perf_counter() - t0) * 1e3
        if not finite:
            raise SystemExit("bench_train_torch: sampling produced non-finite values")
    print(
        json.dumps(
            {
                "event": "result",
                "impl": "pytorch",
                "losses": losses,
                "step_ms": total,
                "step_ms_median": statistics.median(total),
                "forward_ms_median": statistics.median(fwd),
                "backward_ms_median": statistics.median(bwd),
                "adam_ms_median": statistics.median(upd),
                "sample_ms": sample_ms,
                "sample_k": k,
                "sample_steps": n_steps,
                "sample_batch": chunk,
                "peak_rss_train_mib": rss_train,
                "peak_rss_mib": peak_rss_mib(),
                "threads": torch.get_num_threads(),
            }
        ),
        flush=True,
    )


# --- report -----------------------------------------------------------------


def read_lines(path):
    out = {"setup": [], "result": []}
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line.startswith("{"):
                obj = json.loads(line)
                out.setdefault(obj.get("event"), []).append(obj)
    if not out["result"]:
        raise SystemExit(f"bench_train_torch: no result line in {path}")
    return out


def report(args):
    rs, ts = read_lines(args.rust), read_lines(args.torch)
    r_res, t_res = rs["result"], ts["result"]
    fails = []

    # Same weights and batch: the first-step losses must agree.
    r0, t0 = r_res[0]["losses"][0], t_res[0]["losses"][0]
    print("first-step losses (same weights, same batch):")
    for key in ("flow", "grounding", "loss"):
        a, b = r0[key], t0[key]
        rel = abs(a - b) / max(abs(b), 1e-12)
        ok = rel <= args.tol
        print(f"  {key:<10} tch {a:.8g}  pytorch {b:.8g}  rel diff {rel:.2e}  {'ok' if ok else 'MISMATCH'}")
        if not ok:
            fails.append(f"first-step {key} loss differs by {rel:.2e} relative (> {args.tol:g})")
    if len(r_res[0]["losses"]) > 1 and len(t_res[0]["losses"]) > 1:
        a, b = r_res[0]["losses"][1]["loss"], t_res[0]["losses"][1]["loss"]
        rel = abs(a - b) / max(abs(b), 1e-12)
        note = "ok" if rel <= 1e-3 else "differs (Adam update or gradients?)"
        print(f"  step 2     tch {a:.8g}  pytorch {b:.8g}  rel diff {rel:.2e}  {note} (after one Adam update)")

    def pooled(results, key):
        xs = [x for r in results for x in r[key]]
        return statistics.median(xs), len(xs)

    def med(results, key):
        vals = [r[key] for r in results if r.get(key) is not None]
        return statistics.median(vals) if vals else None

    def worst(results, key):
        vals = [r[key] for r in results if r.get(key) is not None]
        return max(vals) if vals else None

    r_step, rn = pooled(r_res, "step_ms")
    t_step, tn = pooled(t_res, "step_ms")
    rows = [
        ("training step, median (ms)", r_step, t_step),
        ("  forward + loss (ms)", med(r_res, "forward_ms_median"), med(t_res, "forward_ms_median")),
        ("  backward (ms)", med(r_res, "backward_ms_median"), med(t_res, "backward_ms_median")),
        ("  clip + Adam + zero grad (ms)", med(r_res, "adam_ms_median"), med(t_res, "adam_ms_median")),
        (
            f"sampling K={r_res[0]['sample_k']} x {r_res[0]['sample_steps']} steps (ms)",
            med(r_res, "sample_ms"),
            med(t_res, "sample_ms"),
        ),
        ("peak RSS after training (MiB)", worst(r_res, "peak_rss_train_mib"), worst(t_res, "peak_rss_train_mib")),
        ("peak RSS, whole run (MiB)", worst(r_res, "peak_rss_mib"), worst(t_res, "peak_rss_mib")),
    ]
    setup_r, setup_t = rs["setup"][0], ts["setup"][0]
    print()
    print(
        f"preset {setup_r.get('preset')}, Panda, batch {setup_r.get('batch')}, {setup_r.get('params')} parameters, "
        f"{setup_r.get('threads')} / {setup_t.get('threads')} threads, torch {setup_t.get('torch')}, "
        f"{len(r_res)} round(s), {rn} / {tn} timed steps"
    )
    print(f"{'':<40} {'tch (Rust)':>12} {'PyTorch':>12} {'Rust/PyTorch':>13}")
    for name, a, b in rows:
        fa = f"{a:12.1f}" if a is not None else f"{'-':>12}"
        fb = f"{b:12.1f}" if b is not None else f"{'-':>12}"
        ratio = f"{a / b:13.3f}" if a is not None and b else f"{'-':>13}"
        print(f"{name:<40} {fa} {fb} {ratio}")
    ratio = r_step / t_step
    verdict = "goal met" if ratio <= 1.0 else "goal NOT met"
    print(f"\nstep ratio Rust/PyTorch = {ratio:.3f} (goal <= 1.0: {verdict})")
    summary = {
        "event": "summary",
        "step_ms_tch": r_step,
        "step_ms_pytorch": t_step,
        "step_ratio": ratio,
        "sample_ms_tch": med(r_res, "sample_ms"),
        "sample_ms_pytorch": med(t_res, "sample_ms"),
        "peak_rss_mib_tch": worst(r_res, "peak_rss_mib"),
        "peak_rss_mib_pytorch": worst(t_res, "peak_rss_mib"),
        "first_loss_tch": r0["loss"],
        "first_loss_pytorch": t0["loss"],
    }
    print(json.dumps(summary))
    if fails:
        for f in fails:
            print(f"bench-train: {f}", file=sys.stderr)
        raise SystemExit(1)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="time the PyTorch peer on a bench_train file")
    r.add_argument("file")
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--warmup", type=int, default=None, help="default: the Rust run's")
    r.add_argument("--steps", type=int, default=None, help="default: the Rust run's")
    r.add_argument("--k", type=int, default=None, help="candidates to sample (0 skips; default: the Rust run's)")
    q = sub.add_parser("report", help="side-by-side table of a Rust and a PyTorch run")
    q.add_argument("rust")
    q.add_argument("torch")
    q.add_argument("--tol", type=float, default=1e-4, help="relative tolerance of the first-step losses")
    args = p.parse_args()
    if args.cmd == "run":
        run(args)
    else:
        report(args)


if __name__ == "__main__":
    main()
