"""The experiment page in a real headless Chromium, opened from disk.

Chromium is driven over the DevTools protocol on ``--remote-debugging-pipe`` (JSON messages,
NUL-terminated, on file descriptors 3 and 4) with the standard library only. The test checks
that the page loads, that every image decodes (``naturalWidth > 0``), that nothing is fetched
from outside the report folder and that the console stays free of errors; then it keeps a
``--screenshot`` of the page as an artefact in the test's temporary folder.
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import pytest
from matplotlib import image as mpimg

from tests.report.test_experiment_page import synthetic_experiment
from vinenav.report.experiment_page import write_experiment_report

CHROMIUM = Path("/usr/bin/chromium")
INSTALL_SCRIPT = "scripts/install_chromium.sh"
TIMEOUT_S = 90.0  # generous: CI machines may be busy
WINDOW = (1280, 2400)


def chromium_flags(profile: Path) -> list[str]:
    """Headless, no sandbox (containers), nothing fetched from the network, a fresh profile."""
    return [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
    ]


def chromium() -> Path:
    """The browser, or a failure saying how to install it (never a skip)."""
    if not (CHROMIUM.is_file() and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(
            f"{CHROMIUM} is missing: the browser test needs Debian's chromium; install it with "
            f"{INSTALL_SCRIPT} (CI runs it before the tests)"
        )
    return CHROMIUM


class DevTools:
    """A Chromium process and its DevTools pipe: ``call`` a method, read the ``events``."""

    def __init__(self, browser: Path, profile: Path) -> None:
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def to_fds_3_and_4() -> None:
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        self.process = subprocess.Popen(
            [str(browser), *chromium_flags(profile), "--remote-debugging-pipe", "about:blank"],
            pass_fds=(3, 4),
            preexec_fn=to_fds_3_and_4,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict[str, Any]] = []

    def __enter__(self) -> DevTools:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if self.process.poll() is None:
                self._send("Browser.close", {}, None)
                self.process.wait(timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            self.process.kill()
            self.process.wait()
        finally:
            os.close(self._to_browser)
            os.close(self._from_browser)

    def _send(self, method: str, params: dict[str, Any], session: str | None) -> int:
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        os.write(self._to_browser, json.dumps(message).encode("utf-8") + b"\0")
        return self._next_id

    def _receive(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._from_browser], [], [], max(left, 0.0))
            if not ready:
                raise TimeoutError("Chromium did not answer over the DevTools pipe in time")
            chunk = os.read(self._from_browser, 1 << 16)
            if not chunk:
                raise EOFError(f"Chromium closed the DevTools pipe (exit {self.process.poll()})")
            self._buffer += chunk
        message, _, self._buffer = self._buffer.partition(b"\0")
        result: dict[str, Any] = json.loads(message)
        return result

    def call(
        self, method: str, params: dict[str, Any] | None = None, session: str | None = None
    ) -> dict[str, Any]:
        """Send a command and return its ``result``; events received meanwhile are kept."""
        message_id = self._send(method, params or {}, session)
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            message = self._receive(deadline)
            if message.get("id") == message_id:
                assert "error" not in message, f"{method}: {message['error']}"
                result: dict[str, Any] = message["result"]
                return result
            self.events.append(message)

    def wait_for(self, event: str) -> dict[str, Any]:
        """The first event named ``event`` (already received or still to come)."""
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            for message in self.events:
                if message.get("method") == event:
                    return message
            self.events.append(self._receive(deadline))

    def named(self, event: str) -> list[dict[str, Any]]:
        return [m["params"] for m in self.events if m.get("method") == event]


IMAGES_JS = """JSON.stringify({
  ready: document.readyState,
  title: document.title,
  images: Array.from(document.images, (img) => ({
    src: img.getAttribute("src"), complete: img.complete,
    width: img.naturalWidth, height: img.naturalHeight,
  })),
})"""


def _console_errors(tools: DevTools) -> list[str]:
    errors = [
        " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"])
        for p in tools.named("Runtime.consoleAPICalled")
        if p["type"] in ("error", "assert")
    ]
    errors += [p["exceptionDetails"]["text"] for p in tools.named("Runtime.exceptionThrown")]
    errors += [
        f"{p['entry']['text']} ({p['entry'].get('url', '')})"
        for p in tools.named("Log.entryAdded")
        if p["entry"]["level"] == "error"
    ]
    return errors


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    browser_dir = tmp_path_factory.mktemp("browser")
    return write_experiment_report(browser_dir / "report", synthetic_experiment())


def test_page_renders_in_chromium_with_every_image(report: Path, tmp_path: Path) -> None:
    browser = chromium()
    with DevTools(browser, tmp_path / "profile") as tools:
        target = tools.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        attached = tools.call("Target.attachToTarget", {"targetId": target, "flatten": True})
        session = attached["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            tools.call(f"{domain}.enable", {}, session)
        tools.call("Page.navigate", {"url": report.as_uri()}, session)
        tools.wait_for("Page.loadEventFired")
        evaluated = tools.call(
            "Runtime.evaluate", {"expression": IMAGES_JS, "returnByValue": True}, session
        )
        state = json.loads(evaluated["result"]["value"])
        errors = _console_errors(tools)
        requested = [p["request"]["url"] for p in tools.named("Network.requestWillBeSent")]

    assert state["ready"] == "complete"
    assert state["title"] == "Thesis replica <synthetic>"
    expected = sorted(p.name for p in report.parent.glob("*.png"))
    assert sorted(img["src"] for img in state["images"]) == expected
    for img in state["images"]:
        assert img["complete"] and img["width"] > 0 and img["height"] > 0, img
    assert errors == []
    assert requested, "Chromium reported no request at all"
    outside = [url for url in requested if not url.startswith(report.parent.as_uri() + "/")]
    assert outside == [], "the page fetches files from outside its folder"


def test_screenshot_of_the_page_is_kept_and_not_blank(report: Path, tmp_path: Path) -> None:
    browser = chromium()
    shot = tmp_path / "experiment_page.png"
    completed = subprocess.run(
        [
            str(browser),
            *chromium_flags(tmp_path / "profile"),
            f"--screenshot={shot}",
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            "--hide-scrollbars",
            report.as_uri(),
        ],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr.decode(errors="replace")[-2000:]
    assert shot.is_file(), "Chromium wrote no screenshot"
    pixels = np.asarray(mpimg.imread(shot), dtype=np.float64)[..., :3]
    assert pixels.shape[:2] == (WINDOW[1], WINDOW[0])
    not_white = np.any(pixels < 0.9, axis=-1)
    assert 0.02 < float(np.mean(not_white)) < 0.9, "the screenshot looks blank"
    assert np.ptp(pixels) > 0.5
    print(f"screenshot kept as {shot}")
