"""The report page in a real browser: headless Chromium (Debian's ``chromium`` package, which
``.ci/run`` installs when absent) loads ``index.html`` from disk with no console error, no
uncaught exception, no failed resource, and every image decoded.

Driven through the Chrome DevTools Protocol over a local websocket (``--remote-debugging-port``
on 127.0.0.1); skipped when Chromium is not installed.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time
import urllib.request

import pytest

pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


class _Cdp:
    """A minimal DevTools client: send commands, collect events."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, timeout: float = 30.0, **params):
        self.next_id += 1
        mid = self.next_id
        self.ws.send(json.dumps({"id": mid, "method": method, "params": params}))
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = json.loads(self.ws.recv(timeout=max(0.1, end - time.monotonic())))
            if msg.get("id") == mid:
                assert "error" not in msg, msg
                return msg.get("result", {})
            self.events.append(msg)
        raise TimeoutError(method)

    def wait_for(self, method: str, timeout: float = 30.0) -> dict:
        for ev in self.events:
            if ev.get("method") == method:
                return ev
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = json.loads(self.ws.recv(timeout=max(0.1, end - time.monotonic())))
            self.events.append(msg)
            if msg.get("method") == method:
                return msg
        raise TimeoutError(method)


@pytest.fixture
def browser(tmp_path):
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (Debian package 'chromium')")
    pytest.importorskip("websockets.sync.client")
    profile = tmp_path / "profile"
    proc = subprocess.Popen(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--remote-debugging-address=127.0.0.1",
            "--remote-debugging-port=0",
            f"--user-data-dir={profile}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        port_file = profile / "DevToolsActivePort"
        end = time.monotonic() + 60
        while not (port_file.is_file() and port_file.read_text().strip()):
            assert proc.poll() is None, "chromium exited"
            assert time.monotonic() < end, "chromium did not start"
            time.sleep(0.2)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [t for t in json.load(r) if t["type"] == "page"]
        from websockets.sync.client import connect

        with connect(pages[0]["webSocketDebuggerUrl"], max_size=2**26, open_timeout=20) as ws:
            yield _Cdp(ws)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def test_page_renders_without_errors_and_images_load(small_report, browser):
    page = (small_report["out"] / "index.html").resolve()
    for domain in ("Runtime", "Log", "Page", "Network"):
        browser.call(f"{domain}.enable")
    browser.call("Page.navigate", url=page.as_uri())
    browser.wait_for("Page.loadEventFired", timeout=60)
    # images are lazy: scroll through the page so each one is fetched and decoded
    browser.call(
        "Runtime.evaluate",
        expression=(
            "new Promise(async r => { for (const i of document.images) { i.scrollIntoView();"
            " await new Promise(s => setTimeout(s, 50)); } r(true); })"
        ),
        awaitPromise=True,
        timeout=60,
    )
    res = browser.call(
        "Runtime.evaluate",
        expression=(
            "Promise.all([...document.images].map(i => i.decode().then(() => [i.src, "
            "i.naturalWidth], () => [i.src, 0])))"
        ),
        awaitPromise=True,
        returnByValue=True,
        timeout=60,
    )
    images = res["result"]["value"]
    assert len(images) >= 2
    assert all(w > 0 for _, w in images), images
    svg = browser.call(
        "Runtime.evaluate",
        expression="[...document.querySelectorAll('svg.fsm')].map(s => s.getBBox().height)",
        returnByValue=True,
    )["result"]["value"]
    assert svg and all(h > 100 for h in svg)
    errors = [
        e
        for e in browser.events
        if e.get("method") == "Runtime.exceptionThrown"
        or (e.get("method") == "Runtime.consoleAPICalled" and e["params"]["type"] == "error")
        or (e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")
        or e.get("method") == "Network.loadingFailed"
    ]
    assert errors == []
