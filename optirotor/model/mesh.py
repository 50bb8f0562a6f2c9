"""Shaft mesh: nodes at segment ends, uniform subdivisions, and every component position."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optirotor.spec.problem import Problem, ShaftSegment

MERGE_TOLERANCE = 1e-9
"""Points closer than this fraction of the shaft length are one node."""


@dataclass(frozen=True)
class Mesh:
    """Node positions and the segment each element belongs to."""

    nodes_z: np.ndarray
    """Axial node positions, m, ascending."""
    element_segment: tuple[int, ...]
    """Index of the shaft segment of each element (node e to node e + 1)."""

    @property
    def element_lengths(self) -> np.ndarray:
        """Length of every element, m."""
        return np.diff(self.nodes_z)

    def node_at(self, z: float) -> int:
        """Index of the node at axial position ``z`` (which must be a node)."""
        index = int(np.argmin(np.abs(self.nodes_z - z)))
        tolerance = MERGE_TOLERANCE * max(self.nodes_z[-1], 1.0) * 10
        if abs(self.nodes_z[index] - z) > tolerance:
            raise ValueError(f"no node at z = {z} m")
        return index


def segment_ends(shaft: tuple[ShaftSegment, ...]) -> np.ndarray:
    """Axial positions of the segment boundaries, from 0."""
    return np.concatenate([[0.0], np.cumsum([s.length for s in shaft])])


def build_mesh(problem: Problem) -> Mesh:
    """Nodes at every segment end and uniform subdivision, plus one at every disk, bearing and
    unbalance position that does not already fall on one.

    Examples
    --------
    >>> from optirotor.spec.problem import Material, ShaftSegment, Problem, Analysis
    >>> steel = Material("steel", 2e11, 7800.0, 8e10)
    >>> p = Problem("p", "timoshenko", (ShaftSegment(1.0, 0.05, 0.0, steel, 4),), (), (), (),
    ...             (), Analysis((0.0, 10.0), 1.0, (0.0,)))
    >>> build_mesh(p).nodes_z.tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    ends = segment_ends(problem.shaft)
    points = [np.linspace(ends[i], ends[i + 1], s.elements + 1)
              for i, s in enumerate(problem.shaft)]
    extra = [d.position for d in problem.disks] + [b.position for b in problem.bearings]
    extra += [u.position for u in problem.unbalances]
    nodes = np.sort(np.concatenate(points + [np.asarray(extra, dtype=float)]))
    tolerance = MERGE_TOLERANCE * ends[-1]
    keep = np.concatenate([[True], np.diff(nodes) > tolerance])
    nodes = nodes[keep]
    nodes[-1] = ends[-1]
    midpoints = 0.5 * (nodes[:-1] + nodes[1:])
    segment = np.clip(np.searchsorted(ends, midpoints) - 1, 0, len(problem.shaft) - 1)
    return Mesh(nodes, tuple(int(s) for s in segment))
