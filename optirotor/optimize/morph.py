"""Disk axial positions as design variables: a morphed mesh (element lengths as functions of
the disk positions, so the topology and the dof map never change during a search).

The mesh of the problem's starting values fixes the topology: node count, dof map, the
segment of every element and the node of every component. Between neighbouring *anchors*
(segment ends, bearings, unbalances given by position, disks) the interior nodes are spread
uniformly, so every node position, and every element length, is an affine function of the
disk positions v: z = z0 + P v, L = L0 + D v with D = diff(P). A moved disk carries its
node (and the unbalances given by its name); nothing else moves.

The shaft element matrices are smooth in L: one CasADi function per distinct cross-section
gives M_e, K_e, G_e and their exact L-derivatives, so

    dM / dv_j = sum_e scatter(dM_e / dL (L_e)) D[e, j]      (K and G alike).

A layered segment of constant section is a cross-section like any other. The elements of a
tapered segment depend on where they lie, not only on their length: one CasADi function per
tapered segment gives their matrices from the end positions (z_l, z_r) and the exact
derivatives with respect to both, added as dM_e/dz_l P[e, j] + dM_e/dz_r P[e + 1, j].

Disk, bearing and support matrices do not depend on the positions (their nodes never change),
and the support/bearing targets stay affine (:func:`~optirotor.optimize.design.affine_model`).
Bounds that would let a disk leave its segment, pass a bearing, an unbalance or another disk,
or come closer to them than a minimum spacing, are refused: the topology holds on the box.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi
import numpy as np
import scipy.sparse

from optirotor.model.assembly import DofMap, RotorModel
from optirotor.model.mesh import MERGE_TOLERANCE, Mesh, segment_element, segment_ends
from optirotor.optimize.design import AffineModel, affine_model, get_value, with_values
from optirotor.spec.errors import ProblemError
from optirotor.spec.problem import Problem

MIN_SPACING = 1e-3
"""Smallest allowed distance between a moving disk and its neighbouring anchors, as a fraction
of the shaft length."""


@dataclass(frozen=True)
class Anchor:
    """A point the uniform spreading runs between: fixed, or a moving disk."""

    z: float
    """Position at the starting values, m."""
    lower: float
    """Smallest position it can take on the bounds, m (= z when fixed)."""
    upper: float
    """Largest position it can take on the bounds, m (= z when fixed)."""
    column: int | None
    """Index of the moving disk among the disk targets; None for a fixed point."""
    label: str
    """What it is, for messages ("bearing B1", "disk d2", "the left shaft end")."""


@dataclass(frozen=True)
class Morph:
    """Node positions z = offset + slope v of the disk positions v."""

    offset: np.ndarray
    """(nodes,) constant part, m."""
    slope: np.ndarray
    """(nodes, disk targets) d z / d v."""

    def nodes_z(self, disk_positions: np.ndarray) -> np.ndarray:
        """Node positions, m."""
        return self.offset + self.slope @ disk_positions

    @property
    def length_slope(self) -> np.ndarray:
        """(elements, disk targets) d L_e / d v, exact (the lengths are affine)."""
        return np.diff(self.slope, axis=0)


@dataclass(frozen=True)
class ShaftGroup:
    """The elements of one distinct cross-section/material (or of one tapered segment) and
    their CasADi function."""

    elements: np.ndarray
    """Indices of the elements."""
    function: casadi.Function
    """Row of lengths -> M, K, G, dM/dL, dK/dL, dG/dL, each 8 x (8 elements); for a tapered
    segment rows of left and right end positions -> M, K, G, their derivatives with respect
    to the left end, then to the right end."""
    tapered: bool = False
    """True: a function of the end positions (the elements of a tapered segment)."""


@dataclass(frozen=True)
class MorphedModel:
    """M, K, C, G as functions of support/bearing values (affine) and disk positions (mesh
    morphing); the same interface as :class:`~optirotor.optimize.design.AffineModel`."""

    base: RotorModel
    """The model at the problem's own values, on the morphed mesh."""
    targets: tuple[str, ...]
    """Every design variable, in the order of ``values``."""
    affine: AffineModel
    """The support/bearing targets (its base is assembled on the starting mesh)."""
    fixed: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    """M, K, C, G without the shaft elements, affine targets at zero."""
    morph: Morph
    """Node positions as functions of the disk positions."""
    shaft: tuple[ShaftGroup, ...]
    """Element functions, one per distinct cross-section."""
    scatter: scipy.sparse.csr_matrix
    """(dofs^2, elements * 64): element blocks -> flattened global matrix."""
    affine_columns: tuple[int, ...]
    """Positions of the affine targets in ``values``."""
    disk_columns: tuple[int, ...]
    """Positions of the disk targets in ``values``."""

    def _split(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        values = np.asarray(values, dtype=float)
        return values[list(self.affine_columns)], values[list(self.disk_columns)]

    def nodes(self, values: np.ndarray) -> np.ndarray:
        """Node positions at the physical values, m (refused if the mesh folds)."""
        _, disks = self._split(values)
        nodes = self.morph.nodes_z(disks)
        if np.any(np.diff(nodes) <= 0.0):
            names = [self.targets[j] for j in self.disk_columns]
            raise ProblemError(f"{dict(zip(names, disks.tolist(), strict=True))} folds the "
                               "morphed mesh (an element of length <= 0): keep every disk "
                               "position within its bounds", _file(self.base.problem),
                               "optimize.variable")
        return nodes

    def lengths(self, values: np.ndarray) -> np.ndarray:
        """Element lengths at the physical values, m (refused if the mesh folds)."""
        return np.diff(self.nodes(values))

    def _blocks(self, nodes: np.ndarray) -> list[np.ndarray]:
        """(elements, 8, 8) blocks of M, K, G, of their L-derivatives (elements of constant
        section) and of their derivatives with respect to the left and the right end
        (elements of tapered segments), twelve in all."""
        lengths = np.diff(nodes)
        out = [np.zeros((len(lengths), 8, 8)) for _ in range(12)]
        for group in self.shaft:
            if group.tapered:
                results = group.function(nodes[group.elements][None, :],
                                         nodes[group.elements + 1][None, :])
                blocks = out[:3] + out[6:]
            else:
                results, blocks = group.function(lengths[group.elements][None, :]), out[:6]
            for block, result in zip(blocks, results, strict=True):
                block[group.elements] = np.array(result).reshape(8, -1, 8).transpose(1, 0, 2)
        return out

    def _assemble(self, blocks: np.ndarray) -> np.ndarray:
        """Global matrices of (..., elements, 8, 8) element blocks."""
        lead = blocks.shape[:-3]
        n = self.base.dofs.size
        flat = blocks.reshape(-1, blocks.shape[-3] * 64)
        return (self.scatter @ flat.T).T.reshape(*lead, n, n)

    @property
    def speed_dependent(self) -> bool:
        """True when a bearing or seal is given against rotor speed (bearings stay where
        they are as the disks move: their blocks keep their dofs)."""
        return self.affine.speed_dependent

    def matrices(self, values: np.ndarray, speed_hz: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """M, K, C, G at the physical values: at rest, or at rotor speed ``speed_hz``
        (:meth:`AffineModel.matrices <optirotor.optimize.design.AffineModel.matrices>`)."""
        affine, _ = self._split(values)
        M_e, K_e, G_e, *_ = self._blocks(self.nodes(values))
        M0, K0, C0, G0 = self.fixed
        M = M0 + np.tensordot(affine, self.affine.dM, 1) + self._assemble(M_e)
        K = K0 + np.tensordot(affine, self.affine.dK, 1) + self._assemble(K_e)
        C = C0 + np.tensordot(affine, self.affine.dC, 1)
        if speed_hz is not None and self.affine.speed_dependent:
            at_speed = self.affine.matrices(affine, speed_hz)[:3]
            at_rest = self.affine.matrices(affine)[:3]
            M, K, C = (a + (s - r) for a, s, r in zip((M, K, C), at_speed, at_rest,
                                                       strict=True))
        return M, K, C, G0 + self._assemble(G_e)

    def derivatives(self, values: np.ndarray, speed_hz: float | None = None
                    ) -> tuple[np.ndarray, ...]:
        """dM, dK, dC, dG with respect to each physical value, each (variables, n, n), at
        rest or at rotor speed ``speed_hz``."""
        _, _, _, dM_e, dK_e, dG_e, *by_end = self._blocks(self.nodes(values))
        slope = self.morph.length_slope  # (elements, disk targets)
        n, count = self.base.dofs.size, len(self.targets)
        out = [np.zeros((count, n, n)) for _ in range(4)]
        affine, disks = list(self.affine_columns), list(self.disk_columns)
        own = self.affine.derivatives(self._split(values)[0], speed_hz)
        for k, derivative in enumerate(own[:3]):
            out[k][affine] = derivative
        for k, blocks in ((0, dM_e), (1, dK_e), (3, dG_e)):
            out[k][disks] = self._assemble(np.einsum("eab,ej->jeab", blocks, slope))
        if any(group.tapered for group in self.shaft):
            node_slope = self.morph.slope  # (nodes, disk targets)
            for k, left, right in zip((0, 1, 3), by_end[:3], by_end[3:], strict=True):
                out[k][disks] += self._assemble(np.einsum("eab,ej->jeab", left, node_slope[:-1])
                                                + np.einsum("eab,ej->jeab", right,
                                                            node_slope[1:]))
        return tuple(out)

    def rotor_model(self, values: np.ndarray) -> RotorModel:
        """A RotorModel at the physical values: matrices, morphed mesh, moved disks and the
        unbalances given by their name."""
        _, disks = self._split(values)
        M, K, C, G = self.matrices(values)
        mesh = dataclasses.replace(self.base.mesh, nodes_z=self.morph.nodes_z(disks))
        problem = moved(self.base.problem, list(self.targets), np.asarray(values, float))
        return dataclasses.replace(self.base, problem=problem, mesh=mesh, M=M, K=K, C=C, G=G)


def _file(problem: Problem) -> str:
    return str(problem.source) if problem.source else "<problem>"


def moved(problem: Problem, targets: list[str], values: np.ndarray) -> Problem:
    """The problem at the values, with every unbalance given by disk name at its disk."""
    problem = with_values(problem, targets, values)
    at = {d.name: d.position for d in problem.disks}
    unbalances = tuple(dataclasses.replace(u, position=at[u.disk]) if u.disk else u
                       for u in problem.unbalances)
    return dataclasses.replace(problem, unbalances=unbalances)


def _fixed_anchors(problem: Problem, moving: set[str]) -> list[Anchor]:
    ends = segment_ends(problem.shaft)
    names = ["the left shaft end"] + [f"the joint of rotor.shaft[{i}] and [{i + 1}] (a disk "
                                      "stays in its segment)" for i in range(1, len(ends) - 1)]
    points = list(zip(ends, names + ["the right shaft end"], strict=True))
    points += [(b.position, f"bearing {b.name}") for b in problem.bearings]
    points += [(u.position, f"unbalance[{i}] (given by position)")
               for i, u in enumerate(problem.unbalances, 1) if u.disk is None]
    points += [(d.position, f"disk {d.name}") for d in problem.disks if d.name not in moving]
    points.sort(key=lambda point: point[0])  # segment ends first among equals
    merged: list[tuple[float, str]] = []
    for z, label in points:
        if merged and z - merged[-1][0] <= MERGE_TOLERANCE * ends[-1]:
            merged[-1] = (merged[-1][0], f"{merged[-1][1]} and {label}")
        else:
            merged.append((float(z), label))
    return [Anchor(z, z, z, None, label) for z, label in merged]


def _bounds_of(problem: Problem, target: str, bounds: Mapping | None) -> tuple[float, float]:
    if bounds is not None and target in bounds:
        return tuple(float(b) for b in bounds[target])
    declared = problem.optimize.variables if problem.optimize else ()
    for variable in declared:
        if variable.target == target:
            return variable.lower, variable.upper
    raise ProblemError(f"{target} needs bounds: declare it as an [[optimize.variable]] with "
                       "lower and upper (m), or pass bounds", _file(problem), "optimize.variable",
                       "target")


def _table(problem: Problem, target: str) -> str:
    declared = [v.target for v in problem.optimize.variables] if problem.optimize else []
    return f"optimize.variable[{declared.index(target) + 1}]" if target in declared \
        else "optimize.variable"


def anchors(problem: Problem, disk_targets: list[str], bounds: Mapping | None = None,
            min_spacing: float = MIN_SPACING) -> list[Anchor]:
    """Fixed points and moving disks in axial order, checked: on the whole box of bounds
    every moving disk keeps ``min_spacing`` (fraction of the shaft length) to its neighbours."""
    names = [t.split(".")[1] for t in disk_targets]
    moving = []
    for column, (target, name) in enumerate(zip(disk_targets, names, strict=True)):
        start = get_value(problem, target)
        lower, upper = _bounds_of(problem, target, bounds)
        moving.append(Anchor(start, min(lower, start), max(upper, start), column,
                             f"disk {name}"))
    ordered = sorted(_fixed_anchors(problem, set(names)) + moving, key=lambda a: a.z)
    spacing = min_spacing * problem.shaft_length
    for left, right in zip(ordered[:-1], ordered[1:], strict=True):
        if right.lower - left.upper < spacing and (left.column is not None
                                                   or right.column is not None):
            _refuse(problem, disk_targets, left, right, spacing, bounds)
    return ordered


def _refuse(problem: Problem, disk_targets: list[str], left: Anchor, right: Anchor,
            spacing: float, bounds: Mapping | None) -> None:
    mover, other, field = (left, right, "upper") if left.column is not None \
        else (right, left, "lower")
    target = disk_targets[mover.column]
    lower, upper = _bounds_of(problem, target, bounds)
    reach = other.lower if field == "upper" else other.upper
    where = f"{other.label} at {other.z:g} m" if other.column is None \
        else f"{other.label} (whose bounds reach {reach:g} m)"
    limit = f"<= {reach - spacing:g}" if field == "upper" else f">= {reach + spacing:g}"
    raise ProblemError(f"{target}: bounds [{lower:g}, {upper:g}] m (starting value "
                       f"{mover.z:g} m) would let {mover.label} come within {spacing:g} m of "
                       f"{where}; the morphed mesh keeps its topology only with the {field} "
                       f"bound {limit} m", _file(problem), _table(problem, target), field)


def morph(mesh: Mesh, ordered: list[Anchor], disk_count: int) -> Morph:
    """Uniform spreading between the anchors, with the starting mesh's node count in each gap.

    Examples
    --------
    >>> mesh = Mesh(np.array([0.0, 0.25, 0.5, 0.75, 1.0]), (0, 0, 0, 0))
    >>> ends = [Anchor(0.0, 0.0, 0.0, None, "a"), Anchor(1.0, 1.0, 1.0, None, "b")]
    >>> m = morph(mesh, [ends[0], Anchor(0.5, 0.2, 0.8, 0, "disk"), ends[1]], 1)
    >>> m.nodes_z(np.array([0.2])).round(3).tolist()
    [0.0, 0.1, 0.2, 0.6, 1.0]
    """
    index = [mesh.node_at(a.z) for a in ordered]
    offset, slope = np.zeros(len(mesh.nodes_z)), np.zeros((len(mesh.nodes_z), disk_count))

    def add(nodes: np.ndarray, anchor: Anchor, weight: np.ndarray, node: int) -> None:
        if anchor.column is None:
            offset[nodes] += weight * mesh.nodes_z[node]
        else:
            slope[nodes, anchor.column] += weight

    for k, (left, right) in enumerate(zip(ordered[:-1], ordered[1:], strict=True)):
        first, last = index[k], index[k + 1]
        nodes = np.arange(first, last)  # the right anchor's node opens the next gap
        t = (nodes - first) / (last - first)
        add(nodes, left, 1.0 - t, first)
        add(nodes, right, t, last)
    add(np.array([index[-1]]), ordered[-1], np.ones(1), index[-1])
    return Morph(offset, slope)


def _section_key(problem: Problem, seg: int) -> tuple:
    """Elements with equal keys have equal matrices at equal lengths."""
    s = problem.shaft[seg]
    if s.tapered:
        return ("tapered", seg)
    if s.layers:
        return ("layers", s.layers)
    return (s.outer_diameter, s.inner_diameter, s.material)


def _derivatives(blocks: list, symbol: casadi.SX) -> list:
    return [casadi.reshape(casadi.jacobian(casadi.vec(b), symbol), 8, 8) for b in blocks]


def shaft_groups(problem: Problem, mesh: Mesh) -> tuple[ShaftGroup, ...]:
    """One CasADi function of the element length per distinct cross-section, mapped over
    that section's elements; one of the end positions per tapered segment (built once per
    model)."""
    shear = problem.element == "timoshenko"
    keys: dict[tuple, list[int]] = {}
    for e, seg in enumerate(mesh.element_segment):
        keys.setdefault(_section_key(problem, seg), []).append(e)
    ends = segment_ends(problem.shaft)
    groups = []
    for elements in keys.values():
        seg = mesh.element_segment[elements[0]]
        segment = problem.shaft[seg]
        if segment.tapered:
            left, right = casadi.SX.sym("z_left"), casadi.SX.sym("z_right")
            span = [(z - ends[seg]) / segment.length for z in (left, right)]
            element = segment_element(segment, right - left, *span, shear)
            blocks = [element[k] for k in ("M", "K", "G")]
            blocks += _derivatives(blocks, left) + _derivatives(blocks, right)
            function = casadi.Function("tapered_shaft_element", [left, right], blocks)
        else:
            length = casadi.SX.sym("length")
            element = segment_element(segment, length, 0.0, 1.0, shear)
            blocks = [element[k] for k in ("M", "K", "G")]
            blocks += _derivatives(blocks, length)
            function = casadi.Function("shaft_element", [length], blocks)
        groups.append(ShaftGroup(np.array(elements), function.map(len(elements)),
                                 segment.tapered))
    return tuple(groups)


def scatter_matrix(dofs: DofMap, elements: int) -> scipy.sparse.csr_matrix:
    """The 0/1 matrix that adds element e's 8 x 8 block at nodes (e, e + 1)."""
    n = dofs.size
    rows, cols = [], []
    for e in range(elements):
        index = np.array(dofs.node(e) + dofs.node(e + 1))
        rows.append((index[:, None] * n + index[None, :]).ravel())
        cols.append(e * 64 + np.arange(64))
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    return scipy.sparse.csr_matrix((np.ones(len(rows)), (rows, cols)),
                                   shape=(n * n, elements * 64))


def morphed_model(problem: Problem, targets: Sequence[str],
                  bounds: Mapping[str, tuple[float, float]] | None = None,
                  min_spacing: float = MIN_SPACING) -> MorphedModel:
    """The design model of support/bearing targets and ``disk.NAME.position`` targets.

    ``bounds`` maps a disk target to (lower, upper), m; by default the problem's
    ``[[optimize.variable]]`` bounds. The topology is that of the mesh of the problem's own
    values and holds on the whole box (checked); the matrices at the starting values equal
    the assembled ones where the mesher's nodes are already uniform between the anchors.

    Examples
    --------
    >>> import optirotor
    >>> p = optirotor.load_problem("problems/jeffcott.toml")
    >>> model = morphed_model(p, ["disk.disk.position"], {"disk.disk.position": (0.2, 0.8)})
    >>> M, K, C, G = model.matrices(np.array([0.3]))
    >>> model.rotor_model(np.array([0.3])).mesh.nodes_z[5].item()
    0.3
    """
    targets = list(targets)
    for target in targets:
        kind, name, quantity = target.split(".")
        if kind == "disk" and (quantity != "position"
                               or name not in {d.name for d in problem.disks}):
            raise ProblemError(f"{target} is not a disk position; disks: "
                               f"{', '.join(d.name for d in problem.disks) or 'none'}",
                               _file(problem), "optimize.variable", "target")
    disk_columns = tuple(j for j, t in enumerate(targets) if t.startswith("disk."))
    affine_columns = tuple(j for j in range(len(targets)) if j not in disk_columns)
    disk_targets = [targets[j] for j in disk_columns]
    affine = affine_model(problem, [targets[j] for j in affine_columns])
    n = affine.base.dofs.size
    affine = dataclasses.replace(affine, **{k: np.reshape(getattr(affine, k), (-1, n, n))
                                            for k in ("dM", "dK", "dC")})
    mesh = affine.base.mesh
    ordered = anchors(problem, disk_targets, bounds, min_spacing)
    groups = shaft_groups(problem, mesh)
    scatter = scatter_matrix(affine.base.dofs, len(mesh.element_lengths))
    model = MorphedModel(affine.base, tuple(targets), affine, (), morph(mesh, ordered,
                         len(disk_targets)), groups, scatter, affine_columns, disk_columns)
    M_e, K_e, G_e, *_ = model._blocks(mesh.nodes_z)
    fixed = (affine.M0 - model._assemble(M_e), affine.K0 - model._assemble(K_e), affine.C0,
             affine.base.G - model._assemble(G_e))
    model = dataclasses.replace(model, fixed=fixed)
    start = np.array([get_value(problem, t) for t in targets])
    return dataclasses.replace(model, base=model.rotor_model(start))
