"""`vlv.studies.reach`: the tours' own reach statistics for true rewards, worked by hand on a 6-frame tour."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vlv.data.store import FrameStore
from vlv.studies.reach import main, reach_stats

G = 0.9


def _store(tmp_path, with_meta: bool = True) -> FrameStore:
    st = FrameStore.create(tmp_path / "s", source="syn", image_size=8, views=1)
    frames = np.zeros((6, 1, 8, 8, 3), np.uint8)
    dist = np.full((6, 5), 20.0, np.float32)       # classes 1-4: always far (outside the band)
    dist[:, 0] = [3.0, 2.5, 2.0, 0.5, 3.0, 9.0]    # class 0: one true-reward frame, t = 3
    visible = np.zeros((6, 5), bool)
    visible[1:4, 0] = True                         # in view at t = 1, 2, 3
    st.write_video("h1_t0000", frames, {"dist": dist, "visible": visible} if with_meta else None)
    return st


def test_reach_worked_by_hand(tmp_path) -> None:
    out = reach_stats(_store(tmp_path), gamma=G)
    # returns G_t = clip(r_t+1 + g G_t+1): t=0: g^2, t=1: g, t=2: 1, t=4: 0 (no later reward); t=5 has none
    # in the band (1.5, 8): t = 0, 1, 2, 4; visible there: t = 1, 2; hidden: t = 0, 4
    assert out["visible"] == {"frames": 2, "p_reach": 1.0, "mc_return": pytest.approx((G + 1.0) / 2)}
    assert out["hidden"] == {"frames": 2, "p_reach": 0.5, "mc_return": pytest.approx(G**2 / 2)}
    assert out["p_visible_given_near"] == 1.0  # the one reward frame shows its class
    narrow = reach_stats(_store(tmp_path / "b"), gamma=G, band=(2.2, 8.0))  # drops t = 2 (2.0 m)
    assert narrow["visible"]["frames"] == 1 and narrow["visible"]["mc_return"] == pytest.approx(G)


def test_reach_needs_simulator_metadata(tmp_path) -> None:
    with pytest.raises(ValueError, match="no 'visible'/'dist' metadata"):
        reach_stats(_store(tmp_path, with_meta=False))


def test_cli_takes_the_discount_of_a_run(tmp_path, capsys) -> None:
    from tests.conftest import compose_cfg, saved_run

    st = _store(tmp_path)
    run = saved_run(tmp_path / "run", ["scale=tiny", f"model.gamma={G}"])
    assert main([str(st.root), "--run", str(run)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["visible"]["mc_return"] == pytest.approx((G + 1.0) / 2) and out["gamma"] == G
    assert main([str(st.root)]) == 0                                        # the default run's discount
    assert json.loads(capsys.readouterr().out)["gamma"] == compose_cfg([]).model.gamma
