"""Headless Chromium for looking at a running view: screenshots and clicks (tests, docs).

Uses the system ``chromium`` (Debian package; nothing is downloaded) with software WebGL
(SwiftShader), and the DevTools protocol over a local websocket (``websockets``, a dependency
of viser) to click buttons in the page as a person would. Only 127.0.0.1 is contacted.

Regenerate the README screenshot::

    python -m continuum_nav.view.browser paper-fig11-10 docs/view.png --seconds 3
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

__all__ = ["find_chromium", "chromium_flags", "screenshot", "Page"]


def find_chromium() -> str | None:
    """Path of the Chromium executable, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


def chromium_flags(profile: str, size: tuple[int, int]) -> list[str]:
    """Flags for a quiet headless Chromium with software WebGL, profile folder ``profile``."""
    return ["--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--no-first-run", "--disable-default-apps", "--mute-audio", f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}"]


def screenshot(url: str, path: str | Path, size: tuple[int, int] = (1000, 700), budget_ms: int = 8000,
               timeout: float = 90.0) -> Path:
    """Loads ``url`` and writes a PNG screenshot (``chromium --screenshot``) after ``budget_ms``
    of virtual time. Raises RuntimeError when Chromium is missing or writes nothing."""
    exe = find_chromium()
    if exe is None:
        raise RuntimeError("chromium not found (Debian: apt-get install chromium)")
    path = Path(path).absolute()
    with tempfile.TemporaryDirectory(prefix="cn-view-chromium-") as profile:
        cmd = [exe, *chromium_flags(profile, size), f"--virtual-time-budget={budget_ms}", f"--screenshot={path}", url]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if not path.is_file():
        raise RuntimeError(f"chromium wrote no screenshot (exit {out.returncode}): {out.stderr[-500:]}")
    return path


class Page:
    """One headless Chromium tab driven over the DevTools protocol (a context manager)."""

    def __init__(self, size: tuple[int, int] = (1000, 700), timeout: float = 60.0):
        from websockets.sync.client import connect

        exe = find_chromium()
        if exe is None:
            raise RuntimeError("chromium not found (Debian: apt-get install chromium)")
        self._profile = tempfile.mkdtemp(prefix="cn-view-chromium-")
        self.proc = subprocess.Popen([exe, *chromium_flags(self._profile, size), "--remote-debugging-port=0",
                                      "--remote-allow-origins=*", "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            port_file = Path(self._profile) / "DevToolsActivePort"
            deadline = time.time() + timeout
            while not (port_file.is_file() and port_file.read_text().strip()):
                if time.time() > deadline or self.proc.poll() is not None:
                    raise RuntimeError("chromium did not open its DevTools port")
                time.sleep(0.1)
            port = int(port_file.read_text().split()[0])
            ws_url = None
            while ws_url is None:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
                    pages = [t for t in json.load(r) if t.get("type") == "page"]
                if pages:
                    ws_url = pages[0]["webSocketDebuggerUrl"]
                elif time.time() > deadline:
                    raise RuntimeError("chromium opened no page")
                else:
                    time.sleep(0.1)
            self.ws = connect(ws_url, max_size=None, open_timeout=timeout)
        except BaseException:
            self.close()
            raise
        self._id = 0
        self.timeout = timeout

    def send(self, method: str, **params: Any) -> dict[str, Any]:
        """One DevTools command; returns its result (events in between are dropped)."""
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        deadline = time.time() + self.timeout
        while True:
            msg = json.loads(self.ws.recv(timeout=max(0.1, deadline - time.time())))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page."""
        r = self.send("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"page script failed: {r['exceptionDetails'].get('text')}")
        return r.get("result", {}).get("value")

    def open(self, url: str) -> None:
        self.send("Page.enable")
        self.send("Page.bringToFront")
        self.send("Emulation.setFocusEmulationEnabled", enabled=True)
        self.send("Page.navigate", url=url)

    def wait_for(self, expression: str, timeout: float = 30.0, interval: float = 0.25) -> Any:
        """Polls until ``expression`` is truthy; returns it. Raises TimeoutError."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            self.pump()
            v = self.evaluate(expression)
            if v:
                return v
            time.sleep(interval)
        raise TimeoutError(f"page: timed out waiting for {expression}")

    def pump(self) -> None:
        """Makes the page produce a frame. Headless Chromium may hold back animation frames of an
        idle page, and the viewer applies its updates in animation frames; a 1-pixel capture
        forces one."""
        try:
            self.send("Page.captureScreenshot", format="png", clip={"x": 0, "y": 0, "width": 1, "height": 1, "scale": 1})
        except RuntimeError:  # still navigating: no page to capture yet
            pass

    def wait_for_text(self, text: str, timeout: float = 30.0) -> None:
        self.wait_for(f"document.body && document.body.innerText.includes({json.dumps(text)})", timeout)

    def click_button(self, label: str) -> None:
        """Clicks the first button whose text is ``label`` (a GUI control of the panel)."""
        ok = self.evaluate(
            "(() => { const b = [...document.querySelectorAll('button')]"
            f".find(e => e.innerText.trim() === {json.dumps(label)}); if (!b) return false; b.click(); return true; }})()")
        if not ok:
            raise RuntimeError(f"page: no button {label!r}")

    def dismiss_notifications(self) -> None:
        """Closes the viewer's toasts (e.g. the software-WebGL notice)."""
        self.evaluate("[...document.querySelectorAll('.mantine-Notification-closeButton, "
                      "button.mantine-CloseButton-root')].forEach(b => b.click())")

    def screenshot(self, path: str | Path | None = None) -> bytes:
        """PNG bytes of the page (also written to ``path``)."""
        data = base64.b64decode(self.send("Page.captureScreenshot", format="png")["data"])
        if path is not None:
            Path(path).write_bytes(data)
        return data

    def close(self) -> None:
        ws = getattr(self, "ws", None)
        if ws is not None:
            try:
                ws.close()
            except Exception:
                pass
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        # Chromium's helper processes (its own session) can still be writing into the profile
        # when the browser has exited: end them, then remove the profile, retrying briefly.
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        for attempt in range(20):
            try:
                shutil.rmtree(self._profile)
                break
            except FileNotFoundError:
                break
            except OSError:
                if attempt == 19:
                    raise
                time.sleep(0.1)

    def __enter__(self) -> "Page":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def main(argv: list[str] | None = None) -> None:
    """Serves a scenario live, runs it ``--seconds`` of simulated time and writes a screenshot."""
    import argparse

    import continuum_nav as cn
    from .app import open_live

    ap = argparse.ArgumentParser(description="Screenshot of the live 3D view of a built-in scenario.")
    ap.add_argument("scenario")
    ap.add_argument("out")
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated time before the shot [s]")
    ap.add_argument("--size", default="1200x760", help="window size WxH [px]")
    a = ap.parse_args(argv)
    w, h = (int(v) for v in a.size.lower().split("x"))
    viewer = open_live(cn.scenarios.get(a.scenario), port=0, playing=False)
    import threading

    th = threading.Thread(target=viewer.run, daemon=True)
    th.start()
    try:
        with Page(size=(w, h)) as page:
            page.open(viewer.url)
            page.wait_for_text("Step 1 s")
            viewer.panel.pending = int(round(a.seconds / viewer.loop.dt))  # type: ignore[attr-defined]
            page.wait_for_text(f"t = {a.seconds:.2f} s", timeout=120)
            time.sleep(2.0)
            page.dismiss_notifications()
            time.sleep(1.0)
            page.screenshot(a.out)
    finally:
        viewer.stop()
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
