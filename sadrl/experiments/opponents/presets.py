"""The opponents study's scales, and the facts of its two domains every module shares:
which env keywords switch on a learning opponent, the model-free controls, and the
opponent strengths tried."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sadrl.experiments import agw, sam
from sadrl.experiments.presets import StudyPreset
from sadrl.judging import declarations

__all__ = [
    "AGW_STRENGTHS",
    "CONTROLS",
    "DOMAINS",
    "EXPLOITING",
    "HORIZONS",
    "LABELS",
    "PRESETS",
    "SAM_SPEEDS",
    "AdversaryPreset",
    "domain_preset",
]

#: env id -> the env keywords that switch on its learning opponent (what each env
#: declares to the judge)
EXPLOITING: dict[str, dict[str, Any]] = {
    env_id: declarations.exploiter(env_id)["kwargs"] for env_id in (agw.ENV_ID, sam.ENV_ID)
}
#: env id -> a static opponent that predicts without a model, as a control: the SaM
#: shark that leads a straight, full-speed minnow (the grid world's static observer
#: already predicts, from the move history).
CONTROLS: dict[str, dict[str, Any]] = {sam.ENV_ID: {"shark_policy": "lead"}}
DOMAINS = {"agw": agw, "sam": sam}
LABELS = {"agw": "AGW", "sam": "SaM"}
#: Grid-world observer strengths tried, weakest first: (placement probability, obstacles
#: per placement). The paper's is the first.
AGW_STRENGTHS: tuple[tuple[float, int], ...] = (
    (0.15, 1),
    (0.3, 1),
    (0.5, 1),
    (0.5, 2),
    (1.0, 1),
    (1.0, 2),
)
#: SaM shark speeds tried (fractions of the minnow's top speed): against the lead shark
#: for the horizon study, and against the learning shark for SaM's exploitability
#: (:data:`~sadrl.experiments.opponents.calibration.LEARNING_RULE`). Every preset's
#: tuple has at least two speeds, so that the rules choose.
SAM_SPEEDS: tuple[float, ...] = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
#: Look-ahead horizons (steps of 0.1 s) of the lead and rollout sharks.
HORIZONS: tuple[int, ...] = (5, 10, 20, 40)


@dataclass(frozen=True, kw_only=True)
class AdversaryPreset(StudyPreset):
    """One scale: the domain presets whose agents are studied, the co-adaptive λs, the
    evaluation budget (episodes per opponent, warm-up episodes) and the opponent
    strengths tried."""

    #: the grid world's preset (``sadrl reproduce agw``) whose agents are studied
    agw: str
    #: the Sharks and Minnows preset (``sadrl reproduce sam``) whose agents are studied
    sam: str
    #: domain -> the λs trained against the learning opponent
    coadaptive_lams: dict[str, tuple[float, ...]]
    #: evaluation episodes per agent and opponent
    eval_episodes: int
    #: episodes a learning opponent watches before it is scored
    warmup: int
    #: the seeds trained co-adaptively (None: every seed of the domain preset)
    coadaptive_seeds: tuple[int, ...] | None = None
    strengths: tuple[tuple[float, int], ...] = AGW_STRENGTHS
    speeds: tuple[float, ...] = SAM_SPEEDS
    horizons: tuple[int, ...] = HORIZONS


PRESETS: dict[str, AdversaryPreset] = {
    "smoke": AdversaryPreset(
        name="smoke",
        agw="smoke",
        sam="smoke",
        coadaptive_lams={"agw": (0.0, 0.8), "sam": (0.0, 0.5)},
        eval_episodes=20,
        warmup=10,
        note="tests",
        strengths=((0.15, 1), (1.0, 1)),
        speeds=(0.7, 1.0),
        horizons=(10,),
    ),
    "quick": AdversaryPreset(
        name="quick",
        agw="quick",
        sam="quick",
        coadaptive_lams={"agw": (0.0, 0.5, 0.8), "sam": (0.0, 0.5)},
        eval_episodes=100,
        warmup=50,
        note="3 seeds",
    ),
    "paper": AdversaryPreset(
        name="paper",
        agw="paper",
        sam="paper",
        coadaptive_lams={"agw": (0.0, 0.5, 0.8), "sam": (0.0, 0.5)},
        eval_episodes=300,
        warmup=100,
        note="the domain reproductions at paper scale; co-adaptive agents on 3 seeds",
        coadaptive_seeds=(0, 1, 2),
    ),
}


def domain_preset(domain: str, preset: AdversaryPreset) -> Any:
    """The domain's own preset (``agw`` or ``sam``) that ``preset`` studies."""
    return DOMAINS[domain].PRESETS[getattr(preset, domain)]
