"""The browser test of the course website runs only under `make book-test` (IRL_COURSE_BOOK_TEST=1).

`make test` collects tests/ too; without this it would need a built site, Playwright and Chromium.
"""

import os

if os.environ.get("IRL_COURSE_BOOK_TEST", "0") in ("", "0"):
    collect_ignore_glob = ["test_*.py"]
