"""The training loop's pieces (uavrl.solvers.training): loss means, the compile warm-up, the logged metrics."""

from __future__ import annotations


import pytest
import torch
from helpers import TRAIN_LOOP

from uavrl.solvers.training import LossMeans

TINY = [*TRAIN_LOOP, "train.eval_every=2", "train.validate=2"]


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
    from helpers import uavrl

    p = uavrl("train", f"hydra.run.dir={out}", "problem=P1", *TINY, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    scalars = out / "metrics" / "scalars"
    speed = [float(r.split(",")[1]) for r in (scalars / "time" / "speed.csv").read_text().split()]
    assert len(speed) == 2 and all(0 < s < 1e7 for s in speed)
    losses = [float(r.split(",")[1]) for r in (scalars / "loss" / "critic.csv").read_text().split()]
    assert losses and all(v >= 0 for v in losses)  # a squared TD error


def test_the_wandb_logger_names_the_run_sends_the_config_and_keeps_the_csv(tmp_path, monkeypatch):
    """logger=wandb: the run is named by its folder, wandb gets the resolved config, the experiment
    (<problem>_<curve>_<solver>) as group and problem, family, solver, seed as tags; the CSV metrics
    are written beside it unless logger.wandb.csv=false."""
    import torchrl.record.loggers as tl

    from uavrl.shell.loggers import CsvLogger, Fanout, LoggerConfig, RunMeta, WandbConfig, WandbLogger

    made = []

    class Fake:
        def __init__(self, kind, **kw):
            self.kind, self.kw, self.rows = kind, kw, []
            made.append(self)

        def log_metrics(self, metrics, step=None):
            self.rows.append((step, dict(metrics)))

    monkeypatch.setattr(tl, "get_logger", lambda kind, **kw: Fake(kind, **kw))
    meta = RunMeta({"problem": {"name": "P4"}}, "P4", "spiral", "td3_nolearn", 2)
    lg = WandbLogger.make(WandbConfig(tags=("mine",)), tmp_path / "run_7", meta)
    assert isinstance(lg, Fanout) and sorted(m.kind for m in made) == ["csv", "wandb"]
    made.sort(key=lambda m: m.kind)
    wandb = made[1].kw
    assert wandb["experiment_name"] == "run_7" and wandb["wandb_kwargs"]["config"] == meta.config
    assert wandb["wandb_kwargs"]["group"] == "P4_spiral_td3_nolearn"
    assert wandb["wandb_kwargs"]["tags"] == ["P4", "spiral", "td3_nolearn", "seed2", "mine"]
    lg.log_metrics({"a": 1.0}, step=5)
    assert made[0].rows == made[1].rows == [(5, {"a": 1.0})]
    made.clear()
    alone = WandbLogger.make(WandbConfig(csv=False, group="g"), tmp_path / "r", meta)
    assert [m.kind for m in made] == ["wandb"] and alone is made[0] and made[0].kw["wandb_kwargs"]["group"] == "g"
    assert CsvLogger.make(LoggerConfig(), tmp_path / "c", meta).kind == "csv"


@pytest.mark.parametrize("capacity,batch", [(5, 3), (16, 16), (16, 70), (64, 16)])
def test_the_buffer_state_is_its_transitions_oldest_first_through_wraps_and_resumes(capacity, batch):
    """A checkpoint's replay buffer (``buffer_state``): the transitions it holds, oldest first, after
    the writer wrapped any number of times, and the same again for a buffer loaded from one."""
    from tensordict import TensorDict

    from uavrl.solvers.training_parts import buffer_state, load_buffer, make_replay_buffer

    rb, written = make_replay_buffer(capacity, 4, "cpu"), 0
    assert buffer_state(rb) == {"data": None}
    for step in range(7):
        if step == 3:  # a resume: a fresh buffer loaded from the state, written on
            state = buffer_state(rb)
            rb = make_replay_buffer(capacity, 4, "cpu")
            load_buffer(rb, state)
        rb.extend(
            TensorDict(
                {"x": torch.arange(written, written + batch), "next": {"y": -torch.arange(written, written + batch)}},
                batch_size=[batch],
            )
        )
        written += batch
        data = buffer_state(rb)["data"]
        held = min(written, capacity)
        assert torch.equal(data["x"], torch.arange(written - held, written))
        assert torch.equal(data["next"]["y"], -data["x"])
