"""Benchmarks: each module `NAME.py` exposes `run(quiet: bool) -> dict` and prints a table
unless `quiet`; `scenarios bench NAME --json` prints the returned dict as one JSON object."""
