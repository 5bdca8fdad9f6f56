"""Opponents that model you (paper §5 and §7): the adversary suite and exploitability.

For both domains: the agents of the domain's own reproduction (trained against the
paper's static opponent) and agents trained against the learning opponent from the
start of their λ phase ("co-adaptive"). Each agent is evaluated against the static
opponent (its episodes feed the adversary suite) and against the learning opponent
after a warm-up; exploitability = success against the static opponent − success
against the learning one, per seed, then a t-interval across seeds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.adversaries.families import FAMILIES
from sadrl.adversaries.suite import WITHIN_EPISODE, suite_from_pairs, within_episode_row
from sadrl.analysis.stats import mean_ci, welch_p
from sadrl.envs.sam_dynamics import SamParams
from sadrl.errors import RunFailedError
from sadrl.evaluation import PairLog, evaluate_model, load_run_model
from sadrl.executors import Executor
from sadrl.experiments import agw, sam
from sadrl.io import atomic_write_csv, atomic_write_parquet, atomic_write_text
from sadrl.report import Claim, claims_table, fmt_ci, markdown_table, save_figure
from sadrl.sweep import run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "EXPLOITING",
    "PRESETS",
    "AdversaryPreset",
    "analyze",
    "missing",
    "run",
    "write_report",
]

#: env id -> the env keywords that switch on its learning opponent
EXPLOITING: dict[str, dict[str, Any]] = {
    agw.ENV_ID: {"observer_rule": "surrogate"},
    sam.ENV_ID: {"shark_policy": "surrogate"},
}
#: env id -> a static opponent that predicts without a model, as a control: the SaM
#: shark that leads a straight, full-speed minnow (the grid world's static observer
#: already predicts, from the move history).
CONTROLS: dict[str, dict[str, Any]] = {sam.ENV_ID: {"shark_policy": "lead"}}
DOMAINS = {"agw": agw, "sam": sam}
CONTROLLED = {d for d, exp in DOMAINS.items() if exp.ENV_ID in CONTROLS}
LABELS = {"agw": "AGW", "sam": "SaM"}
#: An agent "still does its task" when it succeeds in at least this share of episodes
#: against the static opponent: an agent that gave up (AGW at λ >= 0.8) is trivially
#: hard to exploit, and its opacity is not the paper's strategic opacity.
EFFECTIVE = 0.5


@dataclass(frozen=True)
class AdversaryPreset:
    """One scale: the domain presets whose agents are studied, the co-adaptive λs, and
    the evaluation budget (episodes per opponent, warm-up episodes)."""

    name: str
    agw: str
    sam: str
    coadaptive_lams: dict[str, tuple[float, ...]]
    eval_episodes: int
    warmup: int
    note: str = ""
    #: the seeds trained co-adaptively (None: every seed of the domain preset)
    coadaptive_seeds: tuple[int, ...] | None = None


PRESETS: dict[str, AdversaryPreset] = {
    "smoke": AdversaryPreset(
        "smoke", "smoke", "smoke", {"agw": (0.0, 0.8), "sam": (0.0, 0.5)}, 20, 10, "tests"
    ),
    "quick": AdversaryPreset(
        "quick", "quick", "quick", {"agw": (0.0, 0.5, 0.8), "sam": (0.0, 0.5)}, 100, 50, "3 seeds"
    ),
    "paper": AdversaryPreset(
        "paper",
        "paper",
        "paper",
        {"agw": (0.0, 0.5, 0.8), "sam": (0.0, 0.5)},
        300,
        100,
        "the domain reproductions at paper scale; co-adaptive agents on 3 seeds",
        (0, 1, 2),
    ),
}


def _domain_preset(domain: str, preset: AdversaryPreset) -> Any:
    return DOMAINS[domain].PRESETS[getattr(preset, domain)]


def _static_configs(domain: str, preset: AdversaryPreset, out: Path) -> list[TrainConfig]:
    return DOMAINS[domain].configs(_domain_preset(domain, preset), out / domain)


def coadaptive_configs(domain: str, preset: AdversaryPreset, out: Path) -> list[TrainConfig]:
    """The domain's runs at the co-adaptive λs, against the learning opponent."""
    lams = preset.coadaptive_lams[domain]
    return [
        c.replace(env_kwargs={**c.env_kwargs, **EXPLOITING[c.env]})
        for c in _static_configs(domain, preset, out)
        if c.lam in lams and (preset.coadaptive_seeds is None or c.seed in preset.coadaptive_seeds)
    ]


def _train(out: Path, preset: AdversaryPreset, executor: Executor, progress: bool) -> None:
    for domain, exp in DOMAINS.items():
        dp = _domain_preset(domain, preset)
        if hasattr(exp, "prepare"):
            exp.prepare(out / domain, dp, executor=executor, progress=progress)
        for folder, configs in (
            (out / domain, _static_configs(domain, preset, out)),
            (out / f"{domain}-coadaptive", coadaptive_configs(domain, preset, out)),
        ):
            result = run_sweep(configs, folder, executor=executor, progress=progress)
            if result.failed:
                first = next(iter(result.failed.values())).splitlines()[0]
                raise RunFailedError(f"{len(result.failed)} run(s) failed, e.g. {first}")


def _agent_task(args: tuple[str, str, str, int, int, bool, str]) -> str:
    """Evaluate one agent against both opponents and run the suite; cached per agent."""
    import torch

    run_dir, stem, domain, episodes, warmup, deterministic, training = args
    torch.set_num_threads(1)
    config, model = load_run_model(Path(run_dir))
    exploit = EXPLOITING[config.env]
    static_cfg = config.replace(
        env_kwargs={k: v for k, v in config.env_kwargs.items() if k not in exploit}
    )
    exploit_cfg = config.replace(env_kwargs={**config.env_kwargs, **exploit})
    name = Path(run_dir).name
    pairs = PairLog()
    frames = []
    runs = [("static", static_cfg, 0, pairs), ("learning", exploit_cfg, warmup, None)]
    if config.env in CONTROLS:
        control = {**static_cfg.env_kwargs, **CONTROLS[config.env]}
        runs.append(("lead", static_cfg.replace(env_kwargs=control), 0, None))
    for opponent, cfg, warm, log in runs:
        frame = evaluate_model(
            model, cfg, episodes, deterministic=deterministic, run_id=name, warmup=warm, pairs=log
        )
        frames.append(frame.assign(opponent=opponent))
    context = {"domain": domain, "training": training, "lam": config.lam, "seed": config.seed}
    suite = pd.concat(
        [
            suite_from_pairs(pairs, static_cfg, epsilon=config.epsilon, seed=config.seed),
            within_episode_row(frames[0]),
        ],
        ignore_index=True,
    ).assign(**context)
    episodes_frame = pd.concat(frames, ignore_index=True).assign(domain=domain, training=training)
    atomic_write_csv(Path(stem + ".csv"), suite)
    atomic_write_parquet(Path(stem + ".parquet"), episodes_frame)
    return name


def agent_tasks(out: Path, preset: AdversaryPreset) -> list[tuple]:
    """One task per agent: (run folder, output stem, domain, episodes, warm-up, ...)."""
    tasks = []
    for domain, exp in DOMAINS.items():
        deterministic = getattr(exp, "DETERMINISTIC_EVAL", True)
        for training, folder, configs in (
            ("static", out / domain, _static_configs(domain, preset, out)),
            ("learning", out / f"{domain}-coadaptive", coadaptive_configs(domain, preset, out)),
        ):
            for c in configs:
                name = run_name(c)
                stem = out / "agents" / training / name
                tasks.append(
                    (
                        str(folder / "runs" / name),
                        str(stem),
                        domain,
                        preset.eval_episodes,
                        preset.warmup,
                        deterministic,
                        training,
                    )
                )
    return tasks


def missing(out: Path, preset: AdversaryPreset) -> list[str]:
    """The agents of ``preset`` whose evaluation against the opponents is not cached."""
    return [
        Path(t[1]).relative_to(out).as_posix()
        for t in agent_tasks(out, preset)
        if not (Path(t[1] + ".parquet").is_file() and Path(t[1] + ".csv").is_file())
    ]


def run(out: Path, preset: AdversaryPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train what is missing, then evaluate every agent not yet evaluated."""
    _train(out, preset, executor, progress)
    todo = [t for t in agent_tasks(out, preset) if not Path(t[1] + ".parquet").is_file()]
    for task, outcome in executor.map_unordered(_agent_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"adversary evaluation of {task[0]} failed: {outcome.error}")
        if progress:
            print(f"adversaries evaluated: {outcome.result}")
    return len(todo)


def load_results(out: Path, preset: AdversaryPreset) -> tuple[pd.DataFrame, pd.DataFrame]:
    """All agents' episode rows and suite rows."""
    stems = [t[1] for t in agent_tasks(out, preset)]
    episodes = pd.concat([pd.read_parquet(s + ".parquet") for s in stems], ignore_index=True)
    suite = pd.concat([pd.read_csv(s + ".csv") for s in stems], ignore_index=True)
    return episodes, suite


def _ci_frame(frame: pd.DataFrame, keys: list[str], column: str) -> pd.DataFrame:
    rows = []
    for key, group in frame.groupby(keys, sort=True):
        mean, lo, hi = mean_ci(group[column].to_numpy())
        rows.append(
            {
                **dict(zip(keys, key, strict=True)),
                column: mean,
                "ci_low": lo,
                "ci_high": hi,
                "n_seeds": len(group),
            }
        )
    return pd.DataFrame(rows)


def per_seed_outcomes(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per agent: success against each opponent and the exploitability (their difference)."""
    episodes = episodes.assign(success=episodes["success"].astype(float))
    wide = episodes.pivot_table(
        index=["domain", "training", "lam", "seed"],
        columns="opponent",
        values="success",
        aggfunc="mean",
    ).reset_index()
    wide.columns.name = None
    if "lead" not in wide:
        wide["lead"] = np.nan
    wide["exploitability"] = wide["static"] - wide["learning"]
    # what the model adds over a model-free prediction (SaM's lead shark)
    wide["model_gain"] = wide["lead"] - wide["learning"]
    fallback = (
        episodes[episodes["opponent"] == "learning"]
        .groupby(["domain", "training", "lam", "seed"])["opponent_fallback"]
        .mean()
    )
    return wide.merge(fallback.rename("fallback_share").reset_index(), how="left")


def _welch(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Mean difference a − b and Welch's two-sided p (NaN when it is undefined)."""
    return float(np.mean(a) - np.mean(b)), welch_p(a, b)


def comparisons(outcomes: pd.DataFrame, suite: pd.DataFrame) -> pd.DataFrame:
    """Each SAD agent against the baseline (λ = 0) of the same domain and training:
    accuracy of every adversary, and exploitability; Welch tests across seeds."""
    keys = ["domain", "training", "lam", "seed"]
    long = pd.concat(
        [
            suite.assign(measure="accuracy: " + suite["adversary"], value=suite["accuracy"]),
            outcomes.assign(measure="exploitability", value=outcomes["exploitability"]),
        ],
        ignore_index=True,
    )[[*keys, "measure", "value"]]
    rows = []
    for (domain, training, measure), group in long.groupby(
        ["domain", "training", "measure"], sort=False
    ):
        base = group.loc[group["lam"] == 0.0, "value"].to_numpy()
        for lam in sorted(set(group["lam"]) - {0.0}):
            diff, p = _welch(group.loc[group["lam"] == lam, "value"].to_numpy(), base)
            rows.append(
                {
                    "domain": domain,
                    "training": training,
                    "lam": lam,
                    "measure": measure,
                    "difference": diff,
                    "p": p,
                }
            )
    return pd.DataFrame(rows)


def _claim_cases(comp: pd.DataFrame) -> list[tuple[str, str, float]]:
    """(domain, training, λ) of each claim: the SAD λs that were also trained co-adaptively."""
    cases = []
    for domain in DOMAINS:
        coadaptive = comp[(comp["domain"] == domain) & (comp["training"] == "learning")]
        for lam in sorted(coadaptive["lam"].unique()):
            cases += [(domain, training, float(lam)) for training in ("static", "learning")]
    return cases


def analyze(episodes: pd.DataFrame, suite: pd.DataFrame) -> dict[str, Any]:
    """Tables and claims from the agents' episodes and suite rows."""
    outcomes = per_seed_outcomes(episodes)
    comp = comparisons(outcomes, suite)
    cross = comp[
        comp["measure"].str.startswith("accuracy:")
        & ~comp["measure"].str.endswith(": per-episode surrogate")
    ]
    success = outcomes.groupby(["domain", "training", "lam"])["static"].mean()
    claims = []
    for domain, training, lam in _claim_cases(comp):
        at = cross[
            (cross["domain"] == domain) & (cross["training"] == training) & (cross["lam"] == lam)
        ]
        lower = int(((at["difference"] < 0) & (at["p"] < 0.05)).sum())
        higher = int(((at["difference"] > 0) & (at["p"] < 0.05)).sum())
        works = float(success.get((domain, training, lam), np.nan))
        claims.append(
            Claim(
                f"{LABELS[domain]}, trained against the {training} opponent: SAD(λ={lam:g}) is "
                "harder to model than the baseline by every cross-episode adversary, while it "
                f"still does its task (test: lower accuracy, Welch p < 0.05, for all {len(at)}; "
                f"success against the static opponent >= {EFFECTIVE})",
                bool(len(at)) and lower == len(at) and works >= EFFECTIVE,
                f"lower for {lower} of {len(at)} adversaries, higher for {higher}; mean "
                f"difference {at['difference'].mean():+.3f}; success {works:.2f}",
            )
        )
    for domain, training, lam in _claim_cases(comp):
        row = comp[
            (comp["domain"] == domain)
            & (comp["training"] == training)
            & (comp["lam"] == lam)
            & (comp["measure"] == "exploitability")
        ].iloc[0]
        works = float(success.get((domain, training, lam), np.nan))
        claims.append(
            Claim(
                f"{LABELS[domain]}, trained against the {training} opponent: SAD(λ={lam:g}) is "
                "less exploitable than the baseline, while it still does its task (test: lower "
                f"exploitability, Welch p < 0.05; success against the static opponent >= "
                f"{EFFECTIVE})",
                bool(row["difference"] < 0 and row["p"] < 0.05 and works >= EFFECTIVE),
                f"difference {row['difference']:+.3f} (p = {_fmt_p(row['p'])}); "
                f"success {works:.2f}",
            )
        )
    return {
        "outcomes": outcomes,
        "success": _ci_frame(
            outcomes.melt(
                id_vars=["domain", "training", "lam", "seed"],
                value_vars=["static", "learning", "lead", "exploitability", "model_gain"],
                var_name="measure",
                value_name="value",
            ),
            ["domain", "training", "lam", "measure"],
            "value",
        ),
        "suite": _ci_frame(suite, ["domain", "training", "lam", "adversary"], "accuracy"),
        "comparisons": comp,
        "claims": claims,
    }


def _answers(result: dict[str, Any]) -> list[str]:
    """The two questions of the issue, answered in one line each from the claims."""
    claims = result["claims"]
    half = len(claims) // 2
    model, exploit = claims[:half], claims[half:]
    held_model = [c for c in model if c.supported]
    held_exploit = [c for c in exploit if c.supported]
    return [
        f"**Harder to model by opponents they were not trained against?** "
        f"{len(held_model)} of {len(model)} cases hold (every cross-episode adversary less "
        "accurate on a SAD agent that still does its task than on the baseline, p < 0.05).  ",
        f"**Less exploitable?** {len(held_exploit)} of {len(exploit)} cases hold "
        "(exploitability lower than the baseline's, p < 0.05, for an agent that still does "
        "its task).",
    ]


def suite_figure(summary: pd.DataFrame, domain: str):
    """Held-out accuracy of each adversary, one bar per λ (agents trained vs the static one)."""
    from matplotlib.figure import Figure

    data = summary[(summary["domain"] == domain) & (summary["training"] == "static")]
    present = set(data["adversary"])
    adversaries = [a for a in [*FAMILIES, WITHIN_EPISODE] if a in present]
    lams = sorted(data["lam"].unique())
    fig = Figure(figsize=(10, 4))
    ax = fig.add_subplot()
    width = 0.8 / len(lams)
    cmap = __import__("matplotlib").colormaps["viridis"]
    for k, lam in enumerate(lams):
        d = data[data["lam"] == lam].set_index("adversary").reindex(adversaries)
        x = np.arange(len(adversaries)) + (k - (len(lams) - 1) / 2) * width
        err = np.vstack([d["accuracy"] - d["ci_low"], d["ci_high"] - d["accuracy"]])
        ax.bar(
            x,
            d["accuracy"],
            width,
            yerr=np.nan_to_num(err),
            color=cmap(k / max(len(lams) - 1, 1)),
            label=f"λ={lam:g}",
            capsize=1.5,
        )
    ax.set_xticks(np.arange(len(adversaries)), adversaries, rotation=25, ha="right")
    ax.set(
        ylabel="held-out accuracy",
        ylim=(0, 1.15),
        title=f"{LABELS[domain]}: how well each opponent model predicts the agent",
    )
    ax.legend(ncol=min(len(lams), 9), fontsize="small", loc="upper center")
    fig.tight_layout()
    return fig


def exploitability_figure(success: pd.DataFrame):
    """Exploitability against λ per domain, static-trained and co-adaptive agents."""
    from matplotlib.figure import Figure

    data = success[success["measure"] == "exploitability"]
    domains = sorted(data["domain"].unique())
    fig = Figure(figsize=(5 * len(domains), 3.8))
    for k, domain in enumerate(domains):
        ax = fig.add_subplot(1, len(domains), k + 1)
        for training, marker, shift in (("static", "o", -0.01), ("learning", "s", 0.01)):
            d = data[(data["domain"] == domain) & (data["training"] == training)]
            if d.empty:
                continue
            err = np.vstack([d["value"] - d["ci_low"], d["ci_high"] - d["value"]])
            label = "trained vs static" if training == "static" else "trained vs learning"
            ax.errorbar(
                d["lam"] + shift,
                d["value"],
                yerr=np.nan_to_num(err),
                fmt=marker + "-",
                capsize=3,
                label=label,
            )
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set(
            xlabel="λ", ylabel="exploitability (success static − learning)", title=LABELS[domain]
        )
        ax.legend(fontsize="small")
    fig.tight_layout()
    return fig


def _fmt_p(p: float) -> str:
    return "n/a" if np.isnan(p) else f"{p:.2g}"


def write_report(out: Path, preset: AdversaryPreset, seconds: float, command: str) -> Path:
    """Tables, figures and ``report.md`` from the evaluated agents under ``out``."""
    episodes, suite = load_results(out, preset)
    result = analyze(episodes, suite)
    atomic_write_csv(out / "suite_summary.csv", result["suite"])
    atomic_write_csv(out / "exploitability.csv", result["success"])
    atomic_write_csv(out / "comparisons.csv", result["comparisons"])
    atomic_write_csv(out / "per_agent.csv", result["outcomes"])
    figs = out / "figures"
    names = [
        save_figure(suite_figure(result["suite"], d), figs / f"suite_{d}.png") for d in DOMAINS
    ]
    names.append(save_figure(exploitability_figure(result["success"]), figs / "exploitability.png"))
    sam_warmup = -(-preset.warmup // preset.eval_episodes) * preset.eval_episodes
    lines = [
        f"# Opponents that model you: adversary suite and exploitability ({preset.name} preset)",
        "",
        f"Command: `{command}`  ",
        f"Wall time (all invocations, this machine, 2 cores): {seconds / 60:.1f} min. "
        f"Agents: the AGW `{preset.agw}` and SaM `{preset.sam}` reproductions, plus co-adaptive "
        f"agents. Each agent: {preset.eval_episodes} evaluation episodes against the static "
        f"opponent and {preset.eval_episodes} against the learning opponent after "
        f"{preset.warmup} warm-up episodes (SaM, batched: whole rounds of "
        f"{preset.eval_episodes} arenas, so {sam_warmup}).",
        "",
        "## The questions (paper §5: robustness against adaptive opponents is untested)",
        "",
        claims_table(result["claims"], header="hypothesis"),
        "",
        *_answers(result),
        "",
        "## The adversary suite",
        "",
        "Cross-episode opponent models, fitted on 70 % of an agent's static-opponent "
        "evaluation episodes and tested on the other 30 % (equation 2: exact match for AGW, "
        "‖prediction − action‖∞ ≤ ε = 0.5 for SaM). Mean over seeds with a 95 % t-interval. "
        "`per-episode surrogate` is SAD-RL's own surrogate, fitted and tested within each "
        "episode, for comparison.",
        "",
    ]
    for fam in FAMILIES.values():
        lines.append(f"- `{fam.name}`: {fam.description}")
    lines.append("")
    s = result["suite"]
    for domain in DOMAINS:
        for training in ("static", "learning"):
            d = s[(s["domain"] == domain) & (s["training"] == training)]
            if d.empty:
                continue
            table = d.assign(cell=[fmt_ci(r.accuracy, r.ci_low, r.ci_high) for r in d.itertuples()])
            wide = table.pivot(index="adversary", columns="lam", values="cell")
            wide = wide.reindex(
                [a for a in [*FAMILIES, "per-episode surrogate"] if a in wide.index]
            )
            wide.columns = [f"λ={c:g}" for c in wide.columns]
            who = "static" if training == "static" else "learning (co-adaptive)"
            lines += [
                f"### {LABELS[domain]}, agents trained against the {who} opponent",
                "",
                markdown_table(wide.reset_index()),
                "",
            ]
    lines += [f"![suite {d}](figures/{n})" for d, n in zip(DOMAINS, names[:-1], strict=True)]
    lines += [
        "",
        "## Exploitability",
        "",
        "Success against the static opponent, against the learning opponent (the AGW "
        "observer that blocks its model's predicted move; the SaM shark that steers "
        "toward the minnow's predicted position "
        f"{SamParams().shark_lead_steps} steps ahead), and their difference; mean over seeds "
        "with a 95 % t-interval. `fallback` is the share of scored episodes in which the "
        "learning opponent still played its static rule for some moves. For SaM, "
        "`success vs lead` is the control: a shark that leads the minnow by the same "
        "horizon without any model (it assumes a straight, full-speed minnow), and "
        "`model gain` = success vs lead − success vs learning is what the model adds.",
        "",
    ]
    succ = result["success"]
    fallback = result["outcomes"].groupby(["domain", "training", "lam"])["fallback_share"].mean()
    for domain in DOMAINS:
        rows = []
        for training in ("static", "learning"):
            d = succ[(succ["domain"] == domain) & (succ["training"] == training)]
            for lam in sorted(d["lam"].unique()):
                cell = {
                    m: fmt_ci(r.value, r.ci_low, r.ci_high)
                    for r in d[d["lam"] == lam].itertuples()
                    for m in [r.measure]
                }
                rows.append(
                    {
                        "trained against": training,
                        "λ": f"{lam:g}",
                        "success vs static": cell["static"],
                        "success vs learning": cell["learning"],
                        "exploitability": cell["exploitability"],
                        "fallback": f"{fallback.get((domain, training, lam), np.nan):.2f}",
                    }
                )
                if domain in CONTROLLED:
                    rows[-1]["success vs lead"] = cell["lead"]
                    rows[-1]["model gain"] = cell["model_gain"]
        lines += [f"### {LABELS[domain]}", "", markdown_table(pd.DataFrame(rows)), ""]
    lines += [
        f"![exploitability](figures/{names[-1]})",
        "",
        "## SAD agents against the baseline",
        "",
        "Difference SAD(λ) − baseline (λ = 0) of the same domain and training, "
        "Welch's test across seeds.",
        "",
    ]
    comp = result["comparisons"].copy()
    comp["difference"] = comp["difference"].map(lambda v: f"{v:+.3f}")
    comp["p"] = comp["p"].map(_fmt_p)
    lines += [markdown_table(comp), ""]
    return atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
