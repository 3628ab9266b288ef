"""``convergence.png`` (every solver's best so far in the problem's order) and ``learning_curve.png``
(the training curves of ``uavrl.train``): what they draw, for P4 that starts infeasible, for empty
series, and from a real quick run whatever its logger."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
import torch
from helpers import TRAIN_LOOP

from uavrl.reporting import plots
from uavrl.problems import BestTracker, make_problem
from uavrl.problems.base import ProblemConfig, rank
from uavrl.problems.paper_problems import OutageCapConfig
from uavrl.solvers.training_parts import History

T_TH = 10.0  # s, the cap of the hand-made P4 below


@pytest.fixture
def p4():
    return make_problem(OutageCapConfig(name="P4", kind="min_power_outage_cap", t_th=T_TH))


def scores(tmax_s: float, power_w: float, cap: float | None = T_TH) -> dict[str, torch.Tensor]:
    """One design's scores as a problem gives them (P4: feasible iff worst T_max <= the cap)."""
    feasible = True if cap is None else tmax_s <= cap
    return {
        "objective": torch.tensor([power_w], dtype=torch.float64),
        "feasible": torch.tensor([feasible]),
        "avg_power_w": torch.tensor([power_w], dtype=torch.float64),
        "tmax_worst_s": torch.tensor([tmax_s], dtype=torch.float64),
        "flight_outside_s": torch.zeros(1, dtype=torch.float64),
        "violations": torch.zeros(1, dtype=torch.float64),
    }


def tracked(problem, designs: list[tuple[float, float]]) -> BestTracker:
    """A tracker that saw ``designs`` (worst T_max s, power W), one evaluation each, in order."""
    t = BestTracker(problem)
    for i, (tmax, power) in enumerate(designs):
        t.update(torch.tensor([[float(i)]]), scores(tmax, power, getattr(problem.config, "t_th", None)))
    t.close_trace()
    return t


# (worst T_max s, power W): over the cap first, the cheaper one at 40 s is no better than the one at 30 s
# (P4 ranks designs over the cap by their worst T_max), then under it (ranked by power)
P4_RUN = [
    (50.0, 100.0),
    (30.0, 300.0),
    (40.0, 90.0),
    (8.0, 500.0),
    (5.0, 600.0),
    (9.0, 400.0),
    (12.0, 50.0),
    (10.0, 200.0),
    (2.0, 250.0),
]


def test_a_p4_run_that_starts_infeasible_is_drawn_in_its_order(p4):
    b = plots.best_so_far(tracked(p4, P4_RUN).trace)
    assert b.evaluations.tolist() == [1, 2, 4, 6, 8, 9]
    # over the cap: the least worst T_max (s), never the power (100 W then 300 W would rise)
    assert b.value[~b.feasible].tolist() == [50.0, 30.0]
    # under it: the power (W), from the first feasible design on (500 W at evaluation 4)
    assert b.value[b.feasible].tolist() == [500.0, 400.0, 200.0, 200.0]
    assert b.first_feasible == 4 and b.total == 9
    assert p4.ranked_on(False) == ("worst T_max", "s") and p4.ranked_on(True) == ("objective", "W")


@pytest.mark.parametrize("seed", range(5))
def test_the_best_so_far_never_gets_worse_in_the_problems_order(p4, seed):
    """Against brute force: after each evaluation, the best of all designs so far by rank()."""
    rng = random.Random(seed)
    designs = [
        (rng.choice([rng.uniform(0, 2 * T_TH), rng.uniform(T_TH, 80)]), rng.uniform(100, 900)) for _ in range(60)
    ]
    b = plots.best_so_far(tracked(p4, designs).trace)
    for n, value, feasible in zip(b.evaluations, b.value, b.feasible):
        seen = {k: torch.cat([scores(t, p)[k] for t, p in designs[:n]]) for k in scores(1, 1)}
        best = int(rank(p4, seen)[0])
        assert bool(seen["feasible"][best]) == feasible
        assert value == float(seen["avg_power_w" if feasible else "tmax_worst_s"][best])
    for phase in (False, True):
        v = b.value[b.feasible == phase]
        assert (np.diff(v) <= 0).all(), (phase, v)
    assert (np.diff(b.feasible.astype(int)) >= 0).all()  # infeasible, then feasible: never back


def test_the_convergence_figure_gives_p4s_phases_their_own_panels(p4):
    fig = plots.convergence_figure(tracked(p4, P4_RUN).trace, p4, "P4")
    top, bottom = fig.axes
    assert "worst T_max [s]" in top.get_ylabel() and bottom.get_ylabel() == "objective [W]"
    assert bottom.get_xlabel() == "objective evaluations"
    curve = top.lines[0].get_ydata()  # the step curve, held to the first feasible evaluation
    assert list(top.lines[0].get_xdata()) == [1, 2, 4] and list(curve) == [50, 30, 30]
    assert list(bottom.lines[0].get_xdata()) == [4, 6, 8, 9]  # to the last evaluation (close_trace)
    for ax in (top, bottom):  # the first feasible evaluation, marked on both
        marks = [ln for ln in ax.lines if ln.get_label().startswith("first feasible")]
        assert len(marks) == 1 and list(marks[0].get_xdata()) == [4, 4]
    assert any(ln.get_label() == f"T_th = {T_TH:g} s (the cap)" for ln in top.lines)
    plots.plt.close(fig)


def test_a_problem_always_feasible_has_one_panel():
    p1 = make_problem(ProblemConfig())
    fig = plots.convergence_figure(tracked(p1, [(30.0, 700.0), (80.0, 150.0), (5.0, 300.0)]).trace, p1, "P1")
    (ax,) = fig.axes
    assert ax.get_ylabel() == "objective [W]" and list(ax.lines[0].get_ydata()) == [700, 150, 150]
    plots.plt.close(fig)


def test_empty_and_infinite_series_draw_a_note_not_a_crash(p4, tmp_path):
    fig = plots.convergence_figure([], p4, "nothing")
    assert "no design was evaluated" in [t.get_text() for t in fig.axes[0].texts]
    plots.plt.close(fig)
    p1 = make_problem(ProblemConfig())
    fig = plots.convergence_figure(tracked(p1, [(30.0, math.inf)]).trace, p1, "at rest")
    assert any("no finite objective" in t.get_text() for t in fig.axes[0].texts)
    plots.plt.close(fig)
    plots.plot_training(tmp_path / "lc.png", {}, p4, "nothing", 0, {"loss/": "no gradient update: why"})
    assert (tmp_path / "lc.png").stat().st_size > 0
    fig = plots.training_figure({}, p4, "nothing", 0, {"loss/": "no gradient update: why"})
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "no gradient update: why" in texts and "no greedy episode" in texts and "no training episode ended" in texts
    plots.plt.close(fig)


def test_the_history_keeps_what_the_figure_draws_and_survives_a_checkpoint():
    h = History()
    h.add(
        64,
        {
            "train/episode_reward": -3.0,
            "train/reward": -0.1,
            "loss/critic": 2.0,
            "time/speed": 9.0,
            "eval/objective": 101.0,
            "train/best_feasible": 1.0,
        },
    )
    h.add(128, {"loss/critic": 1.0, "loss/actor": -0.5})
    assert h.points == {
        "train/episode_reward": [(64, -3.0)],
        "loss/critic": [(64, 2.0), (128, 1.0)],
        "eval/objective": [(64, 101.0)],
        "train/best_feasible": [(64, 1.0)],
        "loss/actor": [(128, -0.5)],
    }
    again = History()
    again.load_state_dict(h.state_dict())
    assert again.points == h.points and again.last_frames("loss/critic") == 128 and again.last_frames("x") is None
    again.load_state_dict(None)  # a checkpoint written before the history was kept
    assert again.points == {}


TINY = [*TRAIN_LOOP, "train.validate=2"]


@pytest.mark.parametrize(
    "extra,losses,evals",
    [
        (["logger=none", "train.eval_every=1"], {"loss/critic", "loss/actor"}, [64, 128]),
        # no gradient update, no greedy episode in the loop: the final greedy episode is still drawn
        (["logger=csv", "train.updates_per_batch=0", "train.eval_every=100"], set(), [128]),
    ],
)
def test_a_quick_training_run_writes_both_figures_whatever_its_logger(tmp_path, monkeypatch, extra, losses, evals):
    from helpers import uavrl

    drawn = {}
    real = plots.plot_training

    def spy(path, history, problem, title, total_frames, notes=None):
        drawn.update(history=history, notes=notes, frames=total_frames)
        real(path, history, problem, title, total_frames, notes)

    monkeypatch.setattr(plots, "plot_training", spy)
    out = tmp_path / "run"
    p = uavrl("train", f"hydra.run.dir={out}", "problem=P4", *TINY, *extra, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    for name in ("convergence.png", "learning_curve.png"):
        assert (out / name).stat().st_size > 10_000, name
    h = drawn["history"]
    assert drawn["frames"] == 128 and {k for k in h if k.startswith("loss/")} == losses
    assert [f for f, _ in h["eval/objective"]] == evals and [f for f, _ in h["train/feasible_share"]] == [64, 128]
    assert all(0.0 <= v <= 1.0 for _, v in h["train/feasible_share"] + h["train/best_feasible"])
    assert [f for f, _ in h["train/episode_reward"]] == [64, 128]  # episodes of 3 steps end in each batch of 4
    if not losses:
        assert drawn["notes"]["loss/"] == "no gradient update: train.updates_per_batch=0"


def test_a_resumed_run_draws_its_whole_history(tmp_path):
    import torch as th
    from helpers import uavrl

    out = tmp_path / "run"
    args = ("problem=P1", *TINY, "train.eval_every=1", "train.checkpoint_every=1", "logger=none")
    assert uavrl("train", f"hydra.run.dir={out}", *args, "train.total_frames=64", cwd=tmp_path).returncode == 0
    p = uavrl("train", f"resume={out}", "train.total_frames=128", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    points = th.load(out / "checkpoints" / "last.pt", weights_only=True)["history"]["points"]
    assert [f for f, _ in points["loss/critic"]] == [64, 128] and [f for f, _ in points["eval/objective"]] == [64, 128]
