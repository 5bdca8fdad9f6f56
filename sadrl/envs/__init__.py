"""sadrl's environments, registered with Gymnasium under the ``sadrl/`` namespace."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = ["ENV_IDS", "NATIVE_VEC_ENVS", "REPLAYING_VEC_ENVS", "register_envs"]

ENV_IDS: tuple[str, ...] = (
    "sadrl/AdversarialGridWorld-v0",
    "sadrl/SharksAndMinnows-v0",
)


#: env id -> "module:class" of a natively batched SB3 VecEnv taking (num_envs, seed, **kwargs)
NATIVE_VEC_ENVS: dict[str, str] = {
    "sadrl/AdversarialGridWorld-v0": "sadrl.envs.grid_world_vec:AdversarialGridWorldVecEnv",
    "sadrl/SharksAndMinnows-v0": "sadrl.envs.sharks_minnows_vec:SharksAndMinnowsVecEnv",
}


#: Native VecEnvs whose arena i replays the single env's episode for seed ``seed + i``;
#: evaluation runs its episodes batched only on these (the batched grid world draws its
#: randomness for all arenas from one generator, so it is evaluated on the single env).
REPLAYING_VEC_ENVS: frozenset[str] = frozenset({"sadrl/SharksAndMinnows-v0"})


def register_envs() -> None:
    """Register sadrl's environments (idempotent; entry points are imported lazily).

    No ``max_episode_steps``: each env truncates its own episodes at ``max_steps`` (an env
    parameter, part of its dynamics), so the step limit lives in one place; the wrappers
    read it from ``env.unwrapped.max_episode_steps``.
    """
    if ENV_IDS[0] not in registry:
        register(
            id=ENV_IDS[0],
            entry_point="sadrl.envs.grid_world:AdversarialGridWorldEnv",
        )
    if ENV_IDS[1] not in registry:
        register(
            id=ENV_IDS[1],
            entry_point="sadrl.envs.sharks_minnows:SharksAndMinnowsEnv",
        )
