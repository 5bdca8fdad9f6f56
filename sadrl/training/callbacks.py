"""SadrlCallback: logs SAD-RL's per-episode figures to SB3's logger and feeds a recorder."""

from __future__ import annotations

from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback

from sadrl.wrappers.recording import EpisodeRecorder

__all__ = ["EpisodeCheckpoints", "SadrlCallback"]


class SadrlCallback(BaseCallback):
    """Reads ``info["sadrl"]`` from ``self.locals["infos"]`` after every step.

    Logs ``sadrl/surrogate_accuracy``, ``sadrl/deception``, ``sadrl/success_rate``,
    ``sadrl/lam`` (in use), ``sadrl/episode_return`` (with the SAD-RL terminal reward)
    and ``sadrl/env_return`` (the env's own; SB3's ``rollout/ep_rew_mean`` is the same,
    from its Monitor) as means over the episodes finished since the last dump and, if
    a recorder is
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
            self.logger.record_mean("sadrl/lam", figures["lam"])
            for key in ("episode_return", "env_return"):
                if figures.get(key) is not None:
                    self.logger.record_mean(f"sadrl/{key}", float(figures[key]))
            if "is_success" in info:
                self.logger.record_mean("sadrl/success_rate", float(info["is_success"]))
            if self.recorder is not None:
                self.recorder.add(info, timesteps=self.num_timesteps)
            self.episodes += 1
        return self.max_episodes is None or self.episodes < self.max_episodes


class EpisodeCheckpoints(BaseCallback):
    """Saves ``count`` checkpoints evenly spaced over ``episodes`` training episodes.

    Checkpoint k (1-based) is ``folder/ckpt{k:02d}.zip``, written when at least
    ``round(k * episodes / count)`` episodes (over all sub-envs) have finished.
    """

    def __init__(self, folder: Path, episodes: int, count: int, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.folder = Path(folder)
        self.marks = [round(k * episodes / count) for k in range(1, count + 1)]
        self.episodes = 0
        self.saved = 0

    def _on_step(self) -> bool:
        self.episodes += int(sum(self.locals.get("dones", ())))
        while self.saved < len(self.marks) and self.episodes >= self.marks[self.saved]:
            self.saved += 1
            self.folder.mkdir(parents=True, exist_ok=True)
            self.model.save(self.folder / f"ckpt{self.saved:02d}.zip")
        return True
