"""vlv.sim: the procedural pybullet world (houses, grid, scene, agent, episodes, gym env).

Importing this package registers the gymnasium environment id ``vlv/ObjectNav-v0``
(entry point ``vlv.sim.env:ObjectNavEnv``); the heavy modules load only when used.
`gym.make("vlv/ObjectNav-v0")` with no arguments navigates the 15 E_train houses of world seed 0
(`split="train", world_seed=0`, 64 px, sparse reward); `houses=`, `house_seeds=` or `split=`
passed to `gym.make` take precedence over these defaults.
"""

from __future__ import annotations

ENV_ID = "vlv/ObjectNav-v0"
# Defaults of the registered id: the training split, where an RL user trains (never E_test).
ENV_DEFAULTS = {"split": "train", "world_seed": 0}


def _register() -> None:
    """Register ENV_ID with gymnasium once (no-op when gymnasium is missing or it is registered)."""
    try:
        import gymnasium
    except ImportError:  # pragma: no cover - gymnasium is a dependency
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="vlv.sim.env:ObjectNavEnv", kwargs=dict(ENV_DEFAULTS))


_register()
