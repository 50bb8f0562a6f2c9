"""Mutation fuzz of the loader: a few hundred damaged copies of the bundled problems.

Each mutation deletes, duplicates or retypes one field, or gives it an extreme or
non-physical value. The loader must either refuse it with a ProblemError that names the
file (and says what is wrong) or return a Problem; never raise anything else (a traceback
for the user). What loads of the small problems is analysed too: the analysis ends (within
a time limit), or fails with a named numerical error, and its result is a finite result
file that fits its layout. The mutations are drawn from a fixed seed, so a failure is
reproducible; ``benchmarks/fuzz_campaign.py`` runs thousands of them through the commands.
"""

from __future__ import annotations

import copy
import json
import math
import random
import signal
import tomllib

import pytest
from conftest import ROOT

import optirotor
from optirotor.results.files import json_text
from optirotor.results.schema import validate
from optirotor.spec.errors import NumericalError, ProblemError
from optirotor.spec.loader import problem_from_dict

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

SOURCES = ["jeffcott.toml", "two_disk_rotor.toml", "jeffcott_design.toml",
           "jeffcott_support_mass.toml", "aero_hp_rotor.toml", "aero_hp_rotor_design.toml"]
VALUES = [0, -1, 0.0, -1.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, True, "",
          "x", [], [1.0], [[1.0]], {}, {"a": 1}, 2**63, -(2**63), 1e20, 1e21]
MUTATIONS = 400
ANALYSED = {"jeffcott.toml", "two_disk_rotor.toml", "jeffcott_design.toml",
            "jeffcott_support_mass.toml"}
"""Sources whose loaded mutations are analysed too (each in about a second)."""
ANALYSES = 4
"""Loaded mutations analysed per seed (the first ones, in the seeded order): 16 analyses in
all, each about two seconds; benchmarks/fuzz_campaign.py analyses thousands."""
TIME_LIMIT_S = 60
"""An analysis of a ~50-dof rotor that takes longer than this hangs."""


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
    refused = loaded = analysed = 0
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
            if path.name in ANALYSED and analysed < ANALYSES:
                analysed += 1
                _analysed(problem_from_dict(damaged, str(path), source=path), what)
    # the mutations are mostly refusals; a few (a deleted optional field, a bigger number
    # that is still valid) load
    assert refused > loaded > 0 and analysed > 0


def _analysed(problem, what: str) -> None:
    """The analysis of a loaded mutation ends, or stops with a named NumericalError; its
    result is finite (json_text refuses NaN and infinity) and fits the result layout."""
    def hang(signum, frame):
        raise TimeoutError
    previous = signal.signal(signal.SIGALRM, hang)
    signal.alarm(TIME_LIMIT_S)
    try:
        result = optirotor.analyze(problem)
        validate(json.loads(json_text(result.to_dict(), "result.json")))
    except NumericalError as exc:
        assert str(exc).strip(), what
    except TimeoutError:
        pytest.fail(f"{what}: no answer in {TIME_LIMIT_S} s")
    except Exception as exc:  # noqa: BLE001 - exactly what the test is about
        pytest.fail(f"{what}: analysis: {type(exc).__name__}: {exc}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
