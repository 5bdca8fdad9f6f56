"""train(): one run from a TrainConfig to a finished run folder.

The folder is built under a temporary name next to its destination and renamed at
the end, so a run folder that exists is complete: ``config.json``,
``episodes.parquet`` (one row per training episode) and ``model.zip``. With
``checkpoint_every`` the run also keeps a resume checkpoint beside it
(:mod:`sadrl.training.resume`), from which a run killed part-way goes on.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sadrl.errors import ConfigMismatchError, CorruptFileError, InvalidParameterError, OutputError
from sadrl.runtime.layout import RUN_FILES, is_finished_run
from sadrl.runtime.provenance import PROVENANCE_FILE, provenance, utc_now
from sadrl.runtime.storage import (
    atomic_write_json,
    atomic_write_pickle,
    building_folder,
    check_destination,
    read_json,
)
from sadrl.training.algorithms import check_algo_space, load_model, make_model
from sadrl.training.callbacks import EpisodeCheckpoints, SadrlCallback
from sadrl.training.config import TrainConfig, check_device
from sadrl.training.factory import check_task_outcome, make_vec_env
from sadrl.training.mode import attach_mode_policy
from sadrl.training.resume import (
    BUFFER_FILE,
    MODEL_FILE,
    SNAPSHOTS,
    ResumeCheckpoints,
    discard_resume,
    latest_resume,
    load_resume,
    restore_env,
    restore_random_states,
    resume_folder,
    write_resume,
)
from sadrl.wrappers.recording import EpisodeRecorder

__all__ = [
    "NORMALIZE_FILE",
    "PROVENANCE_FILE",
    "RUN_FILES",
    "SCORER_FILE",
    "TRAIN_FILE",
    "check_same_config",
    "check_tensorboard_root",
    "config_hash",
    "is_finished_run",
    "load_scorer_states",
    "run_name",
    "save_model",
    "scorer_states",
    "train",
]

NORMALIZE_FILE = "vecnormalize.pkl"
#: Training wall time and steps of a run (not required of a run folder: older ones lack it).
TRAIN_FILE = "train.json"
#: The deception scorers' states at the end of training (λ in use, memory, streams).
SCORER_FILE = "deception_state.pkl"


#: Fields added after runs were first named: at their defaults they are left out of the
#: comparison (and the run name's hash), so runs made before them keep their names.
LATER_FIELDS: tuple[str, ...] = (
    "memory",
    "memory_pairs",
    "target_accuracy",
    "lam_lr",
    "lam_max",
    "device",
    "objective",
    "score_on",
    "beta",
)
_DEFAULTS = TrainConfig().to_dict()
#: Fields that never change a run's results, left out of its name and of the comparison
#: with a finished run: how often it writes resume checkpoints (a resumed run's episodes
#: are an uninterrupted run's), so a run keeps its name with or without them.
NOT_IDENTITY: tuple[str, ...] = ("checkpoint_every",)


def _comparable(config: TrainConfig) -> dict[str, Any]:
    """The config as JSON would store it; ``init_model`` by its last two path parts
    (e.g. ``seed0/model.zip``), so a moved output folder still matches its runs; later
    fields at their defaults (:data:`LATER_FIELDS`) left out."""
    data = json.loads(json.dumps(config.to_dict(), sort_keys=True, default=str))
    for name in NOT_IDENTITY:
        data.pop(name, None)
    for name in LATER_FIELDS:
        if name in data and data[name] == _DEFAULTS[name]:
            del data[name]
    if data.get("init_model"):
        data["init_model"] = "/".join(Path(data["init_model"]).parts[-2:])
    return data


def config_hash(config: TrainConfig) -> str:
    """Eight hex digits of SHA-256 over every field of ``config`` (see :func:`_comparable`)."""
    text = json.dumps(_comparable(config), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:8]


def run_name(config: TrainConfig) -> str:
    """``<env>__<algo>__lam<λ>__seed<s>__<hash>``, safe as a folder name.

    The readable prefix says what the run is; the hash of the full config keeps runs
    that differ in anything else (surrogate, reward, env or algorithm arguments,
    budget) in different folders.
    """
    env = config.env.replace("/", "-")
    return f"{env}__{config.algo}__lam{config.lam:g}__seed{config.seed}__{config_hash(config)}"


def check_same_config(run_dir: Path | str, config: TrainConfig) -> None:
    """Raise :class:`ConfigMismatchError` unless ``run_dir`` was made with ``config``."""
    run_dir = Path(run_dir)
    try:
        stored = TrainConfig.from_dict(read_json(run_dir / "config.json"))
    except InvalidParameterError as err:
        raise CorruptFileError(f"{run_dir / 'config.json'} is not a run config ({err})") from None
    mine, theirs = _comparable(config), _comparable(stored)
    if mine != theirs:
        keys = sorted(k for k in mine if mine[k] != theirs.get(k))
        raise ConfigMismatchError(
            f"{run_dir} was made with other settings ({', '.join(keys)} differ); "
            "use another output folder"
        )


def check_tensorboard_root(tensorboard: Path | str | None) -> None:
    """Raise :class:`OutputError` unless the TensorBoard folder is a writable folder or
    can be made (its nearest existing parent is one); nothing is written. Checked before
    a run starts: SB3's writer would fail only once the model is built, and its error
    was hidden behind another (``'PPO' object has no attribute '_logger'``)."""
    if tensorboard is None:
        return
    folder = Path(tensorboard).absolute()
    while not folder.exists() and not folder.is_symlink():
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        why = "is not a writable folder" if folder.exists() else "is a dangling symbolic link"
        raise OutputError(f"the tensorboard folder {tensorboard} cannot be made: {folder} {why}")


def _build_model(config: TrainConfig, venv: VecEnv) -> BaseAlgorithm:
    """A fresh model, or the one in ``config.init_model`` continued on ``venv``."""
    if config.init_model is None:
        return make_model(
            config.algo,
            venv,
            seed=config.seed,
            algo_kwargs=config.algo_kwargs,
            device=config.device,
            info_reg_beta=config.beta if config.objective == "info-reg" else None,
        )
    path = Path(config.init_model)
    if not path.is_file():
        raise InvalidParameterError(f"init_model {path} does not exist")
    model = load_model(config.algo, path, env=venv, device=config.device, **config.algo_kwargs)
    model.set_random_seed(config.seed)
    return model


def save_model(model: BaseAlgorithm, folder: Path, name: str = "model.zip") -> None:
    """Save the model and, if the env normalises rewards, its statistics beside it."""
    model.save(folder / name)
    venv = model.get_env()
    if isinstance(venv, VecNormalize):
        venv.save(str(folder / NORMALIZE_FILE))


def scorer_states(venv: VecEnv) -> list[dict[str, Any]]:
    """The state of every deception scorer of a training VecEnv (one per sub-env, or one
    for a batched wrapper): what :meth:`EpisodeScorer.restore` takes to continue."""
    from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

    inner: Any = venv
    while not isinstance(inner, SurrogateDeceptionVecEnv) and hasattr(inner, "venv"):
        inner = inner.venv
    if isinstance(inner, SurrogateDeceptionVecEnv):
        return [inner.scorer.state()]
    return [scorer.state() for scorer in inner.get_attr("scorer")]


def load_scorer_states(run_dir: Path | str) -> list[dict[str, Any]]:
    """The scorer states a run folder saved (:func:`scorer_states`), e.g. to continue an
    adaptive-λ run with the λ it reached: ``env.scorer.restore(states[0])``."""
    import pickle

    path = Path(run_dir) / SCORER_FILE
    if not path.is_file():
        raise CorruptFileError(f"{path} is missing (runs before adaptive λ did not save it)")
    return pickle.loads(path.read_bytes())


def _check_tensorboard() -> None:
    """Raise :class:`InvalidParameterError` unless SB3's TensorBoard writer can be used."""
    try:
        import tensorboard  # noqa: F401  (SB3's writer needs it)
    except ImportError:
        raise InvalidParameterError(
            "--tensorboard needs the tensorboard package: pip install 'sadrl[tensorboard]'"
        ) from None


#: the files SB3's TensorBoard writer creates (``events.out.tfevents.<time>.<host>...``)
EVENTS_PATTERN = "events.out.tfevents.*"


def _tensorboard_logger(folder: Path, *, resumed: bool = False) -> Any:
    """SB3's logger writing TensorBoard events to ``folder`` (the run's own folder under
    ``--tensorboard``, so that every run of a sweep is a separate TensorBoard run).

    Called by the holder of the run's claim, the only process building it: events
    already in ``folder`` are a dead attempt's (killed part-way), removed so that the
    folder holds this attempt's alone -- unless this attempt resumes from a checkpoint
    (``resumed``): then they are kept, as the run's history up to it (the steps the
    killed attempt made after its last checkpoint appear twice).
    """
    from stable_baselines3.common.logger import configure

    for stale in folder.glob(EVENTS_PATTERN):
        if not resumed and stale.is_file() and not stale.is_symlink():
            stale.unlink()
    return configure(str(folder), ["tensorboard"])


def _resume(
    config: TrainConfig, out: Path, model: BaseAlgorithm, venv: VecEnv
) -> tuple[BaseAlgorithm, dict[str, Any], Path] | None:
    """The model loaded from ``out``'s newest resume checkpoint, with ``venv`` put back
    as it was, the checkpoint's state and its folder; None when there is none (or it
    does not read back, with a warning). Called under the run's claim."""
    folder = latest_resume(out)
    state = None if folder is None else load_resume(folder)
    if folder is None or state is None:
        return None
    stored = TrainConfig.from_dict(state["config"])
    mine, theirs = _comparable(config), _comparable(stored)
    if mine != theirs:
        keys = sorted(k for k in mine if mine[k] != theirs.get(k))
        raise ConfigMismatchError(
            f"the resume checkpoint {folder} was made with other settings ({', '.join(keys)} "
            f"differ); remove {resume_folder(out)} to train {out} from the beginning"
        )
    # the class of the run's own model (LeanDQN, InfoRegPPO), loaded with its saved
    # counters and _last_obs (force_reset=False: the env goes on where it was)
    loaded = type(model).load(
        folder / MODEL_FILE, env=venv, device=config.device, force_reset=False
    )
    if (folder / BUFFER_FILE).is_file():
        loaded.load_replay_buffer(folder / BUFFER_FILE)  # type: ignore[attr-defined]
    # after load, which reseeded the env, the scorers and the model's action space
    restore_env(venv, loaded, state["env"])
    return loaded, state, folder


def train(
    config: TrainConfig,
    out: Path | str,
    *,
    progress_bar: bool = False,
    tensorboard: Path | str | None = None,
) -> Path:
    """Train ``config`` and leave a complete run folder at ``out``; returns its path.

    With ``tensorboard``, SB3's TensorBoard events (its own ``rollout/``, ``train/``
    scalars and sadrl's ``sadrl/*``) are written live to ``tensorboard/<run name>/``, from
    when this process holds the run's claim: a process that loses the run to another
    writes none, and an attempt's events replace those of an attempt killed before it.

    With ``config.checkpoint_every`` a resume checkpoint is written beside ``out``
    (:func:`~sadrl.training.resume.resume_folder`) every that many episodes. Whenever a
    run starts and finds one (a killed attempt's), it goes on from it, whatever its own
    ``checkpoint_every``, and ends with the episodes of an uninterrupted run; the
    checkpoints are removed once the run folder is in place.

    Raises :class:`OutputError` if ``out`` holds anything already (nothing is
    overwritten) or cannot be written, and the library's named errors for a bad config
    before any training starts; a resume checkpoint of other settings is a
    :class:`ConfigMismatchError`.
    """
    out = Path(out)
    check_destination(out)
    check_device(config.device)  # here, where the run starts: SB3 would fall back to the CPU
    check_tensorboard_root(tensorboard)
    stats = Path(config.init_model).with_name(NORMALIZE_FILE) if config.init_model else None
    check_task_outcome(config)
    venv = make_vec_env(config, normalize_stats=stats)
    logger: Any = None
    try:
        check_algo_space(config.algo, venv.action_space)
        # the model is built before any folder is written: bad arguments fail here
        start, started = time.perf_counter(), utc_now()
        model = _build_model(config, venv)
        if tensorboard is not None:
            _check_tensorboard()
        with building_folder(out) as tmp:
            resumed = _resume(config, out, model, venv)  # under the claim: no one else writes
            state: dict[str, Any] = {}
            if resumed is not None:
                model, state, folder = resumed
                started = state["started"]
            if config.score_on == "mode":
                attach_mode_policy(venv, model)
            if tensorboard is not None:  # claimed: no other process writes these events
                logger = _tensorboard_logger(
                    Path(tensorboard) / out.name, resumed=resumed is not None
                )
                model.set_logger(logger)
            atomic_write_json(tmp / "config.json", config.to_dict())
            recorder = EpisodeRecorder(
                run_id=out.name, env=config.env, algo=config.algo, lam=config.lam, seed=config.seed
            )
            recorder.rows = list(state.get("rows", []))
            sadrl = SadrlCallback(recorder, max_episodes=config.episodes)
            sadrl.episodes = len(recorder.rows)
            callbacks: list[BaseCallback] = [sadrl]
            snapshots: EpisodeCheckpoints | None = None
            if config.checkpoints:
                assert config.episodes is not None  # checked by TrainConfig
                snapshots = EpisodeCheckpoints(
                    tmp / "checkpoints", config.episodes, config.checkpoints
                )
                snapshots.episodes, snapshots.saved = state.get("snapshots", (0, 0))
                if resumed is not None and (folder / SNAPSHOTS).is_dir():
                    shutil.copytree(folder / SNAPSHOTS, tmp / "checkpoints")
                callbacks.append(snapshots)
            spent = float(state.get("seconds", 0.0))
            if config.checkpoint_every:

                def checkpoint() -> None:
                    write_resume(
                        resume_folder(out),
                        model,
                        venv,
                        episodes=len(recorder.rows),
                        state={
                            "config": config.to_dict(),
                            "rows": recorder.rows,
                            "snapshots": (snapshots.episodes, snapshots.saved)
                            if snapshots is not None
                            else (0, 0),
                            "seconds": spent + time.perf_counter() - start,
                            "started": started,
                        },
                        snapshots=tmp / "checkpoints",
                    )

                callbacks.append(
                    ResumeCheckpoints(config.checkpoint_every, checkpoint, len(recorder.rows))
                )
            if resumed is not None:
                restore_random_states(state["random"])  # last: nothing draws before learn
            model.learn(
                # SB3 adds the timesteps done to a resumed run's budget
                total_timesteps=config.timesteps - (model.num_timesteps if state else 0),
                callback=CallbackList(callbacks),
                progress_bar=progress_bar,
                reset_num_timesteps=resumed is None,
            )
            save_model(model, tmp)
            recorder.write(tmp / "episodes.parquet")
            states = scorer_states(venv)
            atomic_write_pickle(tmp / SCORER_FILE, states)
            atomic_write_json(
                tmp / TRAIN_FILE,
                {
                    # over every attempt, up to the checkpoint a resumed one went on from
                    "seconds": spent + time.perf_counter() - start,
                    "timesteps": model.num_timesteps,
                    "lam_final": [s["lam"] for s in states],
                    **({"resumed_at_episode": state["episodes"]} if state else {}),
                },
            )
            atomic_write_json(tmp / PROVENANCE_FILE, provenance(started, utc_now()))
        discard_resume(out)  # the run folder is in place: nothing to resume
    finally:
        if logger is not None:
            logger.close()
        venv.close()
    return out
