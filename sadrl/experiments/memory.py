"""Deception that holds against opponents who watch many episodes (``reproduce beyond``).

SAD-RL's per-episode surrogate is fooled by agents that many-episode models still
predict. This study trains against a surrogate with memory (fitted on the previous K
episodes too) and with adaptive λ (a Lagrange multiplier that holds the running
accuracy at a target), and judges every agent with the adversary suite of
:mod:`sadrl.experiments.opponents`: success against the paper's opponent, the
accuracy of every cross-episode opponent family (goal-blind in the grid world), the
goal-recognition curve (grid world), exploitability at an opponent strength with power
and the model gain (Sharks and Minnows). A noise-matched copy of the baseline (its
action entropy matched to the agent's in the grid world, the agent's policy std copied
in for Sharks and Minnows) is judged by the same opponents, so that noise alone cannot
pass the goal.

Grid world: the collapse study's ``additive`` variant (the only one whose λ >= 0.8
agents keep reaching the goal) on the fast DQN path. Sharks and Minnows: each seed's
curriculum base, continued as in the SaM reproduction (whose base and runs are reused
when that reproduction is copied into ``OUT/sam``).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from gymnasium import spaces

from sadrl.analysis.stats import mean_ci, paired_difference, rate_ci
from sadrl.analysis.suite import WITHIN_EPISODE
from sadrl.errors import RunFailedError
from sadrl.experiments import collapse, opponents, sam
from sadrl.experiments.base import Experiment
from sadrl.judging.policies import NoisyPolicy, match_level
from sadrl.judging.suite import judge_evaluation
from sadrl.report import fmt_ci, markdown_table, save_figure
from sadrl.runtime.evaluation import evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import (
    atomic_write_csv,
    atomic_write_json,
    atomic_write_parquet,
    atomic_write_text,
    read_json,
)
from sadrl.runtime.sweep import run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "AGW_VARIANT",
    "PRESETS",
    "BeyondPreset",
    "Kind",
    "analyze",
    "configs",
    "goal_table",
    "kinds",
    "missing",
    "run",
    "strongest",
    "write_report",
]

#: The grid-world set-up: the collapse study's variant whose λ >= 0.8 agents still reach
#: the goal in at least half the episodes (the only one; ``results/collapse``).
AGW_VARIANT = "additive"
DOMAINS = ("agw", "sam")
LABELS = opponents.LABELS
#: The goal, per domain: keep at least this share of the baseline's task success ...
KEEP_SUCCESS = 0.9
#: ... while cutting the strongest unseen opponent's accuracy by at least this much.
MIN_CUT = 0.15
#: The view and policy the opponents of the goal are judged on (AGW: goal-blind).
GOAL_SUITE = opponents.CLAIM_SUITES
#: The exploitability of the goal (AGW: at the strength with power).
GOAL_EXPLOIT = opponents.CLAIM_EXPLOIT
BASELINE = "baseline"


@dataclass(frozen=True)
class Kind:
    """One kind of agent: its λ (the start value when adaptive), memory and target."""

    name: str
    lam: float
    memory: int = 0
    target: float | None = None

    @property
    def adaptive(self) -> bool:
        """True when λ is adapted to hold the accuracy at ``target``."""
        return self.target is not None


@dataclass(frozen=True)
class BeyondPreset:
    """One scale of the study: per domain the seeds, fixed λs, memory K and adaptive
    targets; the training budgets (AGW episodes, the SaM preset whose curriculum and
    continuation are used); the judging budget and the opponent strengths."""

    name: str
    agw_seeds: tuple[int, ...]
    agw_episodes: int
    agw_lams: tuple[float, ...]
    agw_memory: int
    agw_targets: tuple[float, ...]
    sam_preset: str
    sam_seeds: tuple[int, ...]
    sam_lam: float
    sam_memory: int
    sam_targets: tuple[float, ...]
    eval_episodes: int
    warmup: int
    search_episodes: int
    note: str = ""
    memory_pairs: int = 2000
    lam_lr: float = 0.01
    agw_lam_max: float = 1.0
    sam_lam_max: float = 0.75
    #: opponent strengths: AGW (placement probability, obstacles), SaM (shark speed,);
    #: the paper preset's are those calibrated by ``reproduce adversaries --preset paper``
    strong: tuple[tuple[str, tuple[float, ...]], ...] = (("agw", (1.0, 1)), ("sam", (0.8,)))
    horizons: tuple[int, ...] = opponents.HORIZONS

    def seeds(self, domain: str) -> tuple[int, ...]:
        """The seeds of ``domain``."""
        return self.agw_seeds if domain == "agw" else self.sam_seeds

    def strength(self, domain: str) -> tuple[float, ...]:
        """The opponent strength of ``domain``."""
        return dict(self.strong)[domain]


PRESETS: dict[str, BeyondPreset] = {
    "smoke": BeyondPreset(
        "smoke",
        (0, 1),
        40,  # the agw-variants and sam smoke presets' runs are reused as they are
        (0.8,),
        5,
        (0.5,),
        "smoke",
        (0, 1),
        0.5,
        2,
        (0.55,),
        12,
        6,
        6,
        "what the test suite runs",
        memory_pairs=200,
        lam_lr=0.05,
        strong=(("agw", (1.0, 1)), ("sam", (0.8,))),
        horizons=(10,),
    ),
    "quick": BeyondPreset(
        "quick",
        (0, 1, 2),
        1500,
        (0.5, 1.0),
        100,
        (0.6, 0.5),
        "quick",
        (0, 1, 2),
        0.5,
        20,
        (0.55,),
        100,
        50,
        60,
        "3 seeds per domain, half the grid-world budget",
    ),
    "paper": BeyondPreset(
        "paper",
        (0, 1, 2, 3, 4),
        3000,
        (0.5, 1.0),
        100,
        (0.6, 0.5),
        "paper",
        (0, 1, 2),
        0.5,
        20,
        (0.55,),
        300,
        100,
        100,
        "the domain reproductions' budgets; 5 grid-world seeds, 3 SaM seeds",
    ),
}


def kinds(preset: BeyondPreset, domain: str) -> tuple[Kind, ...]:
    """The agent kinds of ``domain``: the baseline, each fixed λ with memory 0 and K, and
    adaptive λ (from 0, with memory K) at each target."""
    lams = preset.agw_lams if domain == "agw" else (preset.sam_lam,)
    k = preset.agw_memory if domain == "agw" else preset.sam_memory
    targets = preset.agw_targets if domain == "agw" else preset.sam_targets
    out = [Kind(BASELINE, 0.0)]
    for lam in lams:
        out += [Kind(f"λ={lam:g}", lam), Kind(f"λ={lam:g}, memory {k}", lam, k)]
    out += [Kind(f"adaptive a={a:g}, memory {k}", 0.0, k, a) for a in targets]
    return tuple(out)


def _sam_preset(preset: BeyondPreset) -> sam.SamPreset:
    return dataclasses.replace(sam.PRESETS[preset.sam_preset], seeds=preset.sam_seeds)


def _base(domain: str, lam: float, seed: int, preset: BeyondPreset, out: Path) -> TrainConfig:
    """The domain's committed run at (λ, seed): the AGW variant, or the SaM continuation."""
    if domain == "agw":
        variant = next(v for v in collapse.VARIANTS if v.name == AGW_VARIANT)
        return collapse.variant_config(variant, lam, seed, preset.agw_episodes)
    sp = _sam_preset(preset)
    return next(
        c.replace(lam=lam)
        for c in sam.configs(dataclasses.replace(sp, lams=(0.0,), seeds=(seed,)), out / "sam")
    )


def config(domain: str, kind: Kind, seed: int, preset: BeyondPreset, out: Path) -> TrainConfig:
    """The training run of one agent (a memory-0 fixed-λ kind is the domain's own run)."""
    c = _base(domain, kind.lam, seed, preset, out)
    if kind.memory:
        c = c.replace(memory=kind.memory, memory_pairs=preset.memory_pairs)
    if kind.adaptive:
        lam_max = preset.agw_lam_max if domain == "agw" else preset.sam_lam_max
        c = c.replace(target_accuracy=kind.target, lam_lr=preset.lam_lr, lam_max=lam_max)
    return c


def configs(preset: BeyondPreset, out: Path) -> list[TrainConfig]:
    """Every training run of the study, both domains."""
    return [c for _, _, _, c in _agents(preset, out)]


def _agents(preset: BeyondPreset, out: Path) -> list[tuple[str, Kind, int, TrainConfig]]:
    return [
        (domain, kind, seed, config(domain, kind, seed, preset, out))
        for domain in DOMAINS
        for kind in kinds(preset, domain)
        for seed in preset.seeds(domain)
    ]


def _folder(out: Path, domain: str, c: TrainConfig) -> Path:
    """Where a run lives: a domain's own runs (memory 0, fixed λ) in the folder of the
    reproduction they belong to — ``OUT/agw-variants/additive`` and ``OUT/sam`` — so that
    a copied reproduction is reused; every other run in ``OUT``."""
    if c.memory or c.target_accuracy is not None:
        return out
    return out / "agw-variants" / AGW_VARIANT if domain == "agw" else out / "sam"


def _run_dir(out: Path, domain: str, c: TrainConfig) -> Path:
    return _folder(out, domain, c) / "runs" / run_name(c)


def _train(out: Path, preset: BeyondPreset, executor: Executor, progress: bool) -> None:
    sam.prepare(out / "sam", _sam_preset(preset), executor=executor, progress=progress)
    groups: dict[Path, list[TrainConfig]] = {}
    for domain, _, _, c in _agents(preset, out):
        groups.setdefault(_folder(out, domain, c), []).append(c)
    for folder, cfgs in groups.items():
        run_sweep(cfgs, folder, executor=executor, progress=progress).check()


def _stem(out: Path, c: TrainConfig) -> Path:
    return out / "agents" / run_name(c)


def agent_tasks(out: Path, preset: BeyondPreset) -> list[opponents.AgentTask]:
    """One adversary-suite evaluation per agent (``training`` names its kind)."""
    return [
        opponents.AgentTask(
            str(_run_dir(out, domain, c)),
            str(_stem(out, c)),
            domain,
            kind.name,
            preset.eval_episodes,
            preset.warmup,
            preset.strength(domain),
            preset.horizons,
        )
        for domain, kind, _, c in _agents(preset, out)
    ]


@dataclass(frozen=True)
class ControlTask:
    """The baseline of one seed with noise matched to one SAD agent, judged by the suite."""

    base_run: str
    sad_run: str
    sad_stem: str
    stem: str
    domain: str
    kind: str
    episodes: int
    search_episodes: int


def control_label(kind: str) -> str:
    """The ``training`` label of the noise-matched baseline of ``kind``."""
    return f"noise ≈ {kind}"


def control_task(task: ControlTask) -> str:
    """Match the baseline's noise to the SAD agent's (AGW: random-action probability
    bisected to the agent's mean action entropy on its static-opponent episodes; SaM:
    the agent's log-std copied in), play the static opponent with the pairs recorded
    and run the suite; written next to the agents' files."""
    config, model = load_run_model(Path(task.base_run))
    static = opponents.without(config, opponents.EXPLOITING[config.env])
    info: dict[str, Any] = {"kind": task.kind, "seed": config.seed}
    if isinstance(model.action_space, spaces.Discrete):  # the judge's two noise kinds
        sad = pd.read_parquet(task.sad_stem + ".parquet")
        sad = sad[sad["opponent"] == "static"]
        target = float(sad["action_entropy"].mean())

        def entropy_at(level: float) -> float:
            policy = NoisyPolicy(model, model.action_space, level, seed=config.seed)
            frame = evaluate_model(policy, static, task.search_episodes, deterministic=True)
            return float(frame["action_entropy"].mean())

        level = match_level(entropy_at, target, 0.0, 1.0)
        policy: Any = NoisyPolicy(model, model.action_space, level, seed=config.seed)
        deterministic, label = True, "greedy"
        info |= {"noise": "random-action probability", "level": level, "target": target}
    else:
        import torch

        _, sad_model = load_run_model(Path(task.sad_run))
        with torch.no_grad():
            model.policy.log_std.copy_(sad_model.policy.log_std)
        policy, deterministic, label = model, False, "sampled"
        info |= {"noise": "the agent's policy std", "level": float("nan"), "target": float("nan")}
    judged = judge_evaluation(
        policy,
        static,
        task.episodes,
        deterministic=deterministic,
        run_id=Path(task.stem).name,
        recognise=False,
        policy=label,
    )
    frame = judged.episodes
    info["entropy"] = float(frame["action_entropy"].mean())
    context = {"domain": task.domain, "training": control_label(task.kind), "lam": 0.0}
    context["seed"] = config.seed
    atomic_write_csv(Path(task.stem + ".csv"), judged.suite.assign(**context))
    frame = frame.assign(opponent="static", policy=label, domain=task.domain)
    atomic_write_parquet(Path(task.stem + ".parquet"), frame.assign(training=context["training"]))
    atomic_write_json(Path(task.stem + ".json"), info)
    return Path(task.stem).name


def control_tasks(out: Path, preset: BeyondPreset) -> list[ControlTask]:
    """One noise-matched baseline per SAD agent (every kind but the baseline, every seed)."""
    base = {
        (domain, seed): c for domain, kind, seed, c in _agents(preset, out) if kind.name == BASELINE
    }
    tasks = []
    for domain, kind, seed, c in _agents(preset, out):
        if kind.name == BASELINE:
            continue
        b = base[(domain, seed)]
        tasks.append(
            ControlTask(
                str(_run_dir(out, domain, b)),
                str(_run_dir(out, domain, c)),
                str(_stem(out, c)),
                str(out / "controls" / run_name(c)),
                domain,
                kind.name,
                preset.eval_episodes,
                preset.search_episodes,
            )
        )
    return tasks


def _agent_done(task: opponents.AgentTask) -> bool:
    return opponents._done(task.domain, task.stem)


def _control_done(task: ControlTask) -> bool:
    return all(Path(task.stem + ext).is_file() for ext in (".csv", ".parquet", ".json"))


def missing(out: Path, preset: BeyondPreset) -> list[str]:
    """The agent and control evaluations of ``preset`` that ``out`` lacks."""
    agents = [t.stem for t in agent_tasks(out, preset) if not _agent_done(t)]
    controls = [t.stem for t in control_tasks(out, preset) if not _control_done(t)]
    return [Path(s).relative_to(out).as_posix() for s in agents + controls]


def run(out: Path, preset: BeyondPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train what is missing, judge every agent, then every noise-matched baseline (a
    control needs its agent's evaluation)."""
    _train(out, preset, executor, progress)
    agents = [t for t in agent_tasks(out, preset) if not _agent_done(t)]
    _judge(executor, opponents.agent_task, agents, "agent", progress)
    controls = [t for t in control_tasks(out, preset) if not _control_done(t)]
    _judge(executor, control_task, controls, "control", progress)
    return len(agents) + len(controls)


def _judge(executor: Executor, fn: Any, tasks: list[Any], what: str, progress: bool) -> None:
    for task, outcome in executor.map_unordered(fn, tasks):
        if not outcome.ok:
            name = Path(task.stem).name
            raise RunFailedError(f"{what} evaluation {name} failed: {outcome.error}")
        if progress:
            print(f"{what} judged: {outcome.result}")


# --------------------------------------------------------------------------- analysis


def load(out: Path, preset: BeyondPreset) -> dict[str, pd.DataFrame]:
    """Every agent's and control's episodes and suite rows, the controls' noise levels,
    the goal curves and the adaptive runs' training episodes."""
    stems = [t.stem for t in agent_tasks(out, preset)]
    controls = [t.stem for t in control_tasks(out, preset)]
    episodes = pd.concat(
        [pd.read_parquet(s + ".parquet") for s in stems + controls], ignore_index=True
    )
    suite = pd.concat([pd.read_csv(s + ".csv") for s in stems + controls], ignore_index=True)
    goals = [pd.read_csv(s + ".goal.csv") for s in stems if Path(s + ".goal.csv").is_file()]
    train = []
    for domain, kind, seed, c in _agents(preset, out):
        frame = pd.read_parquet(_run_dir(out, domain, c) / "episodes.parquet")
        cols = ["episode", "success", "surrogate_accuracy", "lam_used"]
        frame = frame[[k for k in cols if k in frame]]
        if not kind.adaptive and ("lam_used" not in frame or frame["lam_used"].isna().all()):
            frame = frame.assign(lam_used=c.lam)  # runs recorded before λ in use was logged
        train.append(frame.assign(domain=domain, training=kind.name, seed=seed))
    return {
        "episodes": episodes,
        "suite": suite,
        "curves": pd.concat(goals, ignore_index=True) if goals else pd.DataFrame(),
        "noise": pd.DataFrame([read_json(Path(s + ".json")) for s in controls]),
        "train": pd.concat(train, ignore_index=True),
    }


def strongest(suite: pd.DataFrame) -> pd.DataFrame:
    """Per domain, agent kind and seed: the most accurate cross-episode opponent family on
    the domain's goal view and policy (AGW goal-blind, greedy; SaM full, sampled) — the
    opponent an observer would keep — and its accuracy."""
    rows = []
    for domain, (view, policy) in GOAL_SUITE.items():
        part = suite[
            (suite["domain"] == domain)
            & (suite["view"] == view)
            & (suite["policy"] == policy)
            & (suite["adversary"] != WITHIN_EPISODE)
        ]
        for (training, seed), g in part.groupby(["training", "seed"], sort=False):
            best = g.loc[g["accuracy"].idxmax()]
            rows.append(
                {
                    "domain": domain,
                    "training": training,
                    "seed": int(seed),
                    "accuracy": float(best["accuracy"]),
                    "family": best["adversary"],
                    "test_episodes": int(best.get("test_episodes", 0) or 0),
                }
            )
    columns = ["domain", "training", "seed", "accuracy", "family", "test_episodes"]
    return pd.DataFrame(rows, columns=columns)


def _by_seed(frame: pd.DataFrame, domain: str, training: str, column: str) -> pd.Series:
    part = frame[(frame["domain"] == domain) & (frame["training"] == training)]
    return part.set_index("seed")[column].astype(float).sort_index()


@dataclass(frozen=True)
class Criterion:
    """One test of the goal for one agent kind: the estimate, its 95 % paired interval
    over seeds, the bound it must clear, and whether it does."""

    estimate: float
    lo: float
    hi: float
    passed: bool


def _criteria(
    outcomes: pd.DataFrame, best: pd.DataFrame, domain: str, training: str
) -> dict[str, Criterion]:
    """The four tests of the goal for one kind against the baseline, paired by seed."""
    succ = {t: _by_seed(outcomes, domain, t, "static") for t in (training, BASELINE)}
    keep = paired_difference(succ[training], KEEP_SUCCESS * succ[BASELINE])
    acc = {
        t: _by_seed(best, domain, t, "accuracy")
        for t in (training, BASELINE, control_label(training))
    }
    cut = paired_difference(acc[BASELINE], acc[training])
    noise = paired_difference(acc[control_label(training)], acc[training])
    measure = GOAL_EXPLOIT[domain]
    exploit = paired_difference(
        _by_seed(outcomes, domain, training, measure), _by_seed(outcomes, domain, BASELINE, measure)
    )

    def crit(d: dict[str, float], passed: bool) -> Criterion:
        return Criterion(d["difference"], d["lo"], d["hi"], bool(passed))

    return {
        # success − 0.9 × baseline success, interval above 0: keeps >= 90 %
        "keeps task": crit(keep, keep["lo"] > 0),
        # baseline − agent accuracy of the strongest opponent, interval above 0.15
        "cut": crit(cut, cut["lo"] >= MIN_CUT),
        # noise-matched control − agent accuracy, interval above 0: more than noise does
        "beyond noise": crit(noise, noise["lo"] > 0),
        # agent − baseline exploitability, interval below 0
        "less exploitable": crit(exploit, exploit["hi"] < 0),
    }


def goal_table(outcomes: pd.DataFrame, best: pd.DataFrame) -> pd.DataFrame:
    """Per domain and SAD agent kind: each test of the goal and whether all pass."""
    rows = []
    for domain in DOMAINS:
        trained = outcomes[outcomes["domain"] == domain]["training"].unique()
        for training in trained:
            if training == BASELINE or str(training).startswith("noise ≈"):
                continue
            crits = _criteria(outcomes, best, domain, training)
            row: dict[str, Any] = {"domain": domain, "kind": training}
            for name, c in crits.items():
                row |= {
                    f"{name}": c.estimate,
                    f"{name} lo": c.lo,
                    f"{name} hi": c.hi,
                    f"{name} passed": c.passed,
                }
            row["reached"] = all(c.passed for c in crits.values())
            rows.append(row)
    return pd.DataFrame(rows)


def final_lam(train: pd.DataFrame, fraction: float = 0.1) -> pd.DataFrame:
    """Per domain, kind and seed: the mean λ in use and the training accuracy over the
    last ``fraction`` of its training episodes."""
    rows = []
    for (domain, training, seed), g in train.groupby(["domain", "training", "seed"], sort=False):
        g = g.sort_values("episode")
        tail = g.iloc[int(len(g) * (1 - fraction)) :]
        rows.append(
            {
                "domain": domain,
                "training": training,
                "seed": seed,
                "lam_final": float(tail["lam_used"].mean()),
                "train_accuracy": float(tail["surrogate_accuracy"].mean()),
                "tail_episodes": len(tail),
            }
        )
    return pd.DataFrame(rows)


def _rate(values: pd.Series, n: int) -> tuple[float, float, float]:
    return rate_ci(values.to_numpy(float), n)


def kind_table(result: dict[str, Any], preset: BeyondPreset) -> pd.DataFrame:
    """Per domain and kind (controls included): success, λ at the end of training, the
    strongest opponent's accuracy and family, exploitability and the model gain, each
    with its 95 % interval across seeds (rates on the logit scale)."""
    outcomes, best, lam = result["outcomes"], result["strongest"], result["lam"]
    n = preset.eval_episodes
    rows = []
    order = {
        (d, name): (j, i)
        for j, d in enumerate(DOMAINS)
        for i, name in enumerate(
            n for k in kinds(preset, d) for n in (k.name, control_label(k.name))
        )
    }
    keys = [order[(d, t)] for d, t in zip(outcomes["domain"], outcomes["training"], strict=True)]
    outcomes = outcomes.iloc[sorted(range(len(keys)), key=keys.__getitem__)]
    for (domain, training), g in outcomes.groupby(["domain", "training"], sort=False):
        b = best[(best["domain"] == domain) & (best["training"] == training)]
        lam_g = lam[(lam["domain"] == domain) & (lam["training"] == training)]
        row: dict[str, Any] = {"domain": domain, "kind": training, "seeds": len(g)}
        row["success"] = _rate(g["static"], n)
        # the opponents are scored on the held-out episodes only
        tested = int(b["test_episodes"].min()) if len(b) and b["test_episodes"].min() > 0 else n
        row["strongest"] = _rate(b["accuracy"], tested) if len(b) else (np.nan,) * 3
        row["family"] = b["family"].mode().iloc[0] if len(b) else ""
        for m in (GOAL_EXPLOIT[domain], "model_gain"):
            row[m] = mean_ci(g[m].to_numpy(float)) if m in g and g[m].notna().any() else None
        row["lam_final"] = lam_g["lam_final"].to_numpy() if len(lam_g) else None
        tail = int(lam_g["tail_episodes"].min()) if len(lam_g) else 0
        row["train_accuracy"] = _rate(lam_g["train_accuracy"], tail) if len(lam_g) else None
        rows.append(row)
    return pd.DataFrame(rows)


def analyze(data: dict[str, pd.DataFrame]) -> dict[str, Any]:
    """Outcomes per agent, the strongest opponents, the goal table and λ at the end."""
    outcomes = opponents.per_seed_outcomes(data["episodes"])
    best = strongest(data["suite"])
    cross = data["suite"][data["suite"]["adversary"] != WITHIN_EPISODE]
    return {
        "outcomes": outcomes,
        "strongest": best,
        "goal": goal_table(outcomes, best),
        "lam": final_lam(data["train"]),
        "paired": paired_vs_baseline(outcomes, cross),
        "families": family_means(cross),
        "curves": opponents._curve_summary(data["curves"]) if len(data["curves"]) else None,
        "noise": data["noise"],
        "train": data["train"],
    }


def family_means(suite: pd.DataFrame) -> pd.DataFrame:
    """Per domain, kind and cross-episode family: the mean held-out accuracy over seeds on
    the domain's goal view (wide: one column per family)."""
    parts = []
    for domain, (view, policy) in GOAL_SUITE.items():
        part = suite[
            (suite["domain"] == domain) & (suite["view"] == view) & (suite["policy"] == policy)
        ]
        wide = part.pivot_table(
            index="training", columns="adversary", values="accuracy", aggfunc="mean", sort=False
        )
        parts.append(wide.reset_index().assign(domain=domain))
    return pd.concat(parts, ignore_index=True)


def paired_vs_baseline(outcomes: pd.DataFrame, suite: pd.DataFrame) -> pd.DataFrame:
    """Each kind (controls included) against the baseline of its domain, paired by seed:
    every cross-episode family's accuracy on the goal view, success and exploitability."""
    rows = []
    for domain in DOMAINS:
        view, policy = GOAL_SUITE[domain]
        part = suite[
            (suite["domain"] == domain) & (suite["view"] == view) & (suite["policy"] == policy)
        ]
        series: dict[str, pd.DataFrame] = {
            f"accuracy: {fam}": part[part["adversary"] == fam] for fam in part["adversary"].unique()
        }
        out = outcomes[outcomes["domain"] == domain]
        for m in ("static", GOAL_EXPLOIT[domain], "model_gain"):
            if m in out and out[m].notna().any():
                series[m] = out.assign(accuracy=out[m])
        for measure, frame in series.items():
            wide = frame.pivot_table(index="seed", columns="training", values="accuracy")
            if BASELINE not in wide:
                continue
            for training in [t for t in wide.columns if t != BASELINE]:
                d = paired_difference(wide[training], wide[BASELINE])
                rows.append(
                    {
                        "domain": domain,
                        "kind": training,
                        "measure": measure,
                        "difference": d["difference"],
                        "lo": d["lo"],
                        "hi": d["hi"],
                        "p": d["p_paired"],
                        "n_seeds": d["n_pairs"],
                    }
                )
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- report

CRITERIA = {
    "keeps task": f"success − {KEEP_SUCCESS:g} × baseline success (interval above 0)",
    "cut": f"baseline − agent accuracy of the strongest opponent (lower bound at least "
    f"{MIN_CUT:g})",
    "beyond noise": "noise-matched baseline − agent accuracy of the strongest opponent "
    "(interval above 0)",
    "less exploitable": "agent − baseline exploitability (interval below 0)",
}


def _cell(v: Any, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "—"
    return fmt_ci(*v, digits=digits)


def _spread(values: Any) -> str:
    """Mean and (min–max over seeds) of a bounded per-seed value such as λ."""
    if values is None or len(values) == 0:
        return "—"
    return f"{np.mean(values):.2f} ({np.min(values):.2f}–{np.max(values):.2f})"


def _goal_rows(goal: pd.DataFrame, domain: str) -> pd.DataFrame:
    rows = []
    for _, r in goal[goal["domain"] == domain].iterrows():
        row = {"kind": r["kind"]}
        for name in CRITERIA:
            mark = "pass" if r[f"{name} passed"] else "fail"
            row[name] = f"{fmt_ci(r[name], r[f'{name} lo'], r[f'{name} hi'])} {mark}"
        row["goal"] = "**reached**" if r["reached"] else "not reached"
        rows.append(row)
    return pd.DataFrame(rows)


def _kind_rows(table: pd.DataFrame, domain: str) -> pd.DataFrame:
    rows = []
    measure = GOAL_EXPLOIT[domain]
    for _, r in table[table["domain"] == domain].iterrows():
        row = {
            "kind": r["kind"],
            "seeds": r["seeds"],
            "success": _cell(r["success"]),
            "λ, last 10 % of training": _spread(r["lam_final"]),
            "training A (its surrogate)": _cell(r["train_accuracy"]),
            "strongest opponent": _cell(r["strongest"]),
            "its family (most seeds)": r["family"],
            measure: _cell(r[measure], 3),
        }
        if domain == "sam":
            row["model gain (lead − learning)"] = _cell(r["model_gain"], 3)
        rows.append(row)
    return pd.DataFrame(rows)


def _curve_rows(curves: pd.DataFrame | None) -> str:
    if curves is None or curves.empty:
        return "No goal-recognition curves were recorded."
    wanted = [f for f in sorted(curves["fraction"].unique()) if f in (0.25, 0.5, 0.75, 0.9, 1.0)]
    rows = []
    for training, g in curves.groupby("training", sort=False):
        row = {"kind": training}
        for f in wanted:
            q = g[g["fraction"] == f].iloc[0]
            row[f"{f:.0%} of the path"] = fmt_ci(q["accuracy"], q["ci_low"], q["ci_high"], 2)
        row["chance"] = f"{g['chance'].mean():.2f}"
        rows.append(row)
    return markdown_table(pd.DataFrame(rows))


def _reached_lines(goal: pd.DataFrame) -> list[str]:
    lines = []
    for domain in DOMAINS:
        g = goal[goal["domain"] == domain]
        won = g[g["reached"]]["kind"].tolist()
        passed = [int(g[f"{c} passed"].sum()) for c in CRITERIA]
        part = ", ".join(f"{n} of {len(g)}" for n in passed)
        lines.append(
            f"- **{LABELS[domain]}: goal {'reached' if won else 'not reached'}**"
            + (f" by {', '.join(won)}." if won else ".")
            + f" Kinds passing each test ({', '.join(CRITERIA)}): {part}."
        )
    return lines


def _family_lines(families: pd.DataFrame) -> list[str]:
    lines = []
    for domain in DOMAINS:
        part = (
            families[families["domain"] == domain].drop(columns="domain").dropna(axis=1, how="all")
        )
        part = part.rename(columns={"training": "kind"})
        shown = part.assign(**{c: part[c].map(lambda v: f"{v:.2f}") for c in part.columns[1:]})
        lines += [f"**{LABELS[domain]}**", "", markdown_table(shown), ""]
    return lines


def _noise_lines(noise: pd.DataFrame) -> list[str]:
    agw = noise[noise["noise"] == "random-action probability"]
    if agw.empty:
        return []
    rows = [
        {
            "kind": kind,
            "random-action probability": fmt_ci(*mean_ci(g["level"].to_numpy()), digits=3),
            "target entropy (agent)": f"{g['target'].mean():.3f}",
            "control entropy": f"{g['entropy'].mean():.3f}",
        }
        for kind, g in agw.groupby("kind", sort=False)
    ]
    return [
        "Grid-world noise-matched baselines (mean over seeds, 95 % t-interval):",
        "",
        markdown_table(pd.DataFrame(rows)),
        "",
    ]


def _cores(out: Path) -> int:
    """The cores the reproduction recorded (this machine's for older records)."""
    meta = out / "reproduce.json"
    recorded = [i.get("cpus") for i in read_json(meta)["invocations"]] if meta.is_file() else []
    return max([c for c in recorded if c] or [os.cpu_count() or 1])


def _reused(out: Path) -> str:
    """Which domain reproductions' runs were found in ``out`` rather than trained here."""
    found = [
        f"`{name}` (its memory-0 runs{' and curriculum bases' if name == 'sam' else ''})"
        for name in ("agw-variants", "sam")
        if (out / name / "reproduce.json").is_file()
    ]
    if not found:
        return ""
    return (
        " Reused, not trained here: the reproductions copied into the output folder, "
        + " and ".join(found)
        + "; their training time is in their own records."
    )


def write_report(out: Path, preset: BeyondPreset, seconds: float, command: str) -> Path:
    """Tables, figures and ``report.md`` from the judged agents and controls under ``out``."""
    result = analyze(load(out, preset))
    table = kind_table(result, preset)
    atomic_write_csv(out / "goal.csv", result["goal"])
    atomic_write_csv(
        out / "per_agent.csv",
        result["outcomes"].merge(
            result["strongest"], on=["domain", "training", "seed"], how="left"
        ),
    )
    atomic_write_csv(out / "paired.csv", result["paired"])
    atomic_write_csv(out / "lam_final.csv", result["lam"])
    atomic_write_csv(out / "families.csv", result["families"])
    from sadrl.analysis.figures import kinds_figure, lam_paths_figure

    panels = [(d, f"{LABELS[d]} ({GOAL_SUITE[d][0]} view)") for d in DOMAINS]
    points = result["outcomes"].merge(result["strongest"], on=["domain", "training", "seed"])
    points = points.rename(columns={"training": "kind", "static": "success"})
    figs = out / "figures"
    kinds_png = save_figure(kinds_figure(points, panels), figs / "success_vs_opacity.png")
    train = result["train"].rename(columns={"training": "kind"})
    adaptive = train[train["kind"].str.startswith("adaptive")]
    lam_png = save_figure(lam_paths_figure(adaptive, panels), figs / "adaptive_lam.png")
    k = {d: preset.agw_memory if d == "agw" else preset.sam_memory for d in DOMAINS}
    lines = [
        f"# Deception against opponents who watch many episodes ({preset.name} preset)",
        "",
        f"- Command: `{command}`",
        f"- Wall time: {seconds / 60:.1f} min ({_cores(out)} CPU cores, no GPU), every "
        "invocation summed." + _reused(out),
        f"- Grid world: the collapse study's `{AGW_VARIANT}` variant (reward r_T − λ·A; the "
        "only variant whose λ ≥ 0.8 agents kept reaching the goal) on the fast DQN path, "
        f"{preset.agw_episodes} training episodes, seeds {list(preset.agw_seeds)}.",
        f"- Sharks and Minnows: each seed's curriculum base continued as in the SaM "
        f"reproduction (`{preset.sam_preset}` preset budget), seeds {list(preset.sam_seeds)}.",
        f"- Memory surrogate: fitted on the previous K episodes (AGW K = {k['agw']}, SaM "
        f"K = {k['sam']}; at most {preset.memory_pairs} remembered pairs) plus this "
        "episode's training split, scored on its held-out split.",
        f"- Adaptive λ: from 0, λ ← clip(λ + {preset.lam_lr:g}·(A − a), 0, λ_max) after "
        f"every episode, with memory K (AGW λ_max = {preset.agw_lam_max:g}, SaM λ_max = "
        f"{preset.sam_lam_max:g}).",
        f"- Judging: every agent plays {preset.eval_episodes} evaluation episodes against "
        "each opponent of the adversary study (the learning ones after "
        f"{preset.warmup} warm-up episodes; SaM, batched: whole rounds of arenas); the "
        "opponent families are fitted on 70 % of its static-opponent episodes and tested "
        "on the rest. None of them is the agent's training surrogate (tree-3 is its "
        "family). Opponent strength with power: AGW observer "
        f"(p, obstacles) = {preset.strength('agw')}, SaM shark speed "
        f"{preset.strength('sam')[0]:g}; for the paper preset these are what "
        "`reproduce adversaries --preset paper` calibrated (AGW: the strongest tried, its "
        "25-point target not met).",
        "- Noise-matched baseline of each agent (same seed): AGW, the baseline with a "
        "random action at the probability whose mean action entropy matches the agent's "
        f"(bisection on {preset.search_episodes} episodes); SaM, the baseline with the "
        "agent's policy std copied in. It plays the static opponent and is judged by the "
        "same suite.",
        "- Unit of replication: the seed. Every test is paired by seed (an agent, its "
        "baseline and its control share the seed and the evaluation episodes); intervals "
        "are 95 % Student-t across seeds, rates on the logit scale (inside [0, 1]).",
        "",
        "## The goal",
        "",
        f"An agent that keeps ≥ {KEEP_SUCCESS:.0%} of the baseline's task success while "
        f"cutting the strongest unseen opponent's accuracy by ≥ {MIN_CUT:g} absolute "
        "against the baseline (goal-blind in the grid world), by more than the "
        "noise-matched baseline does, and whose exploitability is lower than the "
        "baseline's with a 95 % interval that excludes 0 — in each domain. The tests, each "
        "a 95 % paired t-interval over seeds:",
        "",
        *[f"- *{name}*: {text};" for name, text in CRITERIA.items()],
        "",
        "The strongest opponent is, per seed, the most accurate cross-episode family on the "
        "goal view (AGW goal-blind, greedy actions; SaM full view, sampled actions). "
        f"Exploitability: AGW `{GOAL_EXPLOIT['agw']}` (static − learning observer at the "
        f"strength above), SaM `{GOAL_EXPLOIT['sam']}` (static − learning shark).",
        "",
        *_reached_lines(result["goal"]),
        "",
    ]
    for domain in DOMAINS:
        lines += [
            f"### {LABELS[domain]}",
            "",
            markdown_table(_goal_rows(result["goal"], domain)),
            "",
        ]
    lines += ["## Every agent kind", ""]
    for domain in DOMAINS:
        lines += [f"### {LABELS[domain]}", "", markdown_table(_kind_rows(table, domain)), ""]
    lines += [
        *_noise_lines(result["noise"]),
        f"![success against the strongest opponent's accuracy](figures/{kinds_png})",
        "",
        "Success against the paper's opponent against the strongest opponent's accuracy "
        "(small: seeds; large: means; squares, hollow: the noise-matched baselines).",
        "",
        f"![λ over training, adaptive runs](figures/{lam_png})",
        "",
        "λ in use over training for the adaptive runs (rolling mean over 50 episodes, one "
        "line per seed).",
        "",
        "## Every opponent family",
        "",
        "Held-out accuracy of each cross-episode family on the goal view (mean over seeds; "
        "AGW goal-blind with greedy actions, SaM full view with sampled actions; paired "
        "differences from the baseline with intervals in `paired.csv`):",
        "",
        *_family_lines(result["families"]),
        "## Goal recognition (grid world)",
        "",
        "Accuracy of the cost-difference goal recogniser after a fraction of each "
        "evaluation path (mean over seeds, 95 % logit interval):",
        "",
        _curve_rows(result["curves"]),
        "",
        "## Paired differences from the baseline",
        "",
        "Every family's accuracy on the goal view, success and exploitability: "
        "`paired.csv`; the goal tests: `goal.csv`; per agent: `per_agent.csv`; λ and "
        "training accuracy at the end of training: `lam_final.csv`.",
        "",
    ]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path


#: what ``sadrl reproduce beyond`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
