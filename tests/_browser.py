"""The one browser check of the pages the harness writes: Debian's headless Chromium, driven by Selenium through
Debian's chromedriver, loads a page from disk at each width and fails on what a reader would see as broken.

``check_page(page, widths=(1280, 390), screenshot_dir=...)`` raises ``AssertionError`` naming the problem on

- a page wider than its viewport: the document's ``scrollWidth`` over the viewport's ``clientWidth`` (CSS px, the
  scroll bar excluded), with the elements that stick out named;
- a broken image (an ``<img>`` that finished loading with no pixels);
- a dead local link: an ``href``/``src``/``data`` to a ``file:`` URL whose file does not exist, or a ``#fragment``
  of the page itself that names no element;
- a resource loaded from the network (an image, script, style sheet or frame with an ``http(s):`` URL): the pages
  are self-contained, readable offline; links that a reader follows (``<a href="https://...">``) are allowed;
- a console error (level SEVERE in the browser's log: uncaught exceptions, failed loads).

Each width gets a fresh emulated viewport (``Emulation.setDeviceMetricsOverride``: that width, device scale 1, not
a mobile user agent) and one full-page PNG, ``<page stem>-<width>.png`` in ``screenshot_dir``; the tests keep them
under :data:`SCREENSHOT_ROOT` (gitignored), the folder the README names.

The test that calls it is skipped when Chromium, its driver or Selenium is missing, unless ``HARNESS_REQUIRE_BROWSER``
is set (as ``.ci/run`` does), where that is a failure.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from base64 import b64decode
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlsplit

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Where the tests keep their browser screenshots (one folder per test), gitignored.
SCREENSHOT_ROOT = REPO / "test-artifacts" / "browser"
CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
#: Flags that let Chromium run headless as root on a machine with no display and no network.
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-dev-shm-usage",
)  # fmt: skip
#: Viewport heights (CSS px) for the widths: a laptop screen, and a phone's 390x844.
VIEWPORT_HEIGHT = {390: 844}
DEFAULT_HEIGHT = 800
#: A full-page screenshot is cut at this height (CSS px) to keep the artefacts small.
MAX_SCREENSHOT_HEIGHT = 12000
#: Seconds to wait for images to finish loading.
IMAGE_WAIT_S = 10.0


@dataclass(frozen=True)
class WidthCheck:
    """What the browser measured at one viewport width (CSS px)."""

    width: int
    client_width: int
    scroll_width: int
    page_height: int
    screenshot: Path


@dataclass(frozen=True)
class PageCheck:
    """A page that passed: what was checked at each width, and the local files it links to."""

    page: Path
    widths: list[WidthCheck]
    n_images: int
    linked_files: list[Path] = field(default_factory=list)

    @property
    def screenshots(self) -> list[Path]:
        return [w.screenshot for w in self.widths]


# Everything a page points at, resolved by the browser (``el.href`` is absolute), with the element that points.
_REFS_JS = """
const out = [];
const attrs = [['a','href'],['area','href'],['link','href'],['img','src'],['script','src'],['iframe','src'],
               ['source','src'],['video','src'],['audio','src'],['embed','src'],['object','data']];
for (const [tag, attr] of attrs) {
  for (const el of document.querySelectorAll(tag + '[' + attr + ']')) {
    const raw = el.getAttribute(attr);
    const rel = (el.getAttribute('rel') || '').toLowerCase();
    out.push({tag: tag, raw: raw, url: new URL(raw, document.baseURI).href, rel: rel});
  }
}
return out;
"""

_IMAGES_JS = """
return Array.from(document.images).map(im => ({src: im.getAttribute('src') || '', complete: im.complete,
  natural: im.naturalWidth, alt: im.getAttribute('alt') || ''}));
"""

# The elements whose right edge is past the viewport, deepest first, outside any box that scrolls on its own.
_OVERFLOW_JS = """
const limit = document.documentElement.clientWidth;
const out = [];
function scrollsItself(el) {
  for (let p = el.parentElement; p && p !== document.body && p !== document.documentElement; p = p.parentElement) {
    const ox = getComputedStyle(p).overflowX;
    if (ox === 'auto' || ox === 'scroll' || ox === 'hidden' || ox === 'clip') return true;
  }
  return false;
}
for (const el of document.body.querySelectorAll('*')) {
  const r = el.getBoundingClientRect();
  if (r.right > limit + 1 && !scrollsItself(el)) {
    const name = el.tagName.toLowerCase() + (el.id ? '#' + el.id : '') +
      (el.classList.length ? '.' + Array.from(el.classList).join('.') : '');
    out.push(name + ' ' + Math.round(r.width) + ' px wide, right edge at ' + Math.round(r.right) + ' px');
  }
}
return out.slice(-5);
"""


def browser_missing() -> str | None:
    """Why the browser check cannot run here, or None when Chromium, chromedriver and Selenium are all present."""
    for path in (CHROMIUM, CHROMEDRIVER):
        if not path.exists():
            return f"{path} is not installed (apt-get install chromium chromium-driver)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[dev]')"
    return None


def _require_browser() -> None:
    reason = browser_missing()
    if reason is None:
        return
    if os.environ.get("HARNESS_REQUIRE_BROWSER"):
        raise AssertionError(f"the browser check is required here (HARNESS_REQUIRE_BROWSER) but {reason}")
    pytest.skip(f"browser check not possible: {reason}")


@contextmanager
def chromium() -> Iterator[Any]:
    """A headless Chromium session (a Selenium ``webdriver.Chrome``) with a fresh profile, closed afterwards."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = Path(tempfile.mkdtemp(prefix="harness-chromium-"))
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)), options=options)
    try:
        driver.set_page_load_timeout(60)
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def _local_file(url: str) -> Path | None:
    parts = urlsplit(url)
    return Path(unquote(parts.path)) if parts.scheme == "file" else None


def _check_refs(driver: Any, page: Path) -> list[Path]:
    """Fail on a dead local link or a network resource; return the local files the page links to."""
    page_url = page.resolve().as_uri()
    files: list[Path] = []
    for ref in driver.execute_script(_REFS_JS):
        url, raw, tag = ref["url"], ref["raw"], ref["tag"]
        scheme = urlsplit(url).scheme
        loaded_rels = {"stylesheet", "icon", "preload", "modulepreload", "manifest"}
        is_resource = tag not in ("a", "area", "link") or bool(loaded_rels & set(ref["rel"].split()))
        if scheme in ("http", "https") and is_resource:
            raise AssertionError(f"{page}: <{tag}> loads {raw!r} from the network; the page must be self-contained")
        target = _local_file(url)
        if target is None:
            continue
        fragment = urlsplit(url).fragment
        if url.split("#")[0] == page_url and fragment:
            found = driver.execute_script("return document.getElementById(arguments[0]) !== null || "
                                          "document.getElementsByName(arguments[0]).length > 0", unquote(fragment))  # fmt: skip
            if not found:
                raise AssertionError(f"{page}: dead link <{tag}> {raw!r}: no element with id {fragment!r} on the page")
        elif not target.exists():
            raise AssertionError(f"{page}: dead link <{tag}> {raw!r}: {target} does not exist")
        elif target != page.resolve():
            files.append(target)
    return sorted(set(files))


def _check_images(driver: Any, page: Path) -> int:
    """Wait for the images (scrolling once through the page for lazy ones); fail on a broken one."""
    import time

    driver.execute_script("window.scrollTo(0, document.documentElement.scrollHeight); window.scrollTo(0, 0);")
    deadline = time.monotonic() + IMAGE_WAIT_S
    images = driver.execute_script(_IMAGES_JS)
    while any(not im["complete"] for im in images) and time.monotonic() < deadline:
        time.sleep(0.1)
        images = driver.execute_script(_IMAGES_JS)
    for im in images:
        if not im["complete"]:
            raise AssertionError(f"{page}: image {im['src']!r} did not finish loading in {IMAGE_WAIT_S:g} s")
        if im["natural"] == 0:
            raise AssertionError(f"{page}: broken image {im['src'][:120]!r} (alt {im['alt']!r}): it has no pixels")
    return len(images)


def _check_width(driver: Any, page: Path, width: int) -> tuple[int, int, int]:
    """(client width, scroll width, page height) in CSS px; fail when the page is wider than its viewport."""
    client, scroll, height = driver.execute_script(
        "const d = document.documentElement; return [d.clientWidth, d.scrollWidth, d.scrollHeight];")
    if scroll > client:
        offenders = driver.execute_script(_OVERFLOW_JS)
        raise AssertionError(f"{page}: at {width} px the page is {scroll} px wide in a {client} px viewport "
                             f"(it scrolls sideways); sticking out: {'; '.join(offenders) or 'nothing named'}")  # fmt: skip
    return int(client), int(scroll), int(height)


def _check_console(driver: Any, page: Path, width: int) -> None:
    errors = [entry["message"] for entry in driver.get_log("browser") if entry.get("level") == "SEVERE"]
    if errors:
        raise AssertionError(f"{page}: console error at {width} px: {errors[0]}"
                             + (f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""))  # fmt: skip


def _screenshot(driver: Any, path: Path, width: int, height: int) -> None:
    clip = {"x": 0, "y": 0, "width": width, "height": min(height, MAX_SCREENSHOT_HEIGHT), "scale": 1}
    shot = driver.execute_cdp_cmd("Page.captureScreenshot",
                                  {"format": "png", "captureBeyondViewport": True, "clip": clip})  # fmt: skip
    path.write_bytes(b64decode(shot["data"]))


def check_page(page: Path, *, widths: Sequence[int] = (1280, 390), screenshot_dir: Path) -> PageCheck:
    """Load ``file://page`` in headless Chromium at each viewport width (CSS px) and fail on a page wider than its
    viewport, a broken image, a dead local link, a network resource or a console error (see the module's text);
    save one full-page PNG per width in ``screenshot_dir``."""
    _require_browser()
    page = Path(page)
    if not page.is_file():
        raise AssertionError(f"{page}: no such page")
    screenshot_dir.mkdir(parents=True, exist_ok=True)
    checks: list[WidthCheck] = []
    n_images, files = 0, []
    with chromium() as driver:
        for width in widths:
            driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
                "width": width, "height": VIEWPORT_HEIGHT.get(width, DEFAULT_HEIGHT),
                "deviceScaleFactor": 1, "mobile": False})  # fmt: skip
            driver.get(page.resolve().as_uri())
            n_images = _check_images(driver, page)
            files = _check_refs(driver, page)
            client, scroll, height = _check_width(driver, page, width)
            _check_console(driver, page, width)
            shot = screenshot_dir / f"{page.stem}-{width}.png"
            _screenshot(driver, shot, width, height)
            checks.append(WidthCheck(width, client, scroll, height, shot))
    return PageCheck(page=page, widths=checks, n_images=n_images, linked_files=files)


def screenshot_dir_for(request: pytest.FixtureRequest) -> Path:
    """The screenshot folder of one test: ``SCREENSHOT_ROOT/<test module>/<test name>``."""
    module = Path(str(request.node.fspath)).stem
    name = "".join(c if c.isalnum() or c in "-_" else "_" for c in request.node.name)
    return SCREENSHOT_ROOT / module / name


@pytest.fixture
def screenshots(request: pytest.FixtureRequest) -> Path:
    """A test's screenshot folder under :data:`SCREENSHOT_ROOT`, emptied first."""
    folder = screenshot_dir_for(request)
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    return folder
