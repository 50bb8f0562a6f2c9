"""Mesh: nodes at segment ends and subdivisions plus every component position."""

from __future__ import annotations

import numpy as np
import pytest
from builders import bearing, rotor_problem, segment

from optirotor import assemble
from optirotor.methods.modal import modal_analysis
from optirotor.model.mesh import build_mesh


def stepped(disk_position, bearing_position=1.0):
    return rotor_problem([segment(0.4, 0.05, 2), segment(0.6, 0.08, 3, inner=0.02)],
                         disks=[{"name": "d", "position": disk_position, "mass": 20.0,
                                 "Id": 0.1, "Ip": 0.2}],
                         bearings=[bearing("A", 0.0, 1e8), bearing("B", bearing_position, 1e8)],
                         unbalances=[{"position": 0.73, "magnitude": 1e-4}])


def test_component_positions_add_nodes_and_elements_keep_their_segment():
    mesh = build_mesh(stepped(0.33, 0.95))
    expected = [0.0, 0.2, 0.33, 0.4, 0.6, 0.73, 0.8, 0.95, 1.0]
    np.testing.assert_allclose(mesh.nodes_z, expected, atol=1e-12)
    # elements left of z = 0.4 belong to the first segment, the rest to the second
    assert mesh.element_segment == (0, 0, 0, 1, 1, 1, 1, 1)


def test_a_component_on_an_existing_node_adds_none():
    # uniform: 0, 0.2, 0.4 | 0.6, 0.8, 1.0; disk 0.2 and bearing 1.0 are on nodes; + 0.73
    assert len(build_mesh(stepped(0.2)).nodes_z) == 7


def test_an_extra_node_does_not_change_the_physics():
    # a node inserted at 0.73 (the unbalance) splits an element in two: the frequencies may
    # only move by the (tiny, h^4) change of discretisation, never jump
    with_node = modal_analysis(assemble(stepped(0.2)), 0.0, damped=False, modes=4).natural_hz
    reference = rotor_problem([segment(0.4, 0.05, 2), segment(0.6, 0.08, 3, inner=0.02)],
                              disks=[{"name": "d", "position": 0.2, "mass": 20.0, "Id": 0.1,
                                      "Ip": 0.2}],
                              bearings=[bearing("A", 0.0, 1e8), bearing("B", 1.0, 1e8)])
    without = modal_analysis(assemble(reference), 0.0, damped=False, modes=4).natural_hz
    np.testing.assert_allclose(with_node, without, rtol=2e-3)
    assert with_node[0] == pytest.approx(without[0], rel=1e-4)
