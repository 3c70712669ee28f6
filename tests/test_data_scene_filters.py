"""The person (COCO Mask R-CNN) and outdoor (Places365 ResNet-18) frame filters, with weights made here.

No weights can be downloaded, so the tests build the torchvision architectures untrained and set their
last layers so that the answers are exact: a box classifier that calls every proposal a person (or
background), a scene head whose softmax is known in closed form, and one that separates a chosen
frame from the others along their features.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from torchvision.models import resnet18
from torchvision.models.detection import maskrcnn_resnet50_fpn

from vlv.data.filters import FilterConfig, FrameFilter, coco_person_scorer
from vlv.data.filters.maskrcnn import COCO_NUM_CLASSES, COCO_PERSON
from vlv.data.filters.places365 import CATEGORIES, NUM_PLACES, OUTDOOR, SceneClassifier, places_input
from vlv.data.ingest import filter_weights, ingest_videos
from vlv.data.sources.videofile import Mp4Writer
from vlv.data.store import file_sha256

OFF = {"dark_threshold": 0, "blur_threshold": 0, "duplicate_threshold": 0}


def texture(seed: int, blue: bool = False) -> np.ndarray:
    small = np.random.default_rng(seed).integers(40, 256, (12, 12, 3), dtype=np.uint8)
    if blue:  # a sky-like frame: the one the outdoor head is made to pick out
        small[..., :2] //= 4
        small[..., 2] = 255
    return cv2.resize(small, (96, 96), interpolation=cv2.INTER_NEAREST)


def write_video(path: Path, frames: list[np.ndarray], fps: int = 10) -> Path:
    with Mp4Writer(path, fps, (96, 96)) as w:
        for img in frames:
            for _ in range(fps):
                w.write(img)
    return path


def test_places_categories_follow_the_official_split():
    assert len(CATEGORIES) == NUM_PLACES and len(OUTDOOR) == 205  # io_places.txt: 160 indoor, 205 outdoor
    assert CATEGORIES[0] == "airfield" and CATEGORIES[-1] == "zen_garden"
    outdoor = {CATEGORIES[i] for i in OUTDOOR}
    assert {"street", "beach", "alley", "apartment_building/outdoor"} <= outdoor
    assert not {"bedroom", "kitchen", "living_room", "corridor"} & outdoor


def _places_weights(path: Path, bias: dict[int, float] | None = None, fc: torch.Tensor | None = None,
                    csail_layout: bool = False) -> Path:
    torch.manual_seed(0)
    m = resnet18(weights=None, num_classes=NUM_PLACES).eval()
    with torch.no_grad():
        m.fc.weight.zero_()
        m.fc.bias.zero_()
        if fc is not None:
            m.fc.weight.copy_(fc)
        for k, b in (bias or {}).items():
            m.fc.bias[k] = b
    state = m.state_dict()
    if csail_layout:  # as CSAIL ships resnet18_places365.pth.tar: DataParallel keys under "state_dict"
        state = {"epoch": 90, "state_dict": {f"module.{k}": v for k, v in state.items()}}
    torch.save(state, path)
    return path


def test_outdoor_mass_known_answers(tmp_path):
    img = texture(1)
    uniform = SceneClassifier(_places_weights(tmp_path / "u.pth", csail_layout=True), device="cpu")
    assert uniform.outdoor_mass(img) == pytest.approx(205 / 365, abs=1e-6)  # equal logits: 205 of 365
    street = SceneClassifier(_places_weights(tmp_path / "s.pth", {CATEGORIES.index("street"): 30.0}), "cpu")
    assert street.outdoor_mass(img) == pytest.approx(1.0, abs=1e-6)
    bedroom = SceneClassifier(_places_weights(tmp_path / "b.pth", {CATEGORIES.index("bedroom"): 30.0}), "cpu")
    assert bedroom.outdoor_mass(img) == pytest.approx(0.0, abs=1e-6)
    # the threshold is inclusive of the mass it is compared with: 0.5616 drops at 0.5, not at 0.6
    u = str(tmp_path / "u.pth")
    assert FrameFilter(FilterConfig(**OFF, outdoor_weights=u)).check(img) == "outdoor"
    assert FrameFilter(FilterConfig(**OFF, outdoor_weights=u, outdoor_threshold=0.6)).check(img) is None
    assert FrameFilter(FilterConfig(**OFF, outdoor_weights=u, outdoor_threshold=0)).check(img) is None  # off
    torch.save({"fc.weight": torch.zeros(10, 512)}, tmp_path / "bad.pth")
    with pytest.raises(ValueError, match="not a resnet18"):
        SceneClassifier(tmp_path / "bad.pth", "cpu")
    with pytest.raises(FileNotFoundError, match="outdoor_weights"):
        FilterConfig(outdoor_weights=str(tmp_path / "missing.pth"))


def _features(path: Path, frames: list[np.ndarray]) -> torch.Tensor:
    """The 512 pooled features the head of the classifier at `path` sees for each frame."""
    m = SceneClassifier(path, "cpu").model
    body = torch.nn.Sequential(*list(m.children())[:-1])
    with torch.no_grad():
        return torch.cat([body(places_input(f)).flatten(1) for f in frames])


def test_outdoor_frame_in_the_middle_is_dropped_and_splits_the_video(tmp_path):
    indoor = [texture(s) for s in (1, 2, 3, 4)]
    sky = texture(5, blue=True)
    base = _places_weights(tmp_path / "base.pth")
    f = _features(base, [*indoor, sky])
    d = f[4] - f[:4].mean(0)
    proj = f @ d
    cut = float((proj[:4].max() + proj[4]) / 2)
    scale = 20.0 / float(proj[4] - cut)
    assert float(proj[4] - proj[:4].max()) > 0.2 * float(proj[4].abs())  # a wide margin for the codec's noise
    # one outdoor unit fires along d; indoor units lead otherwise, so only the sky frame is outdoors
    street = CATEGORIES.index("street")
    fc = torch.zeros(NUM_PLACES, 512)
    fc[street] = scale * d
    bias = {i: 10.0 for i in range(NUM_PLACES) if i not in OUTDOOR}
    bias[street] = -scale * cut
    weights = _places_weights(tmp_path / "sky.pth", bias, fc)
    clf = SceneClassifier(weights, "cpu")
    assert clf.outdoor_mass(sky) > 0.99 and max(clf.outdoor_mass(x) for x in indoor) < 1e-3

    src = tmp_path / "v"
    write_video(src / "tour.mp4", [indoor[0], indoor[1], sky, indoor[2], indoor[3]])
    filters = FilterConfig(outdoor_weights=str(weights))
    st = ingest_videos(src, tmp_path / "s", image_size=32, sample_every_s=1.0, filters=filters, workers=1,
                       progress=False)
    (rec,) = json.loads((tmp_path / "s" / "manifest.json").read_text())["files"]
    assert rec["dropped"]["outdoor"] == 1 and rec["kept"] == 4 and rec["isolated"] == 0
    assert [s["frames"] for s in rec["segments"]] == [2, 2]
    assert [st.meta(v.name)["time_s"].tolist() for v in st.videos] == [[0.0, 1.0], [3.0, 4.0]]
    key = st.info["manifest"]["params"]["filters"]["outdoor_weights"]  # by content, not by path
    assert key == filter_weights(filters)["outdoor_weights"] == f"sha256:{file_sha256(weights)}"


def _maskrcnn_weights(path: Path, label: int) -> Path:
    """Mask R-CNN whose box head gives every proposal class `label` with softmax exp(10)/(exp(10)+90)."""
    torch.manual_seed(0)
    m = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=COCO_NUM_CLASSES)
    box = m.roi_heads.box_predictor
    with torch.no_grad():
        box.cls_score.weight.zero_()
        box.cls_score.bias.zero_()
        box.cls_score.bias[label] = 10.0
        box.bbox_pred.weight.zero_()  # boxes are the proposals themselves
        box.bbox_pred.bias.zero_()
    torch.save(m.state_dict(), path)
    return path


@pytest.fixture(scope="module")
def maskrcnn(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("maskrcnn")
    return {"person": _maskrcnn_weights(d / "person.pth", COCO_PERSON),
            "nobody": _maskrcnn_weights(d / "nobody.pth", 0)}


def test_person_score_known_answers(maskrcnn):
    img = texture(1)
    person = coco_person_scorer(str(maskrcnn["person"]), 64, maskrcnn["person"].stat().st_mtime_ns)
    assert person(img) == pytest.approx(math.exp(10) / (math.exp(10) + 90), abs=1e-4)
    nobody = coco_person_scorer(str(maskrcnn["nobody"]), 64, maskrcnn["nobody"].stat().st_mtime_ns)
    assert nobody(img) == 0.0  # person probability exp(0)/(exp(10)+90) is under the detector's 0.05 floor
    cfg = {**OFF, "person_min_size": 64}
    assert FrameFilter(FilterConfig(**cfg, person_weights=str(maskrcnn["person"]))).check(img) == "person"
    assert FrameFilter(FilterConfig(**cfg, person_weights=str(maskrcnn["nobody"]))).check(img) is None
    assert FrameFilter(FilterConfig(**cfg, person_weights=str(maskrcnn["person"]),
                                    person_threshold=0.999)).check(img) is None  # 0.9959 < 0.999


def test_person_drops_are_recorded_in_the_manifest(maskrcnn, tmp_path):
    src = tmp_path / "v"
    write_video(src / "tour.mp4", [texture(s) for s in (1, 2, 3, 4)])
    cfg = FilterConfig.from_mapping({"person_weights": str(maskrcnn["nobody"]), "person_min_size": 64})
    st = ingest_videos(src, tmp_path / "kept", image_size=32, sample_every_s=1.0, filters=cfg, workers=0,
                       progress=False)
    assert [v.length for v in st.videos] == [4]
    cfg = FilterConfig.from_mapping({"person_weights": str(maskrcnn["person"]), "person_min_size": 64})
    with pytest.warns(UserWarning, match="only 0 frame"), pytest.raises(ValueError, match="no frames kept"):
        ingest_videos(src, tmp_path / "gone", image_size=32, sample_every_s=1.0, filters=cfg, workers=0,
                      progress=False)
    man = json.loads((tmp_path / "gone" / "manifest.json").read_text())
    assert man["dropped"]["person"] == 4 and man["files"][0]["status"] == "skipped"


def test_v_yt_stage_key_names_filter_weights_by_content(tmp_path):
    from tests.conftest import compose_cfg
    from vlv.data.store import FrameStore
    from vlv.pipeline.cache import stage_info
    from vlv.pipeline.stages import Pipeline

    src = tmp_path / "videos"
    write_video(src / "tour.mp4", [texture(s) for s in (1, 2, 3)])
    weights = _places_weights(tmp_path / "indoor.pth", {CATEGORIES.index("bedroom"): 30.0})

    def data(*extra: str) -> tuple[dict, FrameStore]:
        cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", f"paths.root={tmp_path}", "logger=csv",
                           f"paths.output_dir={tmp_path / 'run'}", f"dataset.video_dir={src}",
                           "+dataset.workers=0", *extra])
        path = Pipeline(cfg, tmp_path / "run").get("data")
        return stage_info(path), FrameStore(path)

    plain, _ = data()
    first, st = data(f"+dataset.filters.outdoor_weights={weights}")
    assert first["key"] != plain["key"]
    assert st.info["manifest"]["dropped"]["outdoor"] == 0
    assert [v.length for v in st.videos] == [2]  # samples at 0 and 1.5 s
    moved = weights.rename(tmp_path / "b.pth")
    assert data(f"+dataset.filters.outdoor_weights={moved}")[0] == first  # the same weights elsewhere: a hit
