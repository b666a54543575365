#!/usr/bin/env python3
"""Golden STL robustness vectors for tests/it/stl_golden.rs, from two third-party monitors.

Setup (once):   pip install stljax rtamt jax numpy
                (checked with stljax 1.1.3, rtamt 0.4.10, jax 0.10.2, numpy 2.4)
Run from anywhere:

    python3 tools/stl_golden.py            # writes tests/data/stl/golden.json
    python3 tools/stl_golden.py --check    # recompute and compare with the committed file

A run takes about 8 minutes on 2 cores (stljax compiles its jitted min/max for
every formula, padding mode and trace length) and about 5 GB of memory.

The script evaluates FORMULAS (written in vtla's text syntax, parsed here by a
small parser of our own) on 30 random traces (numpy default_rng(SEED), lengths
T drawn from LENGTHS (20..70), four predicate signals inA, inB, inC, obs rounded
to 3 decimals, shared by every formula) with

* stljax  (UW-CTRL/stljax, `stljax.formula.Eventually/Always/Until/And/Or/Negation`,
  jax float64, approx_method "true" i.e. hard min/max), once with padding=None
  and once with padding="last";
* rtamt   (nickovic/rtamt, `StlDiscreteTimeOfflineSpecification`, predicates
  written `(x >= 0)`, time stamps 0..T-1, sampling period 1 s), once on the
  formula as written and, for formulas with Until, once on the rewriting in
  which every `l U[a,b] r` becomes `l U[a,b] (l & r)`;

and stores every library's raw robustness at every time step 0..T-1.  Nothing
from vtla's own engine is used; a brute-force evaluator of vtla's semantics in
this file (`reference`) is used only to self-check the convention analysis
below (the script aborts if a library value that is declared comparable
disagrees with it), and its values are not written.

Library conventions (read from the installed sources; both index samples
forward in time, output index t = robustness at time t):

rtamt 0.4.10, rtamt/semantics/stl/discrete_time/offline/ast_visitor.py
  * F[a,b] / G[a,b] (visitTimedEventually / visitTimedAlways): output t is the
    max / min of sample[t+a : t+b+1] (Python slicing, so the window is clipped
    at the trace end); the last `a` outputs, whose window is empty, are -inf
    (F) / +inf (G); a trace shorter than b+1 is first padded with -inf (F) /
    +inf (G), which changes nothing.  This is exactly vtla's end-of-trace rule.
  * U[a,b] (visitTimedUntil): output t = max over t' in [t+a, t+b] of
    min(r(t'), min over t'' in [t, t'-1] of l(t'')), with samples past the end
    read as l = +inf, r = -inf.  So windows are clipped and an empty window
    gives -inf, as in vtla, but t'' stops BEFORE t' (exclusive Until), unlike
    vtla.  Inclusive = exclusive applied to (l, l & r), which is why the
    rewritten formula ("rtamt_inclusive") is, provably, vtla's semantics
    everywhere.
  * Values are used as they come (no conversion); +-inf are real infinities.

stljax 1.1.3, stljax/formula.py (classes Eventually, Always, Until; not the
*Recurrent variants, which expect time-reversed signals)
  * Each temporal operator builds a [T + b + 1, T] matrix whose rows s are
    sample times and columns t output times, masks it to s in [t+a, t+b]
    (Until: s in [t, t+k] for the left and s = t+k for the right operand,
    k = a..b, i.e. t'' runs up to AND INCLUDING t': inclusive Until, as vtla),
    and fills the rows s >= T with a pad value:
      padding=None  : F and U pad with -1e9; G pads with -1e9 too (not +1e9!),
                      i.e. G over a window that passes the trace end is -1e9.
      padding="last": F, G and U pad with the operand's value at T-1.
    Entries outside the mask are -1e9 (F) / +1e9 (G, U min parts).
  * Consequences, per operator and time t (window W = [t+a, t+b]):
      padding=None : F, U: max(clipped window, -1e9): equal to vtla when the
                     clipped window is non-empty, -1e9 when it is empty.  Since
                     all our signals are far inside (-1e9, 1e9), the map
                     +-1e9 -> +-inf commutes with min, max and negation, so
                     this is provably vtla's rule up to the name of infinity;
                     the file keeps the raw -1e9/+1e9 values and consumers map
                     |v| >= 1e9 to +-inf.
                     G: equal to vtla only when t+b <= T-1 (window inside the
                     trace); otherwise -1e9, a different rule (a G window that
                     runs past the end is false), not convertible.
      padding=last : F, G, U equal to vtla whenever the clipped window is
                     non-empty (the pad value x(T-1) lies in the clipped
                     window); when it is empty (t+a > T-1) the result is the
                     operand's last value (U: min(r(T-1), min l[t..T-1])),
                     where vtla has -inf (F, U) / +inf (G): not convertible.
    A node's value at t is marked comparable ("1" in the *_ok masks) when the
    operator's rule above agrees with vtla at t and every operand value it
    reads (clipped window, including the pad source T-1) is comparable too.
  * jax_enable_x64 is on, so values are exact float64 copies of the inputs
    (min/max/negation only select and negate).

File layout (tests/data/stl/golden.json, compact JSON, about 0.4 MB):
  scale, traces[{id, T, signals{pred: [k...]}}], formulas[...], hand[...].
Values (signals and robustness) are integers k meaning k * scale = k / 1000
exactly (see `enc`), the strings "inf" / "-inf", or, in stljax padding=None
arrays only, "1e9" / "-1e9" for stljax's +-LARGE_NUMBER sentinels.  Masks are
strings of '0'/'1', one character per time step.  Per formula: text (vtla
syntax), has_until, labels ("until_inclusive_vs_exclusive" where stljax and
rtamt differ), the rtamt texts used; per (formula, trace) result:
  rtamt                  raw rtamt (exclusive Until), every t
  rtamt_inclusive        rtamt on the l U (l & r) rewriting (formulas with Until)
  stljax_none            raw stljax padding=None, every t
  stljax_none_ok         mask: comparable with vtla after +-1e9 -> +-inf
  stljax_last_changes    {"t": [...], "v": [...]}: stljax padding="last" equals
                         stljax_none except that at t[i] it is v[i] (lossless,
                         to save space)
  stljax_last_ok         mask: stljax padding="last" comparable with vtla as is
  n_differs              number of t where the comparable stljax value differs
                         from raw rtamt (the inclusive/exclusive Until gap)
The "hand" section holds tiny hand-made traces that separate the two Untils,
with hand-derived expected values (see `hand_section`).
"""
import argparse
import json
import math
import os
import sys

import numpy as np

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import rtamt  # noqa: E402
from stl_golden_syntax import PREDICATES, count_nodes, has_until, parse, to_rtamt, to_stljax  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "tests", "data", "stl", "golden.json")
SEED = 20261213
N_TRACES = 30
# A few distinct lengths (20..70) rather than every length: stljax recompiles its
# jitted min/max for each new shape, so this keeps a run to a few minutes.
LENGTHS = [20, 23, 27, 32, 38, 45, 64, 70]
SCALE = 1e-3  # signals are integers k in the file; the value is k / 1000 (see enc)
BIG = 1e9  # stljax's LARGE_NUMBER / large_number default

# (name, text in vtla syntax, what it covers)
FORMULAS = [
    ("reach", "F[0,50] inA", "reach"),
    ("avoid", "G[0,63] !obs", "avoid; G window past the end for every T < 64"),
    ("reach_avoid", "F[0,50] inA & G[0,63] !obs", "reach-avoid conjunction"),
    ("sequence", "F[0,20] (inA & F[4,20] (inB & F[0,20] inC))", "three-step sequence, inner a > 0"),
    ("until", "!inB U[0,40] inA", "until"),
    ("until_delayed", "(!inB U[5,40] (inA | inC))", "until with a > 0"),
    ("until_nested_right", "inA U[0,10] (inB U[2,12] inC)", "nested until (right)"),
    ("until_nested_left", "(inA U[1,8] inB) U[0,20] inC", "nested until (left)"),
    ("until_temporal_args", "G[0,5] inA U[3,30] F[0,4] inB", "until of temporal operands"),
    ("stay", "F[0,40] G[0,10] inA", "stay (F G)"),
    ("recurrence", "G[0,40] F[0,8] inA", "recurrence (G F)"),
    ("past_end", "G[10,90] inA | F[60,100] inB", "windows past the end / empty windows"),
    ("past_end_until", "inC U[50,80] inA", "until with empty windows"),
    ("branch_negations", "F[0,30] inA | !(F[0,20] !inB) & !G[3,9] inC | !(inC & obs)",
     "n-ary or, precedence of & over |, negated temporal operators"),
    ("point_windows", "F[3,3] inA & G[0,0] inB & G[7,7] F[2,2] inC", "a == b windows"),
    ("bench11", "G[0,63] !obs & ((!inB U[0,20] inA) U[5,40] F[0,10] inC)",
     "the 11-node benchmark formula (tools/bench-stl)"),
]

# ------------------------------------------------------------- reference (self-check)
def reference(f, sig, T):
    """Brute-force vtla semantics (docs/reference.md section 1), all t."""
    k = f[0]
    inf = math.inf
    if k == "pred":
        return list(sig[f[1]])
    if k == "true":
        return [inf] * T
    if k == "false":
        return [-inf] * T
    if k == "not":
        return [-v for v in reference(f[1], sig, T)]
    if k in ("and", "or"):
        cs = [reference(c, sig, T) for c in f[1]]
        op = min if k == "and" else max
        return [op(c[t] for c in cs) for t in range(T)]
    if k in ("F", "G"):
        c = reference(f[3], sig, T)
        a, b = f[1], f[2]
        out = []
        for t in range(T):
            w = c[t + a: min(t + b, T - 1) + 1]
            out.append((max(w) if w else -inf) if k == "F" else (min(w) if w else inf))
        return out
    if k == "U":
        a, b = f[1], f[2]
        l, r = reference(f[3], sig, T), reference(f[4], sig, T)
        out = []
        for t in range(T):
            best = -inf
            for tp in range(t + a, min(t + b, T - 1) + 1):
                best = max(best, min([r[tp]] + l[t: tp + 1]))
            out.append(best)
        return out
    raise ValueError(k)


def stljax_values(f, sig, T, padding):
    x = jnp.asarray(np.stack([np.asarray(sig[p], dtype=np.float64) for p in PREDICATES], axis=1))
    out = to_stljax(f)(x, padding=padding)
    return [float(v) for v in np.asarray(out)]


def stljax_ok(f, T, padding):
    """Per-t mask: stljax's convention (with +-1e9 read as +-inf) equals vtla's."""
    k = f[0]
    if k == "pred":
        return [True] * T
    if k == "not":
        return stljax_ok(f[1], T, padding)
    if k in ("and", "or"):
        cs = [stljax_ok(c, T, padding) for c in f[1]]
        return [all(c[t] for c in cs) for t in range(T)]
    a, b = f[1], f[2]
    if k in ("F", "G"):
        c = stljax_ok(f[3], T, padding)
        out = []
        for t in range(T):
            lo, hi = t + a, min(t + b, T - 1)
            inner = all(c[lo: hi + 1])
            if padding is None:
                out.append(inner and (k == "F" or t + b <= T - 1))
            else:
                out.append(lo <= T - 1 and inner)
        return out
    if k == "U":
        l, r = stljax_ok(f[3], T, padding), stljax_ok(f[4], T, padding)
        out = []
        for t in range(T):
            lo, hi = t + a, min(t + b, T - 1)
            inner = all(l[t: hi + 1]) and all(r[lo: hi + 1])
            out.append(inner if padding is None else (lo <= T - 1 and inner))
        return out
    raise ValueError(k)


def rtamt_spec(text):
    spec = rtamt.StlDiscreteTimeOfflineSpecification()
    for p in PREDICATES:
        spec.declare_var(p, "float")
    spec.spec = text
    spec.parse()
    return spec


def rtamt_values(spec, sig, T):
    data = {"time": list(range(T))}
    for p in PREDICATES:
        data[p] = [float(v) for v in sig[p]]  # fresh lists: rtamt extends some lists in place
    return [float(v) for _, v in spec.evaluate(data)]


# ------------------------------------------------------------------------ helpers
def enc(v):
    """File form of a value: "inf"/"-inf"; stljax's sentinels +-1e9 as the strings
    "1e9"/"-1e9"; otherwise the integer k with v == k / 1000 exactly (every value is
    an input sample or its negation, and inputs are k / 1000; the division is
    correctly rounded in Python and in Rust, so k / 1000 rebuilds the same double)."""
    if v == math.inf:
        return "inf"
    if v == -math.inf:
        return "-inf"
    if abs(v) == BIG:
        return "1e9" if v > 0 else "-1e9"
    k = round(v * 1000)
    assert k / 1000 == v, v
    return k


def enc_trace(tr):
    return {"id": tr["id"], "T": tr["T"], "signals": {p: [enc(v) for v in vs] for p, vs in tr["signals"].items()}}


def from_big(v):
    """stljax padding=None: +-1e9 (and beyond) stands for +-inf."""
    if v >= BIG:
        return math.inf
    if v <= -BIG:
        return -math.inf
    return v


def mask(bs):
    return "".join("1" if b else "0" for b in bs)


def make_traces(rng):
    traces = []
    for i in range(N_TRACES):
        T = int(rng.choice(LENGTHS))
        t = np.arange(T)
        sig = {}
        for p in PREDICATES:
            amp = rng.uniform(0.3, 1.0)
            period = rng.uniform(8.0, 60.0)
            phase = rng.uniform(0, 2 * np.pi)
            offset = rng.uniform(-0.7, 0.3) if p != "obs" else rng.uniform(-1.0, 0.0)
            walk = np.cumsum(rng.normal(0.0, 0.05, T))
            h = amp * np.sin(2 * np.pi * t / period + phase) + offset + walk
            sig[p] = [int(k) / 1000 for k in np.round(h * 1000).astype(np.int64)]
        traces.append({"id": i, "T": T, "signals": sig})
    return traces


def close(x, y):
    if math.isinf(x) or math.isinf(y):
        return x == y
    return abs(x - y) <= 1e-12


def hand_section():
    """Tiny traces where inclusive and exclusive Until differ, expected by hand.

    inA = [1, -2, 0.5], inB = [-1, 3, 0.25]
    inA U[1,1] inB at t=0: inclusive min(inB(1)=3, inA(0)=1, inA(1)=-2) = -2,
                           exclusive min(inB(1)=3, inA(0)=1)            =  1.
      t=1: inclusive min(inB(2), inA(1), inA(2)) = -2; exclusive min(0.25, -2) = -2.
      t=2: window [3,3] empty: -inf (both).
    inA U[0,1] inB at t=0: inclusive max(min(-1, 1), min(3, 1, -2)) = -1,
                           exclusive max(-1, min(3, 1))              =  1.
      t=1: inclusive max(min(3,-2), min(0.25,-2,0.5)) = -2; exclusive max(3, min(0.25,-2)) = 3.
      t=2: window [2,2]: inclusive min(0.25, 0.5) = 0.25; exclusive 0.25.
    """
    sig = {"inA": [1.0, -2.0, 0.5], "inB": [-1.0, 3.0, 0.25], "inC": [0.0] * 3, "obs": [0.0] * 3}
    cases = [
        ("hand_until_point", "inA U[1,1] inB", [-2.0, -2.0, -math.inf], [1.0, -2.0, -math.inf]),
        ("hand_until_0_1", "inA U[0,1] inB", [-1.0, -2.0, 0.25], [1.0, 3.0, 0.25]),
    ]
    out = []
    for name, text, incl, excl in cases:
        f = parse(text)
        sjv = stljax_values(f, sig, 3, None)
        rtv = rtamt_values(rtamt_spec(to_rtamt(f)), sig, 3)
        rti = rtamt_values(rtamt_spec(to_rtamt(f, True)), sig, 3)
        assert all(close(from_big(a), b) for a, b in zip(sjv, incl)), (name, sjv, incl)
        assert all(close(a, b) for a, b in zip(rtv, excl)), (name, rtv, excl)
        assert all(close(a, b) for a, b in zip(rti, incl)), (name, rti, incl)
        assert all(close(a, b) for a, b in zip(reference(f, sig, 3), incl)), name
        out.append({
            "name": name, "text": text,
            "signals": {"inA": [enc(v) for v in sig["inA"]], "inB": [enc(v) for v in sig["inB"]]},
            "expected_inclusive": [enc(v) for v in incl],
            "expected_exclusive": [enc(v) for v in excl],
            "stljax_none": [enc(v) for v in sjv],
            "rtamt": [enc(v) for v in rtv],
            "rtamt_inclusive": [enc(v) for v in rti],
            "labels": ["until_inclusive_vs_exclusive"],
        })
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="compare with the existing file instead of writing")
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args()

    rng = np.random.default_rng(SEED)
    traces = make_traces(rng)
    formulas = []
    stats = {}
    for name, text, covers in FORMULAS:
        f = parse(text)
        until = has_until(f)
        spec = rtamt_spec(to_rtamt(f))
        spec_incl = rtamt_spec(to_rtamt(f, True)) if until else None
        results = []
        n_diff = n_none_ok = n_last_ok = n_any_ok = n_total = 0
        for tr in traces:
            T, sig = tr["T"], tr["signals"]
            ref = reference(f, sig, T)
            rt = rtamt_values(spec, sig, T)
            rti = rtamt_values(spec_incl, sig, T) if until else rt
            sn, sl = stljax_values(f, sig, T, None), stljax_values(f, sig, T, "last")
            okn, okl = stljax_ok(f, T, None), stljax_ok(f, T, "last")
            # Self-check of the convention analysis in the module docstring.
            for t in range(T):
                assert close(rti[t], ref[t]), (name, tr["id"], t, "rtamt", rti[t], ref[t])
                if okn[t]:
                    assert close(from_big(sn[t]), ref[t]), (name, tr["id"], t, "stljax none", sn[t], ref[t])
                if okl[t]:
                    assert close(sl[t], ref[t]), (name, tr["id"], t, "stljax last", sl[t], ref[t])
                if not until:
                    assert close(rt[t], ref[t]), (name, tr["id"], t, "rtamt raw")
            diff = []
            for t in range(T):
                sv = from_big(sn[t]) if okn[t] else (sl[t] if okl[t] else None)
                diff.append(sv is not None and not close(sv, rt[t]))
            n_diff += sum(diff)
            n_none_ok += sum(okn)
            n_last_ok += sum(okl)
            n_any_ok += sum(a or b for a, b in zip(okn, okl))
            n_total += T
            r = {"trace": tr["id"], "rtamt": [enc(v) for v in rt]}
            if until:
                r["rtamt_inclusive"] = [enc(v) for v in rti]
            r.update({
                "stljax_none": [enc(v) for v in sn], "stljax_none_ok": mask(okn),
                "stljax_last_changes": {
                    "t": [t for t in range(T) if sl[t] != sn[t]],
                    "v": [enc(sl[t]) for t in range(T) if sl[t] != sn[t]],
                },
                "stljax_last_ok": mask(okl),
                "n_differs": sum(diff),
            })
            results.append(r)
        labels = []
        if n_diff:
            assert until, name
            labels.append("until_inclusive_vs_exclusive")
        entry = {
            "name": name, "text": text, "covers": covers, "nodes": count_nodes(f),
            "has_until": until, "labels": labels,
            "rtamt_text": to_rtamt(f),
        }
        if until:
            entry["rtamt_inclusive_text"] = to_rtamt(f, True)
        entry["results"] = results
        formulas.append(entry)
        stats[name] = (n_total, n_none_ok, n_last_ok, n_any_ok, n_diff)
        print("%-20s T-sum %5d  stljax none-ok %5d last-ok %5d any-ok %5d  stljax!=rtamt %4d"
              % ((name,) + stats[name]), file=sys.stderr)

    doc = {
        "schema": "vtla-stl-golden/1",
        "generated_by": "tools/stl_golden.py (see its docstring for every convention)",
        "libraries": {
            "stljax": _version("stljax"), "rtamt": _version("rtamt"),
            "jax": jax.__version__, "numpy": np.__version__,
        },
        "conventions": {
            "vtla": "t = sample index 0..T-1; windows [t+a, t+b] clipped to T-1; empty window: "
                    "F, U -inf, G +inf; Until inclusive: min over t'' in [t, t'] of the left operand.",
            "rtamt": "StlDiscreteTimeOfflineSpecification; same clipping and empty-window rule as vtla "
                     "(used raw); Until EXCLUSIVE (t'' in [t, t'-1]). rtamt_inclusive = rtamt on "
                     "l U[a,b] (l & r), which equals vtla's inclusive Until everywhere.",
            "stljax_none": "padding=None: F and U pad past the end with -1e9 (= vtla with +-1e9 read as "
                           "+-inf); G pads with -1e9 as well, so a G window running past T-1 gives -1e9 "
                           "(differs from vtla). Until inclusive. Compare where stljax_none_ok is '1', "
                           "mapping |v| >= 1e9 to +-inf.",
            "stljax_last": "padding='last': pad with the operand's value at T-1; equals vtla wherever the "
                           "clipped window is non-empty; empty windows give the last value (differs). "
                           "Compare raw where stljax_last_ok is '1'.",
            "n_differs": "number of t where the comparable stljax value differs from raw rtamt: the "
                         "Until inclusive/exclusive difference (formulas labelled until_inclusive_vs_exclusive).",
            "encoding": "values are integers k meaning k * scale (exact: k / 1000), or \"inf\"/\"-inf\", "
                        "or (stljax_none only) \"1e9\"/\"-1e9\" for stljax's +-LARGE_NUMBER; masks are "
                        "'0'/'1' strings; stljax_last = stljax_none with stljax_last_changes applied (value v[i] at step t[i]).",
        },
        "seed": SEED,
        "predicates": PREDICATES,
        "scale": SCALE,
        "traces": [enc_trace(tr) for tr in traces],
        "formulas": formulas,
        "hand": hand_section(),
    }
    text = json.dumps(doc, separators=(",", ":")) + "\n"
    if args.check:
        old = open(args.out).read()
        if old != text:
            sys.exit("golden file differs from a fresh run: %s" % args.out)
        print("golden file is up to date", file=sys.stderr)
        return
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    tmp = args.out + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, args.out)
    print("wrote %s (%d bytes)" % (os.path.relpath(args.out, ROOT), len(text)), file=sys.stderr)


def _version(pkg):
    from importlib.metadata import version

    return version(pkg)


if __name__ == "__main__":
    main()
