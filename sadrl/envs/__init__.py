"""sadrl's environments, registered with Gymnasium under the ``sadrl/`` namespace."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = ["DECOY_KWARGS", "ENV_IDS", "NATIVE_VEC_ENVS", "VECTOR_ENTRY_POINTS", "register_envs"]

ENV_IDS: tuple[str, ...] = (
    "sadrl/AdversarialGridWorld-v0",
    "sadrl/SharksAndMinnows-v0",
    "sadrl/DecoyGridWorld-v0",
)
#: The decoy-goal grid world: the paper's env with this many decoys (and its defaults).
DECOY_KWARGS: dict[str, int] = {"decoys": 2}


#: env id -> "module:class" of a natively batched SB3 VecEnv taking (num_envs, seed, **kwargs)
NATIVE_VEC_ENVS: dict[str, str] = {
    "sadrl/AdversarialGridWorld-v0": "sadrl.envs.grid_world_vec:AdversarialGridWorldVecEnv",
    "sadrl/SharksAndMinnows-v0": "sadrl.envs.sharks_minnows_vec:SharksAndMinnowsVecEnv",
    "sadrl/DecoyGridWorld-v0": "sadrl.envs.grid_world_vec:AdversarialGridWorldVecEnv",
}


#: env id -> "module:function" of its Gymnasium vector form (the ``vector_entry_point``)
VECTOR_ENTRY_POINTS: dict[str, str] = {
    "sadrl/AdversarialGridWorld-v0": "sadrl.envs.gym_vector:grid_world_vector",
    "sadrl/SharksAndMinnows-v0": "sadrl.envs.gym_vector:sharks_minnows_vector",
    "sadrl/DecoyGridWorld-v0": "sadrl.envs.gym_vector:grid_world_vector",
}


def register_envs() -> None:
    """Register sadrl's environments (idempotent; entry points are imported lazily).

    No ``max_episode_steps``: each env truncates its own episodes at ``max_steps`` (an env
    parameter, part of its dynamics), so the step limit lives in one place; the wrappers
    read it from ``env.unwrapped.max_episode_steps``. Each env's batched form is also its
    ``vector_entry_point`` (``gymnasium.make_vec(..., vectorization_mode=
    "vector_entry_point")``); arena i of it replays the single env for seed ``seed + i``.
    """
    entry_points = {
        ENV_IDS[0]: "sadrl.envs.grid_world:AdversarialGridWorldEnv",
        ENV_IDS[1]: "sadrl.envs.sharks_minnows:SharksAndMinnowsEnv",
        ENV_IDS[2]: "sadrl.envs.grid_world:AdversarialGridWorldEnv",
    }
    for env_id, entry_point in entry_points.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=VECTOR_ENTRY_POINTS[env_id],
                kwargs=dict(DECOY_KWARGS) if env_id == ENV_IDS[2] else {},
            )
