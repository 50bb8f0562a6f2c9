"""Whirl direction of mode shapes and orbits.

With the shaft spinning about +z (x towards y), a node moving as x = Re(X e^{i w t}),
y = Re(Y e^{i w t}) has forward and backward circular components r+ = |X + iY| / 2 and
r- = |X - iY| / 2; the orbit's major semi-axis is r+ + r-, the minor |r+ - r-|.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

DEGENERATE_TOLERANCE = 1e-6
"""Roots closer than this (relative) are one degenerate cluster (e.g. x/y pair at rest)."""
DIRECTION_TOLERANCE = 1e-6
"""|r+ - r-| below this fraction of the largest node orbit counts as a straight-line orbit."""
SIGNIFICANT_NODE = 1e-3
"""Nodes whose orbit is below this fraction of the largest are ignored for the label."""


def circular_components(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r+ and r- of complex x and y amplitudes (any shape).

    Examples
    --------
    >>> circular_components(np.array([1.0]), np.array([-1j]))  # x=cos, y=sin: forward
    (array([1.]), array([0.]))
    """
    return np.abs(x + 1j * y) / 2.0, np.abs(x - 1j * y) / 2.0


def major_semi_axis(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Major semi-axis r+ + r- of the orbit of complex x and y amplitudes."""
    forward, backward = circular_components(x, y)
    return forward + backward


def forward_fraction(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """sum r+^2 / sum (r+^2 + r-^2) over nodes (rows), per mode (columns; leading batch
    axes allowed)."""
    forward, backward = circular_components(x, y)
    f2, b2 = (forward ** 2).sum(axis=-2), (backward ** 2).sum(axis=-2)
    return f2 / (f2 + b2)


def whirl_label(x: np.ndarray, y: np.ndarray) -> str:
    """"forward", "backward" or "mixed" for one mode's node amplitudes x, y (1-D)."""
    forward, backward = circular_components(x, y)
    size = forward + backward
    significant = size > SIGNIFICANT_NODE * size.max()
    diff = (forward - backward)[significant]
    tol = DIRECTION_TOLERANCE * size.max()
    if np.all(diff > tol):
        return "forward"
    if np.all(diff < -tol):
        return "backward"
    return "mixed"


def clusters(eigenvalues: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of runs of (near-)equal roots in an array sorted by Im.

    Examples
    --------
    >>> clusters(np.array([1j, 1j * (1 + 1e-9), 2j]))
    [(0, 2), (2, 3)]
    """
    if len(eigenvalues) == 0:
        return []
    scale = np.maximum(np.abs(eigenvalues), 1.0)
    new_run = np.abs(np.diff(eigenvalues)) >= DEGENERATE_TOLERANCE * scale[:-1]
    starts = np.r_[0, np.flatnonzero(new_run) + 1]
    stops = np.r_[starts[1:], len(eigenvalues)]
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def separate_degenerate(eigenvalues: np.ndarray, vectors: np.ndarray, x_rows: np.ndarray,
                        y_rows: np.ndarray) -> np.ndarray:
    """Rotate each cluster of (near-)equal roots into its most backward ... forward vectors.

    An isotropic rotor at rest has double roots whose eigenvectors LAPACK returns in an
    arbitrary basis (often two planar modes). Within a cluster, the combinations a that
    extremise the forward fraction solve Wf^H Wf a = mu (Wf^H Wf + Wb^H Wb) a; they are the
    backward and forward circular modes, returned in that order (ascending mu), so labels
    never depend on the basis LAPACK happened to return.
    """
    vectors = vectors.copy()
    for start, stop in clusters(eigenvalues):
        if stop - start < 2:
            continue
        block = vectors[:, start:stop]
        wf = (block[x_rows] + 1j * block[y_rows]) / 2.0
        wb = (block[x_rows] - 1j * block[y_rows]) / 2.0
        F, T = wf.conj().T @ wf, wf.conj().T @ wf + wb.conj().T @ wb
        try:
            _, combos = scipy.linalg.eigh(F, T)
        except np.linalg.LinAlgError:  # no lateral motion in the cluster: keep the basis
            continue
        vectors[:, start:stop] = block @ combos
    return vectors
