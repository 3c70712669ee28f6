"""vlv.sim: the procedural pybullet world (houses, grid, scene, agent, episodes, gym env).

Importing this package registers the gymnasium environment id ``vlv/ObjectNav-v0``
(entry point ``vlv.sim.env:ObjectNavEnv``); the heavy modules load only when used.
"""

from __future__ import annotations

ENV_ID = "vlv/ObjectNav-v0"


def _register() -> None:
    """Register ENV_ID with gymnasium once (no-op when gymnasium is missing or it is registered)."""
    try:
        import gymnasium
    except ImportError:  # pragma: no cover - gymnasium is a dependency
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="vlv.sim.env:ObjectNavEnv")


_register()
