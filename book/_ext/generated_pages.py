"""Sphinx extension: rewrite book/generated/*.md from the records before the build reads any page.

The pages are made by ``benchmarks/make_pages.py`` (benchmarks from ``benchmarks/records/`` and the shipped
artefacts, the Stable-Baselines3 comparison, the command line's ``--help``); running it here means the site can
never show a page older than its records. Only pages whose text changed are written, so an unchanged build
stays incremental.
"""

from __future__ import annotations

import sys
from pathlib import Path

from sphinx.application import Sphinx
from sphinx.util import logging

ROOT = Path(__file__).resolve().parents[2]
logger = logging.getLogger(__name__)


def write_generated_pages(app: Sphinx) -> None:
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from benchmarks import make_pages

    changed = make_pages.write(Path(app.srcdir) / "generated")
    if changed:
        logger.info(f"generated pages rewritten: {', '.join(changed)}")


def setup(app: Sphinx):
    app.connect("builder-inited", write_generated_pages)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
