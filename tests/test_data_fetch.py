"""`vlv.data.sources.fetch` against a local HTTP server on 127.0.0.1 that this test starts: good files,
a private (403) and a removed (404) video, a truncated download, a dead port; then resume."""

from __future__ import annotations

import contextlib
import http.server
import json
import socket
import threading
from pathlib import Path

import pytest

from tests.ffmpeg_videos import h264_with_bframes_and_audio, vp9
from vlv.data.sources.fetch import fetch_urls, main, read_urls
from vlv.data.store import FrameStore


class Handler(http.server.SimpleHTTPRequestHandler):
    served: dict[str, int] = {}

    def log_message(self, *args):  # keep the test output clean
        pass

    def do_GET(self):
        name = self.path.lstrip("/").split("?")[0]
        if name.startswith("private"):
            self.send_error(403, "Forbidden")
            return
        if name == "truncated.mp4":
            data = (Path(self.directory) / "full.mp4").read_bytes()
            self.send_response(200)
            self.send_header("Content-Type", "video/mp4")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data[: len(data) // 2])
            self.close_connection = True
            return
        if (Path(self.directory) / name).is_file():
            Handler.served[name] = Handler.served.get(name, 0) + 1
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):  # the client read the headers only
            super().do_GET()


@pytest.fixture
def server(tmp_path):
    root = tmp_path / "www"
    root.mkdir()
    h264_with_bframes_and_audio(root / "full.mp4", 9)
    vp9(root / "tour.webm", 6)
    Handler.served = {}
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), lambda *a: Handler(*a, directory=str(root)))
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()


def dead_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


FAST = {"sleep_s": 0, "retries": 1, "retry_sleep_s": 0, "socket_timeout_s": 5}


def test_fetch_records_every_failure_then_ingests_and_resumes(server, tmp_path):
    urls = tmp_path / "urls.txt"
    urls.write_text("\n".join([
        "# house tours",
        f"{server}/full.mp4",
        f"{server}/tour.webm  # a comment after a link",
        f"{server}/private_tour.mp4",
        f"{server}/removed.mp4",
        f"{server}/truncated.mp4",
        f"http://127.0.0.1:{dead_port()}/gone.mp4",
        "",
        f"{server}/full.mp4",
    ]))
    assert len(read_urls(urls)) == 6
    man = fetch_urls(urls, tmp_path / "out", FAST, progress=False)
    by = {r["url"].rsplit("/", 1)[1]: r for r in man["links"]}
    assert by["full.mp4"]["status"] == "fetched" and by["tour.webm"]["status"] == "fetched"
    assert by["full.mp4"]["bytes"] == (Path(tmp_path / "www" / "full.mp4")).stat().st_size
    assert "forbidden" in by["private_tour.mp4"]["reason"]
    assert "not found" in by["removed.mp4"]["reason"]
    assert by["truncated.mp4"]["status"] == "failed" and "truncated" in by["truncated.mp4"]["reason"]
    assert by["gone.mp4"]["status"] == "failed" and "unreachable" in by["gone.mp4"]["reason"]
    assert man["counts"] == {"fetched": 2, "failed": 4} and man["done"]
    assert json.loads((tmp_path / "out" / "fetch_manifest.json").read_text()) == man
    videos = sorted(p.name for p in (tmp_path / "out" / "videos").iterdir() if p.is_file())
    complete = [v for v in videos if not v.endswith(".part")]  # a .part file is kept for a resume
    assert len(complete) == 2 and not any("truncated" in v for v in complete)
    served = dict(Handler.served)

    # the CLI: a second run fetches nothing again and ingests the two files
    rc = main([str(urls), str(tmp_path / "out"), "sleep_s=0", "retries=1", "retry_sleep_s=0",
               "image_size=32", "codec=jpeg"])
    assert rc == 0
    again = json.loads((tmp_path / "out" / "fetch_manifest.json").read_text())
    assert {r["url"].rsplit("/", 1)[1]: r["status"] for r in again["links"]}["full.mp4"] == "already"
    assert Handler.served == served  # no file downloaded twice
    st = FrameStore(tmp_path / "out" / "store")
    assert st.total_frames == 6 + 4 and st.codec == "jpeg"


def test_fetch_refuses_an_out_dir_that_cannot_take_the_store_before_downloading(server, tmp_path, capsys):
    """OUT_DIR a file, or its store of another image size: an error naming it, nothing fetched."""
    urls = tmp_path / "urls.txt"
    urls.write_text(f"{server}/full.mp4\n")
    as_file = tmp_path / "a_file"
    as_file.write_text("not a folder")
    assert main([str(urls), str(as_file)]) == 1
    assert "is a file" in capsys.readouterr().err and Handler.served == {}
    out = tmp_path / "out"
    assert main([str(urls), str(out), "image_size=16"]) == 0  # a 16-px store
    served = dict(Handler.served)
    assert main([str(urls), str(out), "image_size=32"]) == 1
    err = capsys.readouterr().err
    assert "image_size=16" in err and "image_size=32" in err and Handler.served == served
