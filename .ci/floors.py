"""Print a pip constraints file that pins every dependency of ``.[test]`` to its floor.

Each requirement ``name[extras]>=X`` of pyproject.toml (the core dependencies and the
``test`` extra) becomes ``name==X``; a requirement without a floor is an error, so every
dependency states the lowest version the project is tested with.
"""

import re
import sys
import tomllib
from pathlib import Path

project = tomllib.loads((Path(__file__).parent.parent / "pyproject.toml").read_text())["project"]
requirements = project["dependencies"] + project["optional-dependencies"]["test"]
for requirement in requirements:
    match = re.fullmatch(r"([A-Za-z0-9_.-]+)(\[[^\]]*\])?\s*>=\s*([0-9][^,;\s]*)", requirement)
    if match is None:
        sys.exit(f"pyproject.toml: {requirement!r} has no '>=' floor")
    print(f"{match.group(1)}=={match.group(3)}")
