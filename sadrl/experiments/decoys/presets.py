"""The decoys study's scales: numbers of decoys K, separations, episodes per reference."""

from __future__ import annotations

from dataclasses import dataclass

from sadrl.experiments.presets import StudyPreset

__all__ = ["ENV_ID", "PRESETS", "DecoyPreset"]

ENV_ID = "sadrl/AdversarialGridWorld-v0"


@dataclass(frozen=True, kw_only=True)
class DecoyPreset(StudyPreset):
    """One scale: numbers of decoys, separations, episodes per reference."""

    decoys: tuple[int, ...]
    separations: tuple[int, ...]
    episodes: int


PRESETS: dict[str, DecoyPreset] = {
    "smoke": DecoyPreset(name="smoke", decoys=(1, 2), separations=(6,), episodes=24, note="tests"),
    "paper": DecoyPreset(
        name="paper",
        decoys=(1, 2, 3),
        separations=(4, 6, 8),
        episodes=1000,
        note="the yardstick of the methods study",
    ),
}
