"""The package as a user installs it: a wheel with the configs inside and the console
scripts, running an experiment from any directory."""
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_packages_listed_for_the_wheel_are_every_package_and_every_config():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11 on
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "adhoc_torchrl").rglob("__init__.py")}
    assert set(setuptools["packages"]) == found | {"adhoc_torchrl.conf"}
    assert setuptools["package-dir"] == {"adhoc_torchrl.conf": "conf"}
    patterns = setuptools["package-data"]["adhoc_torchrl.conf"]
    shipped = {p for pattern in patterns for p in (ROOT / "conf").glob(pattern)}
    assert shipped == set((ROOT / "conf").rglob("*.yaml")) and shipped


@pytest.mark.slow
def test_the_wheel_ships_the_configs_and_runs_an_experiment_through_its_script(tmp_path):
    source = tmp_path / "source"  # a copy: building writes build/ and *.egg-info beside the sources
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    for name in ("adhoc_torchrl", "conf"):
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", str(source), "-w", str(tmp_path / "dist")],
                   check=True, capture_output=True, timeout=300)
    (wheel,) = (tmp_path / "dist").glob("*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {"adhoc_torchrl/conf/config.yaml", "adhoc_torchrl/conf/team/aware.yaml", "adhoc_torchrl/conf/world/20.yaml",
            "adhoc_torchrl/conf/hydra/launcher/parallel.yaml"} <= set(names)
    entry_points = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("entry_points.txt"))).decode()
    assert "adhoc-train = adhoc_torchrl.cli:train" in entry_points and "adhoc-report" in entry_points
    assert "adhoc-reproduce = adhoc_torchrl.experiment.reproduce:cli" in entry_points

    site = tmp_path / "site"
    subprocess.run([*pip, "install", "--no-deps", "--target", str(site), str(wheel)], check=True, capture_output=True,
                   timeout=300)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}
    where = subprocess.run([sys.executable, "-c", "import adhoc_torchrl; print(adhoc_torchrl.__file__)"], cwd=work, env=env,
                           capture_output=True, text=True, check=True)
    assert where.stdout.startswith(str(site))  # the installed copy, not this checkout
    result = subprocess.run([sys.executable, str(site / "bin" / "adhoc-train"), "agent=random", "eval.episodes=3",
                             "hydra.run.dir=run"], cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert json.loads((work / "run" / "results.json").read_text())["evaluations"][0]["episodes"] == 3
