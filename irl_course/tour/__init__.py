"""The tour, ``python -m irl_course demo``: a short, measured step for each chapter, run by :mod:`irl_course.demo`.

One module per chapter from 03 on (chapters 01 and 02 need only a few lines, which :mod:`irl_course.demo` holds);
each ``demo_step(seed)`` trains or loads something small with the library, prints what it measured and saves its
figure under ``outputs/`` (or ``$IRL_COURSE_OUTPUTS``). The library never imports the tour.
"""
