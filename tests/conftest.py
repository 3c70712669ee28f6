"""Shared test helpers: compose the project's Hydra config the way `python -m vlv.train` does."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Tests run their tiny nets on one torch thread (restored after): on a 2-core machine shared with
    DataLoader workers and environment processes, two intra-op threads ran them up to 10x slower."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="session")
def houses():
    """Fifty generated houses (seeds 0..49), shared by the house-generator test modules."""
    from vlv.sim.generate import generate_house

    return [generate_house(s) for s in range(50)]


def compose_cfg(overrides: list[str], config_name: str = "train") -> DictConfig:
    """The composed (unresolved) config for the given command-line overrides."""
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name=config_name, overrides=overrides)


@pytest.fixture
def tiny_cfg(tmp_path: Path):
    """A factory of scale=tiny configs whose cache and outputs live in the test's temp folder."""

    def make(*overrides: str) -> DictConfig:
        return compose_cfg(
            [
                "scale=tiny",
                f"paths.root={tmp_path}",
                f"paths.output_dir={tmp_path / 'run'}",
                "logger=csv",
                *overrides,
            ]
        )

    return make
