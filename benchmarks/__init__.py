"""Benchmarks: scripts that measure speed and memory and print figures, never assert them.

Convention: each benchmark is a script ``benchmarks/bench_<topic>.py`` whose ``main()`` prints one JSON
object per line, each with at least ``"benchmark"``, ``"case"``, the measured figures with their unit
in the key (``"sweeps_per_s"``, ``"peak_mib"``) and ``"machine"`` facts. Run them all, or some:

    python -m benchmarks                     # every bench_*.py
    python -m benchmarks value_iteration     # just bench_value_iteration.py
    make bench
"""
