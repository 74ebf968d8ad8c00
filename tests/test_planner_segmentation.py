"""Segmentation (Sect. 4): BAP, PAP, RAP and it_part (Alg. 1-2) on every map we have."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from gatherzoo.grid import fmm
from gatherzoo.grid.maps import from_ascii
from gatherzoo.planner.iterative_partition import Steps, initialize_centroids, it_part
from gatherzoo.planner.options import PlannerOptions
from gatherzoo.planner.regions import (
    FOUR,
    adjacency,
    enforce_connectivity,
    frontier,
    graph_levels,
)
from gatherzoo.planner.segmentation import PARTITIONS, _touching, bap, pap, rap, segment
from planner_helpers import check_segmentation, mission_of, planner_maps

MAPS = planner_maps()
BAP_SPREAD_BOUND = 4.0  # measured max over all maps and N_w in {8, 20}: 3.5 (tiny, N_w = 8)

ROOMS = from_ascii(
    """
################################
#.........#..........#.........#
#.........#..........#.........#
#.........#..........#.........#
#...................##.........#
#.........#..........#.........#
#.........#..........#.........#
######.#######.#######....######
#.........#..........#.........#
#.........#..........#.........#
#...............................
#.........#..........#.........#
################################
"""
).free


@pytest.mark.parametrize(("name", "path", "factor"), MAPS, ids=[m[0] for m in MAPS])
@pytest.mark.parametrize("n", [8, 20])
def test_segmentations_cover_the_mission_in_connected_segments(
    name: str, path, factor: int, n: int
) -> None:
    free, oc = mission_of(path, factor)
    spreads = {}
    for method in PARTITIONS:
        seg = segment(method, free, n, oc=oc)
        check_segmentation(seg, free, n)
        assert seg.method == method
        # PAP and RAP terminate on repeated positions well inside the iteration bound.
        assert seg.converged, f"{method} did not converge on {name}"
        assert seg.iterations < 50
        spreads[method] = seg.area_spread
    print(f"{name} N_w={n}: area max/min " + ", ".join(f"{k} {v:.2f}" for k, v in spreads.items()))
    assert spreads["BAP"] <= BAP_SPREAD_BOUND


def test_bap_segments_are_balanced_and_ordered_from_the_oc() -> None:
    free, oc = mission_of(MAPS[0][1], 1)  # paper-a
    seg = bap(free, oc, 10)
    a_opt = free.sum() / 10
    # Every segment holds at least the A_opt / 2 threshold, except halves of a split one.
    assert seg.areas.min() >= 0.5 * a_opt * 0.5
    assert seg.labels[oc] == 0  # the first wavefront starts at the OC
    d_oc = fmm.travel_time(free, [oc])
    nearest = [d_oc[seg.labels == i].min() for i in range(10)]
    assert nearest[0] == 0.0


def test_bap_merges_into_the_labels_4_adjacent_to_the_piece() -> None:
    # The labels on the 4-neighbour ring of a piece (scipy's dilation with FOUR), sorted,
    # on random pieces touching the grid border or not.
    rng = np.random.default_rng(2)
    for _ in range(400):
        shape = tuple(int(v) for v in rng.integers(1, 12, size=2))
        cells = rng.random(shape) < rng.random()
        if not cells.any():
            continue
        labels = rng.integers(-1, 4, size=shape)
        ring = ndimage.binary_dilation(cells, structure=FOUR) & ~cells
        want = np.unique(labels[ring][labels[ring] >= 0])
        np.testing.assert_array_equal(_touching(labels, cells), want)


def test_bap_halves_the_biggest_segment_when_too_few_remain() -> None:
    # A corridor of 1 x 40 cells: every wavefront covers A_opt cells, so the count is met;
    # with a high threshold small leftovers merge and halving must restore the count.
    free = np.zeros((3, 42), dtype=bool)
    free[1, 1:41] = True
    seg = bap(free, (1, 1), 6, PlannerOptions(bap_threshold=1.0))
    check_segmentation(seg, free, 6)
    assert seg.area_spread <= 2.0


def test_pap_and_rap_differ_on_rooms_and_respect_walls() -> None:
    free = ROOMS
    p, r = pap(free, 4), rap(free, 4)
    for seg in (p, r):
        check_segmentation(seg, free, 4)
    assert not np.array_equal(p.labels, r.labels)


def test_initialize_centroids_takes_successive_maxima_and_clears_discs() -> None:
    free = ROOMS
    d_o = fmm.obstacle_distance(free)
    cents = initialize_centroids(free, 5, d_o)
    assert cents.shape == (5, 2)
    assert d_o[tuple(cents[0])] == d_o[free].max()
    # No later centroid lies inside the disc removed around an earlier one.
    for i in range(5):
        for j in range(i):
            dist = np.hypot(*(cents[i] - cents[j]))
            assert dist > d_o[tuple(cents[j])] or d_o[tuple(cents[i])] == 0
    # More centroids than the discs allow: farthest-point sampling fills the rest.
    many = initialize_centroids(free, 40, d_o)
    assert len({tuple(c) for c in many.tolist()}) == 40
    assert free[many[:, 0], many[:, 1]].all()


def test_it_part_detects_cycles_and_reports_its_bound() -> None:
    free = ROOMS
    init = initialize_centroids(free, 3)
    res = it_part(free, init, None, Steps("unit", max_iter=400))
    assert res.converged and res.cycle >= 1
    assert res.iterations < 400
    assert (res.labels[free] >= 0).all()
    for i, (r, c) in enumerate(res.centroids):
        assert res.labels[r, c] == i
    bounded = it_part(free, init, None, Steps("unit", max_iter=2))
    assert bounded.iterations == 2
    assert not bounded.converged and bounded.cycle == 0
    geo = it_part(free, init)
    assert geo.converged and geo.cycle in (1, 2) and geo.iterations < 50


def test_it_part_is_deterministic_and_rejects_bad_input() -> None:
    free = ROOMS
    init = initialize_centroids(free, 4)
    a, b = it_part(free, init), it_part(free, init)
    assert np.array_equal(a.labels, b.labels) and np.array_equal(a.centroids, b.centroids)
    with pytest.raises(ValueError, match="distinct"):
        it_part(free, np.array([[1, 1], [1, 1]]))
    with pytest.raises(ValueError, match=r"^Steps\.step 'huge': expected one of"):
        Steps("huge")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^Steps\.max_iter 0: expected an integer >= 1"):
        Steps(max_iter=0)
    with pytest.raises(ValueError, match=r"^Steps\.decay 1\.5: expected a finite number in"):
        Steps(decay=1.5)
    with pytest.raises(ValueError, match="n"):
        segment("PAP", free, 0)
    with pytest.raises(ValueError, match=r"^segment method 'XAP': expected one of"):
        segment("XAP", free, 3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="oc"):
        segment("BAP", free, 3)


def test_enforce_connectivity_regrows_stray_pieces() -> None:
    labels = np.array(
        [
            [0, 0, 1, 1],
            [0, 1, 0, 1],
            [0, 0, 1, 1],
        ]
    )
    out = enforce_connectivity(labels, 2, anchors=np.array([[0, 0], [0, 3]]))
    assert (out >= 0).all()
    assert out[1, 1] == 0 and out[1, 2] == 1  # stray cells joined their 4-neighbours
    assert out[0, 0] == 0 and out[0, 3] == 1


def test_graph_helpers() -> None:
    labels = np.array([[0, 0, 1, 1], [2, 2, 3, 3], [-1, -1, 4, 4]])
    adj = adjacency(labels, 5)
    assert adj[0, 1] and adj[0, 2] and adj[1, 3] and adj[3, 4] and adj[2, 3]
    assert not adj[0, 3] and not adj[0, 4]
    assert graph_levels(adj, 0).tolist() == [0, 1, 1, 2, 3]
    fr = frontier(labels)
    assert fr[0, 1] and fr[0, 2] and not fr[2, 0]
