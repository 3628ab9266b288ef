"""The training loop's pieces (uavrl.solvers.agent): loss means, the compile warm-up, the logged metrics."""

from __future__ import annotations


import pytest
import torch

from uavrl.solvers.agent import LossMeans

TINY = ["env.grid_n=11", "env.dt=10", "coverage.grid_n=11", "coverage.dt=10", "env.batch_size=16", "env.n_steps=3",
        "train.total_frames=128", "train.frames_per_batch=64", "train.init_random_frames=64", "agent.batch_size=32",
        "train.eval_every=2", "train.validate=2"]


def test_loss_means_average_each_group_over_its_updates():
    m = LossMeans()
    m.add({"critic": torch.tensor(1.0)})
    m.add({"critic": torch.tensor(3.0), "actor": torch.tensor(-2.0)})
    m.add({"critic": torch.tensor(8.0)})
    assert m.means() == {"loss/critic": pytest.approx(4.0), "loss/actor": pytest.approx(-2.0)}
    assert LossMeans().means() == {}


def test_loss_means_do_not_alias_the_first_loss():
    m = LossMeans()
    first = torch.tensor(1.0)
    m.add({"critic": first})
    m.add({"critic": torch.tensor(2.0)})
    assert float(first) == 1.0 and m.means()["loss/critic"] == pytest.approx(1.5)


def test_compiled_step_takes_over_after_the_warmup(monkeypatch):
    from uavrl.agents.update import CompileSettings, Updater

    calls = []

    def fake_compile(fn, mode=None):
        def compiled(*a, **k):
            calls.append("compiled")
            return fn(*a, **k)
        return compiled

    monkeypatch.setattr(torch, "compile", fake_compile)
    w = torch.nn.Parameter(torch.tensor(1.0))

    class Group:
        name, params, lr, every, after = "critic", [w], 0.1, 1, None

        @staticmethod
        def loss(batch):
            calls.append("loss")
            return (w - batch) ** 2

    class Algo:  # the one method the update step asks an algorithm for
        def groups(self):
            return [Group()]

    u = Updater(Algo(), CompileSettings(enabled=True, warmup=2))
    for _ in range(4):
        u(torch.tensor(0.0))
    # two eager updates, then every update through the compiled step
    assert calls == ["loss", "loss", "compiled", "loss", "compiled", "loss"]
    assert u.count == 4 and u.steps == {"critic": 4}


def test_training_logs_loss_means_and_speed(tmp_path):
    out = tmp_path / "run"
    from test_faults import uavrl

    p = uavrl("train", f"hydra.run.dir={out}", "problem=P1", *TINY, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    scalars = out / "metrics" / "scalars"
    speed = [float(r.split(",")[1]) for r in (scalars / "time" / "speed.csv").read_text().split()]
    assert len(speed) == 2 and all(0 < s < 1e7 for s in speed)
    losses = [float(r.split(",")[1]) for r in (scalars / "loss" / "critic.csv").read_text().split()]
    assert losses and all(v >= 0 for v in losses)  # a squared TD error
