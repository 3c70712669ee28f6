"""Initialise the RL policy from a behaviour cloning checkpoint (paper: "Behavior Cloning+RL").

`vlv.learn.bc.BCNet` is trunk -> average pool -> [features, goal one-hot] -> Linear+ReLU (`embed`) ->
GRU -> logits. The RL policy (`vlv.rl.policy.NavEncoder` with `sensors=rgb`, `rgb_encoder=resnet`)
has the same trunk, pool and fused Linear+ReLU, then RecurrentPPO's LSTM and linear heads.
What is mapped: every trunk parameter and BatchNorm statistic (`net.trunk.*` ->
`features_extractor.rgb.trunk.*`) and the embedding (`net.embed.0.*` -> `features_extractor.fuse.0.*`).
What is re-initialised (documented choice): the recurrent cell, since a GRU's gates do not map onto an
LSTM's, and with it the action and value heads that read the recurrent state. As in the paper, BC+RL
uses RGB only (the BC policy never saw depth).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from vlv.checkpoints import load_checkpoint

BC_FILE = "bc.ckpt"


def load_bc_state(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any], Path]:
    """(state_dict, hyper_parameters, file) of a BC checkpoint (file, or a directory holding bc.ckpt)."""
    path = Path(path)
    if path.is_dir():
        path = path / BC_FILE
    ckpt = load_checkpoint(path, "behaviour cloning checkpoint")
    if not isinstance(ckpt, dict) or ckpt.get("vlv_learner") != "bc" or "state_dict" not in ckpt:
        raise ValueError(f"{path} is not a behaviour cloning checkpoint (vlv_learner != 'bc')")
    return ckpt["state_dict"], dict(ckpt.get("hyper_parameters", {})), path


def bc_mapping(extractor: torch.nn.Module, bc_state: dict[str, torch.Tensor]) -> dict[str, str]:
    """policy-extractor key -> BC key, for every tensor that is copied; raises ValueError on a mismatch."""
    if getattr(extractor, "sensors", None) != "rgb" or getattr(extractor, "rgb_kind", None) != "resnet":
        raise ValueError(
            "BC init needs model.sensors=rgb and model.rgb_encoder=resnet (the BC policy's inputs), "
            f"got sensors={getattr(extractor, 'sensors', None)!r}, "
            f"rgb_encoder={getattr(extractor, 'rgb_kind', None)!r}"
        )
    mapping: dict[str, str] = {}
    for key in extractor.state_dict():
        if key.startswith("rgb.trunk."):
            mapping[key] = "net.trunk." + key[len("rgb.trunk.") :]
        elif key.startswith("fuse.0."):
            mapping[key] = "net.embed.0." + key[len("fuse.0.") :]
    ours_trunk = {m[len("rgb.trunk.") :] for m in mapping if m.startswith("rgb.trunk.")}
    extra = [k for k in bc_state if k.startswith("net.trunk.") and k[len("net.trunk.") :] not in ours_trunk]
    if extra:
        raise ValueError(
            f"BC trunk has stages the policy lacks (e.g. {extra[0]!r}): set model.rgb_layers to match"
        )
    own = extractor.state_dict()
    for ours, theirs in mapping.items():
        if theirs not in bc_state:
            raise ValueError(
                f"BC checkpoint has no {theirs!r} for policy key {ours!r}: set model.rgb_arch, "
                "rgb_width and rgb_layers as the BC model (conf/model/bc.yaml: arch, width; 3 stages)"
            )
        if tuple(bc_state[theirs].shape) != tuple(own[ours].shape):
            raise ValueError(
                f"BC {theirs!r} has shape {tuple(bc_state[theirs].shape)} but policy {ours!r} has "
                f"{tuple(own[ours].shape)}: set model.rgb_arch/rgb_width as the BC arch/width and "
                "model.features_dim as the BC hidden size"
            )
    return mapping


@torch.no_grad()
def init_from_bc(model: Any, path: str | Path) -> dict[str, Any]:
    """Copy the BC encoder into `model.policy`'s features extractor; returns what was loaded."""
    state, hparams, file = load_bc_state(path)
    policy = model.policy
    if not policy.share_features_extractor:
        raise ValueError("BC init expects RecurrentPPO's shared features extractor")
    extractor = policy.features_extractor
    mapping = bc_mapping(extractor, state)
    own = extractor.state_dict()
    for ours, theirs in mapping.items():
        own[ours].copy_(state[theirs])
    return {
        "path": str(file),
        "tensors": len(mapping),
        "bc_image_size": hparams.get("image_size"),
        "reinitialised": ["lstm_actor", "lstm_critic", "action_net", "value_net"],
    }
