"""vtla.stl against the `vtla robustness` CLI, the rtamt/stljax golden file
(tests/data/stl/golden.json, written by tools/stl_golden.py) and finite
differences."""
import ast
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import vtla
from vtla import _vtla, stl

from conftest import ROOT

GOLDEN = ROOT / "tests" / "data" / "stl" / "golden.json"
DEMO = ROOT / "tests" / "data" / "eval" / "demo-signals.json"
TOL = 1e-9
BIG = 1e9  # stljax's LARGE_NUMBER: |v| >= 1e9 stands for an infinity


def test_imports_the_built_wheel():
    """The package under test is the installed wheel, not the source tree."""
    assert Path(vtla.__file__).resolve().parent != ROOT / "python" / "vtla"
    assert Path(_vtla.__file__).suffix in (".so", ".pyd")


def num(v):
    """A golden value: k meaning k / 1000 exactly, or "inf"/"-inf"/"1e9"/"-1e9"."""
    if isinstance(v, str):
        return {"inf": math.inf, "-inf": -math.inf, "1e9": BIG, "-1e9": -BIG}[v]
    return v / 1000.0


def nums(vs):
    return np.array([num(v) for v in vs], dtype=np.float64)


def close(ours, expected, tol=TOL):
    """Equal infinities, else |difference| <= tol (elementwise)."""
    ours, expected = np.asarray(ours, dtype=float), np.asarray(expected, dtype=float)
    assert ours.shape == expected.shape
    inf = np.isinf(ours) | np.isinf(expected)
    return bool(np.all(ours[inf] == expected[inf]) and np.all(np.abs(ours[~inf] - expected[~inf]) <= tol))


def cli_value(v):
    if isinstance(v, list):
        return [cli_value(x) for x in v]
    return {"inf": math.inf, "-inf": -math.inf}.get(v, v) if isinstance(v, str) else float(v)


@pytest.fixture(scope="module")
def golden():
    g = json.loads(GOLDEN.read_text())
    assert g["schema"] == "vtla-stl-golden/1" and g["scale"] == 1e-3
    return g


def golden_traces(g):
    return [{k: nums(v) for k, v in tr["signals"].items()} for tr in g["traces"]]


def demo_signals():
    traces = json.loads(DEMO.read_text())["traces"]
    names = sorted(traces[0])
    return {n: np.array([[cli_value(v) for v in tr[n]] for tr in traces]) for n in names}


DEMO_FORMULAS = ["(!inB U[0,3] (inA | inC))", "F[3,10] inC", "G[0,2] (inA | !inB)", "F[0,4] inA & G[1,3] !inC"]


@pytest.mark.parametrize("text", DEMO_FORMULAS)
def test_robustness_equals_the_cli_on_demo_signals(run_cli, text):
    f = stl.parse(text)
    sig = demo_signals()
    assert close(f.robustness(sig), cli_value(run_cli("--formula", text, "--signals", str(DEMO))))
    assert close(f.robustness(sig, all_times=True),
                 cli_value(run_cli("--formula", text, "--signals", str(DEMO), "--all-times")))
    # One trace at a time: a float at t = 0, (T,) at every step.
    for i in range(sig["inA"].shape[0]):
        row = {k: v[i] for k, v in sig.items()}
        r0 = f.robustness(row)
        assert isinstance(r0, float)
        assert close(r0, f.robustness(sig)[i], 0.0)
        assert close(f.robustness(row, all_times=True), f.robustness(sig, all_times=True)[i], 0.0)


def test_demo_values_by_hand():
    """Closed forms of tests/data/eval/demo-signals.json (see learn/tests/it/cli_eval.rs)."""
    f = stl.parse("(!inB U[0,3] (inA | inC))")
    assert f.robustness(demo_signals()).tolist() == [1.0, -0.3, -1.0]
    g = stl.parse("F[3,10] inC").robustness(demo_signals(), all_times=True)
    assert g[2].tolist() == [math.inf, math.inf, -math.inf, -math.inf, -math.inf]


def test_robustness_equals_the_cli_on_golden_traces(run_cli, golden, tmp_path):
    """Every golden formula on every golden trace, batched by trace length."""
    traces = golden_traces(golden)
    by_len = {}
    for i, tr in enumerate(traces):
        by_len.setdefault(len(tr["inA"]), []).append(i)
    for t, ids in sorted(by_len.items()):
        path = tmp_path / f"golden-{t}.json"
        path.write_text(json.dumps({"traces": [{k: v.tolist() for k, v in traces[i].items()} for i in ids]}))
        batch = {k: np.stack([traces[i][k] for i in ids]) for k in traces[ids[0]]}
        for fm in golden["formulas"]:
            f = stl.parse(fm["text"])
            assert close(f.robustness(batch), cli_value(run_cli("--formula", fm["text"], "--signals", str(path)))), fm["text"]
            assert close(f.robustness(batch, all_times=True),
                         cli_value(run_cli("--formula", fm["text"], "--signals", str(path), "--all-times"))), fm["text"]
            val, _ = f.smooth_robustness(batch, 50.0)
            assert close(val, cli_value(run_cli("--formula", fm["text"], "--signals", str(path), "--smooth", "50")), 1e-12), fm["text"]


def test_golden_rtamt(golden):
    """rtamt at every step: raw without Until, on the inclusive rewriting l U (l & r) with Until."""
    traces = golden_traces(golden)
    compared = 0
    for fm in golden["formulas"]:
        f = stl.parse(fm["text"])
        for r in fm["results"]:
            ours = f.robustness(traces[r["trace"]], all_times=True)
            expected = nums(r["rtamt_inclusive"] if fm["has_until"] else r["rtamt"])
            assert close(ours, expected), (fm["text"], r["trace"])
            compared += len(ours)
    assert compared > 1000


def test_golden_stljax_where_conventions_agree(golden):
    traces = golden_traces(golden)
    compared = total = 0
    for fm in golden["formulas"]:
        f = stl.parse(fm["text"])
        for r in fm["results"]:
            ours = f.robustness(traces[r["trace"]], all_times=True)
            none = nums(r["stljax_none"])
            none = np.where(none >= BIG, math.inf, np.where(none <= -BIG, -math.inf, none))
            last = nums(r["stljax_none"])
            for t, v in zip(r["stljax_last_changes"]["t"], r["stljax_last_changes"]["v"]):
                last[t] = num(v)
            for t in range(len(ours)):
                total += 1
                if r["stljax_none_ok"][t] == "1":
                    expected = none[t]
                elif r["stljax_last_ok"][t] == "1":
                    expected = last[t]
                else:
                    continue
                compared += 1
                assert close(ours[t], expected), (fm["text"], r["trace"], t)
    assert compared * 4 > total * 3


def test_golden_hand_traces(golden):
    for h in golden["hand"]:
        f = stl.parse(h["text"])
        ours = f.robustness({k: nums(v) for k, v in h["signals"].items()}, all_times=True)
        assert close(ours, nums(h["expected_inclusive"]), 0.0), h["text"]
        assert not close(ours, nums(h["expected_exclusive"]), 0.0), h["text"]


def random_signals(rng, n, t, names):
    steps = np.arange(t)
    return {p: (np.sin(2 * np.pi * steps / rng.uniform(5, 20, size=(n, 1)) + rng.uniform(0, 6, size=(n, 1)))
                + rng.normal(0, 0.1, size=(n, t))) for p in names}


@pytest.mark.parametrize("text", [
    "F[0,10] a",
    "G[2,8] (a | !b)",
    "(!b U[1,9] (a & c)) | F[0,5] G[0,3] c",
    "a U[0,12] (b U[2,6] c)",
])
def test_smooth_gradient_matches_finite_differences(text):
    rng = np.random.default_rng(3)
    f = stl.parse(text)
    tau, h = 4.0, 1e-6
    sig = random_signals(rng, 3, 16, ["a", "b", "c", "unused"])
    val, grad = f.smooth_robustness(sig, tau)
    assert val.shape == (3,) and set(grad) == {"a", "b", "c", "unused"}
    assert np.all(grad["unused"] == 0.0)
    checked = 0
    for name in f.predicates:
        assert grad[name].shape == (3, 16)
        for i in range(3):
            for t in range(16):
                up = {k: v.copy() for k, v in sig.items()}
                dn = {k: v.copy() for k, v in sig.items()}
                up[name][i, t] += h
                dn[name][i, t] -= h
                fd = (f.smooth_robustness(up, tau)[0][i] - f.smooth_robustness(dn, tau)[0][i]) / (2 * h)
                assert abs(fd - grad[name][i, t]) <= 1e-6 * max(1.0, abs(fd)), (name, i, t, fd, grad[name][i, t])
                checked += 1
    assert checked >= 48
    # One trace gives a float and (T,) gradients equal to its batch row.
    v0, g0 = f.smooth_robustness({k: v[1] for k, v in sig.items()}, tau)
    assert isinstance(v0, float) and v0 == val[1]
    assert all(np.array_equal(g0[k], grad[k][1]) for k in grad)


def test_smooth_tends_to_exact_and_bounds():
    rng = np.random.default_rng(5)
    f = stl.parse("F[0,10] a & G[0,5] b")
    sig = random_signals(rng, 8, 20, ["a", "b"])
    exact = f.robustness(sig)
    smooth, _ = f.smooth_robustness(sig, 1e6)
    assert np.all(np.abs(smooth - exact) < 1e-4)


def test_batch_in_any_float_layout():
    rng = np.random.default_rng(11)
    f = stl.parse("(!inB U[5,40] (inA | inC))")
    sig = random_signals(rng, 64, 50, ["inA", "inB", "inC"])
    ref = f.robustness(sig)
    assert ref.shape == (64,)
    fortran = {k: np.asfortranarray(v) for k, v in sig.items()}
    strided = {k: np.repeat(v, 2, axis=1)[:, ::2] for k, v in sig.items()}
    f32 = {k: v.astype(np.float32) for k, v in sig.items()}
    lists = {k: v.tolist() for k, v in sig.items()}
    assert np.array_equal(f.robustness(fortran), ref)
    assert np.array_equal(f.robustness(strided), ref)
    assert np.array_equal(f.robustness(lists), ref)
    assert close(f.robustness(f32), f.robustness({k: v.astype(np.float64) for k, v in f32.items()}), 0.0)
    for i in range(0, 64, 9):
        assert f.robustness({k: v[i] for k, v in sig.items()}) == ref[i]


def test_bad_formula_raises_with_the_column():
    with pytest.raises(stl.FormulaError) as e:
        stl.parse("F[0,5 inA")
    assert isinstance(e.value, ValueError)
    assert e.value.line == 1 and e.value.column == 7
    assert "column 7" in str(e.value) and "^" in str(e.value)
    with pytest.raises(ValueError, match="column 4"):
        stl.Formula("a &")
    with pytest.raises(ValueError):
        stl.Formula.from_json('{"op": "nope"}')


def test_bad_signals_raise_clear_errors():
    f = stl.parse("F[0,2] a & b")
    with pytest.raises(ValueError, match="`b`"):
        f.robustness({"a": np.zeros(4)})
    with pytest.raises(ValueError, match="same shape"):
        f.robustness({"a": np.zeros(4), "b": np.zeros(5)})
    with pytest.raises(ValueError, match="NaN at row 1, step 2"):
        f.robustness({"a": np.zeros((2, 4)), "b": np.array([[0, 0, 0, 0], [0, 0, np.nan, 0]])})
    with pytest.raises(ValueError, match="shape"):
        f.robustness({"a": np.zeros((2, 2, 2)), "b": np.zeros((2, 2, 2))})
    with pytest.raises(TypeError):
        f.robustness([1, 2, 3])
    with pytest.raises(ValueError, match="tau"):
        f.smooth_robustness({"a": np.zeros(4), "b": np.zeros(4)}, 0.0)


def test_formula_text_json_pickle_roundtrip():
    f = stl.parse("(!inB U[0,3] (inA | inC))")
    assert str(f) == "!inB U[0,3] (inA | inC)"
    assert f.predicates == ["inA", "inB", "inC"]
    assert stl.parse(str(f)) == f and hash(stl.parse(str(f))) == hash(f)
    assert stl.Formula.from_json(f.to_json()) == f
    assert pickle.loads(pickle.dumps(f)) == f
    assert stl.parse("true").robustness({"x": np.zeros(3)}) == math.inf


def test_docstrings_state_the_conventions():
    doc = stl.Formula.__doc__
    for phrase in ["clipped", "-inf", "+inf", "includes", "t = 0"]:
        assert phrase in doc, phrase
    assert "column" in stl.parse.__doc__


def test_stubs_match_the_extension_module():
    """_vtla.pyi declares exactly the public names of the compiled module,
    and every method it declares exists."""
    stub = ast.parse((Path(vtla.__file__).parent / "_vtla.pyi").read_text())
    declared = {n.name: n for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    runtime = {n for n in dir(_vtla) if not n.startswith("__")}
    assert set(declared) == runtime
    for name, node in declared.items():
        if isinstance(node, ast.ClassDef):
            for m in node.body:
                if isinstance(m, ast.FunctionDef) and not m.name.startswith("__"):
                    assert hasattr(getattr(_vtla, name), m.name), f"{name}.{m.name}"
