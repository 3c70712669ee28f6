"""Where the project's own files are, and where a run's files go.

`CONF_DIR` is the Hydra config tree (`conf/` of the repository). `new_dir` is the `${vlv_new_dir:BASE}`
resolver of `conf/hydra/default.yaml`: it creates BASE, or BASE-2, BASE-3, ... when that exists, so two
runs started in the same second take two folders. `route_caches` points the caches of the libraries a run
uses (W&B, matplotlib, torch hub, XDG) under `VLV_ROOT`. A leaf of the import layers (it imports nothing of
vlv), so every package that composes or reads a config file finds it the same way.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


def conf_file(group: str, name: str) -> dict[str, Any]:
    """`conf/<group>/<name>.yaml` as a plain dict (interpolations unresolved), less its `defaults` list (the
    schema line, vlv.schema): the keys of one option, for code that reads a group's file outside a compose."""
    path = CONF_DIR / group / f"{name}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"config file {path} missing (unknown {group} {name!r}?)")
    data = OmegaConf.to_container(OmegaConf.load(path))
    if not isinstance(data, dict):
        raise ValueError(f"config file {path} is not a mapping")
    return {str(k): v for k, v in data.items() if k != "defaults"}


def new_dir(base: str) -> str:
    """Create and return a folder that did not exist: `base`, else `base-2`, `base-3`, ... (mkdir is atomic,
    so of two processes asking for the same name at once exactly one gets it)."""
    path = Path(base)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = 1
    while True:
        candidate = path if n == 1 else path.with_name(f"{path.name}-{n}")
        try:
            candidate.mkdir()
        except FileExistsError:
            n += 1
            continue
        return str(candidate)


def register_run_dir_resolver() -> None:
    """Register `${vlv_new_dir:BASE}`. Cached (`use_cache`), as Hydra's `${now:...}` is: a run resolves its
    folder once, and a sweep's jobs inherit the sweep folder from the launcher's config cache."""
    if not OmegaConf.has_resolver("vlv_new_dir"):
        OmegaConf.register_new_resolver("vlv_new_dir", new_dir, use_cache=True)


# library caches, each a folder under <root>/.cache/ (set only where the user has not set them)
_CACHE_ENV = {
    "WANDB_DIR": "wandb",              # runs log to their run folder (save_dir); the rest lands here
    "WANDB_CACHE_DIR": "wandb/cache",
    "WANDB_CONFIG_DIR": "wandb/config",
    "WANDB_DATA_DIR": "wandb/data",
    "WANDB_ARTIFACT_DIR": "wandb/artifacts",
    "MPLCONFIGDIR": "matplotlib",
    "TORCH_HOME": "torch",
    "XDG_CACHE_HOME": "xdg",
    "VLV_TEXTURE_CACHE": "vlv/textures",
}


def route_caches(root: str | os.PathLike[str]) -> dict[str, str]:
    """Point every library cache a run writes (W&B's logs and settings, matplotlib's font cache, torch hub,
    the texture cache) at `<root>/.cache/...` unless the environment already names one; return what was set.
    Called by `vlv.train` before anything imports those libraries, so nothing of a run lands in `$HOME`."""
    cache = Path(root).resolve() / ".cache"
    chosen: dict[str, str] = {}
    for var, sub in _CACHE_ENV.items():
        if not os.environ.get(var):
            os.environ[var] = chosen[var] = str(cache / sub)
            Path(os.environ[var]).mkdir(parents=True, exist_ok=True)
    return chosen
