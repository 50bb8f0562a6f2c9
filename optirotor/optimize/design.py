"""Design variables: read and set a target on a Problem, scale it, and the model's
(exactly affine) dependence on it.

Each target enters M, K and C linearly on its own: support mass, stiffness and damping; a
bearing's isotropic ``k`` and ``c``, one direct term (``kxx``, ``kyy``, ``cxx``, ``cyy``),
and the factors ``k_scale`` and ``c_scale`` on its whole stiffness or damping matrix as the
problem gives it (:mod:`optirotor.spec.targets`). So M(v) = M(0) + v dM for each target, and
two assemblies give dM exactly. A scale is always relative to the problem as written: the
bearing keeps its written matrices once a scale is set (:attr:`Bearing.written
<optirotor.spec.problem.Bearing.written>`), so setting a scale on a problem that already
holds one replaces it, and the model assembled with every target at 0 still knows what a
scale multiplies.
Each variable is scaled to z in [0, 1]: logarithmically when its lower bound is positive
(stiffness-like variables and scales span decades), linearly otherwise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from optirotor.model.assembly import assemble, speed_blocks
from optirotor.model.kd import CoefficientBlock
from optirotor.spec.errors import ProblemError
from optirotor.spec.problem import Bearing, DesignVariable, Problem
from optirotor.spec.targets import DIRECT, SCALES, clash, matrix_symbol

AFFINE_TARGETS = {("support", "k"), ("support", "mass"), ("support", "c"), ("bearing", "k"),
                  ("bearing", "c"), ("bearing", "kxx"), ("bearing", "kyy"), ("bearing", "cxx"),
                  ("bearing", "cyy"), ("bearing", "k_scale"), ("bearing", "c_scale")}


def _split(target: str) -> tuple[str, str, str]:
    kind, name, quantity = target.split(".")
    return kind, name, quantity


def get_value(problem: Problem, target: str) -> float:
    """The value a problem gives ``target``: a support's or bearing's ``k``/``c`` isotropic (x
    and y equal, no cross terms), a direct term as it stands, a scale as set (1 when none
    has been: the problem as written).

    Examples
    --------
    >>> import optirotor
    >>> p = optirotor.load_problem("problems/jeffcott_support_mass.toml")
    >>> get_value(p, "support.S1.mass"), get_value(p, "bearing.B1.k")
    (8.0, 5000000.0)
    >>> get_value(p, "bearing.B1.k_scale"), get_value(p, "bearing.B1.kyy")
    (1.0, 5000000.0)
    """
    kind, name, quantity = _split(target)
    if kind == "disk":
        return next(d for d in problem.disks if d.name == name).position
    if kind == "support":
        s = next(s for s in problem.supports if s.name == name)
        if quantity == "mass":
            return s.mass
        pair = s.stiffness if quantity == "k" else s.damping
        if pair[0] != pair[1]:
            raise ProblemError(f"{target} is anisotropic ({pair[0]:g}, {pair[1]:g}); a design "
                               "variable needs one value", _file(problem), f"support {name}")
        return pair[0]
    b = _bearing(problem, target)
    if quantity in SCALES:
        return b.scales[_axis(quantity)]
    matrix = b.stiffness if matrix_symbol(quantity) == "k" else b.damping
    if quantity in DIRECT:
        i = DIRECT[quantity][1]
        return matrix[i][i]
    if matrix[0][0] != matrix[1][1] or matrix[0][1] or matrix[1][0]:
        raise ProblemError(f"{target} is anisotropic or cross-coupled; a design variable needs "
                           f"one isotropic value (bearing.{name}.{quantity}_scale scales the "
                           f"whole matrix, bearing.{name}.{quantity}xx and {quantity}yy set "
                           "one direct term)", _file(problem), f"bearing {name}")
    return matrix[0][0]


def target_reading(problem: Problem, target: str):
    """What a problem file holds of ``target``: its value (:func:`get_value`), or for a
    scale the matrix it multiplies, as nested tuples. A file written with a scale holds the
    scaled coefficients and reads back with scale 1, so its coefficients are what must
    match."""
    kind, _, quantity = _split(target)
    if kind == "bearing" and quantity in SCALES:
        b = _bearing(problem, target)
        if b.coefficients is not None:  # every speed's coefficients of the scaled matrix
            columns = slice(0, 4) if SCALES[quantity] == "k" else slice(4, 8)
            return tuple(tuple(float(v) for v in row)
                         for row in b.coefficients.values[:, columns])
        return b.stiffness if SCALES[quantity] == "k" else b.damping
    return get_value(problem, target)


def _file(problem: Problem) -> str:
    return str(problem.source) if problem.source else "<problem>"


def _axis(quantity: str) -> int:
    """0 for a stiffness quantity, 1 for a damping one (the index into ``written``)."""
    return 0 if matrix_symbol(quantity) == "k" else 1


def _variable_table(problem: Problem, target: str) -> str:
    declared = [v.target for v in problem.optimize.variables] if problem.optimize else []
    return f"optimize.variable[{declared.index(target) + 1}]" if target in declared \
        else "optimize.variable"


def speed_table_refusal(problem: Problem, target: str) -> ProblemError:
    """The error for a single-value design target on a bearing given against rotor speed."""
    _, name, quantity = _split(target)
    return ProblemError(f"{target}: bearing {name} is given against rotor speed (a speed "
                        f"table), and one value of {quantity} cannot replace a table; "
                        f"bearing.{name}.k_scale and bearing.{name}.c_scale scale its "
                        "stiffness or damping at every speed", _file(problem),
                        _variable_table(problem, target), "target")


def _bearing(problem: Problem, target: str) -> Bearing:
    """The bearing a target names; one given against rotor speed carries only the scales
    (a single value cannot replace its table)."""
    _, name, quantity = _split(target)
    bearing = next(b for b in problem.bearings if b.name == name)
    if bearing.coefficients is not None and quantity not in SCALES:
        raise speed_table_refusal(problem, target)
    return bearing


def _scaled(matrix, factor: float) -> tuple[tuple[float, float], tuple[float, float]]:
    return tuple(tuple(factor * entry for entry in row) for row in matrix)


def _set_bearing(bearing: Bearing, target: str, value: float, file: str) -> Bearing:
    """The bearing with one of its targets set (a scale on the matrices as written)."""
    _, name, quantity = _split(target)
    axis = _axis(quantity)
    field = ("stiffness", "damping")[axis]
    written = bearing.written
    if quantity in SCALES:
        written = written or (bearing.stiffness, bearing.damping)
        scales = (value, bearing.scales[1]) if axis == 0 else (bearing.scales[0], value)
        table = None if bearing.coefficients is None else bearing.coefficients.scaled(*scales)
        return dataclasses.replace(bearing, **{field: _scaled(written[axis], value)},
                                   written=written, scales=scales, coefficients=table)
    if written is not None and bearing.scales[axis] != 1.0:
        raise ProblemError(f"{target}: bearing {name}'s {field} is scaled "
                           f"({('k_scale', 'c_scale')[axis]} {bearing.scales[axis]:g}); a "
                           "direct term and a scale of the same matrix cannot both be set",
                           file, "optimize.variable", "target")
    (xx, xy), (yx, yy) = getattr(bearing, field)
    if quantity in DIRECT:
        xx, yy = (value, yy) if DIRECT[quantity][1] == 0 else (xx, value)
    else:  # isotropic k or c: both direct terms (cross terms, zero by get_value, kept)
        xx = yy = value
    matrix = ((xx, xy), (yx, yy))
    if written is not None:  # a later scale multiplies the matrix as now set
        written = (matrix, written[1]) if axis == 0 else (written[0], matrix)
    return dataclasses.replace(bearing, **{field: matrix}, written=written)


def set_value(problem: Problem, target: str, value: float) -> Problem:
    """The problem with ``target`` set to ``value``: a support's or bearing's ``k``/``c`` x
    and y alike, a direct term alone, a scale times the bearing's matrix as written (so
    setting a scale twice is setting it once)."""
    kind, name, quantity = _split(target)
    if kind == "disk":  # an unbalance given by the disk's name moves with it
        disks = tuple(dataclasses.replace(d, position=value) if d.name == name else d
                      for d in problem.disks)
        unbalances = tuple(dataclasses.replace(u, position=value) if u.disk == name else u
                           for u in problem.unbalances)
        level1 = problem.level1  # so does a Level I cross-coupling given by the disk's name
        if level1 is not None and level1.disk == name:
            level1 = dataclasses.replace(level1, location=value)
        return dataclasses.replace(problem, disks=disks, unbalances=unbalances, level1=level1)
    if kind == "support":
        field = {"mass": "mass", "k": "stiffness", "c": "damping"}[quantity]
        new = value if quantity == "mass" else (value, value)
        supports = tuple(dataclasses.replace(s, **{field: new}) if s.name == name else s
                         for s in problem.supports)
        return dataclasses.replace(problem, supports=supports)
    bearing = _bearing(problem, target)
    bearings = tuple(_set_bearing(b, target, value, _file(problem)) if b is bearing else b
                     for b in problem.bearings)
    return dataclasses.replace(problem, bearings=bearings)


def with_values(problem: Problem, targets: list[str], values: np.ndarray) -> Problem:
    """The problem with every target set to its value."""
    for target, value in zip(targets, values, strict=True):
        problem = set_value(problem, target, float(value))
    return problem


def bearing_derivatives(problem: Problem, name: str, targets: list[str]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """d K_b / d v and d C_b / d v, each (variables, 2, 2), of constant bearing ``name``'s own
    stiffness and damping with respect to each target (zero for other elements' targets).
    Each bearing target is affine on its own (a scale multiplies the matrices as written),
    so the matrices at 1 minus those at 0 are the derivative exactly (I for ``k``, one
    diagonal entry for ``kxx``, the written matrix for ``k_scale``)."""
    dK, dC = np.zeros((len(targets), 2, 2)), np.zeros((len(targets), 2, 2))
    for j, target in enumerate(targets):
        kind, owner, _ = _split(target)
        if kind != "bearing" or owner != name:
            continue
        one, zero = (next(b for b in set_value(problem, target, v).bearings if b.name == name)
                     for v in (1.0, 0.0))
        dK[j] = np.subtract(one.stiffness, zero.stiffness)
        dC[j] = np.subtract(one.damping, zero.damping)
    return dK, dC


@dataclass(frozen=True)
class Scaling:
    """z in [0, 1] <-> the physical value of one variable."""

    lower: float
    upper: float
    log: bool

    @classmethod
    def of(cls, variable: DesignVariable) -> Scaling:
        """Log for positive stiffness-like bounds; linear for positions and zero bounds."""
        return cls(variable.lower, variable.upper,
                   variable.lower > 0.0 and not variable.target.startswith("disk."))

    def value(self, z):
        """Physical value at z (floats or CasADi symbols)."""
        if self.log:
            import casadi

            exp = casadi.exp if not isinstance(z, (float, int, np.floating)) else math.exp
            return self.lower * exp(z * math.log(self.upper / self.lower))
        return self.lower + z * (self.upper - self.lower)

    def dvalue_dz(self, z: float) -> float:
        """d value / d z."""
        if self.log:
            return self.value(z) * math.log(self.upper / self.lower)
        return self.upper - self.lower

    def d2value_dz2(self, z: float) -> float:
        """d^2 value / d z^2."""
        if self.log:
            return self.value(z) * math.log(self.upper / self.lower) ** 2
        return 0.0

    def z(self, value: float) -> float:
        """z of a physical value (clipped to [0, 1])."""
        if self.log:
            z = math.log(max(value, self.lower) / self.lower) / math.log(self.upper / self.lower)
        else:
            z = (value - self.lower) / (self.upper - self.lower)
        return min(max(z, 0.0), 1.0)


@dataclass(frozen=True)
class SpeedElement:
    """A bearing or seal given against rotor speed as the design model carries it: its block
    with the coefficients as written (every scale multiplies those) and the factor on its
    stiffness and on its damping, each a design variable or fixed."""

    block: CoefficientBlock
    """The element's coefficients as written, at rest as the assembly puts them in M, K, C
    (times the scales)."""
    k_variable: int | None
    """The index of its ``k_scale`` target, or None (then :attr:`k_fixed`)."""
    c_variable: int | None
    k_fixed: float = 1.0
    c_fixed: float = 1.0

    def scales(self, values: np.ndarray) -> tuple[float, float]:
        """(k factor, c factor) at the physical values."""
        return (self.k_fixed if self.k_variable is None else float(values[self.k_variable]),
                self.c_fixed if self.c_variable is None else float(values[self.c_variable]))


@dataclass(frozen=True)
class AffineModel:
    """M, K, C of the problem as M0 + sum_j v_j dM_j (G does not depend on the targets), the
    model at rest; with bearings or seals given against rotor speed, at a rotor speed W also
    each element's change from rest, its stiffness and damping times their scales:
    K(v, W) = K(v) + sum_e s_k,e(v) (K_e(W) - K_e(0)), the same for C, M without a scale. A
    scale is a design value itself, so the model stays affine in the values at every speed.

    The interface the NLP uses (any design model provides it): ``matrices(values,
    speed_hz=None)`` -> M, K, C, G (at rest, or at rotor speed ``speed_hz``);
    ``derivatives(values, speed_hz=None)`` -> dM, dK, dC, dG with respect to each physical
    value; ``rotor_model(values)``; ``base`` (a RotorModel: dof map, mesh, problem);
    ``speed_dependent``.
    """

    base: object
    """The RotorModel with every target at zero (dof map, mesh, G); its problem's bearings
    keep their written matrices, so a scale set on it is relative to the problem as
    written."""
    targets: tuple[str, ...]
    """The design targets, in the order of the values."""
    M0: np.ndarray
    K0: np.ndarray
    C0: np.ndarray
    dM: np.ndarray
    """(variables, n, n) derivatives of M with respect to each physical value."""
    dK: np.ndarray
    dC: np.ndarray
    speed_elements: tuple[SpeedElement, ...] = ()
    """The bearings and seals given against rotor speed."""

    @property
    def speed_dependent(self) -> bool:
        """True when a bearing or seal is given against rotor speed: the model then has no
        single matrix pencil, and M, K, C hold at one speed (:meth:`matrices`)."""
        return bool(self.speed_elements)

    def matrices(self, values: np.ndarray, speed_hz: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """M, K, C, G at the physical values: at rest, or at rotor speed ``speed_hz``
        (every element given against speed at its coefficients there)."""
        M = self.M0 + np.tensordot(values, self.dM, 1)
        K = self.K0 + np.tensordot(values, self.dK, 1)
        C = self.C0 + np.tensordot(values, self.dC, 1)
        if speed_hz is not None:
            for element, (dK, dC, dM) in zip(self.speed_elements,
                                              self.speed_changes(speed_hz), strict=True):
                k, c = element.scales(values)
                index = np.ix_(element.block.dofs, element.block.dofs)
                K[index] += k * dK
                C[index] += c * dC
                M[index] += dM
        return M, K, C, self.base.G

    def speed_changes(self, speed_hz) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per speed element, (dK, dC, dM) on its block's dofs at ``speed_hz`` against rest,
        as written (before the scales); stacked over an array of speeds."""
        return [element.block.changes(element.block.at(speed_hz))
                for element in self.speed_elements]

    def speed_slopes(self, speed_hz) -> list[tuple[int, tuple[int, ...], np.ndarray, str]]:
        """What each scale variable adds to dK or dC at ``speed_hz`` (float or array):
        (variable, dofs, change from rest as written, "K" or "C") per scale variable of an
        element given against speed (:meth:`derivatives` adds them to the constant part)."""
        out = []
        for element, (dK, dC, _) in zip(self.speed_elements, self.speed_changes(speed_hz),
                                        strict=True):
            for variable, change, name in ((element.k_variable, dK, "K"),
                                           (element.c_variable, dC, "C")):
                if variable is not None:
                    out.append((variable, element.block.dofs, change, name))
        return out

    def derivatives(self, values: np.ndarray, speed_hz: float | None = None
                    ) -> tuple[np.ndarray, ...]:
        """dM, dK, dC, dG at the physical values, each (variables, n, n): constant at rest
        (the same arrays at every call); at rotor speed ``speed_hz`` a scale of an element
        given against speed adds its coefficients' change from rest there."""
        zero = self.__dict__.get("_zero_dG")
        if zero is None:
            zero = np.zeros_like(self.dM)
            zero.setflags(write=False)
            object.__setattr__(self, "_zero_dG", zero)  # frozen dataclass
        slopes = self.speed_slopes(speed_hz) if speed_hz is not None else []
        if not slopes:
            return self.dM, self.dK, self.dC, zero
        dK, dC = self.dK.copy(), self.dC.copy()
        for variable, dofs, change, name in slopes:
            (dK if name == "K" else dC)[variable][np.ix_(dofs, dofs)] += change
        return self.dM, dK, dC, zero

    def rotor_model(self, values: np.ndarray):
        """A RotorModel with the matrices at the physical values and its problem holding
        them too (bearing forces read the bearings' k and c from the problem)."""
        M, K, C, G = self.matrices(values)
        problem = self.base.problem if self.targets is None else \
            with_values(self.base.problem, list(self.targets), values)
        return dataclasses.replace(self.base, problem=problem, M=M, K=K, C=C, G=G)


def affine_model(problem: Problem, targets: list[str]) -> AffineModel:
    """Assemble the model's affine dependence on the targets (two assemblies per target).

    The dof map does not depend on the values (a support of zero mass keeps its dofs, which
    are then massless), so it never changes during a search. Tabulated supports and disk
    positions are not affine and are refused here, and so are single-value targets on a
    bearing given against rotor speed (only its scales apply to every speed), scales of a
    table read from a CSV file (the design could not be written back), and two targets of
    one bearing's matrix of which one is a scale (their product is not affine; the loader
    refuses them too). Bearings and seals given against speed are the model's
    :class:`SpeedElement` s.
    """
    for i, target in enumerate(targets):
        kind, name, quantity = _split(target)
        if (kind, quantity) not in AFFINE_TARGETS:
            raise ProblemError(f"{target} is not affine in the matrices: use "
                               "optirotor.optimize.morph.morphed_model", _file(problem),
                               "optimize.variable")
        if kind == "bearing":
            _bearing(problem, target)
            for other in targets[:i]:
                if other.startswith(f"bearing.{name}.") and clash(quantity, _split(other)[2]):
                    raise ProblemError(f"{target} and {other} both move bearing {name}'s "
                                       "matrix and one is a scale (or both set one entry): "
                                       "not affine in the design; give one of them",
                                       _file(problem), _variable_table(problem, target),
                                       "target")
    if any(s.tabulated for s in problem.supports):
        raise ProblemError("the optimiser needs tabulated supports as their modal realisation "
                           "(give realisation_modes = N in the support): with K_D(W) read "
                           "directly from the table it is not implemented yet", _file(problem),
                           "optimize")
    _refuse_unwritable_scales(problem, targets)
    base = assemble(with_values(problem, targets, np.zeros(len(targets))))
    dM, dK, dC = [], [], []
    for j in range(len(targets)):
        unit = np.zeros(len(targets))
        unit[j] = 1.0
        model = assemble(with_values(problem, targets, unit))
        dM.append(model.M - base.M)
        dK.append(model.K - base.K)
        dC.append(model.C - base.C)
    return AffineModel(base, tuple(targets), base.M, base.K, base.C, np.array(dM), np.array(dK),
                       np.array(dC), _speed_elements(problem, targets, base))


def _speed_elements(problem: Problem, targets: list[str], base) -> tuple[SpeedElement, ...]:
    """Every bearing and seal given against rotor speed, with its coefficients as written
    (the problem with every such bearing's scales at 1) and its scales: a design variable's
    index, or the factor the problem already holds (``base``: the model with the targets at
    0, whose problem holds the fixed factors)."""
    tables = [b.name for b in problem.bearings if b.coefficients is not None]
    written = with_values(problem, [f"bearing.{name}.{q}" for name in tables for q in SCALES],
                          np.ones(len(tables) * len(SCALES)))
    held = {b.name: b.scales for b in base.problem.bearings}
    elements = []
    for block in speed_blocks(written, base.mesh, base.dofs):
        k, c = (f"bearing.{block.name}.{q}" for q in SCALES)
        k_fixed, c_fixed = held.get(block.name, (1.0, 1.0))
        elements.append(SpeedElement(block, targets.index(k) if k in targets else None,
                                     targets.index(c) if c in targets else None,
                                     k_fixed, c_fixed))
    return tuple(elements)


def _refuse_unwritable_scales(problem: Problem, targets: list[str]) -> None:
    """Refuse a scale of a bearing whose coefficients come from a CSV file: the design is
    written back into the problem file's lines (:mod:`optirotor.spec.writer`), and the
    scaled coefficients have no line there."""
    for target in targets:
        kind, name, quantity = _split(target)
        if kind != "bearing" or quantity not in SCALES:
            continue
        table = next(b for b in problem.bearings if b.name == name).coefficients
        if table is not None and table.key == "coefficients":  # a CSV file's table
            raise ProblemError(f"{target}: bearing {name} reads its coefficients from a "
                               "file (coefficients = { file = ... }), and a design is written "
                               "into the problem file's lines, where the scaled coefficients "
                               "have none; give "
                               "the table in the problem file (speed_rpm and the coefficient "
                               "arrays) to scale it", _file(problem),
                               _variable_table(problem, target), "target")
