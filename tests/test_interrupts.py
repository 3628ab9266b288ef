"""Interrupts honoured within seconds in every long phase of an evaluation (README, "Runs you can
trust": Ctrl-C / SIGTERM exit 130 / 143 and leave a resumable run or nothing).

The promise is :data:`PROMISE_S` from the signal to the exit, whatever the phase: the C kernel reads
a stop flag once per top block, the chunked passes (positions, the torch backend, the energy, the
flight envelope) check the stop request between chunks (``uavrl.core.stop``). Each case below starts a
phase that runs far longer than the promise (tens of seconds to minutes on this machine, so a run
that waits for the phase to end fails), sends its signal once the process has written the phase's
name to ``$UAVRL_PHASE_FILE`` (not after a fixed sleep), and allows the promise times
:func:`slowdown`: on a machine with more runnable tasks than cores every step, the interpreter's
own exit included (about 0.3 s idle, 1-2 s at a load of 3 per core here), runs that much slower.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import torch

from helpers import ENV, files, strict

PROMISE_S = 2.0
"""Seconds from a SIGINT / SIGTERM to the exit that the README's interrupt promise allows on an idle core."""


def slowdown() -> float:
    """How much slower than on an idle core a CPU-bound step runs here now: the runnable tasks per
    core (the 1-minute load average over the cores), at least 1."""
    return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))


def bound() -> float:
    """The promise on this machine now (s)."""
    return PROMISE_S * slowdown()


def signal_in_phase(
    args: list[str], phase: str, sig: int, tmp: Path
) -> tuple[subprocess.CompletedProcess, float, float]:
    """``python -m uavrl.evaluate args`` in ``tmp``, sent ``sig`` once it has entered ``phase``;
    returns its result, the seconds from the signal to its exit (inf, and killed, if it had not
    exited within the bound) and the bound."""
    marker = tmp / f"phases-{time.monotonic_ns()}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavrl.evaluate", *args],
        cwd=tmp,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**ENV, "UAVRL_PHASE_FILE": str(marker)},
    )
    try:
        deadline = time.monotonic() + 240
        while not (marker.exists() and phase in marker.read_text().splitlines()):
            assert proc.poll() is None, f"exited before the {phase} phase: {proc.communicate()[1][-3000:]}"
            assert time.monotonic() < deadline, f"the {phase} phase was never reached"
            time.sleep(0.02)
        proc.send_signal(sig)
        sent, allowed = time.monotonic(), bound()
        try:
            out, err = proc.communicate(timeout=allowed)
            took = time.monotonic() - sent
        except subprocess.TimeoutExpired:
            took = math.inf
    finally:
        if proc.poll() is None:
            proc.kill()
            out, err = proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), took, allowed


def assert_resumable(run: Path, p: subprocess.CompletedProcess) -> None:
    """Stopped with the hint that continues it, marked interrupted, no result row written."""
    assert p.stderr.strip().splitlines()[-1].endswith(f"continue with: python -m uavrl.evaluate resume={run}"), (
        p.stderr[-2000:]
    )
    assert "Traceback" not in p.stderr
    assert strict(run / "run.json")["status"] == "interrupted"
    rows = run / "results.jsonl"
    assert not rows.exists() or rows.read_text() == ""


KERNEL = ["coverage.grid_n=2001", "coverage.dt=0.002", "max_plots=0"]
"""The C kernel for minutes here: 3.1 million points over 500 000 samples (the positions, 2.5
million UAV-samples, take a second)."""


def test_the_kernel_stops_at_sigterm_and_its_resume_at_sigint(tmp_path):
    """The issue's case: SIGTERM while the C kernel runs exits 143 within the promise (not when the
    kernel ends, minutes later), leaving a resumable run; its resume, sent SIGINT in the kernel,
    exits 130 within the promise and is still resumable."""
    run = tmp_path / "run"
    p, took, allowed = signal_in_phase([*KERNEL, f"hydra.run.dir={run}"], "kernel", signal.SIGTERM, tmp_path)
    assert took <= allowed, f"exited {took:.2f} s after SIGTERM (allowed {allowed:.2f} s)"
    assert p.returncode == 143, p.stderr[-2000:]
    assert_resumable(run, p)
    p, took, allowed = signal_in_phase([f"resume={run}"], "kernel", signal.SIGINT, tmp_path)
    assert took <= allowed, f"the resume exited {took:.2f} s after SIGINT (allowed {allowed:.2f} s)"
    assert p.returncode == 130, p.stderr[-2000:]
    assert_resumable(run, p)


def test_the_torch_backend_stops_at_sigint(tmp_path):
    """coverage.backend=torch (the fallback without a C compiler): the hierarchy's passes check the
    stop request between their torch steps."""
    run = tmp_path / "run"
    args = ["coverage.backend=torch", "coverage.grid_n=301", "coverage.dt=0.005", "max_plots=0", f"hydra.run.dir={run}"]
    p, took, allowed = signal_in_phase(args, "torch coverage", signal.SIGINT, tmp_path)
    assert took <= allowed, f"exited {took:.2f} s after SIGINT (allowed {allowed:.2f} s)"
    assert p.returncode == 130, p.stderr[-2000:]
    assert_resumable(run, p)


def test_the_flight_envelope_stops_at_sigterm(tmp_path, monkeypatch, handlers):
    """The sampled flight envelope (the reference, and the envelope of a family that names no
    corners) of 20 designs at a million samples a period (minutes here), inside an evaluation's
    deferred block: SIGTERM stops it within the promise, at its next pass. (The searched envelope
    of the paper's families reads a few thousand samples a design and has no long pass.)"""
    from uavrl.core import stop
    from uavrl.physics import FlightSpec, Scenario, make_curve
    from uavrl.physics.flight import sampled_envelope

    marker = tmp_path / "phases"
    monkeypatch.setenv("UAVRL_PHASE_FILE", str(marker))
    curve = make_curve("spiral", Scenario())
    designs = torch.tensor([[0.5 + 0.02 * i, 10.0 + i] for i in range(20)], dtype=torch.float64)
    thread, sent = signal_when(marker, "flight", signal.SIGTERM)
    with pytest.raises(stop.Interrupted) as caught, handlers.deferred(abandon=True):
        sampled_envelope(curve, designs, FlightSpec(dt=0.004))
    took = time.monotonic() - sent[0]
    assert caught.value.signum == signal.SIGTERM and took <= bound(), f"{took:.2f} s"
    thread.join()


def test_the_energy_while_validating_stops_at_sigint_and_leaves_nothing(tmp_path):
    """curve.tau=1e12 s at energy.dt=19200 s: the average power of one leg is 52 million samples,
    computed while the inputs are checked (before the run folder exists): SIGINT exits 130 within
    the promise, and nothing is written. (Outside the deferred block the handler raised between
    torch ops before this fix too, one op of 52 million samples at a time, so the old code mostly
    met this bound here; the energy of a batch inside it did not: see
    test_the_energy_of_a_run_stops_inside_the_deferred_block.)"""
    run = tmp_path / "run"
    args = [
        "curve.tau=1e12",
        "energy.dt=19200",
        "flight.dt=4e6",
        "coverage.grid_n=21",
        "coverage.dt=1",
        f"hydra.run.dir={run}",
    ]
    p, took, allowed = signal_in_phase(args, "energy", signal.SIGINT, tmp_path)
    assert took <= allowed, f"exited {took:.2f} s after SIGINT (allowed {allowed:.2f} s)"
    assert p.returncode == 130, p.stderr[-2000:]
    assert p.stderr.strip().splitlines()[-1] == "uavrl.evaluate: interrupted by signal 2; nothing was written"
    assert not run.exists() and {f for f in files(tmp_path) if not f.startswith("phases-")} == set()


# ---- in this process: the stop request reaches every long pass ------------------------------------
@pytest.fixture
def handlers():
    """uavrl.core.interrupt's handlers for the test, this process's own put back afterwards (and the
    stop request forgotten)."""
    from uavrl.core import interrupt, stop

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    interrupt.install()
    try:
        yield interrupt
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
        stop.clear()


def signal_when(phase_file: Path, phase: str, sig: int) -> tuple[threading.Thread, list[float]]:
    """A thread that sends ``sig`` to this process once ``phase`` is in ``phase_file``; the list gets
    the time it was sent (time.monotonic)."""
    sent: list[float] = []

    def send() -> None:
        deadline = time.monotonic() + 120
        while not (phase_file.exists() and phase in phase_file.read_text().splitlines()):
            if time.monotonic() > deadline:
                return
            time.sleep(0.01)
        sent.append(time.monotonic())
        os.kill(os.getpid(), sig)

    thread = threading.Thread(target=send, daemon=True)
    thread.start()
    return thread, sent


def test_the_energy_of_a_run_stops_inside_the_deferred_block(tmp_path, monkeypatch, handlers):
    """Inside ``interrupt.deferred(abandon=True)`` (an evaluation's batches) a signal sets the flag
    for the loop's next safe point and stops the computation in progress: the energy pass of a
    batch, 52 million samples (a minute here), leaves at its next slice (the issue's 46 s)."""
    from uavrl.core import stop
    from uavrl.physics import Scenario, make_curve

    marker = tmp_path / "phases"
    monkeypatch.setenv("UAVRL_PHASE_FILE", str(marker))
    curve = make_curve("spiral", Scenario())
    design = curve.complete(torch.tensor([[0.77, 13.4163]], dtype=torch.float64))
    design[:, curve.param_names.index("tau")] = 1e12
    thread, sent = signal_when(marker, "energy", signal.SIGINT)
    with pytest.raises(stop.Interrupted) as caught, handlers.deferred(abandon=True):
        curve.average_power(design, "default", 19200.0)
    took = time.monotonic() - sent[0]
    assert caught.value.signum == signal.SIGINT and took <= bound(), f"{took:.2f} s"
    thread.join()


def test_a_step_that_is_not_abandoned_finishes(handlers):
    """``interrupt.deferred()`` without ``abandon`` (a training's iterations, checkpointed at the
    next safe point): a signal asks no computation to stop; the step runs to its end and the
    block raises the signal as it closes."""
    from uavrl.core import stop
    from uavrl.physics import Scenario, make_curve

    curve = make_curve("spiral", Scenario())
    with pytest.raises(stop.Interrupted) as caught, handlers.deferred():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.1)  # the handler runs in this thread at its next bytecode
        assert handlers.requested() == signal.SIGTERM and stop.requested() is None
        power = curve.average_power(curve.default_design()[None], "default", 1.0)
    assert caught.value.signum == signal.SIGTERM and torch.isfinite(power).all()


def test_a_stop_reaches_the_power_on_a_helper_thread(tmp_path, monkeypatch):
    """The power beside the coverage path runs on a helper thread, which no signal handler runs in:
    the stop request set by the main thread's handler reaches it (else the exit would wait for it,
    as the interpreter joins such threads)."""
    from concurrent.futures import ThreadPoolExecutor

    from uavrl.core import stop
    from uavrl.physics import Scenario, make_curve

    marker = tmp_path / "phases"
    monkeypatch.setenv("UAVRL_PHASE_FILE", str(marker))
    curve = make_curve("spiral", Scenario())
    design = curve.complete(torch.tensor([[0.77, 13.4163]], dtype=torch.float64))
    design[:, curve.param_names.index("tau")] = 1e12
    try:
        with ThreadPoolExecutor(1) as pool:
            future = pool.submit(curve.average_power, design, "default", 19200.0)
            while not (marker.exists() and "energy" in marker.read_text().splitlines()):
                assert not future.done(), future.result()
                time.sleep(0.01)
            stop.request(signal.SIGTERM)
            sent = time.monotonic()
            with pytest.raises(stop.Interrupted):
                future.result(timeout=60)
            took = time.monotonic() - sent
    finally:
        stop.clear()
    assert took <= bound(), f"{took:.2f} s"


def test_the_kernel_stops_at_a_request_and_computes_the_same_maps_after(scenario):
    """The kernel's flag, set from another thread while a call runs, ends that call within the
    promise (one read per top block); a short call (run in the calling thread) made while a stop
    is requested ends at once; cleared, the next call gives the maps of a call that was never
    stopped (the flag changes no result)."""
    from uavrl.core import stop
    from uavrl.physics import make_curve, native
    from uavrl.physics.coverage import FINEST_BLOCK, default_levels, user_grid

    if not native.available():
        pytest.skip("no C compiler: the kernel is not built")
    curve = make_curve("spiral", scenario)
    small = curve.positions(curve.default_design()[None], torch.arange(0.0, 1000.0, 1.0, dtype=torch.float64))
    pts, _ = user_grid(scenario.rho, 41)
    levels = default_levels(1.0, small.shape[2], FINEST_BLOCK["native"])
    before = native.outage_counts(small, pts, scenario.coverage_radius_sq, False, levels)
    big_t = torch.arange(0.0, 1000.0, 0.002, dtype=torch.float64)
    big = curve.positions(curve.default_design()[None], big_t)
    big_pts, _ = user_grid(scenario.rho, 2001)
    big_levels = default_levels(0.002, big.shape[2], FINEST_BLOCK["native"])
    timer = threading.Timer(0.5, stop.request, (signal.SIGINT,))
    try:
        timer.start()
        t0 = time.monotonic()
        with pytest.raises(stop.Interrupted):
            native.outage_counts(big, big_pts, scenario.coverage_radius_sq, False, big_levels)
        took = time.monotonic() - t0 - 0.5
    finally:
        timer.cancel()
        stop.clear()
    assert took <= bound(), f"{took:.2f} s"
    stop.request(signal.SIGTERM)
    try:
        with pytest.raises(stop.Interrupted):
            native.outage_counts(small, pts, scenario.coverage_radius_sq, False, levels)
    finally:
        stop.clear()
    after = native.outage_counts(small, pts, scenario.coverage_radius_sq, False, levels)
    assert torch.equal(before[0], after[0]) and torch.equal(before[1], after[1])


# ---- the slices that make the passes stoppable change no number -----------------------------------
def test_energy_slices_give_the_one_pass_mean(monkeypatch, scenario):
    """Designs taken a few at a time give each row's mean bit for bit; a span cut into slices of
    steps gives the mean as a sum of slice sums: 1000 samples of ~100 W, each sum rounded within
    1000 x 2^-53 relative, so 1e-12 relative bounds the difference."""
    from uavrl.physics import make_curve
    from uavrl.physics.curves import base

    for name in ("spiral", "oval"):
        curve = make_curve(name, scenario)
        designs = curve.complete(curve.default_design().reshape(1, -1)).repeat(5, 1)
        designs[:, 0] *= torch.linspace(0.9, 1.1, 5, dtype=torch.float64)
        whole = curve.average_power(designs, "default", 1.0)
        monkeypatch.setattr(base, "ENERGY_PASS", 2000)  # 2 designs of 1000 steps a pass
        assert torch.equal(curve.average_power(designs, "default", 1.0), whole)
        monkeypatch.setattr(base, "ENERGY_PASS", 96)  # 1000 steps in 11 slices
        torch.testing.assert_close(curve.average_power(designs, "default", 1.0), whole, rtol=1e-12, atol=0.0)
        monkeypatch.undo()


@pytest.mark.parametrize("backend", ["native", "torch"])
def test_position_and_torch_coverage_slices_give_the_same_maps(monkeypatch, scenario, backend):
    """Positions computed in time slices are the same numbers (each a function of its own time);
    the torch backend's window cut into slices of top blocks folds to the same run statistics."""
    import importlib

    from uavrl.physics import make_curve, native

    cov = importlib.import_module("uavrl.physics.coverage")  # the module (uavrl.physics.coverage is also a function)

    if backend == "native" and not native.available():
        pytest.skip("no C compiler: the kernel is not built")
    curve = make_curve("spiral", scenario)
    designs = curve.complete(torch.tensor([[0.77, 13.4163], [0.6, 25.0]], dtype=torch.float64))
    spec = cov.CoverageSpec(grid_n=21, dt=1.0, backend=backend)
    whole = cov.coverage(curve, designs, spec)
    monkeypatch.setattr(cov, "POSITION_PASS", 1000)  # 2 designs x 5 UAVs x 100 samples a slice
    monkeypatch.setattr(cov, "HIERARCHY_PASS", 317 * 5 * 3)  # 3 top blocks of one design a pass
    sliced = cov.coverage(curve, designs, spec)
    assert torch.equal(sliced.pc, whole.pc) and torch.equal(sliced.tmax, whole.tmax)
