"""The control suite's parts: open-loop schedules, the disturbance controller, paired
differences and seed ranges, the side-by-side GIF."""
import math

import numpy as np
import pytest
from scipy import stats

from agents.baselines import EnvSpec
from agents.controllers import DisturbanceFeedback, OpenLoop, open_loop_basis, switch
from agents.reports import paired_table
from agents.rollouts import Result, parse_seeds
from agents.stats import paired_differences


def spec(grid=(8, 8), regions=(4, 4)):
    return EnvSpec("single", "vertex_env/Disturbance-v1", regions, (-0.36, 0.0), -0.18,
                   np.array([17.0, 15.0]), regions, grid, None)


def test_parse_seeds():
    assert parse_seeds("3000-3049") == range(3000, 3050)
    assert parse_seeds("7") == range(7, 8)
    for bad in ("9-3", "a-b", "1.5"):
        with pytest.raises(ValueError):
            parse_seeds(bad)


def test_open_loop_follows_its_schedule_whatever_it_sees():
    pol = OpenLoop(spec(), switch(1.0, -0.5, 2))
    acts = [pol.act(None) for _ in range(4)]
    assert [float(a[0, 0]) for a in acts] == [1.0, 1.0, -0.5, -0.5]
    assert acts[0].shape == (4, 4) and acts[0].dtype == np.float32
    pol.reset(0)
    assert float(pol.act(None)[0, 0]) == 1.0
    basis = open_loop_basis()
    assert len(basis) == 5 + 10 * 3  # 5 levels, 10 pairs to a lower level, 3 switch steps
    assert all(basis[k](40) <= basis[k](0) for k in basis)  # never back to less contraction


def _obs(e):
    return {"elongation": np.asarray(e, np.float32)}


def test_disturbance_feedback_guards_where_the_tissue_stretches():
    pol = DisturbanceFeedback(spec(), delta=0.05, lag=2)
    base = np.full((8, 8), 0.4)
    for _ in range(3):  # a uniform rise is the whole tissue, not a patch: no guard
        base = base + 0.05
        a = pol.act(_obs(base))
    assert np.all(a == 1.0)
    bump = base.copy()
    for k in range(3):
        bump[4:7, 1:4] += 0.08  # a 3 x 3-bin patch stretching around bin (5, 2)
        a = pol.act(_obs(bump))
    guarded = a == -1.0
    assert guarded[2, 1] and guarded[2, 0] and guarded[3, 1]   # regions of bins 4..6 x 1..3
    assert not guarded[0, 3] and guarded.sum() <= 4
    pol.reset(1)
    assert np.all(pol.act(_obs(base)) == 1.0)


def test_feedback_guard_expires_after_hold_steps():
    pol = DisturbanceFeedback(spec(), delta=0.05, lag=2, hold=2)
    base = np.full((8, 8), 0.4)
    for _ in range(3):
        pol.act(_obs(base))
    bump = base.copy()
    bump[4:7, 1:4] += 0.3  # one jump: triggers while it is within the lag
    trig = [bool((pol.act(_obs(bump)) == -1.0).any()) for _ in range(5)]
    assert trig[0] and trig[1]            # guarded at the trigger steps
    assert not any(trig[3:])              # and released hold = 2 steps after the last one
    assert pol.triggers and pol.triggers[0] == 3  # steps counted since reset


@pytest.mark.parametrize("unguarded_only", [False, True])
def test_relaxing_guard_is_not_a_second_patch_only_with_unguarded_only(unguarded_only):
    """A guarded patch relaxes: against the whole grid's mean the rest seems to rise and the
    plain controller guards more regions; looking at unguarded bins only it does not, and
    it still finds a second patch."""
    pol = DisturbanceFeedback(spec(), delta=0.05, lag=2, unguarded_only=unguarded_only)
    e = np.full((8, 8), 0.4)
    for _ in range(3):
        pol.act(_obs(e))
    e = e.copy()
    e[4:7, 1:4] += 0.08  # a first patch stretching around bin (5, 2), once
    pol.act(_obs(e))
    pol.act(_obs(e))
    first = pol.guarded.copy()
    assert first.sum() == 4
    for _ in range(3):
        e = e.copy()
        e[4:8, 0:4] -= 0.15  # its guarded regions relax; nothing else changes
        pol.act(_obs(e))
    assert (pol.guarded.sum() > 4) != unguarded_only
    for _ in range(3):
        e = e.copy()
        e[0:3, 5:8] += 0.08  # a second patch, away from the first
        a = pol.act(_obs(e))
    assert a[0, 3] == -1.0 and np.all(a[first] == -1.0)


def _result(name, values, seeds):
    return Result(name, [{"seed": s, "return": v, "final_S": 0.0, "final_S_direction": math.nan,
                          "final_distance": math.nan, "failed": 0.0, "success": 1.0}
                         for s, v in zip(seeds, values)])


def test_paired_differences_pair_by_seed():
    rng = np.random.default_rng(0)
    common = rng.normal(10, 5, 30)           # the start state: most of the spread
    a, b = common + 1.0 + rng.normal(0, 0.3, 30), common + rng.normal(0, 0.3, 30)
    seeds = list(range(100, 130))
    ra, rb = _result("a", a, seeds), _result("b", b[::-1], seeds[::-1])  # order must not matter
    iv = paired_differences([ra, rb], "b")["a"]
    d = a - b
    half = stats.t.ppf(0.975, 29) * d.std(ddof=1) / math.sqrt(30)
    assert iv.estimate == pytest.approx(d.mean()) and iv.low == pytest.approx(d.mean() - half)
    assert iv.low > 0  # paired: clearly positive; unpaired the spread of 5 would hide it
    welch = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert welch.low < 0 < iv.low
    table = paired_table([ra, rb], ["b"])
    assert "| a - b |" in table and "| yes |" in table
    with pytest.raises(ValueError):
        paired_differences([ra, _result("c", a, range(30))], "c")


def test_paired_forest_plot_draws_every_row(tmp_path):
    """The table's rows and the plot's (``paired_rows``): every policy against each reference, a
    pair of two references once; the plot is written; an unknown reference is refused."""
    import matplotlib.image as mpimg

    from agents.plots import plot_paired
    from agents.stats import paired_rows

    seeds = list(range(10))
    rs = [_result(n, np.arange(10.0) + k, seeds) for k, n in enumerate(("ref", "fb", "m/0"))]
    rows = paired_rows(rs, ["ref", "fb"])
    assert [(ref, [n for n, _ in r]) for ref, r in rows] == [("ref", ["fb", "m/0"]),
                                                            ("fb", ["m/0"])]
    assert [iv.estimate for _, iv in rows[0][1]] == pytest.approx([1.0, 2.0])
    path = plot_paired(rs, ["ref", "fb"], tmp_path / "paired.png", title="t")
    assert mpimg.imread(path).shape[0] > 50
    with pytest.raises(ValueError, match="no result named"):
        plot_paired(rs, ["nothing"], tmp_path / "x.png")


def test_side_by_side_gif(tmp_path):
    import imageio.v3 as iio

    from agents.baselines import ConstantZeta
    from agents.rollouts import make_env
    from agents.showcase import panel_boxes, side_by_side_gif

    kw = dict(nx=8, ny=8, warmup=5.0, bank_size=2, control_interval=0.5, render_width=120,
              max_episode_steps=3)
    path = side_by_side_gif("vertex_env/Disturbance-v1", kw,
                            lambda env: OpenLoop(EnvSpec.of(env), lambda n: -1.0),
                            lambda env: ConstantZeta(EnvSpec.of(env)), 4, tmp_path / "x.gif")
    frames = iio.imread(path)
    assert frames.shape[0] == 4 and frames.shape[2] >= 2 * 120 + 8
    # a multi-agent side: the same constant zeta on the parallel env draws the same tissue
    path = side_by_side_gif("vertex_env/Disturbance-v1", kw,
                            lambda env: ConstantZeta(EnvSpec.of(env)),
                            lambda env: ConstantZeta(EnvSpec.of(env)), 4, tmp_path / "m.gif",
                            marl_kwargs=({"flat": True}, None))
    frames = iio.imread(path)
    assert frames.shape[0] == 4
    env = make_env("vertex_env/Disturbance-v1", {**kw, "render_mode": "rgb_array"})
    env.reset(seed=4)
    h, w = env.render().shape[:2]
    env.close()
    (r0, c0), (r1, c1) = panel_boxes(h, w)
    np.testing.assert_array_equal(frames[:, r0, c0], frames[:, r1, c1])
    assert not np.array_equal(frames[0, r0, c0], frames[-1, r0, c0])  # the tissue moved


def test_patch_response_single_and_multi_agent():
    """A fixed pattern reads the same with and without the patch, on the single-agent env and
    (one action per agent) on the parallel env alike; the feedback controller reacts."""
    from agents.baselines import EnvSpec, Policy
    from agents.controllers import DisturbanceFeedback
    from agents.showcase import patch_response

    kw = dict(nx=12, ny=12, warmup=5.0, bank_size=2, control_interval=0.5, onset=(2, 4))

    class Stripes(Policy):
        def act(self, observation):
            return (np.arange(16).reshape(4, 4) % 3 - 1).astype(np.float32)

        def act_batch(self, observations):
            return (np.arange(len(observations)) % 3 - 1).astype(np.float32)[:, None]

    single = patch_response(lambda e: Stripes(EnvSpec.of(e)), kw, [5, 6])
    multi = patch_response(lambda e: Stripes(EnvSpec.of(e)), kw, [5, 6], marl_kwargs={})
    assert np.isfinite(np.array(single)).all() and np.allclose(single, multi)
    assert all(r[1] == r[2] for r in single if np.isfinite(r[1]))
    fb = patch_response(lambda e: DisturbanceFeedback(EnvSpec.of(e), delta=0.0), kw, [5, 6])
    assert any(r[1] < r[2] for r in fb)
