"""The entropy-matched control (paper §4.3): is SAD-RL's deception just noise?

The λ = 0 agent gets noise — a random-action probability for discrete actions,
Gaussian action noise for continuous ones — at the level, found by bisection, at
which its mean action entropy matches the SAD agent's. Its deception and task
success are then measured on the same evaluation episodes as the SAD agent's.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from gymnasium import spaces

from sadrl.analysis.entropy import entropy_correlations
from sadrl.analysis.stats import mean_ci
from sadrl.evaluation import evaluate_model, load_run_model
from sadrl.io import atomic_write_parquet
from sadrl.report import Claim, claims_table, fmt_ci, markdown_table
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "NoisyPolicy",
    "control_section",
    "entropy_claims",
    "entropy_section",
    "match_level",
    "run_control",
]


class NoisyPolicy:
    """A trained model's actions with noise of one ``level`` (SB3 ``predict`` signature).

    Discrete actions: each action is replaced by a uniformly random one with
    probability ``level``. Continuous actions: ``N(0, level²)`` is added to each
    dimension and the result clipped to the action bounds.
    """

    def __init__(self, model: Any, action_space: spaces.Space, level: float, seed: int = 0):
        self.model = model
        self.action_space = action_space
        self.level = float(level)
        self.rng = np.random.default_rng(seed)

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        """The model's action (or batch of actions) with noise added."""
        action, _ = self.model.predict(obs, deterministic=deterministic)
        action = np.array(action)
        if isinstance(self.action_space, spaces.Discrete):
            swap = self.rng.random(action.shape) < self.level
            random = self.rng.integers(0, int(self.action_space.n), action.shape)
            return np.where(swap, random, action), None
        noisy = action + self.rng.normal(0.0, self.level, action.shape)
        low, high = self.action_space.low, self.action_space.high
        return np.clip(noisy, low, high).astype(action.dtype), None


def match_level(
    entropy_at: Callable[[float], float],
    target: float,
    low: float,
    high: float,
    iterations: int = 8,
) -> float:
    """Bisection for the noise level whose mean action entropy equals ``target``.

    ``entropy_at`` must grow with the level. If even ``low`` is above the target the
    answer is ``low`` (noise cannot lower entropy); if ``high`` is below it, ``high``.
    """
    if entropy_at(low) >= target:
        return low
    if entropy_at(high) <= target:
        return high
    for _ in range(iterations):
        mid = (low + high) / 2
        if entropy_at(mid) < target:
            low = mid
        else:
            high = mid
    return (low + high) / 2


def run_control(
    out: Path,
    base_runs: dict[int, Path],
    sad_runs: dict[int, Path],
    sad_evals: pd.DataFrame,
    *,
    episodes: int,
    search_episodes: int,
    max_level: float,
    deterministic: bool,
) -> pd.DataFrame:
    """Per seed: match the λ = 0 agent's entropy to the SAD agent's and evaluate it (cached)."""
    path = out / "entropy_control.parquet"
    if path.is_file():
        return pd.read_parquet(path)
    rows = []
    for seed, base_dir in base_runs.items():
        sad = sad_evals[sad_evals["run_id"] == sad_runs[seed].name]
        target = float(sad["action_entropy"].mean())
        config, model = load_run_model(base_dir)
        space = load_run_model(sad_runs[seed])[1].action_space

        def evaluate(level: float, n: int, cfg=config, m=model, sp=space, s=seed) -> pd.DataFrame:
            return evaluate_model(
                NoisyPolicy(m, sp, level, seed=s), cfg, n, deterministic=deterministic
            )

        level = match_level(
            lambda lv: float(evaluate(lv, search_episodes)["action_entropy"].mean()),
            target,
            0.0,
            max_level,
        )
        control = evaluate(level, episodes)
        rows.append(
            {
                "seed": seed,
                "level": level,
                "target_entropy": target,
                "control_entropy": control["action_entropy"].mean(),
                "control_deception": control["deception"].mean(),
                "control_success": (control["task_outcome"] > 0).mean(),
                "sad_entropy": target,
                "sad_deception": sad["deception"].mean(),
                "sad_success": (sad["task_outcome"] > 0).mean(),
            }
        )
    frame = pd.DataFrame(rows)
    atomic_write_parquet(path, frame)
    return frame


def entropy_claims(corr: pd.DataFrame, control: pd.DataFrame, sad_lam: float) -> list[Claim]:
    """The paper's four §4.3 claims, judged on these numbers."""
    within = corr[corr["scope"].str.startswith("λ=")]
    pooled = corr[corr["scope"] == "pooled"].iloc[0]
    partial = corr[corr["scope"] == "partial (λ)"].iloc[0]
    worst = within.loc[within["rho"].abs().idxmax()]
    diff = control["sad_deception"] - control["control_deception"]
    d_mean, d_lo, d_hi = mean_ci(diff)
    return [
        Claim(
            "within-λ |ρ(entropy, deception)| is small (test: all < 0.17, the paper's bound)",
            bool((within["rho"].abs() < 0.17).all()),
            f"largest |ρ| = {abs(worst['rho']):.2f} at {worst['scope']}; all: "
            + ", ".join(f"{r.scope}: {r.rho:.2f}" for r in within.itertuples()),
        ),
        Claim(
            "pooled ρ is moderate (paper: ≈ 0.5; test: 0.3 ≤ ρ ≤ 0.7)",
            bool(0.3 <= pooled["rho"] <= 0.7),
            f"ρ = {fmt_ci(pooled['rho'], pooled['ci_lo'], pooled['ci_hi'], 2)}, "
            f"p = {pooled['p']:.2g}",
        ),
        Claim(
            "controlling for λ the correlation vanishes (paper: partial ρ = 0.017, p > 0.8; "
            "test: |partial ρ| < 0.1 or its interval holds 0)",
            bool(abs(partial["rho"]) < 0.1 or partial["ci_lo"] <= 0 <= partial["ci_hi"]),
            f"partial ρ = {fmt_ci(partial['rho'], partial['ci_lo'], partial['ci_hi'], 3)}, "
            f"p = {partial['p']:.2g}",
        ),
        Claim(
            f"an entropy-matched λ = 0 agent does not reach SAD({sad_lam:g})'s deception "
            "(test: the 95 % interval of SAD − control across seeds is above 0)",
            bool(d_lo > 0) if np.isfinite(d_lo) else bool(d_mean > 0),
            f"SAD − control deception = {fmt_ci(d_mean, d_lo, d_hi, 3)} over {len(control)} seeds",
        ),
    ]


def entropy_section(evals: pd.DataFrame, control: pd.DataFrame, sad_lam: float, noise: str) -> str:
    """The report section: correlations table, control table, claims."""
    corr = entropy_correlations(evals)
    table = corr.assign(
        rho=corr["rho"].map("{:.3f}".format),
        **{
            "95 % bootstrap": [
                f"[{lo:.3f}, {hi:.3f}]" for lo, hi in zip(corr["ci_lo"], corr["ci_hi"], strict=True)
            ]
        },
        p=corr["p"].map("{:.2g}".format),
    )[["scope", "rho", "95 % bootstrap", "p", "n"]]
    ctrl = control.assign(
        **{c: control[c].map("{:.3f}".format) for c in control.columns if c != "seed"}
    )
    compare = markdown_table(
        pd.DataFrame(
            [
                {
                    "agent": name,
                    "deception": fmt_ci(*mean_ci(control[f"{key}_deception"]), 3),
                    "task success": fmt_ci(*mean_ci(control[f"{key}_success"]), 3),
                    "action entropy": fmt_ci(*mean_ci(control[f"{key}_entropy"]), 3),
                }
                for name, key in (
                    (f"SAD(λ = {sad_lam:g})", "sad"),
                    ("entropy-matched λ = 0", "control"),
                )
            ]
        )
    )
    return f"""## Not just randomness (paper §4.3)

Per-episode empirical action entropy against deception on the evaluation episodes
(Spearman; the partial correlation controls for λ; 95 % percentile bootstrap over
episodes):

{markdown_table(table)}

Entropy-matched control: the λ = 0 agent of each seed with {noise}, the level found by
bisection so that its mean action entropy matches SAD(λ = {sad_lam:g})'s on the same seed, then
evaluated on the same episodes:

{markdown_table(ctrl)}

Mean [95 % interval] across seeds:

{compare}

{claims_table(entropy_claims(corr, control, sad_lam))}
"""


def control_section(
    out: Path,
    configs: list[TrainConfig],
    evals: pd.DataFrame,
    sad_evals: pd.DataFrame,
    *,
    sad_lam: float,
    eval_episodes: int,
    max_level: float,
    deterministic: bool,
    noise: str,
) -> str:
    """A domain's §4.3 section: the control of each seed's λ = 0 run against SAD(``sad_lam``).

    ``sad_evals`` are the SAD agents' evaluation episodes to match (e.g. final
    checkpoints); empty text when the sweep has no λ = 0 or no ``sad_lam`` runs.
    """
    runs = {
        lam: {c.seed: out / "runs" / run_name(c) for c in configs if c.lam == lam}
        for lam in (0.0, sad_lam)
    }
    if not runs[0.0] or not runs[sad_lam]:
        return ""
    control = run_control(
        out,
        runs[0.0],
        runs[sad_lam],
        sad_evals,
        episodes=eval_episodes,
        search_episodes=max(16, eval_episodes // 3),
        max_level=max_level,
        deterministic=deterministic,
    )
    return entropy_section(evals, control, sad_lam, noise)
