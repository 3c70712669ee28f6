"""Typed schemas of the config groups: model, nav, detector, logger (the groups that build objects),
eval, sim, inverse, actions, pretrain, dataset, reward, ablation and scale.

Each `conf/<group>/<name>.yaml` starts from one of these (`defaults: [/schema/<group>/<kind>@_here_]`),
so Hydra checks it at compose time: a key the schema lacks (a typo in a YAML file or an experiment)
and a value of the wrong type fail before anything runs. The schemas hold types only; every value
lives in the YAML file (fields left `???` are reported by `vlv.config.validate`). `_target_` names
what the config builds; `hydra.utils.instantiate` (or `get_method`) builds it.

`import vlv` registers them in Hydra's ConfigStore, so any compose over `conf/` finds them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from omegaconf import MISSING, OmegaConf


@dataclass
class TrainingSchema:
    """What every offline learner's training loop reads (vlv.learn.fit); not constructor arguments."""

    _target_: str = MISSING   # the LightningModule class
    name: str = MISSING       # the learner's name in tables and cache keys
    steps: int = MISSING
    batch_size: int = MISSING
    ckpt_every: int = MISSING
    snapshots: list[int] = MISSING
    num_workers: int = MISSING


TRAINING_KEYS = frozenset(f.name for f in fields(TrainingSchema))


@dataclass
class ValueLearnerSchema(TrainingSchema):
    """td0, mc, strong: vlv.learn.base.ValueLearner's constructor keys."""

    arch: str = MISSING
    width: int = MISSING
    views: int = MISSING
    fusion: str = MISSING
    lr: float = MISSING
    gamma: float = MISSING
    target_sync: int = MISSING
    tau: float = MISSING
    loss: str = MISSING
    channels_last: bool = MISSING
    compile: bool = MISSING
    pretrained_path: str | None = MISSING
    trunk: str = MISSING      # finetune | frozen (vlv.learn.features)


@dataclass
class DQNSchema(ValueLearnerSchema):
    """dqn: Double DQN's own keys on top of a value learner's."""

    double: bool = MISSING
    return_bound: bool = MISSING
    n_step: int = MISSING


@dataclass
class StrongVLVSchema(DQNSchema):
    """strong_vlv: the weight of the Q-learning loss beside the strong one."""

    vlv_weight: float = MISSING


@dataclass
class BCSchema(TrainingSchema):
    """bc: vlv.learn.bc.BCLearner's constructor keys."""

    arch: str = MISSING
    width: int = MISSING
    views: int = MISSING
    lr: float = MISSING
    bc_horizon: int = MISSING
    hidden: int = MISSING
    rnn: str = MISSING
    with_stop: bool = MISSING
    pretrained_path: str | None = MISSING


@dataclass
class NoModelSchema:
    """none: no learned value (the classical baselines)."""

    name: str = MISSING
    views: int = MISSING


@dataclass
class PPOSchema:
    """ppo: end-to-end RL (vlv.rl.ppo.build_model builds the RecurrentPPO)."""

    _target_: str = MISSING
    name: str = MISSING
    sensors: str = MISSING
    rgb_encoder: str = MISSING
    rgb_arch: str = MISSING
    rgb_width: int = MISSING
    rgb_layers: int = MISSING
    cnn_dim: int = MISSING
    features_dim: int = MISSING
    lstm_hidden: int = MISSING
    pretrained_path: str | None = MISSING
    init: str | None = MISSING
    bc: Any = None            # the BC learner config that initialises BC + RL (a BCSchema when set)
    env_splits: list[str] = MISSING
    reward: str = MISSING
    success_reward: float = MISSING
    slack: float = MISSING
    allow_stop: bool = MISSING
    max_steps: int = MISSING
    paper_frames: int = MISSING   # the paper's frame budget for this row (scale.rl decides what runs)
    frames: int = MISSING
    n_envs: int = MISSING
    lr: float = MISSING
    n_steps: int = MISSING
    n_minibatches: int = MISSING
    n_epochs: int = MISSING
    gamma: float = MISSING
    gae_lambda: float = MISSING
    clip_range: float = MISSING
    ent_coef: float = MISSING
    vf_coef: float = MISSING
    max_grad_norm: float = MISSING
    device: str = MISSING
    deterministic: bool = MISSING


@dataclass
class NavSchema:
    """The hierarchical policy's weights and geometry (vlv.nav.params.NavParams)."""

    _target_: str = MISSING
    name: str = MISSING
    l1: float = MISSING
    l2: float = MISSING
    l3: float = MISSING
    k: int = MISSING
    spread_deg: float = MISSING
    goal_min: float = MISSING
    goal_max: float = MISSING
    goal_fallback_min: float = MISSING
    node_min_sep: float = MISSING
    goal_tolerance: float = MISSING
    too_far_ratio: float = MISSING
    map_size: float = MISSING
    map_resolution: float = MISSING
    max_range: float = MISSING


@dataclass
class OursDetectorSchema:
    """ours: the segmentation detector trained on E_external renders (vlv.labels.detector)."""

    _target_: str = MISSING   # the function that builds the detector's stage directory
    name: str = MISSING
    arch: str = MISSING
    width: int = MISSING
    depth: int = MISSING
    stem_stride: int = MISSING
    channels_last: bool = MISSING
    lr: float = MISSING
    weight_decay: float = MISSING
    class_weight_power: float = MISSING
    class_weight_cap: float = MISSING
    images: int = MISSING
    steps: int = MISSING
    batch: int = MISSING
    split: str = MISSING
    houses: int = MISSING
    image_size: int = MISSING
    look_at_prob: float = MISSING
    score_topk: float = MISSING
    mask_threshold: float = MISSING
    min_area: float = MISSING
    eval_images: int = MISSING
    renderer: str = MISSING
    seed: int = MISSING


@dataclass
class CocoDetectorSchema:
    """coco_maskrcnn: torchvision Mask R-CNN with COCO weights from a local file (vlv.labels.coco)."""

    _target_: str = MISSING
    name: str = MISSING
    weights_path: str | None = MISSING
    min_size: int = MISSING
    max_size: int = MISSING
    batch_size: int = MISSING
    score_threshold: float = MISSING
    detections_per_img: int = MISSING
    mask_threshold: float = MISSING
    eval_images: int = MISSING


@dataclass
class WandbSchema:
    project: str = MISSING
    mode: str = MISSING       # offline | online | disabled
    group: str = MISSING
    tags: list[str] = MISSING


@dataclass
class LoggerSchema:
    """The Lightning loggers of each training stage (vlv.tracking.make_loggers, built partially)."""

    _target_: str = MISSING
    _partial_: bool = True
    wandb: WandbSchema | None = MISSING
    csv: bool = MISSING
    tensorboard: bool = MISSING


@dataclass
class EvalSchema:
    """ObjectGoal evaluation (vlv.evaluate): stop settings, episodes, intervals, what the agent is given."""

    stop: str = MISSING
    tau: float = MISSING
    d_grid: list[float] = MISSING
    calib_episodes: int = MISSING
    workers: int = MISSING
    max_steps: int = MISSING
    episodes: int = MISSING
    split: str = MISSING
    classes: list[str] | None = MISSING
    bootstrap: int = MISSING
    spl_reference: str = MISSING
    seed: int = MISSING
    step_policy: str = MISSING
    value_fn: str = MISSING
    oracle_gamma: float = MISSING
    detector: str = MISSING
    pictures: int = MISSING


@dataclass
class SimSchema:
    """The house generator and renderer (vlv.sim)."""

    world_seed: int = MISSING
    renderer: str = MISSING
    image_size: int = MISSING
    grid_resolution: float = MISSING
    rooms: list[int] = MISSING
    one_finish: float = MISSING
    style: str = MISSING
    splits: dict[str, int] = MISSING


@dataclass
class InverseSchema:
    """The inverse model psi (vlv.labels.inverse)."""

    trunk_layers: int = MISSING
    width: int = MISSING
    conv_channels: int = MISSING
    fc_hidden: int = MISSING
    pool: int = MISSING
    lr: float = MISSING
    weight_decay: float = MISSING
    pretrained_path: str | None = MISSING
    channels_last: bool = MISSING
    steps: int = MISSING
    batch: int = MISSING
    val_fraction: float = MISSING
    val_every_n_epochs: int = MISSING
    view: int = MISSING
    num_workers: int = MISSING
    seed: int = MISSING


@dataclass
class InverseActionsSchema:
    """actions=inverse: the inverse model psi labels the videos' actions (the paper; the `inverse` group)."""

    source: str = MISSING


@dataclass
class LatentActionsSchema:
    """actions=latent: K latent actions learnt from the videos alone (vlv.labels.latent, LAQ)."""

    source: str = MISSING
    k: int = MISSING
    target_size: int = MISSING
    eps: float = MISSING
    restart_every: int = MISSING
    restart_ratio: float = MISSING
    init_noise: float = MISSING
    lr: float = MISSING
    steps: int = MISSING
    batch: int = MISSING
    view: int = MISSING
    num_workers: int = MISSING
    eval_pairs: int = MISSING
    seed: int = MISSING


@dataclass
class NoPretrainSchema:
    name: str = MISSING


@dataclass
class SegPretrainSchema:
    """Trunk pretraining on E_external segmentation (vlv.labels.pretrain), the ImageNet stand-in."""

    name: str = MISSING
    split: str = MISSING
    houses: int = MISSING
    images: int = MISSING
    steps: int = MISSING
    batch: int = MISSING
    eval_images: int = MISSING
    lr: float = MISSING
    weight_decay: float = MISSING
    channels_last: bool = MISSING
    class_weight_power: float = MISSING
    class_weight_cap: float = MISSING
    room_types: bool = MISSING
    look_at_prob: float = MISSING
    renderer: str = MISSING
    seed: int = MISSING


@dataclass
class InteractionDatasetSchema:
    """dataset=interaction: random-action robot data in E_train with true actions (trains psi)."""

    name: str = MISSING
    split: str = MISSING
    n_houses: int = MISSING
    n_frames: int = MISSING
    action_probs: list[float] = MISSING
    episode_len: list[int] = MISSING
    seed: int = MISSING
    workers: int = MISSING


@dataclass
class SynDatasetSchema:
    """dataset=syn: V_syn, noisy shortest-path tours of E_video with true actions (vlv.data.sources.tours)."""

    name: str = MISSING
    split: str = MISSING
    n_houses: int = MISSING
    tours_per_house: int = MISSING
    noise_prob: float = MISSING
    min_geodesic: float = MISSING
    max_geodesic: float = MISSING
    visible_fraction: float = MISSING
    seed: int = MISSING
    workers: int = MISSING


@dataclass
class VideographerSchema:
    """How the walkthrough's camera moves (vlv.data.sources.videographer); [lo, hi] pairs are ranges."""

    speed: list[float] = MISSING
    height: list[float] = MISSING
    hfov: list[float] = MISSING
    pitch_deg: list[float] = MISSING
    pitch_jitter_deg: float = MISSING
    roll_jitter_deg: float = MISSING
    bob_m: float = MISSING
    turn_rate_deg: float = MISSING
    pan_rate_deg: list[float] = MISSING
    pan_deg: list[float] = MISSING
    pause_s: list[float] = MISSING
    pause_prob: float = MISSING


@dataclass
class WalkthroughDatasetSchema:
    """dataset=walkthrough: E_video filmed like a phone walkthrough, written as .mp4 (the V_yt stand-in)."""

    name: str = MISSING
    split: str = MISSING
    n_houses: int = MISSING
    videos: int = MISSING
    seconds: int = MISSING       # whole seconds
    fps: int = MISSING
    render_every: int = MISSING
    width: int = MISSING
    height: int = MISSING
    seed: int = MISSING
    workers: int = MISSING
    videographer: VideographerSchema = MISSING


@dataclass
class FramesFilterSchema:
    """The frame filters of ingestion (vlv.data.filters); optional weights files are added with `+`."""

    dark_threshold: float = MISSING
    blur_threshold: float = MISSING
    duplicate_threshold: float = MISSING
    person_threshold: float = MISSING
    analysis_size: int = MISSING


@dataclass
class YtDatasetSchema:
    """dataset=yt: a folder of videos ingested into a frame store (vlv.data.ingest). The optional keys
    (store_dir, codec, quality, workers, filters.*_weights) are absent unless added with `+`, so that
    a default run's stage keys hold only what it sets."""

    name: str = MISSING
    video_dir: str | None = MISSING
    sample_every_s: float = MISSING
    extensions: list[str] = MISSING
    min_frames: int = MISSING
    filters: FramesFilterSchema = MISSING
    person_detector: str | None = MISSING


@dataclass
class DetectorRewardSchema:
    """reward=detector (and all_detections): goal labels from the detector's scores (vlv.labels.rewards)."""

    source: str = MISSING
    rule: str = MISSING
    quantile: float = MISSING
    fires_at: float = MISSING
    thresholds: list[float] = MISSING
    views: list[int] = MISSING


@dataclass
class TrueDetectionsRewardSchema:
    """reward=true_detections: r^c = 1 where the simulator sees class c (V_syn only)."""

    source: str = MISSING


@dataclass
class TrueRewardsRewardSchema:
    """reward=true_rewards: r^c = 1 within `success_distance` of an instance of c (V_syn only)."""

    source: str = MISSING
    success_distance: float = MISSING


@dataclass
class AblationSchema:
    """The `ablation` block of conf/ablation/*.yaml. A Table S6 row gives its label and place (order);
    `none` is no row, so those two are null there."""

    name: str = MISSING
    true_actions: bool = MISSING
    label: str | None = None
    order: float | None = None


@dataclass
class HousesSchema:
    train: int = MISSING
    test: int = MISSING
    video: int = MISSING
    external: int = MISSING


@dataclass
class StepsBatchSchema:
    steps: int = MISSING
    batch: int = MISSING


@dataclass
class ScaleInverseSchema(StepsBatchSchema):
    """psi's budget; trunk_layers and width are the paper scale's (the YAML of `inverse` reads them with
    `oc.select`, so a scale without them keeps conf/inverse/default.yaml's)."""

    trunk_layers: int | None = MISSING
    width: int | None = MISSING


@dataclass
class ScaleImagesSchema(StepsBatchSchema):
    images: int = MISSING
    eval_images: int = MISSING


@dataclass
class ScaleLearnerSchema(StepsBatchSchema):
    """The value learners' budget, and the trunk mode it affords (finetune, or frozen: the trunk's features
    computed once per frame, so 100K+ updates fit a CPU); conf/model files read it as `model.trunk`."""

    trunk: str = MISSING


@dataclass
class ScaleWalkthroughSchema:
    videos: int = MISSING
    seconds: int = MISSING       # whole seconds
    render_every: int = MISSING
    width: int = MISSING
    height: int = MISSING


@dataclass
class ScaleNetSchema:
    arch: str = MISSING


@dataclass
class ScalePPOSchema:
    rgb_arch: str = MISSING
    rgb_width: int = MISSING
    cnn_dim: int = MISSING
    hidden: int = MISSING
    n_envs: int = MISSING
    rollout: int = MISSING


@dataclass
class ScaleRLSchema:
    frames: int | None = MISSING
    paper_up_to: int | None = MISSING


@dataclass
class ScaleSchema:
    """Sizes (conf/scale/{tiny,small,medium,paper}.yaml): houses, frames, steps, batches, and the learners'
    trunk mode the budget affords (`learner.trunk`); never the method otherwise."""

    name: str = MISSING
    image_size: int = MISSING
    houses: HousesSchema = MISSING
    interaction_frames: int = MISSING
    tours_per_house: int = MISSING
    walkthrough: ScaleWalkthroughSchema = MISSING
    net: ScaleNetSchema = MISSING
    inverse: ScaleInverseSchema = MISSING
    latent: StepsBatchSchema | None = MISSING
    detector: ScaleImagesSchema = MISSING
    pretrain: ScaleImagesSchema = MISSING
    learner: ScaleLearnerSchema = MISSING
    bc: StepsBatchSchema = MISSING
    ppo: ScalePPOSchema = MISSING
    rl: ScaleRLSchema = MISSING
    test_episodes: int = MISSING
    calib_episodes: int = MISSING
    max_steps: int = MISSING


SCHEMAS: dict[str, dict[str, type]] = {
    "model": {"value_learner": ValueLearnerSchema, "dqn": DQNSchema, "strong_vlv": StrongVLVSchema,
              "bc": BCSchema, "none": NoModelSchema, "ppo": PPOSchema},
    "nav": {"nav": NavSchema},
    "detector": {"ours": OursDetectorSchema, "coco_maskrcnn": CocoDetectorSchema},
    "logger": {"logger": LoggerSchema},
    "eval": {"eval": EvalSchema},
    "sim": {"sim": SimSchema},
    "inverse": {"inverse": InverseSchema},
    "actions": {"inverse": InverseActionsSchema, "latent": LatentActionsSchema},
    "pretrain": {"none": NoPretrainSchema, "seg": SegPretrainSchema},
    "dataset": {"interaction": InteractionDatasetSchema, "syn": SynDatasetSchema,
                "walkthrough": WalkthroughDatasetSchema, "yt": YtDatasetSchema},
    "reward": {"detector": DetectorRewardSchema, "true_detections": TrueDetectionsRewardSchema,
               "true_rewards": TrueRewardsRewardSchema},
    "ablation": {"ablation": AblationSchema},
    "scale": {"scale": ScaleSchema},
}


def rl_frames(paper_frames: int, frames: int | None, paper_up_to: int | None) -> int:
    """The frames an RL row trains for at a scale: the paper's own budget when it is at most
    `paper_up_to` (None: always), else the scale's `frames` (`${vlv_rl_frames:...}`, conf/model/ppo.yaml)."""
    if paper_up_to is None or int(paper_frames) <= int(paper_up_to):
        return int(paper_frames)
    if frames is None:
        raise ValueError(f"scale.rl.frames is null, but paper_frames={paper_frames} is above "
                         f"paper_up_to={paper_up_to}")
    return int(frames)


def register() -> None:
    """Store every schema as `schema/<group>/<kind>` in Hydra's ConfigStore and the `vlv_rl_frames`
    resolver in OmegaConf (idempotent)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    for group, kinds in SCHEMAS.items():
        for kind, node in kinds.items():
            cs.store(group=f"schema/{group}", name=kind, node=node)
    if not OmegaConf.has_resolver("vlv_rl_frames"):
        OmegaConf.register_new_resolver("vlv_rl_frames", rl_frames)


_ABSENT = object()


def plain(cfg: Any, key: str) -> Any:
    """The resolved plain-Python value at dotted `key` of a config (DictConfig or dict); a KeyError
    naming the key when it is absent (null is a value: None). No fallback default: the value lives in
    conf/, and a config without it is an error, not a silent guess."""
    v = OmegaConf.select(cfg if OmegaConf.is_config(cfg) else OmegaConf.create(cfg), key, default=_ABSENT)
    if v is _ABSENT:
        raise KeyError(f"config has no key {key!r} (compose it from conf/, e.g. via vlv.train)")
    return OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
