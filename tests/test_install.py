"""Installable anywhere: the wheel carries the config tree; an installed uavrl runs from any folder."""

from __future__ import annotations

import json
import runpy
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_folder_of_the_code_and_the_configs_is_a_package():
    """setup.py finds the packages from the tree: every folder of uavrl/ and conf/ (as uavrl.conf.*),
    no cache folder."""
    found = set(runpy.run_path(str(ROOT / "setup.py"), run_name="setup_under_test")["packages"]())
    code = {
        ".".join(p.relative_to(ROOT).parts)
        for p in [ROOT / "uavrl", *(ROOT / "uavrl").rglob("*")]
        if p.is_dir() and p.name != "__pycache__" and "__pycache__" not in p.parts
    }
    conf = {"uavrl.conf"} | {
        "uavrl.conf." + ".".join(p.relative_to(ROOT / "conf").parts)
        for p in (ROOT / "conf").rglob("*")
        if p.is_dir() and "__pycache__" not in p.parts
    }
    assert found == code | conf


def tracked(folder: str) -> list[str]:
    """The files git tracks under ``folder`` of the checkout (paths relative to the checkout)."""
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", folder], capture_output=True, text=True, check=True)
    return out.stdout.split()


def install_wheel(tmp_path: Path) -> tuple[Path, dict[str, str], Path]:
    """Build the wheel from a copy of the sources and install it into a fresh venv; returns the venv's
    python, an environment without PYTHONPATH and an empty folder outside the checkout."""
    # build from a copy of the sources, so the build leaves nothing in the checkout
    src = tmp_path / "src"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".git", ".venv", "runs", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis"
        ),
    )
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q", "-w", str(dist)],
        check=True,
        capture_output=True,
        text=True,
    )
    wheel = next(dist.glob("uavrl-*.whl"))
    # every tracked file of the code and the configs is in the wheel (conf/ as uavrl/conf/)
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    shipped = [f for f in tracked("uavrl") if not f.endswith(".pyc")] + ["uavrl/" + f for f in tracked("conf")]
    assert not [f for f in shipped if f not in names], "files missing from the wheel"
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    # the dependencies (torch, hydra, ...) come from this interpreter's site-packages, uavrl from the wheel
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)],
        check=True,
        capture_output=True,
        text=True,
    )
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    return py, {**env, "WANDB_MODE": "disabled"}, work


def test_wheel_installs_and_runs_from_another_folder(tmp_path):
    py, env, work = install_wheel(tmp_path)
    venv = tmp_path / "venv"
    where = subprocess.run(
        [str(py), "-c", "import uavrl, uavrl.configuration.config as c; print(uavrl.__file__); print(c.config_dir())"],
        cwd=work,
        check=True,
        capture_output=True,
        text=True,
        env=env,
    ).stdout.split()
    assert all(Path(w).is_relative_to(venv) for w in where), where
    assert (Path(where[1]) / "curve" / "spiral.yaml").is_file()
    p = subprocess.run(
        [str(py), "-m", "uavrl.evaluate", "coverage.grid_n=11", "coverage.dt=10", "max_plots=0"],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    runs = list((work / "runs" / "evaluate").iterdir())
    assert len(runs) == 1 and (runs[0] / "results.jsonl").is_file()
    # the bench times the brute-force reference from the installed package, not from the checkout's tests
    p = subprocess.run(
        [
            str(py),
            "-m",
            "uavrl.bench",
            "--min-time",
            "0.01",
            "--worker",
            "spiral",
            "11",
            "10",
            "1",
            "reference",
            "measured",
            "own",
        ],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout.splitlines()[-1])["evals_per_s"] > 0
