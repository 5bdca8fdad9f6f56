"""SadrlCallback: logs SAD-RL's per-episode figures to SB3's logger and feeds a recorder."""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

from sadrl.recording import EpisodeRecorder

__all__ = ["SadrlCallback"]


class SadrlCallback(BaseCallback):
    """Reads ``info["sadrl"]`` from ``self.locals["infos"]`` after every step.

    Logs ``sadrl/surrogate_accuracy``, ``sadrl/deception`` and ``sadrl/success_rate``
    (means over the episodes finished since the last dump) and, if a recorder is
    given, adds one row per finished episode to it. With ``max_episodes`` it stops
    training once that many episodes (over all sub-envs) have finished.
    """

    def __init__(
        self,
        recorder: EpisodeRecorder | None = None,
        max_episodes: int | None = None,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        self.recorder = recorder
        self.max_episodes = max_episodes
        self.episodes = 0

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            figures = info.get("sadrl")
            if figures is None:
                continue
            self.logger.record_mean("sadrl/surrogate_accuracy", figures["surrogate_accuracy"])
            self.logger.record_mean("sadrl/deception", figures["deception"])
            if "is_success" in info:
                self.logger.record_mean("sadrl/success_rate", float(info["is_success"]))
            if self.recorder is not None:
                self.recorder.add(info, timesteps=self.num_timesteps)
            self.episodes += 1
        return self.max_episodes is None or self.episodes < self.max_episodes
