"""pytest configuration: the ROSS golden generator runs under its own Python (see
tests/ross/README.md) and is never imported by the test suite."""

collect_ignore = ["ross/make_golden.py"]
