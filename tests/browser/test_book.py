"""The course website (`make book` or `make book-quick`, then `make book-test`), checked as a reader sees it.

Headless Chromium (Debian's `chromium`, driven by Playwright for Python through its executable path) opens every
chapter page from a local HTTP server and checks: no console error or failed request, at least one figure and
every image loaded (naturalWidth > 0), no cell output showing an error or traceback, the maths typeset by
MathJax with no TeX error; the search page finds "Bellman" and "GAIL"; screenshots of a chapter page, of chapter
07's BC-versus-GAIL figure and of the API page go to _build/screenshots/. Without Chromium or Playwright those
tests are skipped with a message that says so. The file checks need no browser and always run: every internal
link and fragment of every page resolves, no page outweighs 5 MB, figures are PNG, the home page is the README's
introduction and the pages moved out of the README exist.

    IRL_COURSE_BOOK_TEST=1 .venv/bin/python -m pytest tests/browser -p no:cacheprovider
"""

from __future__ import annotations

import functools
import html
import html.parser
import http.server
import os
import re
import shutil
import threading
import urllib.parse
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SITE = Path(os.environ.get("IRL_COURSE_BOOK_HTML", ROOT / "_build" / "html"))
SCREENSHOTS = Path(os.environ.get("IRL_COURSE_BOOK_SCREENSHOTS", ROOT / "_build" / "screenshots"))
CHROMIUM = os.environ.get("IRL_COURSE_CHROMIUM", "/usr/bin/chromium")
CHAPTERS = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
# Chapters with nothing to plot, and why (every other chapter must show at least one figure).
NO_FIGURE = {"00_start_here": "the preface: set-up, run modes and how to check an exercise; it computes no result"}
MAX_PAGE_BYTES = 5 * 1024 * 1024
TIMEOUT_MS = 120_000  # a loaded 2-core machine; MathJax on the longest chapter takes a few seconds


def _site_or_fail():
    if not (SITE / "index.html").is_file():
        pytest.fail(f"no site at {SITE}: build it first with `make book-quick` (or `make book`)")


# --- file checks: no browser needed ---------------------------------------------------------------------------

class _Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids, self.links, self.images = set(), [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("id", "name"):
            if attrs.get(key) and (key == "id" or tag == "a"):
                self.ids.add(attrs[key])
        if tag == "a" and attrs.get("href"):
            self.links.append(attrs["href"])
        if tag in ("img", "script") and attrs.get("src"):
            self.links.append(attrs["src"])
            if tag == "img":
                self.images.append(attrs["src"])
        if tag == "link" and attrs.get("href") and attrs.get("rel") in ("stylesheet", "icon", "prev", "next"):
            self.links.append(attrs["href"])


@functools.lru_cache(maxsize=None)
def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8", errors="replace"))
    return page


def _pages():
    return sorted(p for p in SITE.rglob("*.html") if "_static" not in p.parts)


def test_every_chapter_and_the_api_have_a_page():
    _site_or_fail()
    missing = [c for c in CHAPTERS if not (SITE / "notebooks" / f"{c}.html").is_file()]
    assert not missing, f"chapters without a page: {missing}"
    assert (SITE / "api" / "index.html").is_file() and (SITE / "search.html").is_file()
    assert (SITE / "api" / "generated" / "irl_course.irl.gail.html").is_file(), "API pages not generated"


def _text(path: Path) -> str:
    """The visible words of a page's article, one space between them."""
    page = path.read_text(encoding="utf-8")
    article = page[page.find("<article"):page.rfind("</article>")] if "<article" in page else page
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", article)).split())


def test_the_home_page_is_the_readme_introduction_and_the_moved_pages_exist():
    _site_or_fail()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    intro = readme.split("<!-- intro-start -->")[1].split("<!-- intro-end -->")[0]
    home = _text(SITE / "index.html")
    first_words = " ".join(re.sub(r"[*`]", "", intro).split()[:12])
    assert first_words in home, f"the home page does not open with the README's introduction: {first_words!r}"
    assert "The test command is" not in home and "Quick start" not in home, "the home page has more than the intro"
    assert _parse(SITE / "index.html").images, "the README's figure is not on the home page"
    for page in ("setup", "development", "generated/benchmarks", "generated/vs_sb3", "generated/cli"):
        assert (SITE / f"{page}.html").is_file(), f"{page} has no page on the site"
    assert "sweep-table" in _text(SITE / "generated" / "cli.html")


def test_every_internal_link_resolves():
    _site_or_fail()
    broken, checked = [], 0
    for path in _pages():
        for link in _parse(path).links:
            parts = urllib.parse.urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:", "data:")):
                continue  # external: the site must not need them, but it may point at them
            target = path if not parts.path else (path.parent / urllib.parse.unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            checked += 1
            if not target.is_file():
                broken.append(f"{path.relative_to(SITE)} -> {link}")
            elif parts.fragment and target.suffix == ".html" and parts.fragment not in _parse(target).ids:
                broken.append(f"{path.relative_to(SITE)} -> {link} (no such anchor)")
    assert checked > 1000, f"only {checked} internal links found: is the site complete?"
    assert not broken, f"{len(broken)} broken internal links, e.g.\n" + "\n".join(broken[:30])


def test_no_page_over_5_mb_and_figures_are_png():
    _site_or_fail()
    heavy, not_png = [], []
    for path in _pages():
        size = path.stat().st_size
        for src in set(_parse(path).images):
            if urllib.parse.urlsplit(src).scheme:
                continue
            image = (path.parent / urllib.parse.unquote(src.split("#")[0])).resolve()
            size += image.stat().st_size if image.is_file() else 0
            if "notebooks" in path.parts and image.suffix.lower() not in (".png", ".svg"):
                not_png.append(f"{path.name}: {src}")
        if size > MAX_PAGE_BYTES:
            heavy.append(f"{path.relative_to(SITE)}: {size / 1e6:.1f} MB")
    assert not heavy, f"pages over 5 MB with their images: {heavy}"
    assert not not_png, f"chapter figures that are not PNG/SVG: {not_png}"


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_no_cell_shows_an_error(chapter):
    _site_or_fail()
    text = (SITE / "notebooks" / f"{chapter}.html").read_text(encoding="utf-8")
    for marker in ("output traceback", "Traceback (most recent call last)", "highlight-ipythontb"):
        assert marker not in text, f"{chapter}: an executed cell shows an error ({marker!r} in the page)"


# --- the browser ------------------------------------------------------------------------------------------------

class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def server():
    _site_or_fail()
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                            functools.partial(_QuietHandler, directory=str(SITE)))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        pytest.skip(f"BROWSER TEST NOT RUN: Playwright is not installed ({exc}); pip install -e '.[book]'")
    if not (Path(CHROMIUM).is_file() or shutil.which(CHROMIUM)):
        pytest.skip(f"BROWSER TEST NOT RUN: no Chromium at {CHROMIUM}; install it with `apt-get install -y chromium` "
                    "(as root) or point IRL_COURSE_CHROMIUM at one")
    with sync_playwright() as p:
        try:
            chromium = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"], headless=True)
        except Exception as exc:  # noqa: BLE001 - any launch failure means: no browser here
            pytest.skip(f"BROWSER TEST NOT RUN: Chromium at {CHROMIUM} did not start: {str(exc)[:500]}")
        yield chromium
        chromium.close()


class _Watched:
    """A page with its console errors, uncaught exceptions and failed requests recorded."""

    def __init__(self, browser, width=1280, height=900):
        self.context = browser.new_context(viewport={"width": width, "height": height})
        self.page = self.context.new_page()
        self.page.set_default_timeout(TIMEOUT_MS)
        self.problems = []
        self.page.on("console", lambda m: m.type == "error" and self.problems.append(f"console: {m.text}"))
        self.page.on("pageerror", lambda e: self.problems.append(f"exception: {e}"))
        self.page.on("requestfailed", lambda r: self.problems.append(f"request failed: {r.url} {r.failure}"))
        self.page.on("response", lambda r: r.status >= 400 and self.problems.append(f"HTTP {r.status}: {r.url}"))

    def open(self, url):
        self.page.goto(url, wait_until="load")
        self.page.wait_for_load_state("networkidle")
        return self.page

    def close(self):
        self.context.close()


def _typeset(page):
    """Wait for MathJax to finish; (math elements, rendered containers, TeX errors)."""
    page.wait_for_function("() => !document.querySelector('.math') || (window.MathJax && MathJax.startup"
                           " && MathJax.startup.promise)")
    page.evaluate("() => window.MathJax && MathJax.startup ? MathJax.startup.promise.then(() => true) : true")
    return page.evaluate("""() => [document.querySelectorAll('span.math, div.math').length,
                                   document.querySelectorAll('mjx-container').length,
                                   document.querySelectorAll('mjx-merror, [data-mjx-error]').length]""")


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_chapter_page_in_chromium(browser, server, chapter):
    watched = _Watched(browser)
    try:
        page = watched.open(f"{server}/notebooks/{chapter}.html")
        page.wait_for_function("() => [...document.images].every(i => i.complete)")
        images = page.evaluate("() => [...document.images].map(i => [i.currentSrc || i.src, i.naturalWidth])")
        figures = page.locator(".cell_output img").count()
        errors = page.locator(".cell_output .traceback, .output.traceback, .output.error").count()
        maths, rendered, tex_errors = _typeset(page)
        title = page.title()
        problems = list(watched.problems)
    finally:
        watched.close()
    assert not problems, f"{chapter}: {problems}"
    assert figures >= 1 or chapter in NO_FIGURE, f"{chapter}: no figure in the executed chapter"
    unloaded = [src for src, width in images if not width]
    assert not unloaded, f"{chapter}: images that did not load: {unloaded}"
    assert errors == 0, f"{chapter}: {errors} cell outputs show an error"
    assert rendered >= maths, f"{chapter}: {maths} maths elements but {rendered} typeset by MathJax"
    assert tex_errors == 0, f"{chapter}: {tex_errors} maths expressions with a TeX error"
    assert "Chapter" in title or chapter.startswith("00"), f"{chapter}: unexpected title {title!r}"


def test_the_maths_is_typeset_where_the_chapters_have_it(browser, server):
    watched = _Watched(browser)
    try:
        page = watched.open(f"{server}/notebooks/01_mdps_and_gymnasium.html")
        maths, rendered, tex_errors = _typeset(page)
    finally:
        watched.close()
    assert maths >= 10 and rendered >= maths and tex_errors == 0, (maths, rendered, tex_errors)


@pytest.mark.parametrize("word, expected", [("Bellman", "01_mdps_and_gymnasium"), ("GAIL", "07_imitation_and_gail")])
def test_search_finds(browser, server, word, expected):
    watched = _Watched(browser)
    try:
        page = watched.open(f"{server}/search.html?q={word}")
        page.wait_for_selector("#search-results ul.search li", state="attached")
        page.wait_for_function("() => !document.querySelector('#search-progress') || "
                               "!document.querySelector('#search-progress').textContent.includes('Preparing')")
        page.wait_for_timeout(500)  # results are appended as they are scored
        hits = page.evaluate("() => [...document.querySelectorAll('#search-results ul.search li a')]"
                             ".map(a => a.getAttribute('href'))")
        problems = list(watched.problems)
    finally:
        watched.close()
    assert not problems, problems
    assert any(expected in (h or "") for h in hits), f"search for {word!r} did not list {expected}: {hits[:10]}"


def test_screenshots(browser, server):
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    watched = _Watched(browser)
    try:
        page = watched.open(f"{server}/notebooks/07_imitation_and_gail.html")
        _typeset(page)
        page.screenshot(path=str(SCREENSHOTS / "chapter_07.png"))
        figure = page.locator("div.cell", has_text="BC and GAIL against the number of demonstrations").locator(
            ".cell_output img").first  # the two-panel BC-versus-GAIL figure
        figure.scroll_into_view_if_needed()
        figure.screenshot(path=str(SCREENSHOTS / "chapter_07_bc_vs_gail.png"))
        page = watched.open(f"{server}/api/index.html")
        page.screenshot(path=str(SCREENSHOTS / "api.png"))
        page = watched.open(f"{server}/api/generated/irl_course.irl.gail.html")
        page.screenshot(path=str(SCREENSHOTS / "api_gail.png"))
        problems = list(watched.problems)
    finally:
        watched.close()
    assert not problems, problems
    for name in ("chapter_07.png", "chapter_07_bc_vs_gail.png", "api.png", "api_gail.png"):
        assert (SCREENSHOTS / name).stat().st_size > 10_000, f"{name} looks empty"
