"""The entropy-matched control (paper §4.3): is SAD-RL's deception just noise?

The λ = 0 agent gets noise — a random-action probability for discrete actions,
Gaussian action noise for continuous ones — at the level, found by bisection, at
which its mean action entropy matches the SAD agent's. Its deception and task
success are then measured on the same evaluation episodes as the SAD agent's. For a
Gaussian policy a second control copies the SAD agent's per-dimension policy std into
the baseline (``run_std_control``): the same noise as the SAD agent, exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.analysis.entropy import entropy_correlations
from sadrl.analysis.stats import (
    RATE_DIFFERENCE,
    bounded_mean_ci,
    mean_ci,
    rate_ci,
    untested_reason,
)
from sadrl.errors import CorruptFileError
from sadrl.judging.policies import NoisyPolicy, match_level, policy_std
from sadrl.report import Claim, claims_table, fmt_ci, fmt_p, markdown_table
from sadrl.runtime.evaluation import evaluate_model, load_run_model
from sadrl.runtime.storage import atomic_write_parquet, read_parquet
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "SAD_STD_LAM",
    "STD_CONTROL_FILE",
    "NoisyPolicy",
    "cache_parquet",
    "control_file",
    "control_runs",
    "entropy_claims",
    "entropy_section",
    "match_level",
    "policy_std",
    "read_cached",
    "read_controls",
    "read_std_control",
    "require",
    "run_control",
    "run_controls",
    "run_std_control",
]

#: Where the policy-std-matched control is cached (in the reproduction folder).
STD_CONTROL_FILE = "std_control.parquet"


def require(path: Path) -> Path:
    """``path``, which the finish step of ``sadrl reproduce`` writes; a missing one is a
    one-line :class:`CorruptFileError` that says how to make it (a report only reads)."""
    if not path.is_file():
        raise CorruptFileError(
            f"{path} is missing; finish the reproduction with sadrl reproduce "
            "(same experiment, preset and --out): sadrl report runs no policy"
        )
    return path


def read_cached(path: Path) -> pd.DataFrame:
    """The Parquet table the finish step cached at ``path`` (see :func:`require`)."""
    return read_parquet(require(path))


def cache_parquet(path: Path, compute: Callable[[], pd.DataFrame]) -> Path:
    """Write ``compute()`` to ``path`` unless an earlier finish did (so finish resumes)."""
    if not path.is_file():
        atomic_write_parquet(path, compute())
    return path


def control_file(out: Path, sad_lam: float | None = None) -> Path:
    """Where the entropy-matched control against SAD(``sad_lam``) is cached:
    ``entropy_control_lam<λ>.parquet``, or ``entropy_control.parquet`` for None."""
    name = "entropy_control" + ("" if sad_lam is None else f"_lam{sad_lam:g}")
    return out / f"{name}.parquet"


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
    sad_lam: float | None = None,
) -> pd.DataFrame:
    """Per seed: match the λ = 0 agent's entropy to the SAD agent's and evaluate it
    (cached in :func:`control_file`)."""
    path = control_file(out, sad_lam)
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


def run_std_control(
    out: Path,
    base_runs: dict[int, Path],
    sad_runs: dict[int, Path],
    sad_evals: pd.DataFrame,
    *,
    episodes: int,
) -> pd.DataFrame:
    """Per seed: the λ = 0 agent with the SAD agent's policy std (its log_std copied in),
    evaluated with sampled actions on the same episodes (cached in :data:`STD_CONTROL_FILE`).

    The entropy-matched control adds noise until the *binned empirical* entropy matches,
    which needs far less noise than the SAD agent's policy has; this control gives the
    baseline exactly the SAD agent's per-dimension Gaussian noise, so what SAD-RL adds
    beyond noise is SAD − this control.
    """
    import torch

    path = out / STD_CONTROL_FILE
    if path.is_file():
        return pd.read_parquet(path)
    rows = []
    for seed, base_dir in base_runs.items():
        config, model = load_run_model(base_dir)
        _, sad_model = load_run_model(sad_runs[seed])
        base_std, sad_std = policy_std(model), policy_std(sad_model)
        with torch.no_grad():
            model.policy.log_std.copy_(sad_model.policy.log_std)
        control = evaluate_model(model, config, episodes, deterministic=False)
        sad = sad_evals[sad_evals["run_id"] == sad_runs[seed].name]
        row: dict[str, Any] = {"seed": seed}
        for k in range(len(sad_std)):
            row[f"base_std_{k}"], row[f"sad_std_{k}"] = base_std[k], sad_std[k]
        row |= {
            "control_deception": control["deception"].mean(),
            "control_success": (control["task_outcome"] > 0).mean(),
            "control_entropy": control["action_entropy"].mean(),
            "sad_deception": sad["deception"].mean(),
            "sad_success": (sad["task_outcome"] > 0).mean(),
            "sad_entropy": sad["action_entropy"].mean(),
        }
        rows.append(row)
    frame = pd.DataFrame(rows)
    atomic_write_parquet(path, frame)
    return frame


#: The paper's bound on within-λ |ρ(entropy, deception)| (§4.3), used as the margin of
#: the equivalence test of "small".
WITHIN_BOUND = 0.17
#: The margin of the equivalence test of "the correlation vanishes, controlling for λ".
VANISH_MARGIN = 0.1


def _control_claim(control: pd.DataFrame, sad_lam: float, what: str, episodes: int) -> Claim:
    diff = control["sad_deception"] - control["control_deception"]
    untested = untested_reason(diff)
    d_mean, d_lo, d_hi = bounded_mean_ci(diff, *RATE_DIFFERENCE, n=episodes)
    return Claim(
        f"{what} λ = 0 agent does not reach SAD({sad_lam:g})'s deception (test: the 95 % "
        "paired interval of SAD − control across seeds, on the logit scale of [−1, 1], is "
        "above 0; unit: seed)",
        bool(d_lo > 0) if np.isfinite(d_lo) else False,
        f"SAD − control deception = {fmt_ci(d_mean, d_lo, d_hi, 3)} over {len(control)} seeds",
        untested=untested,
    )


def _first_reason(rows: pd.DataFrame) -> str:
    """The first ``untested`` reason among correlation rows, ``""`` when all were tested."""
    reasons = [r for r in rows.get("untested", pd.Series(dtype=str)).fillna("") if r]
    return reasons[0] if reasons else ""


def entropy_claims(
    corr: pd.DataFrame,
    controls: dict[float, pd.DataFrame],
    std_control: pd.DataFrame | None = None,
    *,
    episodes: int,
) -> list[Claim]:
    """The paper's four §4.3 claims, judged on these numbers (each names its test)."""
    within = corr[corr["scope"].str.startswith("λ=")]
    pooled = corr[corr["scope"] == "pooled"].iloc[0]
    partial = corr[corr["scope"] == "partial (λ)"].iloc[0]
    strat = corr[corr["scope"] == "stratified"].iloc[0]
    equivalent = within["p_tost_within"] < 0.05
    claims = [
        Claim(
            f"within-λ |ρ(entropy, deception)| is small (paper: < {WITHIN_BOUND}; test: per λ, "
            f"the mean within-model ρ is equivalent to 0 within ±{WITHIN_BOUND}, TOST across "
            "seeds p < 0.05; unit: seed, models = run × checkpoint)",
            bool(len(within)) and bool(equivalent.all()),
            "; ".join(
                f"{r.scope}: {fmt_ci(r.rho, r.ci_lo, r.ci_hi, 2)}, TOST p = "
                f"{fmt_p(r.p_tost_within, getattr(r, 'untested', ''))}"
                for r in within.itertuples()
            ),
            untested=_first_reason(within) if len(within) else "no λ",
        ),
        Claim(
            "pooled ρ is moderate (paper: ≈ 0.5; descriptive: 0.3 ≤ pooled ρ ≤ 0.7 over all "
            "episodes, which mixes models, so no test)",
            bool(0.3 <= pooled["rho"] <= 0.7),
            f"ρ = {fmt_ci(pooled['rho'], pooled['ci_lo'], pooled['ci_hi'], 2)} "
            f"(episode bootstrap, {int(pooled['n'])} episodes of {int(pooled['n_models'])} "
            "models)",
        ),
        Claim(
            "controlling for λ the correlation vanishes (paper: partial ρ = 0.017, p > 0.8; "
            f"test: the stratified within-model ρ is equivalent to 0 within ±{VANISH_MARGIN}, "
            "TOST across seeds p < 0.05; unit: seed)",
            bool(strat["p_tost"] < 0.05),
            f"stratified ρ = {fmt_ci(strat['rho'], strat['ci_lo'], strat['ci_hi'], 3)} "
            f"(t across {int(strat['n_seeds'])} seeds), TOST p = "
            f"{fmt_p(strat['p_tost'], strat.get('untested', ''))}, p(≠ 0) = "
            f"{fmt_p(strat['p'], strat.get('untested', ''))}; beside it the partial ρ on λ "
            f"over episodes = {fmt_ci(partial['rho'], partial['ci_lo'], partial['ci_hi'], 3)} "
            f"(seed bootstrap), p = {partial['p']:.2g} (episodes as if independent)",
            untested=strat.get("untested", "") or "",
        ),
    ]
    for sad_lam, control in controls.items():
        claims.append(_control_claim(control, sad_lam, "an entropy-matched", episodes))
    if std_control is not None and len(std_control):
        claims.append(_control_claim(std_control, SAD_STD_LAM, "a policy-std-matched", episodes))
    return claims


#: The SAD agent whose policy std the std-matched control copies (SaM).
SAD_STD_LAM = 0.5


def _reasons(corr: pd.DataFrame) -> list[str]:
    """Each row's ``untested`` reason (``""`` where tested, or for tables without one)."""
    if "untested" not in corr.columns:
        return [""] * len(corr)
    return [str(r) if isinstance(r, str) else "" for r in corr["untested"]]


def _corr_table(corr: pd.DataFrame) -> str:
    table = corr.assign(
        rho=corr["rho"].map("{:.3f}".format),
        **{
            "95 % interval": [
                why or f"[{lo:.3f}, {hi:.3f}]"
                for lo, hi, why in zip(corr["ci_lo"], corr["ci_hi"], _reasons(corr), strict=True)
            ],
            "seed bootstrap": [
                f"[{lo:.3f}, {hi:.3f}]"
                for lo, hi in zip(corr["boot_lo"], corr["boot_hi"], strict=True)
            ],
        },
        p=[fmt_p(p, why) for p, why in zip(corr["p"], _reasons(corr), strict=True)],
        p_tost=[
            "" if np.isnan(v) and not why else fmt_p(v, why)
            for v, why in zip(corr["p_tost"], _reasons(corr), strict=True)
        ],
    )
    cols = ["scope", "statistic", "role", "rho", "95 % interval", "ci_method", "seed bootstrap"]
    cols += ["p", "p_tost", "n", "n_models", "n_seeds"]
    return markdown_table(table[cols])


def _compare(control: pd.DataFrame, sad_lam: float, label: str, episodes: int) -> str:
    return markdown_table(
        pd.DataFrame(
            [
                {
                    "agent": name,
                    "deception": fmt_ci(*rate_ci(control[f"{key}_deception"], episodes), 3),
                    "task success": fmt_ci(*rate_ci(control[f"{key}_success"], episodes), 3),
                    "action entropy": fmt_ci(*mean_ci(control[f"{key}_entropy"]), 3),
                }
                for name, key in ((f"SAD(λ = {sad_lam:g})", "sad"), (label, "control"))
            ]
        )
    )


def entropy_section(
    evals: pd.DataFrame,
    controls: dict[float, pd.DataFrame],
    noise: str,
    *,
    episodes: int,
    choice: str = "",
    std_control: pd.DataFrame | None = None,
) -> str:
    """The report section: correlations table, control tables, claims."""
    corr = entropy_correlations(evals, margin=VANISH_MARGIN)
    # only its TOST p at the paper's bound is used: no bootstrap needed
    within = entropy_correlations(evals, margin=WITHIN_BOUND, n_boot=2)
    corr["p_tost_within"] = within["p_tost"]
    parts = [
        "## Not just randomness (paper §4.3)",
        "",
        "Per-episode empirical action entropy against deception on the evaluation episodes. "
        "The unit of replication is the seed (all λ of one seed share evaluation episodes); "
        "a model is one run at one checkpoint. Primary: the Spearman ρ within each model's "
        "own episodes, averaged over the models of a λ (per λ) and then over λ "
        "(stratified: controlling for λ without assuming λ acts linearly), each with a "
        "Student-t interval across seeds, a t test against 0 (`p`) and a TOST equivalence "
        f"test (`p_tost`, margin ±{VANISH_MARGIN}). Beside them a percentile bootstrap that "
        "resamples seeds (narrower than nominal with five seeds). The pooled ρ over all "
        "episodes and the partial ρ on λ are kept as the paper's numbers: both count "
        "differences between models as within-λ correlation.",
        "",
        _corr_table(corr),
        "",
    ]
    for sad_lam, control in controls.items():
        ctrl = control.assign(
            **{c: control[c].map("{:.3f}".format) for c in control.columns if c != "seed"}
        )
        parts += [
            f"Entropy-matched control for SAD(λ = {sad_lam:g}): the λ = 0 agent of each seed "
            f"with {noise}, the level found by bisection so that its mean action entropy "
            f"matches SAD(λ = {sad_lam:g})'s on the same seed, then evaluated on the same "
            "episodes:",
            "",
            markdown_table(ctrl),
            "",
            "Mean [95 % interval] across seeds (success and deception: logit-scale interval "
            "of per-seed values in [0, 1]):",
            "",
            _compare(control, sad_lam, "entropy-matched λ = 0", episodes),
            "",
        ]
    if choice:
        parts += [choice, ""]
    if std_control is not None and len(std_control):
        ctrl = std_control.assign(
            **{c: std_control[c].map("{:.3f}".format) for c in std_control.columns if c != "seed"}
        )
        parts += [
            f"Policy-std-matched control for SAD(λ = {SAD_STD_LAM:g}): the λ = 0 agent of each "
            f"seed with its Gaussian log-std replaced by SAD(λ = {SAD_STD_LAM:g})'s (final "
            "models; `base_std_k`, `sad_std_k`: each policy's std of action dimension k), "
            "sampled actions on the same episodes:",
            "",
            markdown_table(ctrl),
            "",
            _compare(std_control, SAD_STD_LAM, "std-matched λ = 0", episodes),
            "",
        ]
    parts.append(claims_table(entropy_claims(corr, controls, std_control, episodes=episodes)))
    return "\n".join(parts) + "\n"


def control_runs(configs: list[TrainConfig], out: Path, lam: float) -> dict[int, Path]:
    """Seed -> run folder of the sweep's runs at ``lam``."""
    return {c.seed: out / "runs" / run_name(c) for c in configs if c.lam == lam}


def _control_pairs(
    configs: list[TrainConfig], out: Path, sad_lams: list[float]
) -> list[tuple[float, dict[int, Path], dict[int, Path]]]:
    """(SAD λ, λ = 0 runs, SAD runs) of each control ``sad_lams`` asks for and the sweep
    has (λ = 0 itself, and λs the sweep lacks, are left out)."""
    base = control_runs(configs, out, 0.0)
    pairs = []
    for lam in sad_lams:
        sad = control_runs(configs, out, lam)
        if base and sad and lam != 0.0:
            pairs.append((lam, base, sad))
    return pairs


def run_controls(
    out: Path,
    configs: list[TrainConfig],
    sad_evals: pd.DataFrame,
    sad_lams: list[float],
    *,
    eval_episodes: int,
    max_level: float,
    deterministic: bool,
) -> dict[float, pd.DataFrame]:
    """The entropy-matched control of each seed's λ = 0 run against each SAD(λ) of
    ``sad_lams`` (cached); λs the sweep lacks are left out."""
    return {
        lam: run_control(
            out,
            base,
            sad,
            sad_evals,
            episodes=eval_episodes,
            search_episodes=max(16, eval_episodes // 3),
            max_level=max_level,
            deterministic=deterministic,
            sad_lam=lam,
        )
        for lam, base, sad in _control_pairs(configs, out, sad_lams)
    }


def read_controls(
    out: Path, configs: list[TrainConfig], sad_lams: list[float]
) -> dict[float, pd.DataFrame]:
    """The controls :func:`run_controls` cached for the same ``sad_lams``, read only."""
    return {
        lam: read_cached(control_file(out, lam))
        for lam, _, _ in _control_pairs(configs, out, sad_lams)
    }


def read_std_control(out: Path, configs: list[TrainConfig]) -> pd.DataFrame | None:
    """The cached policy-std-matched control, or None where the sweep has no λ = 0 or no
    SAD(:data:`SAD_STD_LAM`) runs (so none was run)."""
    if not (control_runs(configs, out, 0.0) and control_runs(configs, out, SAD_STD_LAM)):
        return None
    return read_cached(out / STD_CONTROL_FILE)
