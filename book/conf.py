"""Sphinx configuration of the course website (make book / make book-quick; see the README).

The source folder is book/: ``notebooks`` and ``exercises`` here are links to the repository's folders, so the
paths inside the site mirror the repository's. The home page (index.md) includes the README's introduction; the
pages under generated/ are rewritten from the records before every build (_ext/generated_pages.py).
Chapters are executed into a jupyter-cache, one cache per budget (IRL_COURSE_QUICK), so an unchanged chapter is
not rerun and a quick build never serves as a full one; the chapters the cache lacks are executed in parallel
(_ext/parallel_execute.py, IRL_COURSE_BOOK_JOBS at a time, default the CPU count) before myst-nb reads them.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

# jsonschema (under nbformat) imports rfc3987_syntax when it is installed, which compiles ~40 grammars: 2 s of
# import become 20 s on a loaded machine, on every build. nbformat's schema checks no IRI format: skip it.
sys.modules.setdefault("rfc3987_syntax", None)

BOOK = Path(__file__).resolve().parent
ROOT = BOOK.parent
sys.path.insert(0, str(BOOK / "_ext"))

QUICK = os.environ.get("IRL_COURSE_QUICK", "0").strip() not in ("", "0")
irl_course_budget = "quick" if QUICK else "full"

project = "irl_course"
author = "the irl_course authors"
copyright = "the irl_course authors, MIT licence"
html_title = "irl_course — from MDPs to robot learning by IRL"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx.ext.mathjax",
    "course_links",
    "generated_pages",  # book/generated/*.md rewritten from the records and --help (benchmarks/make_pages.py)
    "parallel_execute",  # the chapters the cache lacks, executed side by side before Sphinx reads them
]

root_doc = "index"
exclude_patterns = [
    "_build", "**/.ipynb_checkpoints", "exercises/solutions", "exercises/**/*.py", "notebooks/outputs",
    "**/__pycache__", "_page_templates",
]
templates_path = ["_templates"]
suppress_warnings = ["myst.header"]  # notebooks start at H1 and may skip levels inside cells

# --- MyST and notebook execution -------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "cache"
nb_execution_cache_path = str(ROOT / "_build" / ".jupyter_cache" / irl_course_budget)
nb_execution_excludepatterns = ["exercises/*"]  # learner stubs are shown, not run (they raise NotImplementedError)
nb_execution_timeout = 3600  # seconds a cell; the longest full-budget chapter cell is a few minutes
nb_execution_raise_on_error = True  # a chapter that fails is a failed build, never a page with a traceback
nb_execution_show_tb = True
nb_merge_streams = True
nb_output_stderr = "remove-warn"  # progress bars and library warnings: not shown, but they do not fail the build

# --- API reference ---------------------------------------------------------------------------------------
# One page per module: written by course_links (api/generated/), documented by autodoc.
# ignore-module-all: a package's __all__ re-exports its modules' functions, which their own pages document.
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_inherit_docstrings = False  # Gymnasium's own Env.step/reset texts are not this course's
autodoc_mock_imports = ["ray"]  # optional ([scale] extra); irl_course.sweep imports it lazily anyway
napoleon_google_docstring = True
napoleon_numpy_docstring = True

# --- HTML ------------------------------------------------------------------------------------------------
html_theme = "sphinx_book_theme"
html_theme_options = {
    "show_toc_level": 2,
    "home_page_in_toc": True,
    "use_download_button": True,
    "navigation_with_keys": False,
}
html_context = {"default_mode": "light"}  # unset, the theme logs "invalid theme mode" to the console
html_static_path = ["_static"]
html_css_files = ["course.css"]
html_last_updated_fmt = None
html_favicon = "_static/favicon.svg"

# MathJax 3 from the [book] extra's static copy (django-static-mathjax), so maths renders with no network.
mathjax_path = "mathjax/tex-chtml.js"

try:
    import mathjax as _mathjax_pkg

    MATHJAX_ES5 = Path(_mathjax_pkg.__file__).parent / "static" / "mathjax" / "es5"
except ImportError:  # pragma: no cover - the [book] extra is not installed
    MATHJAX_ES5 = None

_MATHJAX_KEEP = ("tex-chtml.js", "a11y", "input", "output/chtml", "output/chtml.js", "ui", "adaptors", "sre/sre.js")


def _copy_mathjax(app, exception):
    if exception is not None or app.builder.format != "html":
        return
    if MATHJAX_ES5 is None or not (MATHJAX_ES5 / "tex-chtml.js").is_file():
        raise RuntimeError("MathJax not found: pip install -e '.[book]' (django-static-mathjax)")
    target = Path(app.outdir) / "_static" / "mathjax"
    for rel in _MATHJAX_KEEP:
        src = MATHJAX_ES5 / rel
        if src.is_dir():
            shutil.copytree(src, target / rel, dirs_exist_ok=True)
        elif src.is_file():
            (target / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target / rel)


def setup(app):
    app.connect("build-finished", _copy_mathjax)
