"""What the user declared: frozen dataclasses, SI units inside.

Nothing here computes; the loader (:mod:`optirotor.spec.loader`) builds these from a
TOML problem file and validates every field on the way in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Material:
    """An isotropic elastic material."""

    name: str
    """Name of the ``[materials.NAME]`` table."""
    E: float
    """Young's modulus, Pa."""
    rho: float
    """Density, kg/m^3."""
    G: float
    """Shear modulus, Pa (given, or E / (2 (1 + nu)))."""

    @property
    def nu(self) -> float:
        """Poisson's ratio E / (2 G) - 1."""
        return self.E / (2.0 * self.G) - 1.0


@dataclass(frozen=True)
class ShaftLayer:
    """One concentric annulus of a layered shaft segment (a core, a sleeve, a shrunk-on hub)."""

    outer_diameter: tuple[float, float]
    """(left, right) outer diameter, m (equal for a uniform layer)."""
    inner_diameter: tuple[float, float]
    """(left, right) inner diameter, m."""
    material: Material
    """Material of the layer."""
    stiffness: bool = True
    """True: the layer carries bending and shear (adds to EI and kappa G A); False: it adds
    mass, rotary and polar inertia only (a sleeve or impeller hub that does not stiffen)."""


@dataclass(frozen=True)
class ShaftSegment:
    """A hollow or solid circular shaft section: uniform, linearly tapered, or built of
    concentric layers (which may taper too)."""

    length: float
    """Axial length, m."""
    outer_diameter: float
    """Outer diameter, m: at the left end of a tapered segment; the outermost layer's of a
    layered one."""
    inner_diameter: float
    """Inner diameter, m (0 for a solid shaft): at the left end of a tapered segment; the
    innermost layer's of a layered one."""
    material: Material
    """Material of the section; of a layered segment, its innermost load-carrying layer's
    (each layer has its own, in ``layers``)."""
    elements: int
    """Number of uniform finite elements the segment is cut into (before extra nodes)."""
    outer_diameter_right: float | None = None
    """Outer diameter at the right end, m, of a tapered segment (linear in between); None:
    the same as at the left."""
    inner_diameter_right: float | None = None
    """Inner diameter at the right end, m, of a tapered segment; None: as at the left."""
    layers: tuple[ShaftLayer, ...] = ()
    """Concentric layers from the inside out, each touching the next; empty: one layer, the
    segment's own diameters and material."""

    @property
    def outer_diameters(self) -> tuple[float, float]:
        """(left, right) outer diameter, m."""
        right = self.outer_diameter_right
        return self.outer_diameter, self.outer_diameter if right is None else right

    @property
    def inner_diameters(self) -> tuple[float, float]:
        """(left, right) inner diameter, m."""
        right = self.inner_diameter_right
        return self.inner_diameter, self.inner_diameter if right is None else right

    @property
    def tapered(self) -> bool:
        """True when a diameter of the segment or of one of its layers changes along it."""
        pairs = [self.outer_diameters, self.inner_diameters]
        pairs += [pair for layer in self.layers
                  for pair in (layer.outer_diameter, layer.inner_diameter)]
        return any(left != right for left, right in pairs)

    @property
    def uniform(self) -> bool:
        """True for one layer of constant section (the plain shaft element)."""
        return not self.layers and not self.tapered

    @property
    def section_layers(self) -> tuple[ShaftLayer, ...]:
        """The layers from the inside out; one for a segment given without layers."""
        return self.layers or (ShaftLayer(self.outer_diameters, self.inner_diameters,
                                          self.material),)

    @property
    def mass(self) -> float:
        """Mass of the segment, kg, every layer counted (exact for linear tapers: a
        frustum's volume pi L / 12 (D_l^2 + D_l D_r + D_r^2), less its bore's)."""
        def volume(pair: tuple[float, float]) -> float:
            left, right = pair
            return math.pi / 12.0 * self.length * (left * left + left * right + right * right)

        return sum(layer.material.rho * (volume(layer.outer_diameter)
                                         - volume(layer.inner_diameter))
                   for layer in self.section_layers)


@dataclass(frozen=True)
class Disk:
    """A rigid disk attached at one shaft node."""

    name: str
    """Unique name (shared namespace with bearings)."""
    position: float
    """Axial position from the left shaft end, m."""
    mass: float
    """Mass, kg."""
    Id: float
    """Diametral moment of inertia, kg m^2."""
    Ip: float
    """Polar moment of inertia, kg m^2."""


@dataclass(frozen=True)
class Bearing:
    """Linear bearing: force on the journal -K (u_j - u_s) - C d/dt (u_j - u_s)."""

    name: str
    """Unique name (shared namespace with disks)."""
    position: float
    """Axial position from the left shaft end, m."""
    stiffness: tuple[tuple[float, float], tuple[float, float]]
    """[[kxx, kxy], [kyx, kyy]], N/m."""
    damping: tuple[tuple[float, float], tuple[float, float]]
    """[[cxx, cxy], [cyx, cyy]], N s/m."""
    support: str | None = None
    """Name of the support the bearing sits on; None means ground."""
    mass: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
    """[[mxx, 0], [0, myy]], kg: force -M d^2/dt^2 (u_j - u_s) on the journal."""
    coefficients: Any = None
    """The coefficients against rotor speed
    (:class:`~optirotor.elements.bearing.SpeedTable`), evaluated at the rotor speed in
    every analysis; then ``stiffness``, ``damping`` and ``mass`` hold its values at rest
    (W = 0, by the table's ``outside`` rule; a "refuse" table that does not reach 0 gives
    its lowest speed's values): what static loads and the supported-rotor check use.
    None: constant coefficients."""
    written: tuple[tuple[tuple[float, float], tuple[float, float]],
                   tuple[tuple[float, float], tuple[float, float]]] | None = \
        field(default=None, compare=False, repr=False)
    """(stiffness, damping) as the problem gives them, kept once a design scale
    (``bearing.NAME.k_scale`` or ``c_scale``,
    :func:`~optirotor.optimize.design.set_value`) has been set: every scale multiplies
    these, so it is relative to the problem as written and setting it again replaces it.
    None: no scale set. Not compared: bearings with equal coefficients are equal."""
    scales: tuple[float, float] = field(default=(1.0, 1.0), compare=False, repr=False)
    """(k_scale, c_scale) applied to ``written`` (1: as written)."""


@dataclass(frozen=True)
class Seal:
    """A seal (labyrinth, damper seal, impeller eye): a linear element from the shaft to
    ground or to a support, force on the shaft -K (u_j - u_s) - C d/dt (u_j - u_s)
    - M d^2/dt^2 (u_j - u_s), as a bearing's; its direct stiffness may be negative."""

    name: str
    """Unique name (shared namespace with disks, bearings and supports)."""
    position: float
    """Axial position from the left shaft end, m (a node of the shaft mesh)."""
    stiffness: tuple[tuple[float, float], tuple[float, float]]
    """[[kxx, kxy], [kyx, kyy]], N/m (at rest when ``coefficients`` is given)."""
    damping: tuple[tuple[float, float], tuple[float, float]]
    """[[cxx, cxy], [cyx, cyy]], N s/m (at rest when ``coefficients`` is given)."""
    support: str | None = None
    """Name of the support the seal's stator sits on; None means ground."""
    mass: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
    """[[mxx, 0], [0, myy]], kg (at rest when ``coefficients`` is given)."""
    coefficients: Any = None
    """The coefficients against rotor speed, as :attr:`Bearing.coefficients`; None:
    constant."""


@dataclass(frozen=True)
class Support:
    """A pedestal or casing between one bearing and ground (mass on spring and damper)."""

    name: str
    """Unique support name."""
    mass: float
    """Mass, kg (0: massless, condensed into its bearing). For a tabulated or realised
    support: a mass added at the bearing housing (a modification of the measured support)."""
    stiffness: tuple[float, float]
    """(kxx, kyy) to ground, N/m (tabulated or realised: added in parallel at the housing)."""
    damping: tuple[float, float]
    """(cxx, cyy) to ground, N s/m (tabulated or realised: added in parallel at the housing)."""
    dynamic_stiffness: tuple[Any, Any] | None = None
    """(x, y) tabulated K_D(f) (DynamicStiffnessTable) replacing mass, stiffness and damping;
    None for a mass/spring/damper support."""

    structure: tuple[Any, Any] | None = None
    """(x, y) realised support structures, each with arrays ``mass``, ``stiffness``,
    ``damping`` (n x n, dof 0 at the bearing), e.g. from
    :func:`optirotor.supports.realisation.realise`; None otherwise."""
    realisation: dict | None = None
    """How the structure was fitted to the tables (modes, frequencies, fit error)."""
    tables: tuple[Any, Any] | None = None
    """(x, y) K_D tables a realised support was fitted to, kept so that a design can be
    checked against the data themselves (:func:`optirotor.spec.supports.on_tables`); None
    otherwise."""

    @property
    def sizes(self) -> tuple[int, int]:
        """(x, y) dofs: (1, 1) for a mass/spring support, each direction's chain length for
        a structure (the x and y fits may differ: one with a residual flexibility has a
        massless bearing dof more, or they keep different numbers of modes)."""
        if self.structure is None:
            return 1, 1
        return len(self.structure[0].mass), len(self.structure[1].mass)

    @property
    def tabulated(self) -> bool:
        """True when the support is given by dynamic stiffness tables."""
        return self.dynamic_stiffness is not None


@dataclass(frozen=True)
class Unbalance:
    """A rotating unbalance force m e W^2 (cos(W t + phase), sin(W t + phase))."""

    position: float
    """Axial position, m (the disk's position when given by disk name)."""
    magnitude: float
    """m e, kg m."""
    phase_deg: float
    """Angle from the x axis in the direction of rotation, degrees."""
    disk: str | None = None
    """Disk the unbalance sits on, if it was given by disk name."""


@dataclass(frozen=True)
class Analysis:
    """What the analyses sweep and report."""

    speed_range_hz: tuple[float, float]
    """Lowest and highest speed of the sweep, Hz."""
    speed_step_hz: float
    """Grid step, Hz; the grid lo, lo + step, ... includes hi."""
    campbell_speeds_hz: tuple[float, ...]
    """Speeds of the Campbell diagram, Hz."""
    modes: int = 12
    """How many lowest modes to report."""
    mcs_hz: float | None = None
    """Maximum continuous speed as given (``mcs_hz`` or ``mcs_rpm``), Hz; None: the top of
    the highest operating band (:attr:`Problem.mcs_hz`)."""
    speed_unit: str = "hz"
    """"hz" or "rpm": the unit the file gives its MCS in, else its speed range (reports
    use it)."""


@dataclass(frozen=True)
class OperatingBand:
    """A speed band that every critical speed must stay clear of by its margin."""

    name: str
    """Name of the band (reports and check names use it)."""
    min_hz: float
    """Lower edge, Hz."""
    max_hz: float
    """Upper edge, Hz."""
    margin: float | str
    """Separation margin as a fraction, or "api684"."""


@dataclass(frozen=True)
class ForceLimit:
    """A cap on the amplitude of a bearing's reaction force."""

    bearing: str
    """Bearing name."""
    max_n: float
    """Largest allowed force amplitude (major semi-axis), N."""
    over: str = "operating"
    """"operating" (within the operating bands) or "range" (the whole sweep)."""


@dataclass(frozen=True)
class Probe:
    """A proximity probe: the shaft's motion along one radial direction at one position."""

    name: str
    """Unique name (shared namespace with disks, bearings and supports)."""
    position: float
    """Axial position from the left shaft end, m (a node of the shaft mesh)."""
    angle_deg: float
    """Direction the probe reads, from the x axis towards y (the sense of rotation), degrees:
    0 reads x, 90 reads y."""


@dataclass(frozen=True)
class ProbeLimit:
    """A cap on a probe's peak-to-peak unbalance response."""

    probe: str
    """Probe name."""
    max_um_pkpk: float | None
    """Largest allowed peak-to-peak amplitude, micrometres; None: the API 617 limit
    25.4 um sqrt(12000 / N), at most 25.4 um, N the maximum continuous speed in rpm."""
    over: str = "operating"
    """"operating" (within the operating bands) or "range" (the whole sweep)."""


@dataclass(frozen=True)
class Level1:
    """API 617 Level I stability screen: a destabilising cross-coupled stiffness Q
    (kxy = Q, kyx = -Q) at one shaft position, swept from 0 to ``max_ratio`` Q_A at the
    maximum continuous speed."""

    location: float
    """Axial position of Q, m (the disk's position when given by disk name)."""
    disk: str | None = None
    """Disk Q acts on, if it was given by disk name (Q follows the disk if it moves)."""
    qa_n_per_m: float | None = None
    """Anticipated cross coupling Q_A as given, N/m; None: from the API 617 compressor
    formula and the three inputs below."""
    power_kw: float | None = None
    """Rated power of the impeller, kW (formula input)."""
    impeller_diameter_m: float | None = None
    """Impeller diameter, m (formula input)."""
    min_width_m: float | None = None
    """Smaller of the diffuser and the impeller discharge width, m (formula input)."""
    density_ratio: float = 1.0
    """Discharge over suction gas density of the impeller, rho_d / rho_s (formula input)."""
    max_ratio: float = 10.0
    """The sweep runs from Q = 0 to this multiple of Q_A."""


@dataclass(frozen=True)
class DesignVariable:
    """One design variable of ``[optimize]`` (used by the optimiser)."""

    target: str
    """What it changes, e.g. "support.S1.k"."""
    lower: float
    """Lower bound (SI)."""
    upper: float
    """Upper bound (SI)."""


@dataclass(frozen=True)
class Optimize:
    """The ``[optimize]`` table."""

    objective: str
    """min_support_mass | max_margin | min_peak_force."""
    variables: tuple[DesignVariable, ...]
    """The design variables with their bounds."""
    reserve: float = 0.001
    """Separation margin the optimiser keeps beyond every band's required margin, a fraction
    of speed like the margin (0.001 = 0.1 percentage point): its design passes by at least
    this much, so rounding (or another model of the same support) cannot flip the verdict
    of a design on the edge. 0 <= reserve < 0.1."""


@dataclass(frozen=True)
class Problem:
    """A whole problem file, validated, in SI units."""

    name: str
    """Problem name."""
    element: str
    """"timoshenko" or "euler_bernoulli"."""
    shaft: tuple[ShaftSegment, ...]
    """Shaft segments from left (z = 0) to right."""
    disks: tuple[Disk, ...]
    """Rigid disks."""
    bearings: tuple[Bearing, ...]
    """Bearings."""
    supports: tuple[Support, ...]
    """Supports (each serves one bearing)."""
    unbalances: tuple[Unbalance, ...]
    """Unbalances of the response sweep."""
    analysis: Analysis
    """Sweep settings."""
    operating_bands: tuple[OperatingBand, ...] = ()
    """Operating bands to check criticals against."""
    force_limits: tuple[ForceLimit, ...] = ()
    """Bearing force caps."""
    optimize: Optimize | None = None
    """The optimisation statement, if any."""
    min_log_dec: float | None = None
    """``[stability] min_log_dec``: the smallest logarithmic decrement allowed for every mode
    whose damped frequency lies in the speed range, at the top speed of the range (a check,
    and a constraint of the optimiser); None: not checked."""
    materials: tuple[Material, ...] = ()
    """Every declared material."""
    probes: tuple[Probe, ...] = ()
    """Proximity probes: the unbalance response along their directions."""
    probe_limits: tuple[ProbeLimit, ...] = ()
    """Caps on probe amplitudes."""
    level1: Level1 | None = None
    """The ``[level1]`` stability screen, if any."""
    seals: tuple[Seal, ...] = ()
    """Seals."""
    source: Path | None = field(default=None, compare=False)
    """File the problem was read from."""

    @property
    def mcs_hz(self) -> float:
        """Maximum continuous speed, Hz, where stability is judged: ``[analysis] mcs_hz`` /
        ``mcs_rpm``, else the top of the highest operating band, else the top of the speed
        range."""
        if self.analysis.mcs_hz is not None:
            return self.analysis.mcs_hz
        if self.operating_bands:
            return max(b.max_hz for b in self.operating_bands)
        return self.analysis.speed_range_hz[1]

    @property
    def shaft_length(self) -> float:
        """Total shaft length, m."""
        return sum(segment.length for segment in self.shaft)

    def support(self, name: str) -> Support:
        """The support called ``name``."""
        return next(s for s in self.supports if s.name == name)
