"""Real faults in data ingestion and the frame store (no mocks): SIGKILL mid-ingestion and
mid-write, then a rerun gives what one uninterrupted run gives; a write that fails part way
(RLIMIT_FSIZE) leaves the store readable and the next run completes it; a full disk while
fetching is a manifest line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests.test_data_fetch import FAST, server  # noqa: F401 - the local HTTP server fixture
from vlv.data.sources.videofile import write_pattern_video
from vlv.data.store import FrameStore

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO / "src"), "PYTHONHASHSEED": "0"}


def corpus(d: Path, n: int = 6) -> Path:
    for k in range(n):
        write_pattern_video(d / f"tour{k}.mp4", seconds=6 + 3 * k, fps=30, size=(128, 96), seed=k)
    (d / "notes.mp4").write_text("text")
    return d


def store_state(out: Path) -> tuple[list, list]:
    """What a run produced: the listed videos (name, length, content and frames hashes) and the
    manifest's per-file outcome (a resumed file counts as ingested)."""
    st = FrameStore(out)
    for v in st.videos:
        assert st.has(v.name, v.hash, verify=True), v.name
    videos = sorted((v.name, v.length, v.hash, v.frames_sha256) for v in st.videos)
    man = json.loads((out / "manifest.json").read_text())
    files = [(r["file"], "ingested" if r["status"] == "resumed" else r["status"], r.get("kept"))
             for r in man["files"]]
    return videos, files


def ingest_cmd(src: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "vlv.data.ingest", str(src), str(out), "image_size=48", *extra]


def listed(out: Path) -> int:
    try:
        return len(json.loads((out / "index.json").read_text())["videos"])
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return 0


def kill_when(proc: subprocess.Popen, ready, timeout: float = 120) -> None:
    t0 = time.monotonic()
    while not ready():
        if proc.poll() is not None:
            pytest.fail(f"process ended (rc {proc.returncode}) before the fault could be injected")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            pytest.fail("fault point never reached")
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)  # the job and its decoding workers, as a scheduler kills them
    proc.wait(timeout=30)


@pytest.mark.parametrize("codec", ["npy", "jpeg"])
def test_sigkill_during_ingestion_then_rerun_equals_one_run(tmp_path, codec):
    src = corpus(tmp_path / "v")
    subprocess.run(ingest_cmd(src, tmp_path / "once", f"codec={codec}"), env=ENV, check=True,
                   capture_output=True, timeout=300)
    out = tmp_path / "killed"
    proc = subprocess.Popen(ingest_cmd(src, out, f"codec={codec}"), env=ENV, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kill_when(proc, lambda: listed(out) >= 2)
    assert proc.returncode == -signal.SIGKILL
    assert 2 <= listed(out) < 6 and not (out / "manifest.json").exists()
    FrameStore(out)  # readable after the kill
    r = subprocess.run(ingest_cmd(src, out, f"codec={codec}"), env=ENV, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert store_state(out) == store_state(tmp_path / "once")
    statuses = [f["status"] for f in json.loads((out / "manifest.json").read_text())["files"]]
    assert statuses.count("resumed") >= 2
    leftovers = [p for sub in ("videos", "shards") if (out / sub).is_dir() for p in (out / sub).glob(".*")]
    assert not leftovers  # what the killed run left half-written is gone


WRITER = textwrap.dedent("""
    import sys
    import numpy as np
    from vlv.data.store import FrameStore

    st = FrameStore.create(sys.argv[1], source="syn", image_size=64, views=4, codec=sys.argv[2])
    for k in range(6):
        name = f"tour{k}"
        rng = np.random.default_rng(k)
        frames = rng.integers(0, 256, (60 + 10 * k, 4, 64, 64, 3), dtype=np.uint8)
        meta = {"action": rng.integers(0, 3, len(frames) - 1).astype(np.int8)}
        if not st.has(name, f"key{k}", verify=True):
            st.write_video(name, frames, meta, {"k": k}, content_hash=f"key{k}")
""")


def write_store(out: Path, codec: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", WRITER, str(out), codec], env=ENV, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, **kw)


@pytest.mark.parametrize("codec", ["npy", "jpeg"])
def test_sigkill_during_a_store_write_then_rerun_equals_one_run(tmp_path, codec):
    once = write_store(tmp_path / "once", codec)
    assert once.wait(timeout=300) == 0, once.stderr.read()
    out = tmp_path / "killed"
    proc = write_store(out, codec)
    sub = out / ("shards" if codec == "jpeg" else "videos")
    kill_when(proc, lambda: listed(out) >= 2 and sub.is_dir()
              and any(p.name.endswith(".building") and p.stat().st_size > 0 for p in sub.iterdir()))
    st = FrameStore(out)  # readable, and every listed video is whole
    assert 2 <= len(st) < 6 and all(st.has(v.name, v.hash, verify=True) for v in st.videos)
    rerun = write_store(out, codec)
    assert rerun.wait(timeout=300) == 0, rerun.stderr.read()
    a, b = FrameStore(out), FrameStore(tmp_path / "once")
    assert [v.to_json() for v in a.videos] == [v.to_json() for v in b.videos]
    assert not [p for p in sub.iterdir() if p.name.startswith(".")]  # the rewrite replaced the leftover


def test_write_failing_part_way_leaves_the_store_readable_and_the_next_run_completes(tmp_path):
    src = corpus(tmp_path / "v")
    subprocess.run(ingest_cmd(src, tmp_path / "once"), env=ENV, check=True, capture_output=True, timeout=300)
    # a file-size limit below the longest videos' frame files: their writes fail with EFBIG part way
    limited = textwrap.dedent("""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit then raises OSError
        resource.setrlimit(resource.RLIMIT_FSIZE, (50_000, resource.RLIM_INFINITY))
        from vlv.data.ingest.cli import main
        sys.exit(main(sys.argv[1:]))
    """)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-c", limited, str(src), str(out), "image_size=48"], env=ENV,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    files = {f["file"]: f for f in json.loads((out / "manifest.json").read_text())["files"]}
    failed = [f for f, rec in files.items() if "write failed" in rec.get("reason", "")]
    assert failed and all("File too large" in files[f]["reason"] for f in failed)
    assert 0 < sum(rec["status"] == "ingested" for rec in files.values()) < 6
    st = FrameStore(out)
    assert all(st.has(v.name, v.hash, verify=True) for v in st.videos)
    assert not [p for p in (out / "videos").iterdir() if p.name.startswith(".")]  # no partial files
    r = subprocess.run(ingest_cmd(src, out), env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert store_state(out) == store_state(tmp_path / "once")


def test_full_disk_while_fetching_is_a_manifest_line_and_keeps_earlier_files(tmp_path, server):  # noqa: F811
    urls = tmp_path / "urls.txt"
    urls.write_text(f"{server}/tour.webm\n{server}/full.mp4\n")
    small = (tmp_path / "www" / "tour.webm").stat().st_size
    big = (tmp_path / "www" / "full.mp4").stat().st_size
    assert small < big
    script = textwrap.dedent(f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({(small + big) // 2}, resource.RLIM_INFINITY))
        from vlv.data.sources.fetch import fetch_urls
        fetch_urls(sys.argv[1], sys.argv[2], {FAST!r}, progress=False)
    """)
    r = subprocess.run([sys.executable, "-c", script, str(urls), str(tmp_path / "out")], env=ENV,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    links = json.loads((tmp_path / "out" / "fetch_manifest.json").read_text())["links"]
    assert [x["status"] for x in links] == ["fetched", "failed"]
    assert "file too large" in links[1]["reason"].lower()
    assert (tmp_path / "out" / "videos" / links[0]["files"][0]).stat().st_size == small
