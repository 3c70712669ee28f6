"""Initialise the RL policy from a behaviour cloning checkpoint (paper: "Behavior Cloning+RL": the BC
policy fine-tuned with RL).

`vlv.learn.bc.BCNet` is trunk -> average pool -> [features, goal one-hot] -> Linear+ReLU (`embed`) ->
recurrent core -> linear logits. The RL policy (`vlv.rl.policy.NavEncoder` with `sensors=rgb`,
`rgb_encoder=resnet`, then RecurrentPPO's LSTM and linear heads) has the same shape, so with a BC net
whose core is an LSTM (`model.rnn=lstm`, as the BC + RL rows train it) the whole policy carries over:
- encoder: every trunk parameter and BatchNorm statistic (`net.trunk.*` -> `features_extractor.rgb.trunk.*`)
  and the embedding (`net.embed.0.*` -> `features_extractor.fuse.0.*`);
- recurrent core: `net.core.*` -> `lstm_actor.*`, and the critic's LSTM starts as a copy of it;
- action head: the move-action rows of `net.out` -> `action_net` (the BC STOP logit has no counterpart in
  the move-only RL policy).
What cannot carry over, and so starts fresh, is recorded: the value head (BC has no value function); with
a GRU core (the paper's plain BC), also the core and the action head that reads it, as a GRU's gates do not
map onto an LSTM's. As in the paper, BC+RL uses RGB only (the BC policy never saw depth).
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


def _copy_lstm(lstm: torch.nn.Module, state: dict[str, torch.Tensor], prefix: str) -> int:
    own = lstm.state_dict()
    for k, v in own.items():
        theirs = state[prefix + k]
        if tuple(theirs.shape) != tuple(v.shape):
            raise ValueError(f"BC {prefix + k!r} has shape {tuple(theirs.shape)} but the policy's LSTM "
                             f"has {tuple(v.shape)}: set model.lstm_hidden and features_dim as the BC "
                             "hidden size")
        v.copy_(theirs)
    return len(own)


@torch.no_grad()
def init_from_bc(model: Any, path: str | Path) -> dict[str, Any]:
    """Copy the BC policy into `model.policy` where the networks match; returns what was carried over and
    what starts fresh, with why."""
    state, hparams, file = load_bc_state(path)
    policy = model.policy
    if not policy.share_features_extractor:
        raise ValueError("BC init expects RecurrentPPO's shared features extractor")
    extractor = policy.features_extractor
    mapping = bc_mapping(extractor, state)
    own = extractor.state_dict()
    for ours, theirs in mapping.items():
        own[ours].copy_(state[theirs])
    tensors = len(mapping)
    carried = ["encoder"]
    fresh = {"value_net": "the BC policy has no value function"}
    rnn = str(hparams.get("rnn", "gru"))
    if rnn == "lstm" and policy.lstm_actor.num_layers == 1:
        tensors += _copy_lstm(policy.lstm_actor, state, "net.core.")
        carried.append("lstm_actor")
        if policy.lstm_critic is not None:
            tensors += _copy_lstm(policy.lstm_critic, state, "net.core.")
            carried.append("lstm_critic (a copy of the BC core)")
        n_act = policy.action_net.out_features
        w, b = state["net.out.weight"], state["net.out.bias"]
        if w.shape[0] < n_act or w.shape[1] != policy.action_net.in_features:
            raise ValueError(f"BC action head {tuple(w.shape)} does not fit the policy's {n_act} actions on "
                             f"{policy.action_net.in_features} features")
        policy.action_net.weight.copy_(w[:n_act])
        policy.action_net.bias.copy_(b[:n_act])
        tensors += 2
        carried.append("action_net")
        if w.shape[0] > n_act:
            fresh["bc_stop_logit"] = "the move-only RL policy has no STOP action (dropped, not copied)"
    else:
        why = (f"the BC core is a {rnn.upper()}, whose gates do not map onto RecurrentPPO's LSTM "
               "(train BC with model.rnn=lstm)")
        fresh.update({"lstm_actor": why, "lstm_critic": why,
                      "action_net": "it reads the fresh recurrent state"})
    return {
        "path": str(file),
        "tensors": tensors,
        "bc_image_size": hparams.get("image_size"),
        "carried": carried,
        "reinitialised": sorted(fresh),
        "why_fresh": fresh,
    }
