#!/usr/bin/env python3
"""Re-score every stored demonstration of a vtla dataset from the definitions
of docs/episode-format.md alone (numpy; no vtla code): the predicate formulas
("Predicates"), the STL semantics ("Robustness") and the formula layouts
("Formulas": `formula_json` and the text grammar, which must agree).

    python3 tools/rescore_episodes.py DIR [--tol 1e-9]

Prints one line per problem and exits 1, or prints "ok: ..." with the
largest difference found.
"""
import argparse
import math
import re
import sys

import numpy as np

import read_episodes  # beside this script, so on sys.path when it runs

INF = math.inf


# ---- STL robustness (spec: "Robustness") ---------------------------------

def robustness(f, sig, T):
    """Robustness of formula_json node `f` at every step 0..T-1 (numpy array)."""
    op = f["op"]
    if op == "true":
        return np.full(T, INF)
    if op == "false":
        return np.full(T, -INF)
    if op == "pred":
        return np.asarray(sig[f["name"]], dtype=float)
    if op == "not":
        return -robustness(f["arg"], sig, T)
    if op in ("and", "or"):
        vals = [robustness(a, sig, T) for a in f["args"]]
        return np.minimum.reduce(vals) if op == "and" else np.maximum.reduce(vals)
    a, b = f["interval"]
    out = np.empty(T)
    if op in ("F", "G"):
        x = robustness(f["arg"], sig, T)
        for t in range(T):
            lo, hi = t + a, min(t + b, T - 1)
            if lo > T - 1:
                out[t] = -INF if op == "F" else INF
            else:
                w = x[lo: hi + 1]
                out[t] = w.max() if op == "F" else w.min()
        return out
    if op == "U":
        left = robustness(f["left"], sig, T)
        right = robustness(f["right"], sig, T)
        for t in range(T):
            lo, hi = t + a, min(t + b, T - 1)
            if lo > T - 1:
                out[t] = -INF
                continue
            # min of left over [t, t'] including t', for t' in [lo, hi].
            run = np.minimum.accumulate(left[t: hi + 1])[lo - t:]
            out[t] = np.minimum(right[lo: hi + 1], run).max()
        return out
    raise ValueError(f"unknown op {op!r}")


# ---- Predicates (spec: "Predicates") --------------------------------------

def predicates(rec, demo):
    """Predicate name -> signal, from the record's `aps` and the demo's arrays."""
    sig = {}
    for name, info in rec["aps"].items():
        o = info["object"]
        c = np.asarray(o["centre"], dtype=float)
        s = float(o["size"])
        if rec["domain"] == "panda":
            ee, u = demo["ee"], demo["hand_axis"]
            if info["ap_type"] == "reach":
                d = ee - (c + np.array([0.0, 0.0, 0.1]))
                reach = (s * s - (d * d).sum(axis=1)) / s
                down = u[:, 2] - 0.9
                sig[name] = np.minimum(reach, down)
            elif info["ap_type"] == "obstacle":
                d = ee - c
                sig[name] = (3 * s * s - (d * d).sum(axis=1)) / (math.sqrt(3) * s)
            else:
                raise ValueError(f"ap_type {info['ap_type']!r}")
        else:
            d = demo["xy"] - c[:2]
            sig[name] = s * s - (d * d).sum(axis=1)
    return sig


# ---- Text grammar (spec: "Formulas") --------------------------------------

TOKEN = re.compile(r"\s*(?:(\d+)|([A-Za-z_][A-Za-z0-9_]*)|(.))")


def parse(text):
    """The text syntax -> the formula_json layout."""
    toks = []
    for m in TOKEN.finditer(text):
        if m.group(0).strip() == "":
            continue
        toks.append(int(m.group(1)) if m.group(1) else (m.group(2) or m.group(3)))
    toks.append(None)
    pos = [0]

    def peek():
        return toks[pos[0]]

    def take(expect=None):
        t = toks[pos[0]]
        if expect is not None and t != expect:
            raise ValueError(f"expected {expect!r}, found {t!r} in {text!r}")
        pos[0] += 1
        return t

    def interval():
        take("[")
        a = take()
        take(",")
        b = take()
        take("]")
        return [a, b]

    def nary(sym, op, sub):
        args = [sub()]
        while peek() == sym:
            take()
            args.append(sub())
        return args[0] if len(args) == 1 else {"op": op, "args": args}

    def p_or():
        return nary("|", "or", p_and)

    def p_and():
        return nary("&", "and", p_until)

    def p_until():
        left = p_unary()
        if peek() == "U":
            take()
            iv = interval()
            return {"op": "U", "interval": iv, "left": left, "right": p_unary()}
        return left

    def p_unary():
        t = peek()
        if t == "!":
            take()
            return {"op": "not", "arg": p_unary()}
        if t in ("F", "G"):
            take()
            iv = interval()
            return {"op": t, "interval": iv, "arg": p_unary()}
        if t == "(":
            take()
            f = p_or()
            take(")")
            return f
        if t in ("true", "false"):
            take()
            return {"op": t}
        take()
        return {"op": "pred", "name": t}

    f = p_or()
    take(None)
    return f


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir")
    p.add_argument("--tol", type=float, default=1e-9)
    a = p.parse_args()
    problems, demos, steps, worst = [], 0, 0, 0.0
    for ep in read_episodes.read_dataset(a.dir):
        rec = ep["record"]
        i = rec["index"]
        f = rec["formula_json"]
        if parse(rec["formula"]) != f:
            problems.append(f"record {i}: the text {rec['formula']!r} does not parse to formula_json")
        for d in ep["demos"]:
            sig = predicates(rec, d)
            T = len(next(iter(sig.values())))
            rho = robustness(f, sig, T)
            diff = abs(rho[0] - d["robustness"])
            worst = max(worst, diff)
            demos += 1
            if not diff <= a.tol:
                problems.append(f"record {i} demo {d['demo']}: re-scored {rho[0]!r}, stored {d['robustness']!r}")
            if d["demo"] != 0:
                continue
            stored = np.asarray(ep["robustness"])
            plotted = np.asarray(ep["robustness_plotted"])
            finite = np.isfinite(rho)
            bound = np.abs(rho[finite]).max() if finite.any() else 0.0
            if stored.shape != rho.shape:
                problems.append(f"record {i}: {stored.shape[0]} per-step values, expected {T}")
                continue
            same_inf = np.array_equal(np.isfinite(stored), finite) and np.array_equal(stored[~finite], rho[~finite])
            step_diff = np.abs(stored[finite] - rho[finite]).max(initial=0.0)
            worst = max(worst, step_diff)
            steps += T
            if not same_inf or not step_diff <= a.tol:
                problems.append(f"record {i}: per-step robustness differs (max {step_diff}, infinities equal {same_inf})")
            if rec["format_version"] >= 3:
                # +inf at the largest finite value, -inf at the smallest (0 without one).
                hi = rho[finite].max() if finite.any() else 0.0
                lo = rho[finite].min() if finite.any() else 0.0
                want = np.where(rho[~finite] > 0, hi, lo)
                if not np.array_equal(plotted[~finite], want):
                    problems.append(f"record {i}: infinite steps not plotted at the finite max {hi} / min {lo}")
            elif not np.array_equal(plotted[~finite], np.sign(rho[~finite]) * bound):
                problems.append(f"record {i}: infinite steps not plotted at +-{bound}")
    for line in problems:
        print(line)
    if problems:
        return 1
    if demos == 0:
        print("no demonstrations found")
        return 1
    print(f"ok: {demos} demonstrations and {steps} per-step values re-scored, max difference {worst:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
