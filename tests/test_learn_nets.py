"""Q-network shapes (1 and 4 views), normalisation, local pretrained weights, channels_last."""

from __future__ import annotations

import pytest
import torch
import torchvision

from vlv.learn.nets import QNet, make_trunk, to_float


def test_to_float_normalises_each_view_with_imagenet_statistics():
    x = torch.full((2, 12, 4, 4), 255, dtype=torch.uint8)
    y = to_float(x)
    assert y.dtype == torch.float32 and y.shape == x.shape
    assert torch.allclose(y[:, 0], torch.full((2, 4, 4), (1 - 0.485) / 0.229))
    assert torch.allclose(y[:, 3], y[:, 0]) and torch.allclose(y[:, 11], y[:, 2])   # views repeat stats
    with pytest.raises(ValueError, match="uint8"):
        to_float(torch.zeros(1, 3, 4, 4))
    with pytest.raises(ValueError, match="3\\*views"):
        to_float(torch.zeros(1, 4, 4, 4, dtype=torch.uint8))


def test_paper_qnet_is_resnet18_minus_last_block_with_the_papers_head():
    net = QNet("paper", image_size=64)
    assert net.trunk.out_channels == 256 and not hasattr(net.trunk, "layer4")
    assert net.conv[0].out_channels == 64 and net.conv[0].kernel_size == (3, 3)
    linears = [m for m in net.head if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linears] == [512, 256, 15]
    q = net(torch.zeros(2, 3, 64, 64, dtype=torch.uint8))
    assert q.shape == (2, 3, 5)


def test_four_views_share_one_trunk():
    net = QNet("small", width=4, image_size=16, views=4).eval()
    x = torch.randint(0, 256, (3, 12, 16, 16), dtype=torch.uint8)
    assert net(x).shape == (3, 3, 5)
    assert net.conv[0].in_channels == 4 * net.trunk.out_channels
    # permuting the views changes the output (the head knows which direction is which)
    perm = torch.cat([x[:, 3:], x[:, :3]], 1)
    assert not torch.allclose(net(x), net(perm))
    with pytest.raises(ValueError, match="views=4"):
        net(torch.zeros(1, 3, 16, 16, dtype=torch.uint8))


def test_late_fusion_gives_each_view_the_whole_head_conv():
    """`fusion="late"`: each view goes through the shared trunk and the shared 3x3 conv on its own, and
    the FC layers see the 4 flattened maps side by side (4x a single view's width). One view: no change."""
    net = QNet("small", width=4, image_size=16, views=4, fusion="late").eval()
    one = QNet("small", width=4, image_size=16, views=1).eval()
    assert net.conv[0].in_channels == net.trunk.out_channels
    assert net.head[1].in_features == 4 * one.head[1].in_features
    x = torch.randint(0, 256, (3, 12, 16, 16), dtype=torch.uint8)
    with torch.no_grad():
        per_view = [net.conv(net.trunk(to_float(x[:, 3 * v: 3 * v + 3]))).flatten(1) for v in range(4)]
        want = net.head(torch.cat(per_view, 1)).view(3, 3, 5)
        assert torch.allclose(net(x), want, atol=1e-5)
        assert not torch.allclose(net(x), net(torch.cat([x[:, 3:], x[:, :3]], 1)))   # order matters
    same = QNet("small", width=4, image_size=16, views=1, fusion="late")
    assert [p.shape for p in same.parameters()] == [p.shape for p in one.parameters()]
    with pytest.raises(ValueError, match="fusion"):
        QNet("small", width=4, image_size=16, views=4, fusion="middle")


def test_local_pretrained_weights_load_and_bad_files_fail(tmp_path):
    ref = torchvision.models.resnet18(weights=None)
    path = tmp_path / "r18.pt"
    torch.save(ref.state_dict(), path)
    trunk = make_trunk("paper", pretrained_path=str(path))
    assert torch.equal(trunk.layer3[1].conv2.weight, ref.layer3[1].conv2.weight)
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        make_trunk("paper", pretrained_path=str(tmp_path / "missing.pt"))
    with pytest.raises(ValueError, match="width"):
        make_trunk("small", width=16, pretrained_path=str(path))    # shapes do not fit a narrow trunk
    torch.save({"conv1.weight": torch.zeros(1)}, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="missing keys"):
        make_trunk("paper", pretrained_path=str(tmp_path / "bad.pt"))


def test_channels_last_gives_the_same_values():
    torch.manual_seed(0)
    a = QNet("small", width=4, image_size=16).eval()
    b = QNet("small", width=4, image_size=16).eval()
    b.load_state_dict(a.state_dict())
    b.to(memory_format=torch.channels_last)
    x = torch.randint(0, 256, (2, 3, 16, 16), dtype=torch.uint8)
    assert torch.allclose(a(x), b(x), atol=1e-5)


def test_compile_option_compiles_only_for_fitting_and_keeps_checkpoint_keys():
    """`model.compile`: the nets are compiled in place at fit start (nothing compiles until a forward),
    so the state dict a checkpoint stores has the eager learner's keys; other stages stay eager."""
    from vlv.bench.learn import parse_setting
    from vlv.learn.dqn import DQNLearner

    eager = DQNLearner(arch="small", image_size=32)
    learner = DQNLearner(arch="small", image_size=32, compile=True)
    learner.setup("validate")
    assert learner.net._compiled_call_impl is None
    learner.setup("fit")
    assert learner.net._compiled_call_impl is not None and learner.target_net._compiled_call_impl is not None
    assert list(learner.state_dict()) == list(eager.state_dict())
    assert parse_setting("eager") == set()
    assert parse_setting("channels_last+bf16") == {"channels_last", "bf16"}
    with pytest.raises(ValueError, match="flags joined"):
        parse_setting("channels_last+fast")
