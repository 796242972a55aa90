"""The browser check (tests/_browser.py) on small pages written here: a good page passes at 1280 and 390 px with a
screenshot per width; a page too wide, a broken image, a dead link, a dead fragment, a network resource and a
console error each fail, with the problem named."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import pytest

from tests._browser import check_page

HEAD = '<!doctype html><html><head><meta charset="utf-8"><meta name="viewport" content="width=device-width">'


def _png(path: Path, width: int = 4, height: int = 3) -> Path:
    """A real (tiny, grey) PNG, so that a good image is one the browser decodes."""
    raw = b"".join(b"\x00" + b"\x80" * width for _ in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw))
                     + chunk(b"IEND", b""))  # fmt: skip
    return path


def _page(folder: Path, name: str, body: str) -> Path:
    path = folder / name
    path.write_text(f"{HEAD}<title>{name}</title></head><body>{body}</body></html>")
    return path


def _good_body(folder: Path) -> str:
    _png(folder / "dot.png")
    (folder / "other.html").write_text(f"{HEAD}<title>other</title></head><body>other</body></html>")
    wide_table = "<table><tr>" + "".join(f"<td>column_{i}_value</td>" for i in range(60)) + "</tr></table>"
    return ('<h1 id="top">A good page</h1><p><img src="dot.png" alt="a dot" style="max-width:100%"></p>'
            f'<p><a href="other.html">other</a> <a href="#top">top</a> <a href="https://example.org/paper">paper</a></p>'
            f'<div style="overflow-x:auto">{wide_table}</div><script>console.log("fine"); console.warn("a warning");</script>')  # fmt: skip


def test_a_good_page_passes_at_both_widths_with_a_screenshot_each(tmp_path: Path, screenshots: Path) -> None:
    page = _page(tmp_path, "good.html", _good_body(tmp_path))
    result = check_page(page, screenshot_dir=screenshots)
    assert [w.width for w in result.widths] == [1280, 390]
    assert all(w.client_width <= w.width and w.scroll_width <= w.client_width for w in result.widths)
    assert result.n_images == 1
    assert result.linked_files == [tmp_path / "dot.png", tmp_path / "other.html"]
    for shot, width in zip(result.screenshots, (1280, 390)):
        header = shot.read_bytes()[:24]
        assert header[:8] == b"\x89PNG\r\n\x1a\n"
        assert struct.unpack(">I", header[16:20])[0] == width  # the PNG is as wide as the viewport


@pytest.mark.parametrize(
    ("body", "problem"),
    [
        ('<div style="width:1600px">a fixed-width block</div>', r"at 1280 px the page is 16\d\d px wide .*div"),
        ('<div style="width:600px">fits a laptop, not a phone</div>', r"at 390 px the page is 6\d\d px wide"),
        ('<img src="missing.png" alt="gone">', r"broken image 'missing.png'"),
        ('<img src="not-an-image.png" alt="junk">', r"broken image 'not-an-image.png'"),
        ('<a href="runs/nowhere.html">a run</a>', r"dead link <a> 'runs/nowhere.html'"),
        ('<a href="#no-such-id">jump</a>', r"dead link <a> '#no-such-id': no element"),
        ('<script src="https://cdn.example.org/lib.js"></script>', r"loads 'https://cdn.example.org/lib.js' from the network"),
        ('<link rel="stylesheet" href="https://fonts.example.org/a.css">', r"<link> loads 'https://fonts.example.org/a.css' from the network"),
        ('<script>console.error("something broke")</script>', r"console error at 1280 px: .*something broke"),
        ("<script>undefinedFunction()</script>", r"console error at 1280 px: .*undefinedFunction"),
    ],
    ids=["too-wide", "too-wide-on-a-phone", "missing-image", "undecodable-image", "dead-link", "dead-fragment",
         "network-script", "network-style-sheet", "console-error", "uncaught-exception"],  # fmt: skip
)
def test_a_broken_page_fails_naming_the_problem(tmp_path: Path, screenshots: Path, body: str, problem: str) -> None:
    (tmp_path / "not-an-image.png").write_text("this is not a PNG")
    page = _page(tmp_path, "bad.html", _good_body(tmp_path) + body)
    with pytest.raises(AssertionError, match=problem):
        check_page(page, screenshot_dir=screenshots)
