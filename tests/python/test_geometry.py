"""fieldsense.geometry against analytic answers and the mesh's own identities."""

import numpy as np
import pytest

import fieldsense
from fieldsense import geometry


@pytest.fixture(scope="module")
def bunny(source_dir):
    mesh, report = geometry.read_mesh(str(source_dir / "data" / "bunny.obj"), scale=0.015)
    return mesh, report


def unit_cube():
    V = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    F = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]], dtype=np.int32)
    return geometry.Mesh(V, F)


def test_bunny_reads_closed_with_its_counts(bunny):
    mesh, report = bunny
    assert mesh.num_vertices == 1839 and mesh.num_faces == 3674
    assert report["topology"]["closed"] and report["topology"]["boundary_edges"] == 0
    lo, hi = mesh.bounding_box()
    assert 0.1 < (hi - lo).max() < 0.2  # scaled to ≈ 0.15 m
    assert mesh.signed_volume() > 0
    # Each face's area shared a third to each vertex: the vertex areas sum to the surface.
    assert mesh.vertex_areas().sum() == pytest.approx(mesh.surface_area(), rel=1e-12)
    n = mesh.vertex_normals()
    assert n.shape == (1839, 3) and np.allclose(np.linalg.norm(n, axis=1), 1)


def test_mesh_arrays_are_views_and_round_trip(tmp_path):
    cube = unit_cube()
    assert np.shares_memory(cube.V, cube.V) and not cube.V.flags.writeable
    assert cube.surface_area() == pytest.approx(6.0) and cube.signed_volume() == pytest.approx(1.0)
    assert cube.topology()["closed"]
    geometry.write_mesh(str(tmp_path / "cube.ply"), cube)
    back, _ = geometry.read_mesh(str(tmp_path / "cube.ply"))
    assert np.array_equal(back.V, cube.V) and np.array_equal(back.F, cube.F)


def test_a_face_naming_a_missing_vertex_is_an_input_error():
    with pytest.raises(fieldsense.InputError, match="face 0 names vertex 9"):
        geometry.Mesh(np.zeros((3, 3)), np.array([[0, 1, 9]], dtype=np.int32))


def test_paper_control_points_meet_the_target_count(bunny):
    mesh, _ = bunny
    points, summary = geometry.select_control_points(mesh, target_count=300)
    assert abs(len(points) - 300) <= 0.10 * 300 and summary["count"] == len(points)
    assert set(points.kind) == {"surface"}
    ids = np.array(points.vertex_id)
    assert np.array_equal(points.p_WP, mesh.V[ids])  # each on its mesh vertex
    q = points.quality(mesh)
    assert 0 < q["spacing_min"] <= q["spacing_median"] <= q["spacing_max"]
    inner = geometry.interior_lattice(mesh, 0.01)
    assert len(inner) > 0 and set(inner.kind) == {"interior"}
    g = geometry.surface_graph(mesh, points)
    ij, length, factor = g.edges
    assert g.kind == "surface" and g.num_points == len(points) and (ij[:, 0] < ij[:, 1]).all()
    assert np.allclose(length, np.linalg.norm(points.p_WP[ij[:, 0]] - points.p_WP[ij[:, 1]], axis=1))
    L = g.laplacian()
    assert abs(L @ np.ones(len(points))).max() < 1e-9 * abs(L).max()  # constants in its null space
    assert g.measure.sum() == pytest.approx(mesh.surface_area(), rel=1e-6)


def test_am_part_follows_its_options():
    part = geometry.make_am_part(layers=2, beads_per_layer=1)
    assert part.options["layers"] == 2 and geometry.am_part_defaults()["layers"] == 12
    assert set(part.layer) == {0, 1} and set(part.bead) == {0}
    t = part.deposition_time
    assert (np.diff(np.sort(t)) >= 0).all() and t.max() <= part.path.end_time
    seg = part.path.segments[0]
    assert np.allclose(part.path.position(seg["t_start"]), seg["p_start"])
    assert part.path.num_layers == 2 and part.path.segment_at(seg["t_start"]) >= 0
    top = int(np.argmax(t))
    assert part.exterior(top, part.path.end_time)
    assert part.deposited_volume(part.path.end_time) > part.deposited_volume(t.max() / 2) > 0
    assert part.deposited_mesh(part.path.end_time).topology()["closed"]
    g = part.graph()
    assert g.kind == "volume" and g.num_points == len(part.points)
    # Over the unit cube's top (z = 1) along x through y = 0.5, from 2h in to 2h before the end.
    path = geometry.mesh_spot_path(unit_cube(), 0.1, 20.0, 100.0, 0.05)
    assert path.end_time == pytest.approx(20.0)
    heated = [s for s in path.segments if s["power"] > 0]
    assert heated and all(s["p_start"][2] == pytest.approx(1.0) and s["p_start"][1] == pytest.approx(0.5) for s in heated)
    assert heated[0]["p_start"][0] == pytest.approx(0.2) and heated[-1]["p_end"][0] == pytest.approx(0.8)


def test_unknown_and_out_of_range_keys_name_the_key():
    with pytest.raises(fieldsense.InputError, match=r"unknown key 'part.layer'.*did you mean 'part.layers'"):
        geometry.make_am_part(layer=3)
    with pytest.raises(fieldsense.InputError, match=r"part.layers = 0"):
        geometry.make_am_part(layers=0)
