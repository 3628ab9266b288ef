"""Start-up: ``--help``, ``--cfg job`` and the refusals of bad input that need no physics import no
torch (about 2 s of a 3 s start, docs/performance.md "Start-up"), for every entry point."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from helpers import ENV

HEAVY = ("torch", "torchrl", "tensordict", "matplotlib")

CALLS = [  # (module with main, argv, exit status, a piece of its stderr / stdout)
    ("uavrl.evaluate", ["--help"], 0, "Config groups"),
    ("uavrl.evaluate", ["--cfg", "job"], 0, "grid_n: 101"),
    ("uavrl.evaluate", ["coverage.grid_n=-3"], 2, "coverage.grid_n=-3 is out of range"),
    ("uavrl.evaluate", ["nope=1"], 2, "nope"),
    ("uavrl.evaluate", ["curve=nope"], 2, "nope"),
    ("uavrl.evaluate", ["-m", "coverage.grid_n=-3,21"], 2, "sweep job 0 of 2"),
    # a design or box out of its family's ranges, and the oval's and the formation's own rules
    ("uavrl.evaluate", ["curve=formation", "curve.r=-5"], 2, "curve.r=-5 is out of range: allowed > 0 and <= "),
    ("uavrl.evaluate", ["curve.k=0"], 2, "curve.k=0 is out of range"),
    ("uavrl.evaluate", ["curve.box.zeta=[-1,30]"], 2, "curve.box 0 (0: lows, 1: highs): curve.zeta=-1 is out"),
    ("uavrl.evaluate", ["curve=oval", "curve.a=3000", "curve.b=2000"], 2, "curve.a=3000 > curve.b=2000"),
    ("uavrl.evaluate", ["curve=formation", "curve.turns=0"], 2, "curve.turns=0: a fixed wing cannot hover"),
    ("uavrl.optimize", ["curve=oval", "curve.a=nan"], 2, "curve.a=nan must be a finite number"),
    ("uavrl.train", ["--help"], 0, "Config groups"),
    ("uavrl.train", ["--cfg", "job"], 0, "total_frames"),
    ("uavrl.train", ["train.total_frames=-5"], 2, "train.total_frames=-5"),
    ("uavrl.train", ["agent.hidden=[0]"], 2, "agent.hidden=[0]"),
    ("uavrl.train", ["problem=P4", "problem.t_th=-1"], 2, "problem.t_th=-1"),
    ("uavrl.train", ["logger=wandb", "logger.wandb.mode=loud"], 2, "logger.wandb.mode='loud' is not a known option"),
    ("uavrl.train", ["logger=[csv,nope]"], 2, "unknown option logger=nope: allowed csv, none, tensorboard, wandb"),
    ("uavrl.train", ["logger=[none,csv]"], 2, "none selects no logger and cannot be listed with others"),
    ("uavrl.train", ["case=nope"], 2, "unknown option case=nope: allowed P1, P1_tau,"),
    ("uavrl.train", ["case=P4_oval", "--cfg", "job"], 0, "P4_oval"),
    ("uavrl.evaluate", ["case=P4_oval", "--cfg", "job"], 0, "t_th: 5.0"),
    ("uavrl.evaluate", ["case=P4_oval", "problem.t_th=-1"], 2, "problem.t_th=-1"),
    ("uavrl.evaluate", ["case=nope"], 2, "unknown option case=nope: allowed P1, P1_tau,"),
    (
        "uavrl.plan.__main__",
        ["case=P1"],
        2,
        "case=P1: a case (conf/case/) is one problem on one family, and python -m uavrl.plan poses none",
    ),
    ("uavrl.train", ["logger=[csv,tensorboard]", "--cfg", "job"], 0, "tensorboard"),
    ("uavrl.scan", ["--help"], 0, "Config groups"),
    ("uavrl.scan", ["scan.n=-1"], 2, "scan.n=-1"),
    ("uavrl.optimize", ["--help"], 0, "Config groups"),
    ("uavrl.optimize", ["budget=-1"], 2, "budget=-1"),
    ("uavrl.optimize", ["optimizer=cmaes", "optimizer.popsize=-1"], 2, "optimizer.popsize=-1"),
    ("uavrl.optimize", ["optimizer=de", "optimizer.popsize=0"], 2, "optimizer.popsize=0"),
    ("uavrl.frontier", ["--help"], 0, "Config groups"),
    ("uavrl.frontier", ["pareto.batch=0"], 2, "pareto.batch=0"),
    ("uavrl.frontier", ["case=P4_oval", "--cfg", "job"], 0, "P4_oval"),
    ("uavrl.paper_check", ["--help"], 0, "Config groups"),
    ("uavrl.paper_check", ["scenario.N=0"], 2, "scenario.N=0"),
    ("uavrl.compare.__main__", ["--help"], 0, "Config groups"),
    ("uavrl.compare.__main__", ["--cfg", "job"], 0, "solver"),
    ("uavrl.compare.__main__", ["coverage.grid_n=-3"], 2, "coverage.grid_n=-3 is out of range"),
    ("uavrl.reproduce.__main__", ["--help"], 0, "Config groups"),
    ("uavrl.reproduce.__main__", ["reproduce.nope=1"], 2, "reproduce.nope"),
    ("uavrl.plan.__main__", ["--help"], 0, "Config groups"),
    ("uavrl.plan.__main__", ["coverage.grid_n=-3"], 2, "coverage.grid_n=-3 is out of range"),
    ("uavrl.bench", ["--help"], 0, "usage"),
    ("uavrl.bench", ["--min-time", "-1"], 2, "--min-time=-1"),
    ("uavrl.bench", ["case=P1"], 2, "case=P1: a case (conf/case/) is one problem on one family"),
    ("uavrl.amortize.__main__", ["--help"], 0, "Config groups"),
    ("uavrl.amortize.__main__", ["context.rho=[6000,2000]"], 2, "context.rho=[6000.0, 2000.0] is inverted"),
    ("uavrl.amortize.__main__", ["train.total_frames=-5"], 2, "train.total_frames=-5"),
    ("uavrl.amortize.__main__", ["query", "--help"], 0, "forward pass"),
    ("uavrl.amortize.__main__", ["query", "policy=/nonexistent"], 2, "no policy.pt there"),
    ("uavrl.amortize.__main__", ["query", "N=0"], 2, "N=0 is out of range"),
    ("uavrl.amortize.__main__", ["judge", "heldout=0"], 2, "heldout=0 is out of range"),
    ("uavrl.amortize.__main__", ["judge", "policy=/nonexistent"], 2, "no policy.pt there"),
    ("uavrl.physics.formations", ["--help"], 0, "usage"),
    ("uavrl.physics.formations", ["--table", "x"], 2, "invalid float value"),
]

DRIVER = textwrap.dedent("""
    import contextlib, importlib, io, json, sys
    heavy, calls = json.loads(sys.argv[1])
    for module, argv, _, _ in calls:
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = importlib.import_module(module).main(argv)
            except SystemExit as e:  # argparse's --help and its refusals
                code = e.code
        loaded = [m for m in heavy if m in sys.modules]
        print(json.dumps([code, out.getvalue() + err.getvalue(), loaded]), flush=True)
        if loaded:
            break
""")


def test_help_cfg_and_refusals_import_no_torch(tmp_path):
    """Every call in one fresh interpreter, in turn: each gives its exit status and line, and none
    imports torch, torchrl, tensordict or matplotlib (a module-level ``import torch`` on the path
    of composing and checking the settings, or a group's settings checked only after the physics is
    built, fails it)."""
    p = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps([HEAVY, CALLS])],
        cwd=tmp_path,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    results = [json.loads(line) for line in p.stdout.splitlines()]
    for (module, argv, code, piece), (got, text, loaded) in zip(CALLS, results):
        call = f"{module} {' '.join(argv)}"
        assert got == code, f"{call}: exit {got}, not {code}: {text[-500:]}"
        assert piece in text, f"{call}: {piece!r} not in {text[-500:]!r}"
        assert not loaded, f"{call} imported {loaded}"
    assert len(results) == len(CALLS)
    assert not list(tmp_path.iterdir()), "a refusal wrote something"


def test_lazy_module_imports_on_first_use_and_rebinds():
    """The stand-in imports its module on the first attribute read and puts the real module in
    its place in the namespace, so later uses cost a plain global lookup."""
    from uavrl.core.lazy import lazy_import

    sys.modules.pop("xml.dom.minidom", None)
    ns: dict = {}
    ns["minidom"] = lazy_import("xml.dom.minidom", ns)
    assert "xml.dom.minidom" not in sys.modules
    assert ns["minidom"].parseString("<a/>").documentElement.tagName == "a"
    import xml.dom.minidom

    assert ns["minidom"] is xml.dom.minidom


def test_a_signal_during_a_lazy_import_is_raised_once_the_module_is_whole(tmp_path):
    """A SIGINT that lands inside the first use's import (torch's takes 1-2 s of every start-up)
    must not cut the import in half: an exception out of the middle of torch's import left its C++
    half-initialised and the process aborted (SIGABRT) instead of ending with 130. The module here
    signals itself halfway through its own import; the import must finish (its last line runs) and
    the interrupt come out after it, from the attribute read."""
    import subprocess

    (tmp_path / "selfsignal.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGINT)\ntime.sleep(0.2)\nWHOLE = True\n"
    )
    code = (
        "import sys\nfrom uavrl.core import interrupt\nfrom uavrl.core.lazy import lazy_import\ninterrupt.install()\n"
        "m = lazy_import('selfsignal', globals())\n"
        "try:\n    m.WHOLE\nexcept interrupt.Interrupted as e:\n"
        "    print('interrupted', e.signum, sys.modules['selfsignal'].WHOLE)\n    sys.exit(130)\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(tmp_path)},
    )
    assert p.returncode == 130 and p.stdout.split() == ["interrupted", "2", "True"], (
        p.returncode,
        p.stdout,
        p.stderr[-2000:],
    )


def test_a_signal_inside_a_library_is_the_interrupt(monkeypatch, capsys):
    """A SIGINT raised inside Hydra's or OmegaConf's code can come out as their error (OmegaConf's
    clean-up of a half-built node raises AttributeError; compose turns a library error into a
    ConfigError): with a stop requested it is the interrupt, one line and 128 + 2, not a traceback
    or a refusal (exit 2); without one the error stays the error."""
    import signal

    import pytest

    from uavrl.core import stop
    from uavrl.shell import app
    from uavrl.evaluate import ENTRY

    def raising(error: BaseException, signum: int | None):
        def compose(*args, **kwargs):
            if signum is not None:
                stop.request(signum)  # what the handler does before it raises inside the library
            raise error

        return compose

    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for error in (
            AttributeError("'NoneType' object has no attribute '_invalidate_flags_cache'"),
            app.ConfigError("defaults: a library's message"),
        ):
            monkeypatch.setattr(app, "compose", raising(error, 2))
            assert app.main(ENTRY, ["coverage.grid_n=21"]) == 130
            assert capsys.readouterr().err.splitlines() == [
                "uavrl.evaluate: interrupted by signal 2; nothing was written"
            ]
        monkeypatch.setattr(app, "compose", raising(AttributeError("a bug"), None))
        with pytest.raises(AttributeError, match="a bug"):
            app.main(ENTRY, ["coverage.grid_n=21"])
    finally:
        stop.clear()
        for s, h in handlers.items():
            signal.signal(s, h)


@pytest.mark.parametrize("module", ["uavrl.plan", "uavrl.compare", "uavrl.evaluate"])
def test_help_into_a_closed_pipe_ends_quietly_as_sigpipe_would(module, tmp_path):
    """``--help | head`` where the reader has gone: no traceback and no error line (the studies
    raised BrokenPipeError through their help, the entry points said 'error: Broken pipe' and 2),
    the exit status a shell gives a process SIGPIPE ended (141)."""
    from uavrl.shell.app import SIGPIPE_STATUS

    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first write
    try:
        p = subprocess.run(
            [sys.executable, "-m", module, "--help"],
            stdout=w,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            timeout=120,
        )
    finally:
        os.close(w)
    assert (p.returncode, p.stderr) == (SIGPIPE_STATUS, "") == (141, "")
