"""Headless Chromium for checking the HTML views: find it, take a screenshot, run a probe.

Used by the tests (and to make the README's screenshot). Chromium is optional: a normal
install of riga does not need it (``scripts/setup.sh`` installs Debian's ``chromium``
only when ``CI`` or ``RIGA_CHROMIUM=1`` is set). WebGL runs on Chromium's software
renderer (SwiftShader), so no GPU or display is needed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from riga.errors import InputError

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--mute-audio")


def find_chromium() -> str | None:
    """Path of a Chromium/Chrome binary: ``$RIGA_CHROMIUM_BIN``, else the first on PATH."""
    env = os.environ.get("RIGA_CHROMIUM_BIN")
    if env:
        return env if Path(env).is_file() else None
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    exe = find_chromium()
    if exe is None:
        raise InputError("no headless Chromium found (apt-get install chromium, or set RIGA_CHROMIUM_BIN)")
    with tempfile.TemporaryDirectory(prefix="riga-chromium-") as profile:
        return subprocess.run([exe, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True,
                              timeout=timeout, check=False)


def _with_script(html_path: Path, script: str, folder: Path) -> Path:
    """A copy of the page with ``script`` run after it loads (the original is untouched)."""
    text = html_path.read_text(encoding="utf-8")
    probe = f"<script>window.addEventListener('load', function () {{ setTimeout(function () {{ {script} }}, 50); }});</script>"
    out = folder / f"probe-{html_path.name}"
    out.write_text(text.replace("</body>", probe + "</body>", 1) if "</body>" in text else text + probe,
                   encoding="utf-8")
    return out


def click_button_js(index: int) -> str:
    """JavaScript that clicks the ``index``-th Plotly menu button (0-based)."""
    return (f"var b = document.querySelectorAll('.updatemenu-button')[{int(index)}];"
            "if (b) b.dispatchEvent(new MouseEvent('click', {bubbles: true}));")


def screenshot(html_path, png_path, size=(1200, 800), script: str | None = None, wait_ms: int = 6000,
               timeout: float = 60.0) -> Path:
    """PNG of ``html_path`` as headless Chromium renders it (``script`` runs after load)."""
    html_path, png_path = Path(html_path).resolve(), Path(png_path).resolve()
    with tempfile.TemporaryDirectory(prefix="riga-page-") as tmp:
        page = _with_script(html_path, script, Path(tmp)) if script else html_path
        r = _run([f"--window-size={int(size[0])},{int(size[1])}", f"--virtual-time-budget={int(wait_ms)}",
                  f"--screenshot={png_path}", page.as_uri()], timeout)
    if not png_path.is_file():
        raise RuntimeError(f"chromium wrote no screenshot (exit {r.returncode}): {r.stderr[-500:]}")
    return png_path


def probe(html_path, script: str, wait_ms: int = 6000, timeout: float = 60.0) -> str:
    """Run ``script`` in the loaded page; it must call ``rigaReport(text)``; returns the text.

    The page's DOM is dumped after ``wait_ms`` of virtual time and the report read back.
    """
    html_path = Path(html_path).resolve()
    wrapped = ("window.rigaReport = function (t) { var p = document.createElement('pre'); p.id = 'riga-report';"
               " p.textContent = t; document.body.appendChild(p); };"
               f"try {{ {script} }} catch (e) {{ rigaReport('ERROR ' + e); }}")
    with tempfile.TemporaryDirectory(prefix="riga-page-") as tmp:
        page = _with_script(html_path, wrapped, Path(tmp))
        r = _run([f"--virtual-time-budget={int(wait_ms)}", "--dump-dom", page.as_uri()], timeout)
    m = re.search(r'<pre id="riga-report">(.*?)</pre>', r.stdout, re.S)
    if m is None:
        raise RuntimeError(f"the probe reported nothing (chromium exit {r.returncode}): {r.stderr[-500:]}")
    import html

    return html.unescape(m.group(1))
