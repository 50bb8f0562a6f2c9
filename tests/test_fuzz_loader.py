"""Mutation fuzz of the loader: a few hundred damaged copies of the bundled problems.

Each mutation deletes, duplicates or retypes one field, or gives it an extreme or
non-physical value. The loader must either refuse it with a ProblemError that names the
file (and says what is wrong) or return a Problem; never raise anything else (a traceback
for the user). The mutations are drawn from a fixed seed, so a failure is reproducible.
"""

from __future__ import annotations

import copy
import math
import random
import tomllib

import pytest
from conftest import ROOT

from optirotor.spec.errors import ProblemError
from optirotor.spec.loader import problem_from_dict

SOURCES = ["jeffcott.toml", "two_disk_rotor.toml", "jeffcott_design.toml",
           "jeffcott_support_mass.toml", "aero_hp_rotor.toml", "aero_hp_rotor_design.toml"]
VALUES = [0, -1, 0.0, -1.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, True, "",
          "x", [], [1.0], [[1.0]], {}, {"a": 1}, 2**63, -(2**63), 1e20, 1e21]
MUTATIONS = 400


def leaves(data, path=()):
    """Every (path, value) of a parsed TOML document, tables and arrays descended."""
    if isinstance(data, dict):
        for key, value in data.items():
            yield path + (key,), value
            yield from leaves(value, path + (key,))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield path + (i,), value
            yield from leaves(value, path + (i,))


def mutated(data, rng: random.Random):
    """A deep copy of ``data`` with one field deleted, duplicated under another name, or
    replaced by a value of VALUES."""
    data = copy.deepcopy(data)
    path, _ = rng.choice(list(leaves(data)))
    parent = data
    for step in path[:-1]:
        parent = parent[step]
    key = path[-1]
    action = rng.choice(["delete", "replace", "replace", "rename"])
    if action == "delete":
        del parent[key]
    elif action == "rename" and isinstance(parent, dict):
        parent[f"{key}_x"] = parent.pop(key)
    else:
        parent[key] = rng.choice(VALUES)
    return data, f"{action} {'.'.join(map(str, path))}"


def documents():
    for name in SOURCES:
        path = ROOT / "problems" / name
        yield path, tomllib.loads(path.read_text())


@pytest.mark.parametrize("seed", range(4))
def test_a_damaged_problem_is_refused_naming_the_file_or_loads(seed):
    rng = random.Random(seed)
    sources = list(documents())
    refused = loaded = 0
    for _ in range(MUTATIONS // 4):
        path, data = rng.choice(sources)
        damaged, what = mutated(data, rng)
        try:
            problem_from_dict(damaged, str(path), source=path)
        except ProblemError as exc:
            assert exc.file == str(path), what
            assert exc.reason.strip(), what
            refused += 1
        except Exception as exc:  # noqa: BLE001 - exactly what the test is about
            pytest.fail(f"{what}: {type(exc).__name__}: {exc}")
        else:
            loaded += 1
    # the mutations are mostly refusals; a few (a deleted optional field, a bigger number
    # that is still valid) load
    assert refused > loaded > 0
