"""vlv.threads: the intra-op thread cap that learners train under."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import torch

from vlv.threads import capped_threads, pinned_threads, thread_cap


@pytest.fixture
def threads() -> Iterator[None]:
    """Leave torch's thread count as the test found it."""
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize(("cap", "start", "inside"), [(None, 2, 1), ("1", 2, 1), ("64", 1, 1), ("2", 2, 2)])
def test_cap_lowers_never_raises_and_is_restored(
    monkeypatch: pytest.MonkeyPatch, threads: None, cap: str | None, start: int, inside: int
) -> None:
    if cap is None:
        monkeypatch.delenv("VLV_TORCH_THREADS", raising=False)  # the default cap is 1
    else:
        monkeypatch.setenv("VLV_TORCH_THREADS", cap)
    torch.set_num_threads(start)
    with capped_threads() as n:
        assert n == inside == torch.get_num_threads()
    assert torch.get_num_threads() == start


def test_cap_restored_after_an_error(monkeypatch: pytest.MonkeyPatch, threads: None) -> None:
    monkeypatch.setenv("VLV_TORCH_THREADS", "1")
    torch.set_num_threads(2)
    with pytest.raises(RuntimeError), capped_threads():
        raise RuntimeError("boom")
    assert torch.get_num_threads() == 2


@pytest.mark.parametrize("raw", ["0", "-2", "two", "1.5"])
def test_bad_value_names_the_variable(monkeypatch: pytest.MonkeyPatch, raw: str) -> None:
    monkeypatch.setenv("VLV_TORCH_THREADS", raw)
    with pytest.raises(ValueError, match="VLV_TORCH_THREADS"):
        thread_cap()


def test_pinned_threads_sets_the_cap_and_restores(monkeypatch: pytest.MonkeyPatch, threads: None) -> None:
    monkeypatch.delenv("VLV_TORCH_THREADS", raising=False)
    torch.set_num_threads(1)
    with pinned_threads(2):
        assert torch.get_num_threads() == 2 and thread_cap() == 2
        with capped_threads() as n:  # a learner inside the run keeps the pinned count
            assert n == 2
    assert torch.get_num_threads() == 1 and thread_cap() == 1
    monkeypatch.setenv("VLV_TORCH_THREADS", "3")
    with pinned_threads(2):
        assert thread_cap() == 2
    assert thread_cap() == 3  # the user's own setting comes back
    with pinned_threads(None):
        assert thread_cap() == 3 and torch.get_num_threads() == 1


@pytest.mark.parametrize("bad", [0, -1, True, 1.5])
def test_pinned_threads_rejects_bad_counts(bad: object) -> None:
    with pytest.raises(ValueError, match="torch_threads"), pinned_threads(bad):  # type: ignore[arg-type]
        pass


def test_default_none_keeps_torchs_count(monkeypatch: pytest.MonkeyPatch, threads: None) -> None:
    monkeypatch.delenv("VLV_TORCH_THREADS", raising=False)
    torch.set_num_threads(2)
    with capped_threads(default=None) as n:   # torch's own count
        assert n == 2
    with capped_threads() as n:               # the learners' and PPO's default: one
        assert n == 1
    monkeypatch.setenv("VLV_TORCH_THREADS", "1")
    with capped_threads(default=None) as n:
        assert n == 1
    assert torch.get_num_threads() == 2
