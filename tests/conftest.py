"""pytest configuration and what every test file shares.

The ROSS golden generator runs under its own Python (see tests/ross/README.md) and is never
imported by the test suite.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
"""The repository's top folder: problems/, results/ and benchmarks/ are found from it."""

collect_ignore = ["ross/make_golden.py"]
