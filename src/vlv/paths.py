"""Where the project's own files are: `CONF_DIR`, the Hydra config tree (`conf/` of the repository).

A leaf of the import layers (it imports nothing of vlv), so every package that composes or reads a
config file finds it the same way.
"""

from __future__ import annotations

from pathlib import Path

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
