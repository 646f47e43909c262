"""A real MLflow UI for the tests: ``mlflow server`` over an existing store, read by headless
Chromium (the Debian package ``chromium``, which ``.ci/run`` installs when missing).

The UI is a React app: ``chromium --headless --dump-dom`` with a ``--virtual-time-budget``
returns the page once its scripts have fetched and rendered the runs (about 10 s here), and
``--screenshot`` saves what a person would see at that moment.
"""

from __future__ import annotations

import html.parser
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from tests.processes import stop_process_group

#: Virtual time the UI gets to fetch and render a page, in milliseconds.
_BUDGET_MS = 25000


def chromium_binary() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


class _Text(html.parser.HTMLParser):
    """The visible text of a page, one stripped line per text node (scripts, styles left out)."""

    def __init__(self) -> None:
        super().__init__()
        self.lines: list[str] = []
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        self._skip += tag in ("script", "style")

    def handle_endtag(self, tag):
        self._skip -= tag in ("script", "style") and self._skip > 0

    def handle_data(self, data):
        if not self._skip and data.strip():
            self.lines.append(data.strip())


def visible_text(page: str) -> list[str]:
    parser = _Text()
    parser.feed(page)
    return parser.lines


class Browser:
    """Headless Chromium with a profile of its own (under ``folder``)."""

    def __init__(self, folder: Path) -> None:
        self.binary = chromium_binary()
        self.folder = Path(folder)

    def _run(self, url: str, *args: str, size: str) -> str:
        command = [self.binary, "--headless", "--no-sandbox", "--disable-gpu",
                   "--disable-dev-shm-usage", "--hide-scrollbars", "--no-first-run",
                   f"--user-data-dir={self.folder / 'profile'}", f"--window-size={size}",
                   f"--virtual-time-budget={_BUDGET_MS}", *args, url]
        done = subprocess.run(command, capture_output=True, text=True, timeout=180)
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout

    def read(self, url: str, expect: str, tries: int = 3) -> list[str]:
        """The visible text of ``url`` once it shows ``expect`` (a slow server: tried again)."""
        return visible_text(self.read_dom(url, expect, tries))

    def read_dom(self, url: str, expect: str, tries: int = 3) -> str:
        """The rendered DOM (HTML) of ``url`` once its visible text shows ``expect``."""
        for _ in range(tries):
            page = self._run(url, "--dump-dom", size="1600,2400")
            lines = visible_text(page)
            if expect in lines:
                return page
        raise AssertionError(f"{url} never showed {expect!r}; last text: {lines[:80]}")

    def screenshot(self, url: str, path: Path, size: str = "1600,1000") -> Path:
        self._run(url, f"--screenshot={path}", size=size)
        return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class UiServer:
    """``mlflow server`` on 127.0.0.1 (a free port) over the store ``store_uri``, in a process
    group of its own, stopped as a whole (it starts worker processes)."""

    def __init__(self, store_uri: str, folder: Path) -> None:
        self.store_uri, self.folder, self.port = store_uri, Path(folder), _free_port()
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    def __enter__(self) -> UiServer:
        mlflow = str(Path(sys.executable).with_name("mlflow"))
        env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
        self.folder.mkdir(parents=True, exist_ok=True)
        log = (self.folder / "ui-server.log").open("w")
        self.proc = subprocess.Popen(
            [mlflow, "server", "--host", "127.0.0.1", "--port", str(self.port), "--workers", "1",
             "--backend-store-uri", self.store_uri], stdout=log, stderr=subprocess.STDOUT,
            env=env, cwd=self.folder, start_new_session=True)
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, (self.folder / "ui-server.log").read_text()[-3000:]
            try:
                with urllib.request.urlopen(self.url + "health", timeout=2):
                    return self
            except OSError:
                time.sleep(0.5)
        self.__exit__()
        raise RuntimeError("mlflow server did not answer within 180 s")

    def __exit__(self, *exc) -> None:
        if self.proc is not None and self.proc.poll() is None:
            stop_process_group(self.proc)
        self.proc = None
