"""The design-variable targets of ``[[optimize.variable]]``: what each kind of table offers,
what a bearing's targets move, and which of them cannot be declared together.

A target is ``kind.NAME.quantity``. A bearing offers its isotropic ``k`` and ``c`` (both
direct terms), one direct term (``kxx``, ``kyy``, ``cxx``, ``cyy``), and a scale of its whole
stiffness or damping matrix (``k_scale``, ``c_scale``: a factor on [[kxx, kxy], [kyx, kyy]]
as the problem gives it, 1 = the problem as written), which lets anisotropic and
cross-coupled bearings be designed. Each is affine in the matrices on its own; a scale of a
matrix another variable also sets is not (their product), and ``k`` with ``kxx`` would set
one entry twice, so those pairs are refused at load (:func:`check_bearing_targets`).
"""

from __future__ import annotations

QUANTITIES = {"support": ("k", "mass", "c"),
              "bearing": ("k", "c", "kxx", "kyy", "cxx", "cyy", "k_scale", "c_scale"),
              "disk": ("position",)}
"""The quantities each kind of table offers as a design variable."""
SCALES = {"k_scale": "k", "c_scale": "c"}
"""Each scale and the matrix symbol it multiplies (``k``: stiffness, ``c``: damping)."""
DIRECT = {"kxx": ("k", 0), "kyy": ("k", 1), "cxx": ("c", 0), "cyy": ("c", 1)}
"""Each direct-term target: its matrix symbol and the diagonal index it sets."""
UNITS = {"k": "N/m", "kxx": "N/m", "kyy": "N/m", "c": "N s/m", "cxx": "N s/m",
         "cyy": "N s/m", "mass": "kg"}
"""SI unit of each quantity that carries one (a scale is a plain factor)."""


def matrix_symbol(quantity: str) -> str | None:
    """``"k"`` or ``"c"``: the bearing matrix a bearing quantity moves (None otherwise).

    Examples
    --------
    >>> matrix_symbol("k_scale"), matrix_symbol("cyy"), matrix_symbol("mass")
    ('k', 'c', None)
    """
    if quantity in SCALES:
        return SCALES[quantity]
    if quantity in DIRECT:
        return DIRECT[quantity][0]
    return quantity if quantity in ("k", "c") else None


def clash(first: str, second: str) -> bool:
    """True when two quantities of one bearing cannot both be design variables: they move
    the same matrix and one of them is a scale (the model would hold their product), or
    both set the same entry (``k`` with ``kxx``). ``kxx`` with ``kyy`` is fine.

    Examples
    --------
    >>> clash("k_scale", "kxx"), clash("k", "kyy"), clash("kxx", "kyy"), clash("k_scale", "c")
    (True, True, False, False)
    """
    symbol = matrix_symbol(first)
    if symbol is None or symbol != matrix_symbol(second):
        return False
    return not (first in DIRECT and second in DIRECT and first != second)


def check_bearing_targets(item, target: str, earlier: list[str], bearings) -> None:
    """Refuse a bearing target whose bearing cannot carry it: one that clashes with an
    earlier target of the same bearing (:func:`clash`), and a scale of a matrix that is
    zero (the variable would change nothing). ``item``: the variable's TableReader."""
    _, name, quantity = target.split(".")
    what = "stiffness" if matrix_symbol(quantity) == "k" else "damping"
    for other in earlier:
        kind, other_name, other_quantity = other.split(".")
        if kind == "bearing" and other_name == name and clash(quantity, other_quantity):
            why = "a scale of a matrix another variable also sets is not affine in the " \
                "design (the model would hold their product)" \
                if quantity in SCALES or other_quantity in SCALES else \
                "they would set the same entry twice"
            raise item.error("target", f"{target!r} and {other!r} both move bearing {name}'s "
                                       f"{what}: {why}; give one of them (kxx with kyy, or "
                                       "k_scale with c_scale, is fine)")
    bearing = next(b for b in bearings if b.name == name)
    if quantity in SCALES and bearing.coefficients is None:
        matrix = bearing.stiffness if SCALES[quantity] == "k" else bearing.damping
        if not any(value for row in matrix for value in row):
            raise item.error("target", f"{target!r} scales bearing {name}'s {what}, which "
                                       "the problem gives as zero: the variable would change "
                                       f"nothing; give the bearing a {what} or choose "
                                       f"bearing.{name}.{SCALES[quantity]}")


def check_variable_bounds(item, target: str, lower: float, upper: float, length: float,
                          tabulated: set[str], decades: int) -> None:
    """Refuse bounds that admit a value the target's own field refuses (so no design the
    search returns can be one the loader would not accept), or more than ``decades``
    decades. A scale must stay > 0: it multiplies the bearing's matrix as written."""
    kind, name, quantity = target.split(".")
    if kind == "disk":
        if lower < 0.0 or upper > length:
            raise item.error("lower" if lower < 0.0 else "upper",
                             f"disk positions lie on the shaft, 0 to {length:g} m; got "
                             f"[{lower:g}, {upper:g}]")
        return
    plain_support_k = kind == "support" and quantity == "k" and name not in tabulated
    if plain_support_k and lower <= 0.0:
        raise item.error("lower", f"support stiffness to ground must be > 0 N/m, got {lower:g}")
    if quantity in SCALES and lower <= 0.0:
        raise item.error("lower", f"{quantity} is a factor on bearing {name}'s matrix as the "
                                  f"problem gives it and must stay > 0, got {lower:g} (1 = "
                                  "the problem as written)")
    if lower < 0.0:
        raise item.error("lower", f"{quantity} must be >= 0 {UNITS[quantity]}, got {lower:g}")
    if lower > 0.0 and upper / lower > 10.0 ** decades:
        raise item.error("upper", f"[{lower:g}, {upper:g}] spans more than {decades} "
                                  "decades; narrow the bounds to the values a design can "
                                  "have")
