"""vlv.threads: the intra-op thread cap that learners train under."""

from __future__ import annotations

import pytest
import torch

from vlv.threads import capped_threads, thread_cap


def test_cap_defaults_to_one_and_is_restored(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VLV_TORCH_THREADS", raising=False)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        with capped_threads() as n:
            assert n == 1 and torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_cap_never_raises_the_count(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VLV_TORCH_THREADS", "64")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with capped_threads() as n:
            assert n == 1
    finally:
        torch.set_num_threads(before)


def test_cap_restored_after_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VLV_TORCH_THREADS", "1")
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        with pytest.raises(RuntimeError), capped_threads():
            raise RuntimeError("boom")
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


@pytest.mark.parametrize("raw", ["0", "-2", "two", "1.5"])
def test_bad_value_names_the_variable(monkeypatch: pytest.MonkeyPatch, raw: str) -> None:
    monkeypatch.setenv("VLV_TORCH_THREADS", raw)
    with pytest.raises(ValueError, match="VLV_TORCH_THREADS"):
        thread_cap()
