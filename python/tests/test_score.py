"""vtla.score: each stored demonstration gets its stored robustness exactly
(the generator verified it with the same core scorers), and the motion
verdict accepts the stored motions and rejects broken ones."""
import json

import numpy as np
import pytest

from vtla import score, stl
from vtla.episodes import Dataset


def demos(ds):
    return [(rec, d) for rec in ds for d in rec.demos]


def test_panda_scorer_gives_stored_robustness_exactly(panda_dir):
    ds = Dataset(panda_dir)
    pairs = demos(ds)
    assert pairs, "the small Panda dataset has no demonstration"
    scorer = score.PandaScorer()
    for rec, d in pairs:
        assert scorer.robustness(rec, d.q) == d.robustness > 0
        assert scorer.robustness(rec.task, d.q) == d.robustness
    # A batch of candidates: in order, each exactly.
    rec = pairs[0][0]
    qs = np.stack([d.q for d in rec.demos] + [rec.demos[0].q])
    assert scorer.robustness(rec, qs).tolist() == [d.robustness for d in rec.demos] + [rec.demos[0].robustness]


def test_panda_signals_give_the_stored_per_step_robustness(panda_dir):
    """scorer.signals + vtla.stl reproduce the stored per-step robustness of demo 0."""
    scorer = score.PandaScorer()
    checked = 0
    for rec in Dataset(panda_dir):
        if not rec.demos:
            continue
        sig = scorer.signals(rec, rec.demos[0].q)
        assert set(sig) == set(rec.aps) and all(v.shape == (65,) for v in sig.values())
        f = stl.Formula.from_json(json.dumps(rec.formula_json))
        assert f == stl.parse(rec.formula)
        per_step = f.robustness(sig, all_times=True)
        assert per_step.tolist() == rec.robustness.tolist()
        assert f.robustness(sig) == rec.demos[0].robustness
        checked += 1
    assert checked >= 1


def test_panda_motion_verdict(panda_dir):
    scorer = score.PandaScorer()
    rec, d = demos(Dataset(panda_dir))[0]
    v = scorer.check_motion(rec, d.q, d.u)
    assert v and v.ok and v.kind is None and v.clearance >= 1e-3
    assert v.clearance == d.scalars["clearance"]
    s = scorer.score(rec, d.q, d.u)
    assert s.success and s.robustness == d.robustness and s.motion.clearance == v.clearance
    # Controls above 1 rad/s are illegal, even when the states follow them
    # (q_{t+1} = q_t + u_t dt, dt = 0.05 s).
    fast = d.u * 0 + 1.5
    q_fast = d.q[0] + np.concatenate([np.zeros((1, 7)), np.cumsum(fast * 0.05, axis=0)])
    bad = scorer.check_motion(rec, q_fast, fast)
    assert not bad and bad.kind == "limits" and "rad/s" in bad.message and bad.clearance is None
    # Controls the states do not follow are refused too.
    assert not scorer.check_motion(rec, d.q, fast)
    # A jump between two states breaks q_{t+1} = q_t + u_t dt.
    q = d.q.copy()
    q[30:, 0] += 1.0
    jump = scorer.check_motion(rec, q, d.u)
    assert not jump and jump.kind == "limits"
    # Shapes are checked.
    with pytest.raises(ValueError, match="shape"):
        scorer.robustness(rec, d.q[:, :6])
    assert not scorer.check_motion(rec, d.q, d.u[:-1])


def test_antmaze_scorer_gives_stored_robustness_exactly(antmaze_dir):
    ds = Dataset(antmaze_dir)
    pairs = demos(ds)
    assert pairs
    for rec, d in pairs:
        assert score.antmaze_robustness(rec, d.xy) == d.robustness > 0
        sig = score.antmaze_signals(rec, d.xy)
        assert stl.parse(rec.formula).robustness(sig) == d.robustness
    rec = pairs[0][0]
    batch = np.stack([d.xy for d in rec.demos])
    assert score.antmaze_robustness(rec, batch).tolist() == [d.robustness for d in rec.demos]


def test_scorers_refuse_the_other_domain(panda_dir, antmaze_dir):
    p, a = Dataset(panda_dir)[0], Dataset(antmaze_dir)[0]
    with pytest.raises(ValueError, match="antmaze task"):
        score.PandaScorer().robustness(a, np.zeros((65, 7)))
    with pytest.raises(ValueError, match="panda task"):
        score.antmaze_robustness(p, np.zeros((512, 2)))
    with pytest.raises(TypeError):
        score.antmaze_robustness("not a record", np.zeros((512, 2)))
    assert score.Task.from_message_json(json.dumps(a.message)).formula == a.formula
