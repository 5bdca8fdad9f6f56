"""The memory study's scales (``smoke``, ``quick``, ``paper``) and its agent kinds.

A kind is one way of training against the surrogate: the baseline (λ = 0), a fixed λ
with a per-episode surrogate or one with memory K, or adaptive λ (memory K) held at a
target accuracy. Each SAD kind has a noise-matched baseline beside it (its label:
:func:`control_label`).
"""

from __future__ import annotations

from dataclasses import dataclass

from sadrl.experiments import opponents
from sadrl.experiments.presets import StudyPreset

__all__ = [
    "AGW_VARIANT",
    "BASELINE",
    "DOMAINS",
    "LABELS",
    "PRESETS",
    "BeyondPreset",
    "Kind",
    "MemoryPreset",
    "control_label",
    "kinds",
]

#: The grid-world set-up: the collapse study's variant whose λ >= 0.8 agents still reach
#: the goal in at least half the episodes (the only one; ``results/collapse``).
AGW_VARIANT = "additive"
DOMAINS = ("agw", "sam")
LABELS = opponents.LABELS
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


@dataclass(frozen=True, kw_only=True)
class MemoryPreset(StudyPreset):
    """One scale of the study: per domain the seeds, fixed λs, memory K and adaptive
    targets; the training budgets (AGW episodes, the SaM preset whose curriculum and
    continuation are used); the judging budget and the opponent strengths."""

    #: the grid world's seeds
    agw_seeds: tuple[int, ...]
    #: training episodes of every grid-world run
    agw_episodes: int
    #: the grid world's fixed λs (each with memory 0 and memory ``agw_memory``)
    agw_lams: tuple[float, ...]
    #: K, the episodes the grid world's memory surrogate remembers
    agw_memory: int
    #: the grid world's adaptive targets (accuracies λ is adapted to hold)
    agw_targets: tuple[float, ...]
    #: the SaM preset whose curriculum and continuation budgets are used
    sam_preset: str
    #: Sharks and Minnows' seeds
    sam_seeds: tuple[int, ...]
    #: Sharks and Minnows' fixed λ
    sam_lam: float
    #: K of Sharks and Minnows' memory surrogate
    sam_memory: int
    #: Sharks and Minnows' adaptive targets
    sam_targets: tuple[float, ...]
    #: evaluation episodes per agent and opponent
    eval_episodes: int
    #: warm-up episodes of the learning opponents
    warmup: int
    #: episodes per step of the grid world's noise-matching bisection
    search_episodes: int
    #: at most this many remembered pairs in a memory fit
    memory_pairs: int = 2000
    #: the adaptive λ's step size
    lam_lr: float = 0.01
    #: the λ adaptive runs start from, stated before the runs: from 0 (the first
    #: round) λ stayed near 0 for the first two thirds of training in both domains, so
    #: the rule had no time to act (issue 29, section 2); 0.5 is the fixed λ both
    #: domains' SAD agents train at, and below both ceilings
    adaptive_start: float = 0.5
    #: the grid world's adaptive λ ceiling
    agw_lam_max: float = 1.0
    #: Sharks and Minnows' adaptive λ ceiling
    sam_lam_max: float = 0.75
    #: opponent strengths: AGW (placement probability, obstacles), SaM (shark speed,);
    #: the paper preset's are those calibrated by ``reproduce adversaries --preset paper``
    strong: tuple[tuple[str, tuple[float, ...]], ...] = (("agw", (1.0, 1)), ("sam", (0.8,)))
    #: the learning shark's speed, at which SaM's exploitability
    #: (``exploitability@calibrated``: static − learning shark) is measured; set from
    #: ``reproduce adversaries --preset paper``'s calibration.json (key ``sam_learning``)
    #: once rerun. PLACEHOLDER, not calibrated for the learning shark: the lead shark's
    #: calibrated speed (0.8) until then (``learning_calibrated`` says which)
    learning_strong: tuple[tuple[str, tuple[float, ...]], ...] = (("sam", (0.8,)),)
    #: whether ``learning_strong`` was calibrated for the learning shark (the report
    #: says so either way); False while it is the lead shark's speed as a placeholder
    learning_calibrated: bool = False
    #: the horizons (episodes watched) of the opponents' horizon curve
    horizons: tuple[int, ...] = opponents.HORIZONS

    def seeds(self, domain: str) -> tuple[int, ...]:
        """The seeds of ``domain``."""
        return self.agw_seeds if domain == "agw" else self.sam_seeds

    def strength(self, domain: str) -> tuple[float, ...]:
        """The opponent strength of ``domain``."""
        return dict(self.strong)[domain]

    def learning_strength(self, domain: str) -> tuple[float, ...]:
        """The learning opponent's own calibrated strength of ``domain`` (SaM: the
        learning shark's speed); empty where the domain has none (AGW)."""
        return dict(self.learning_strong).get(domain, ())


#: The study's preset under its old name (``reproduce beyond``), kept for one release.
BeyondPreset = MemoryPreset

PRESETS: dict[str, MemoryPreset] = {
    "smoke": MemoryPreset(
        name="smoke",
        agw_seeds=(0, 1),
        agw_episodes=40,  # the agw-variants and sam smoke presets' runs are reused as they are
        agw_lams=(0.8,),
        agw_memory=5,
        agw_targets=(0.5,),
        sam_preset="smoke",
        sam_seeds=(0, 1),
        sam_lam=0.5,
        sam_memory=2,
        sam_targets=(0.55,),
        eval_episodes=12,
        warmup=6,
        search_episodes=6,
        note="what the test suite runs",
        memory_pairs=200,
        lam_lr=0.05,
        strong=(("agw", (1.0, 1)), ("sam", (0.8,))),
        horizons=(10,),
    ),
    "quick": MemoryPreset(
        name="quick",
        agw_seeds=(0, 1, 2),
        agw_episodes=1500,
        agw_lams=(0.5, 1.0),
        agw_memory=100,
        agw_targets=(0.6, 0.5),
        sam_preset="quick",
        sam_seeds=(0, 1, 2),
        sam_lam=0.5,
        sam_memory=20,
        sam_targets=(0.55,),
        eval_episodes=100,
        warmup=50,
        search_episodes=60,
        note="3 seeds per domain, half the grid-world budget",
    ),
    "paper": MemoryPreset(
        name="paper",
        agw_seeds=(0, 1, 2, 3, 4),
        agw_episodes=3000,
        agw_lams=(0.5, 1.0),
        agw_memory=100,
        agw_targets=(0.6, 0.5),
        sam_preset="paper",
        sam_seeds=(0, 1, 2),
        sam_lam=0.5,
        sam_memory=20,
        sam_targets=(0.55,),
        eval_episodes=300,
        warmup=100,
        search_episodes=100,
        note="the domain reproductions' budgets; 5 grid-world seeds, 3 SaM seeds",
    ),
}


def kinds(preset: MemoryPreset, domain: str) -> tuple[Kind, ...]:
    """The agent kinds of ``domain``: the baseline, each fixed λ with memory 0 and K, and
    adaptive λ (from ``preset.adaptive_start``, with memory K) at each target."""
    lams = preset.agw_lams if domain == "agw" else (preset.sam_lam,)
    k = preset.agw_memory if domain == "agw" else preset.sam_memory
    targets = preset.agw_targets if domain == "agw" else preset.sam_targets
    out = [Kind(BASELINE, 0.0)]
    for lam in lams:
        out += [Kind(f"λ={lam:g}", lam), Kind(f"λ={lam:g}, memory {k}", lam, k)]
    start = preset.adaptive_start
    out += [Kind(f"adaptive a={a:g}, memory {k}", start, k, a) for a in targets]
    return tuple(out)


def control_label(kind: str) -> str:
    """The ``training`` label of the noise-matched baseline of ``kind``."""
    return f"noise ≈ {kind}"
