"""The package's shape: a light core, and which subpackages may import which."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "sadrl"


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_the_core_and_the_wrapper_load_without_torch_or_sb3():
    code = (
        "import sys, gymnasium as gym, sadrl\n"
        "for env_id in ('sadrl/AdversarialGridWorld-v0', 'sadrl/SharksAndMinnows-v0'):\n"
        "    env = sadrl.SurrogateDeception(gym.make(env_id), lam=0.5)\n"
        "    env.reset(seed=0)\n"
        "    env.step(env.action_space.sample())\n"
        "heavy = [m for m in ('torch', 'stable_baselines3', 'matplotlib') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "sadrl.SurrogateDeceptionVecEnv  # loads SB3 when asked for\n"
        "assert 'stable_baselines3' in sys.modules\n"
    )
    result = _run(code)
    assert result.returncode == 0, result.stderr


def test_importing_the_library_changes_no_process_wide_setting():
    code = (
        "import torch\n"
        "torch.set_num_threads(2)\n"
        "import sadrl, sadrl.training.run, sadrl.runtime.evaluation\n"
        "import sadrl.experiments.agw.figures\n"
        "import matplotlib\n"
        "assert torch.get_num_threads() == 2\n"
        "print(matplotlib.get_backend())\n"
    )
    result = _run(code)
    assert result.returncode == 0, result.stderr


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


@pytest.mark.parametrize(
    ("package", "forbidden"),
    [
        # the envs are the bottom layer: opponents are plug-ins they are given
        ("envs", ("sadrl.adversaries", "sadrl.training", "sadrl.experiments", "sadrl.analysis")),
        # analysis is tables in, results out: it runs no policy
        ("analysis", ("sadrl.training", "sadrl.runtime.evaluation", "sadrl.experiments")),
    ],
)
def test_layering(package, forbidden):
    bad = {
        f"{path.relative_to(PACKAGE)}: {name}"
        for path in (PACKAGE / package).rglob("*.py")
        for name in _imports(path)
        if name.startswith(forbidden)
    }
    assert not bad
