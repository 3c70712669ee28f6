"""`python -m vlv.data.sources.fetch URLS.txt OUT_DIR [key=value ...]`: video links -> files -> a frame store.

Downloads each link of URLS.txt (one per line; blank lines and `#` comments ignored) with yt-dlp
into `OUT_DIR/videos/`, then ingests that folder into `OUT_DIR/store` (`vlv.data.ingest`, the
same key=value options: image_size, codec, workers, sample_every_s, filters.*, ...).

- Resumable: a link whose file is already in `OUT_DIR/videos` (yt-dlp's download archive,
  `OUT_DIR/archive.txt`) is not fetched again; an interrupted download continues from its `.part`
  file. Files are named `<sha256(link)[:12]>-<id>.<ext>`, so links never collide.
- Polite: `rate_limit` (bytes/s, default 2 MB/s), `retries` per download (default 3, with
  exponential back-off from `retry_sleep_s`), `sleep_s` between downloads (default 1),
  `socket_timeout_s` (30).
- `format` picks the stream (default: best at most 480 p, which is more than 224 px needs).
- `OUT_DIR/fetch_manifest.json` lists every link: `fetched` (file, bytes), `already` (from an
  earlier run), or `failed` with the reason (broken link, HTTP 403/404 for a private or removed
  video, a truncated download, a full disk). A failure never removes a file already fetched.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any, cast

from vlv.data.ingest.cli import main as ingest_main
from vlv.fileio import atomic_write

FETCH_DEFAULTS: dict[str, Any] = {
    "rate_limit": 2_000_000,
    "retries": 3,
    "retry_sleep_s": 1.0,
    "sleep_s": 1.0,
    "socket_timeout_s": 30.0,
    "format": "bv*[height<=480]+ba/b[height<=480]/bv*+ba/b",
    "ingest": True,
}


def read_urls(path: str | os.PathLike[str]) -> list[str]:
    """Links in a text file, in order, without blanks, comments or repeats."""
    seen: dict[str, None] = {}
    for line in Path(path).read_text().splitlines():
        url = line.split("#", 1)[0].strip() if not line.lstrip().startswith("#") else ""
        if url:
            seen.setdefault(url, None)
    return list(seen)


def url_prefix(url: str) -> str:
    return hashlib.sha256(url.encode()).hexdigest()[:12]


def finished_files(videos: Path, url: str) -> list[str]:
    """Complete files fetched from `url` (named by its prefix; partial downloads excluded)."""
    pre = url_prefix(url) + "-"
    return sorted(p.name for p in videos.iterdir() if p.is_file() and p.name.startswith(pre)
                  and not p.name.endswith((".part", ".ytdl", ".temp")) and ".part-Frag" not in p.name)


class _Log:
    """yt-dlp logger that keeps the last error (the manifest's reason) and stays quiet otherwise."""

    def __init__(self) -> None:
        self.errors: list[str] = []

    def debug(self, msg: str) -> None:
        pass

    def info(self, msg: str) -> None:
        pass

    def warning(self, msg: str) -> None:
        pass

    def error(self, msg: str) -> None:
        self.errors.append(msg)


def _reason(e: BaseException, log: _Log) -> str:
    text = log.errors[-1] if log.errors else str(e)
    text = text.removeprefix("ERROR: ").strip()
    low = text.lower()
    if "no space left" in low:
        return f"disk full: {text}"
    if "http error 403" in low:
        return f"forbidden (private or geo-blocked video?): {text}"
    if "http error 404" in low or "http error 410" in low:
        return f"not found (removed video or broken link): {text}"
    if any(k in low for k in ("content too short", "incomplete", "did not get any data", "more expected")):
        return f"truncated download: {text}"
    if "connection refused" in low or "name or service not known" in low or "timed out" in low:
        return f"unreachable: {text}"
    return text


def fetch_one(url: str, videos: Path, archive: Path, opts: dict[str, Any]) -> dict[str, Any]:
    """Download one link; the manifest record."""
    import yt_dlp

    log = _Log()

    def backoff(n: int) -> float:
        return min(float(opts["retry_sleep_s"]) * 2.0**n, 30.0)

    params: dict[str, Any] = {
        "outtmpl": str(videos / f"{url_prefix(url)}-%(id).60s.%(ext)s"),
        "paths": {"temp": str(videos / ".partial")},
        "download_archive": str(archive),
        "format": opts["format"],
        "ratelimit": int(opts["rate_limit"]) or None,
        "retries": int(opts["retries"]),
        "fragment_retries": int(opts["retries"]),
        "retry_sleep_functions": {"http": backoff, "fragment": backoff},
        "socket_timeout": float(opts["socket_timeout_s"]),
        "continuedl": True,
        "noprogress": True,
        "quiet": True,
        "no_warnings": True,
        "logger": log,
        "noplaylist": True,
        "restrictfilenames": True,
        "windowsfilenames": True,
    }
    try:
        import imageio_ffmpeg

        params["ffmpeg_location"] = imageio_ffmpeg.get_ffmpeg_exe()  # merges video and audio streams
    except (ImportError, RuntimeError):
        pass
    rec: dict[str, Any] = {"url": url}
    done = finished_files(videos, url)
    if done:  # fetched by an earlier run: not even asked for again
        rec.update(status="already", files=done, bytes=sum((videos / f).stat().st_size for f in done))
        return rec
    before = {p.name for p in videos.iterdir() if p.is_file()}
    try:
        with yt_dlp.YoutubeDL(params) as ydl:
            info = ydl.extract_info(url, download=True)
    except yt_dlp.utils.DownloadError as e:
        rec.update(status="failed", reason=_reason(e, log))
        return rec
    except OSError as e:  # e.g. the disk filled while writing: the .part file stays for a resume
        rec.update(status="failed", reason=_reason(e, log))
        return rec
    files = [Path(d["filepath"]) for d in (info or {}).get("requested_downloads") or [] if d.get("filepath")]
    new = sorted({p.name for p in videos.iterdir() if p.is_file()} - before)
    if files and all(p.is_file() for p in files):
        rec.update(status="fetched" if any(p.name in new for p in files) else "already",
                   files=[p.name for p in files], bytes=sum(p.stat().st_size for p in files))
    elif info is None or not files:  # recorded in the archive by an earlier run
        mine = finished_files(videos, url)
        if mine:
            rec.update(status="already", files=mine)
        else:
            rec.update(status="failed", reason="; ".join(log.errors) or "yt-dlp returned no file")
    else:
        rec.update(status="failed", reason="yt-dlp reported files that are not on disk")
    return rec


def fetch_urls(urls_file: str | os.PathLike[str], out_dir: str | os.PathLike[str],
               options: dict[str, Any] | None = None, progress: bool = True) -> dict[str, Any]:
    """Fetch every link of `urls_file` into `out_dir/videos` and return (and write) the manifest."""
    import time

    from tqdm.auto import tqdm

    opts = {**FETCH_DEFAULTS, **(options or {})}
    out = Path(out_dir)
    videos = out / "videos"
    videos.mkdir(parents=True, exist_ok=True)
    urls = read_urls(urls_file)
    records: list[dict[str, Any]] = []
    manifest: dict[str, Any] = {"urls_file": str(urls_file), "links": [], "counts": {}, "done": not urls}
    if not urls:
        atomic_write(out / "fetch_manifest.json", lambda f: f.write(json.dumps(manifest, indent=1).encode()))
    for k, url in enumerate(tqdm(urls, desc="fetch videos", unit="link", disable=not progress)):
        if k and float(opts["sleep_s"]) > 0:
            time.sleep(float(opts["sleep_s"]))
        records.append(fetch_one(url, videos, out / "archive.txt", opts))
        counts: dict[str, int] = {}
        for r in records:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        manifest = {"urls_file": str(urls_file), "links": records, "counts": counts,
                    "done": len(records) == len(urls)}
        # after every link, so an interrupted run still says what it fetched
        blob = json.dumps(manifest, indent=1).encode()
        atomic_write(out / "fetch_manifest.json", lambda f, b=blob: f.write(b))
    return manifest


def main(argv: list[str] | None = None) -> int:
    """CLI (see module doc). Exit status 0 when the store holds frames, 1 otherwise."""
    import argparse

    from omegaconf import OmegaConf

    ap = argparse.ArgumentParser(prog="python -m vlv.data.sources.fetch", description=__doc__.splitlines()[0])
    ap.add_argument("urls_file")
    ap.add_argument("out_dir")
    ap.add_argument("overrides", nargs="*", help="key=value: fetch options and the ingest options")
    args = ap.parse_args(argv)
    given = cast(dict[str, Any], OmegaConf.to_container(OmegaConf.from_dotlist(args.overrides)))
    assert isinstance(given, dict)
    fetch_opts = {k: given.pop(k) for k in list(given) if k in FETCH_DEFAULTS}
    rest = [f"{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in _flat(given).items()]
    if {**FETCH_DEFAULTS, **fetch_opts}["ingest"]:  # a store that cannot take this run: say so first
        from vlv.data.ingest import check_out_dir
        from vlv.data.ingest.cli import cli_config

        opts = cli_config(rest)
        try:
            check_out_dir(Path(args.out_dir) / "store", image_size=int(opts["image_size"]),
                          codec=str(opts["codec"]))
        except (NotADirectoryError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
    manifest = fetch_urls(args.urls_file, args.out_dir, fetch_opts, progress=sys.stderr.isatty())
    for r in manifest["links"]:
        print(f"{r['status']:8s} {r['url']}" + (f"  ({r['reason']})" if r.get("reason") else ""))
    print(", ".join(f"{k} {v}" for k, v in sorted(manifest["counts"].items())) +
          f"; manifest: {Path(args.out_dir) / 'fetch_manifest.json'}")
    if not {**FETCH_DEFAULTS, **fetch_opts}["ingest"]:
        return 0
    return ingest_main([str(Path(args.out_dir) / "videos"), str(Path(args.out_dir) / "store"), *rest])


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


if __name__ == "__main__":
    raise SystemExit(main())
