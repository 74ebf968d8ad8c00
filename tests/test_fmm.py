"""The FMM toolkit (paper Sect. 3.2, eq. 4).

Hand-placed cases first (corridors whose distances are known exactly, every error case), then
accuracy against exact references (Euclidean distance on an empty non-square grid, 8-connected
corner-safe Dijkstra and the straight line on obstacle maps, per-source argmin for
``partition``, an exact rational line-of-sight), as property loops over generated maps.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
import skfmm
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from gatherzoo.grid import fmm, links, mapgen
from gatherzoo.grid.maps import GridMap, from_ascii, load_map, mission_space
from gatherzoo.scenario.config import load_scenario

# --------------------------------------------------------------------------- references


def dijkstra8(free: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """8-connected, corner-safe grid Dijkstra: a diagonal step needs both side cells free."""
    rows, cols = free.shape
    idx = np.arange(rows * cols).reshape(rows, cols)
    src, dst, w = [], [], []
    for dr, dc in fmm.MOVES:
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        ok = free[r0:r1, c0:c1] & free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        if dr and dc:
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        src.append(idx[r0:r1, c0:c1][ok])
        dst.append(idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok])
        w.append(np.full(int(ok.sum()), np.hypot(dr, dc)))
    g = sparse.csr_matrix(
        (np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(idx.size,) * 2
    )
    d = csgraph.dijkstra(g, indices=idx[source])
    return d.reshape(rows, cols)


def los_reference(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Exact rational line of sight between cell centres (the rule of the fmm docstring).

    Blocked when the segment crosses the open square of an obstacle cell, or passes exactly
    through a grid corner whose two side cells (off the segment) are both obstacles.
    """
    rows, cols = free.shape
    (r0, c0), (r1, c1) = a, b
    for r, c in (a, b):
        if not (0 <= r < rows and 0 <= c < cols and free[r, c]):
            return False
    dr, dc = r1 - r0, c1 - c0
    half = Fraction(1, 2)

    def window(p0: int, d: int, i: int) -> tuple[Fraction, Fraction] | None:
        if d == 0:
            return (Fraction(-1), Fraction(2)) if i == p0 else None
        lo, hi = (i - half - p0) / Fraction(d), (i + half - p0) / Fraction(d)
        return (min(lo, hi), max(lo, hi))

    for i in range(min(r0, r1), max(r0, r1) + 1):
        wr = window(r0, dr, i)
        for j in range(min(c0, c1), max(c0, c1) + 1):
            wc = window(c0, dc, j)
            if free[i, j] or wr is None or wc is None:
                continue
            if max(wr[0], wc[0], Fraction(0)) < min(wr[1], wc[1], Fraction(1)):
                return False
    if dr and dc:
        sr, sc = (1 if dr > 0 else -1), (1 if dc > 0 else -1)
        for k in range(abs(dr)):
            t = Fraction(2 * k + 1, 2 * abs(dr))  # the segment crosses a row boundary here
            c = c0 + t * dc
            if c.denominator == 2:  # ... and a column boundary at the same time: a corner
                R, C = r0 + t * dr, c
                side1 = (int(R - half * sr), int(C + half * sc))
                side2 = (int(R + half * sr), int(C - half * sc))
                if not free[side1] and not free[side2]:
                    return False
    return True


def corner_safe_steps(path: np.ndarray, free: np.ndarray) -> bool:
    steps = np.diff(path, axis=0)
    if len(steps) and np.abs(steps).max() > 1:
        return False
    for (r, c), (dr, dc) in zip(path[:-1], steps):
        if dr and dc and not free[r + dr, c] and not free[r, c + dc]:
            return False
    return bool(free[path[:, 0], path[:, 1]].all())


def generated(kinds=("rooms", "halls"), seeds=range(4), shape=(44, 67)):
    for kind in kinds:
        for seed in seeds:
            yield kind, seed, mapgen.generate(kind, *shape, seed=seed).free


# --------------------------------------------------------------------------- travel_time


def test_corridor_distances_are_exact_integers():
    free = np.zeros((6, 7), dtype=bool)
    free[1, 1:6] = True
    free[1:5, 5] = True  # an L-shaped 1-cell corridor
    t = fmm.travel_time(free, (1, 1))
    np.testing.assert_allclose(t[1, 1:6], [0, 1, 2, 3, 4], atol=1e-9)
    np.testing.assert_allclose(t[2:5, 5], [5, 6, 7], atol=1e-9)
    assert np.isinf(t[~free]).all()
    t = fmm.travel_time(free, [(1, 1), (4, 5)])  # two sources: distance to the nearest
    np.testing.assert_allclose(t[1, 1:6], [0, 1, 2, 3, 3], atol=1e-9)
    np.testing.assert_allclose(t[2:5, 5], [2, 1, 0], atol=1e-9)


def test_staircase_corridor_costs_manhattan_length():
    # The 4-neighbour stencil never passes between cells touching only at a corner.
    free = from_ascii(
        """
        ..###
        #..##
        ##..#
        ###..
        """
    ).free
    t = fmm.travel_time(free, (0, 0))
    assert t[3, 4] == pytest.approx(7.0)


def test_scalar_speed_gives_seconds():
    free = mapgen.rooms(30, 41, seed=2).free
    src = tuple(np.argwhere(free)[100])
    d = fmm.travel_time(free, src)
    t = fmm.travel_time(free, src, speed=2.0)
    fin = np.isfinite(d)
    np.testing.assert_array_equal(np.isfinite(t), fin)
    np.testing.assert_allclose(t[fin], d[fin] / 2.0, rtol=1e-12)


def test_speed_array_slows_the_front():
    free = np.ones((1, 10), dtype=bool)
    speed = np.where(np.arange(10) < 5, 1.0, 0.5)[None, :]
    t = fmm.travel_time(free, (0, 0), speed)
    np.testing.assert_allclose(t[0, :5], [0, 1, 2, 3, 4], atol=1e-9)
    np.testing.assert_allclose(np.diff(t[0, 7:]), 2.0, atol=0.03)  # 1 / F past the change
    assert t[0, 9] == pytest.approx(4 + 0.5 + 0.5 * 2 + 4 * 2, abs=0.05)


def test_unreachable_and_obstacles_are_inf_source_is_zero():
    g = from_ascii(
        """
        ....#...
        ....#.#.
        ....#...
        """
    )
    t = fmm.travel_time(g, (1, 1))
    assert t[1, 1] == 0.0
    assert np.isinf(t[:, 4:]).all() and np.isfinite(t[:, :4]).all()
    assert t[0, 0] == pytest.approx(np.sqrt(2), abs=0.35)


def test_narrow_band_truncates_the_field():
    free = mapgen.halls(60, 80, seed=3).free
    src = tuple(np.argwhere(free)[500])
    full = fmm.travel_time(free, src)
    band = fmm.travel_time(free, src, narrow=12.0)
    fin = np.isfinite(band)
    assert band[fin].max() <= 12.0
    np.testing.assert_allclose(band[fin], full[fin], atol=1e-9)
    assert np.isfinite(band[full < 11.0]).all()
    with pytest.raises(ValueError, match=r"narrow -1\.0: expected a finite number >= 0"):
        fmm.travel_time(free, src, narrow=-1.0)


WALLED = from_ascii(
    """
    .......
    .###...
    .#.#...
    .###...
    """
)


@pytest.mark.parametrize(
    ("sources", "match"),
    [
        ((1, 1), r"source cell \(1, 1\) is on an obstacle"),
        ((4, 0), r"source cell \(4, 0\) is outside the 4x7 grid"),
        ((0, -1), r"source cell \(0, -1\) is outside the 4x7 grid"),
        ((2, 2), r"source cell \(2, 2\) is walled in"),
        ([(0, 0), (2, 2)], r"source cell \(2, 2\) is walled in"),
        ([(0, 0), (3, 2)], r"source cell \(3, 2\) is on an obstacle"),
        ([], "sources: expected a"),
        ([(0, 0, 1)], "sources: expected a"),
        ((0.5, 1), "must be integer"),
        ("a", "sources: expected a"),
    ],
)
def test_source_errors_name_the_cell(sources, match):
    for fn in (fmm.travel_time, fmm.partition):
        with pytest.raises(ValueError, match=match):
            fn(WALLED.free, sources)


def test_only_free_cell_is_walled_in():
    free = np.zeros((3, 4), dtype=bool)
    free[1, 2] = True
    with pytest.raises(ValueError, match=r"\(1, 2\) is walled in"):
        fmm.travel_time(free, (1, 2))


@pytest.mark.parametrize(
    ("speed", "match"),
    [
        (0.0, "speed 0.0: expected a finite number > 0"),
        (-2.0, "speed -2.0: expected a finite number > 0"),
        (np.inf, "speed inf: expected a finite number > 0"),
        (np.ones((3, 3)), r"speed: expected shape \(4, 7\)"),
        (np.zeros((4, 7)), "must be finite and > machine epsilon on every free cell"),
        (np.full((4, 7), np.nan), "must be finite"),
    ],
)
def test_speed_errors(speed, match):
    with pytest.raises(ValueError, match=match):
        fmm.travel_time(WALLED.free, (0, 0), speed)


def test_speed_may_be_zero_on_obstacles():
    speed = np.where(WALLED.free, 1.0, 0.0)
    t = fmm.travel_time(WALLED.free, (0, 0), speed)
    assert t[0, 6] == pytest.approx(6.0)


def test_bad_grid():
    with pytest.raises(ValueError, match="expected a non-empty 2-D boolean grid"):
        fmm.travel_time(np.ones(5, bool), (0, 0))


def test_empty_non_square_grid_matches_euclid_to_order_two():
    free = np.ones((37, 83), dtype=bool)
    src = (11, 60)
    t = fmm.travel_time(free, src)
    rr, cc = np.indices(free.shape)
    err = t - np.hypot(rr - src[0], cc - src[1])
    assert abs(err.mean()) <= 0.3
    assert err.min() >= -1e-9  # never below the straight line
    assert err.max() <= 0.35
    # row/col are not swapped: along the row, distance is the column offset exactly
    np.testing.assert_allclose(t[src[0], :], np.abs(np.arange(83) - src[1]), atol=1e-9)


def test_obstacle_maps_between_straight_line_and_dijkstra():
    rng = np.random.default_rng(5)
    rr, cc = np.indices((44, 67))
    for kind, seed, free in generated():
        cells = np.argwhere(free)
        for src in cells[rng.choice(len(cells), 2, replace=False)]:
            src = (int(src[0]), int(src[1]))
            t = fmm.travel_time(free, src)
            d = dijkstra8(free, src)
            fin = np.isfinite(t)
            np.testing.assert_array_equal(fin, np.isfinite(d))
            euclid = np.hypot(rr - src[0], cc - src[1])
            assert (t[fin] >= euclid[fin] - 1e-9).all(), (kind, seed, src)
            assert (t[fin] <= d[fin] + 1.0).all(), (kind, seed, src, (t - d)[fin].max())


# --------------------------------------------------------------------------- partition


def test_partition_of_a_corridor_splits_in_the_middle():
    free = np.ones((1, 11), dtype=bool)
    labels, times = fmm.partition(free, [(0, 0), (0, 10)])
    assert (labels[0, :5] == 0).all() and (labels[0, 6:] == 1).all()
    assert labels[0, 5] in (0, 1)  # an exact tie
    np.testing.assert_allclose(times[0], [0, 1, 2, 3, 4, 5, 4, 3, 2, 1, 0], atol=1e-9)


def test_partition_labels_obstacles_and_unreachable_minus_one():
    labels, times = fmm.partition(WALLED.free, [(0, 0), (3, 6)])
    assert (labels[~WALLED.free] == -1).all()
    assert labels[0, 0] == 0 and labels[3, 6] == 1
    assert (labels[WALLED.free] >= 0).sum() == WALLED.free_cells - 1  # (2,2) is cut off
    assert labels[2, 2] == -1 and np.isinf(times[2, 2])


def test_partition_duplicate_source_keeps_its_first_index():
    labels, _ = fmm.partition(WALLED.free, [(0, 0), (0, 6), (0, 0)])
    assert set(np.unique(labels[labels >= 0])) == {0, 1}


def test_partition_is_one_multi_source_pass(monkeypatch):
    calls = []
    real = skfmm.distance

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(fmm.skfmm, "distance", counting)
    free = mapgen.rooms(40, 52, seed=0).free
    cells = np.argwhere(free)
    fmm.partition(free, cells[:: len(cells) // 20][:20])
    assert len(calls) == 1


@pytest.mark.parametrize("use_speed", [False, True])
def test_partition_equals_per_source_argmin_except_at_ties(use_speed):
    # A tie: the labelled source's single-source time is within 0.75 cell of the minimum
    # (each order-2 run carries up to 0.33 cell of error; the multi-source front at a
    # collision differs from the per-source minimum by up to about 0.55 cell).
    rng = np.random.default_rng(11)
    mismatched = total = 0
    for kind, seed, free in generated(seeds=range(3)):
        speed = fmm.speed_map(free) if use_speed else None
        unit = 1.0 if speed is None else 1.0 / speed[free].min()  # one cell in field units
        cells = np.argwhere(free)
        sources = cells[rng.choice(len(cells), 12, replace=False)]
        labels, times = fmm.partition(free, sources, speed)
        np.testing.assert_array_equal(times, fmm.travel_time(free, sources, speed))
        per = np.stack([fmm.travel_time(free, s, speed) for s in sources])
        best = per.min(axis=0)
        fin = np.isfinite(best)
        assert (labels[fin] >= 0).all() and (labels[~fin] == -1).all()
        lab_time = np.take_along_axis(per, np.where(labels < 0, 0, labels)[None], 0)[0]
        gap = lab_time[fin] - best[fin]
        assert gap.max() <= 0.75 * unit, (kind, seed, gap.max())
        mismatched += int((labels[fin] != per.argmin(axis=0)[fin]).sum())
        total += int(fin.sum())
        for i, (r, c) in enumerate(sources):
            assert labels[r, c] == i
            region = labels == i
            assert ndimage.label(region, structure=np.ones((3, 3)))[1] == 1  # one piece
    assert mismatched / total < 0.02


def test_partition_parents_follow_the_rule_of_descend():
    # ``partition`` labels a cell by the source its chain of steepest-descent parents ends
    # at; the parent table must be ``descend``'s rule at every cell, the grid border, inf
    # cells (diagonals between two of them are skipped) and tied drops included. Random
    # fields, not FMM ones, so that every branch of the rule is taken.
    rng = np.random.default_rng(5)
    for trial in range(60):
        rows, cols = (int(v) for v in rng.integers(1, 9, size=2))
        t = rng.integers(0, 6, size=(rows, cols)).astype(np.float64)  # many ties
        if trial % 2:
            t += rng.random((rows, cols))
        t[rng.random((rows, cols)) < 0.3] = np.inf
        parent = fmm._parents(t)
        for r in range(rows):
            for c in range(cols):
                i = r * cols + c
                if not np.isfinite(t[r, c]):
                    assert parent[i] == -1
                    continue
                arg = fmm._steepest(t, r, c, fmm.MOVES, fmm.MOVE_LENGTHS)
                assert parent[i] == (i if arg < 0 else arg), (trial, r, c)


# --------------------------------------------------------------------------- D_o and F


def test_obstacle_distance_and_speed_map():
    free = np.ones((5, 7), dtype=bool)
    free[2, 5] = False
    d = fmm.obstacle_distance(free)
    assert d[2, 5] == 0.0
    assert d[0, 0] == 1.0  # the border counts as an obstacle
    assert d[2, 2] == 3.0  # 3 cells from the padded border on every side
    assert d[2, 4] == 1.0 and d[1, 4] == pytest.approx(np.sqrt(2))
    np.testing.assert_allclose(d, ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1])
    f = fmm.speed_map(free)
    assert f.max() == 1.0 and f[2, 5] == 0.0 and (f[free] > 0).all()
    np.testing.assert_allclose(f, d / 3.0)
    with pytest.raises(ValueError, match="no free cell"):
        fmm.speed_map(np.zeros((3, 3), bool))
    with pytest.raises(ValueError, match=r"d_o has shape \(2, 2\)"):
        fmm.speed_map(free, np.ones((2, 2)))


# --------------------------------------------------------------------------- descend


def test_descend_follows_a_corridor_to_the_source():
    free = np.zeros((6, 7), dtype=bool)
    free[1, 1:6] = True
    free[1:5, 5] = True
    t = fmm.travel_time(free, (1, 1))
    path = fmm.descend(t, (4, 5))
    # (2, 5) -> (1, 4) passes one blocked corner, (2, 4): allowed, as in line_of_sight.
    assert path.tolist() == [[4, 5], [3, 5], [2, 5], [1, 4], [1, 3], [1, 2], [1, 1]]
    assert fmm.descend(t, (1, 1)).tolist() == [[1, 1]]
    smooth = fmm.descend(t, (4, 5), smooth=True)
    assert smooth.tolist() == [[4, 5], [2, 5], [1, 4], [1, 1]]  # 6.41 cells, not 7


def test_descend_never_squeezes_between_diagonal_obstacles():
    # The straight way from (0, 4) to (4, 0) runs between the corner-touching obstacles.
    g = from_ascii(
        """
        .....
        .....
        ..#..
        .#...
        .....
        """
    )
    t = fmm.travel_time(g, (4, 0))
    for start in [(0, 4), (2, 3), (1, 2), (3, 2)]:
        path = fmm.descend(t, start)
        assert tuple(path[-1]) == (4, 0)
        assert corner_safe_steps(path, g.free), path.tolist()
        assert not ((path[:-1] == [2, 1]).all(1) & (path[1:] == [3, 2]).all(1)).any()


@pytest.mark.parametrize(
    ("start", "match"),
    [
        ((9, 0), r"start \(9, 0\) is outside"),
        ((1, 1), r"start \(1, 1\) is an obstacle or unreachable"),
        ((2, 2), r"start \(2, 2\) is an obstacle or unreachable"),
    ],
)
def test_descend_errors(start, match):
    t = fmm.travel_time(WALLED.free, (0, 0))
    with pytest.raises(ValueError, match=match):
        fmm.descend(t, start)


def test_descend_reports_a_stall():
    t = np.array([[0.0, 1.0, 2.0, 1.5, 3.0]])  # a local minimum at (0, 3)
    with pytest.raises(ValueError, match=r"stalled at \(0, 3\)"):
        fmm.descend(t, (0, 4))
    with pytest.raises(ValueError, match="2-D field"):
        fmm.descend(np.zeros(3), (0, 0))


def test_descend_reaches_the_source_from_1000_starts_on_a_real_map(shared_maps):
    g = load_map(shared_maps / "cumberland.yaml")
    oc = (300, 500)
    mask, _ = mission_space(g.free, oc)
    t = fmm.travel_time(mask, oc)
    cells = np.argwhere(mask)
    rng = np.random.default_rng(2019)
    starts = cells[rng.choice(len(cells), 1000, replace=False)]
    walk = fmm.descent_lengths(t)
    ratios = []
    for i, (r, c) in enumerate(starts):
        path = fmm.descend(t, (int(r), int(c)))
        assert tuple(path[0]) == (r, c) and tuple(path[-1]) == oc
        assert walk[r, c] == pytest.approx(fmm.path_length(path), abs=1e-9)
        assert corner_safe_steps(path, mask)
        assert (np.diff(t[path[:, 0], path[:, 1]]) < 0).all()
        ratios.append(fmm.path_length(path) / t[r, c])
        if i < 100:
            smooth = fmm.descend(t, (int(r), int(c)), free=mask, smooth=True)
            assert tuple(smooth[0]) == (r, c) and tuple(smooth[-1]) == oc
            assert fmm.path_length(smooth) <= fmm.path_length(path) + 1e-9
            hops = links.line_of_sight_many(mask, smooth[:-1], smooth[1:])
            assert hops.all()
    assert 0.95 < np.mean(ratios) < 1.1 and max(ratios) < 1.2


# --------------------------------------------------------------------------- line of sight


def test_line_of_sight_hand_placed():
    g = from_ascii(
        """
        ......
        ..#...
        .#....
        ......
        """
    )
    f = g.free
    assert links.line_of_sight(f, (0, 0), (0, 5))
    assert links.line_of_sight(f, (3, 3), (3, 3))
    assert not links.line_of_sight(f, (0, 1), (3, 3))  # through (1, 2)
    assert not links.line_of_sight(f, (1, 1), (2, 2))  # between two diagonal obstacles
    assert not links.line_of_sight(f, (2, 2), (1, 1))
    assert not links.line_of_sight(f, (3, 0), (0, 3))  # ... and on a longer diagonal
    assert links.line_of_sight(f, (0, 1), (1, 0)) and links.line_of_sight(f, (2, 2), (3, 1))
    assert links.line_of_sight(f, (0, 2), (1, 3))  # one blocked corner is passable
    assert not links.line_of_sight(f, (1, 2), (0, 0))  # an end on an obstacle
    assert not links.line_of_sight(f, (0, 0), (4, 0))  # an end outside the grid
    assert links.line_of_sight(g, (3, 0), (3, 5))  # a GridMap is accepted


def test_line_of_sight_symmetric_and_exact_on_random_maps():
    rng = np.random.default_rng(7)
    for _ in range(6):
        free = rng.random((13, 17)) > 0.3
        a = rng.integers(0, (13, 17), size=(300, 2))
        b = np.clip(a + rng.integers(-6, 7, size=(300, 2)), 0, (12, 16))
        fwd = links.line_of_sight_many(free, a, b)
        back = links.line_of_sight_many(free, b, a)
        np.testing.assert_array_equal(fwd, back)
        ref = [los_reference(free, tuple(p), tuple(q)) for p, q in zip(a, b)]
        np.testing.assert_array_equal(fwd, ref)
        single = [links.line_of_sight(free, tuple(p), tuple(q)) for p, q in zip(a[:50], b[:50])]
        np.testing.assert_array_equal(fwd[:50], single)
        assert 0 < fwd.sum() < len(fwd)


def test_line_of_sight_many_shapes():
    free = np.ones((3, 3), bool)
    assert links.line_of_sight_many(free, [0, 0], [2, 2]).tolist() == [True]
    with pytest.raises(ValueError, match="differ in shape"):
        links.line_of_sight_many(free, np.zeros((2, 2)), np.zeros((3, 2)))


# --------------------------------------------------------------------------- link rule


def test_link_rule_is_range_and_line_of_sight():
    free = np.ones((8, 8), bool)
    free[2, 6] = False
    assert links.linked(free, (0, 0), (3, 4), 5.0)  # exactly d_com apart (3-4-5)
    assert not links.linked(free, (0, 0), (3, 4), 4.999)
    assert links.linked(free, (0, 0), (1, 1), np.sqrt(2.0))  # sqrt(2)**2 rounds just above 2
    assert links.link_range2(np.sqrt(2.0)) >= 2
    assert not links.linked(free, (1, 6), (3, 6), 5.0)  # in range, wall (2, 6) in between
    assert not links.linked(free, (2, 6), (2, 6), 5.0)  # a cell on an obstacle links to nothing


def test_link_batches_agree_with_the_rule_on_random_maps():
    rng = np.random.default_rng(3)
    for _ in range(4):
        free = np.ascontiguousarray(rng.random((15, 12)) > 0.25)
        n = 9
        pos = np.argwhere(free)[rng.choice(int(free.sum()), n, replace=False)].astype(np.int64)
        d_com = float(rng.uniform(2.0, 7.0))
        pairs = np.triu(rng.random((n, n)) < 0.7, 1)
        active = rng.random(n) < 0.8
        d2 = np.zeros((n, n), np.int64)
        link = np.ones((n, n), bool)  # stale values must be cleared
        links.link_matrix(free, pos, d_com, pairs=pairs, active=active, d2=d2, link=link)
        for i in range(n):
            for j in range(n):
                assert d2[i, j] == ((pos[i] - pos[j]) ** 2).sum()
                want = (pairs[i, j] or pairs[j, i]) and active[i] and active[j]
                want = want and links.linked(free, tuple(pos[i]), tuple(pos[j]), d_com)
                assert link[i, j] == want, (i, j)
        many = links.linked_many(free, pos[:1], pos, d_com)
        assert many.tolist() == [links.linked(free, tuple(pos[0]), tuple(p), d_com) for p in pos]
    with pytest.raises(ValueError, match="linked_many: a"):
        links.linked_many(free, pos[:2], pos[:3], 3.0)


#: A small map with blocked corners, for the descent tables.
NOOKS = from_ascii(
    """
    .......
    .##.#..
    ...#...
    .#.....
    """
)


def test_descent_actions_take_descend_steps():
    g = NOOKS
    t = fmm.travel_time(g.free, [(0, 0)])
    actions = fmm.descent_actions(t)
    assert actions[0, 0] == 0 and (actions[~g.free] == 0).all()
    for r, c in np.argwhere(np.isfinite(t) & (t > 0)):
        path = fmm.descend(t, (int(r), int(c)))
        step = path[1] - path[0]
        assert fmm.MOVES[actions[r, c] - 1].tolist() == step.tolist(), (r, c)
    with pytest.raises(ValueError, match="2-D field"):
        fmm.descent_actions(np.zeros(3))


def test_descent_lengths_are_the_lengths_of_the_descent_paths():
    g = NOOKS
    t = fmm.travel_time(g.free, [(0, 0)])
    walk = fmm.descent_lengths(t)
    assert walk[0, 0] == 0.0 and np.isinf(walk[~g.free]).all()
    for r, c in np.argwhere(np.isfinite(t) & (t > 0)):
        length = fmm.path_length(fmm.descend(t, (int(r), int(c))))
        assert walk[r, c] == pytest.approx(length, abs=1e-12), (r, c)
    # from the (3, 6) corner: 2 diagonal and 5 straight moves
    assert walk[3, 6] == pytest.approx(2 * np.sqrt(2) + 5)
    with pytest.raises(ValueError, match="actions shape"):
        fmm.descent_lengths(t, np.zeros((2, 2), dtype=np.int8))


# --------------------------------------------------------------------------- odds and ends


def test_moves_and_path_length():
    assert fmm.MOVES.tolist()[:3] == [[-1, 0], [-1, 1], [0, 1]]  # N, NE, E
    assert len({tuple(m) for m in fmm.MOVES.tolist()}) == 8
    np.testing.assert_allclose(fmm.MOVE_LENGTHS[::2], 1.0)
    np.testing.assert_allclose(fmm.MOVE_LENGTHS[1::2], np.sqrt(2))
    assert fmm.path_length(np.array([[0, 0], [0, 3], [4, 3]])) == 7.0
    assert fmm.path_length(np.array([[0, 0], [3, 4]])) == 5.0
    assert fmm.path_length(np.zeros((1, 2))) == 0.0


def test_gridmap_is_accepted_everywhere():
    g = GridMap(WALLED.free)
    np.testing.assert_array_equal(fmm.travel_time(g, (0, 0)), fmm.travel_time(g.free, (0, 0)))
    np.testing.assert_array_equal(fmm.obstacle_distance(g), fmm.obstacle_distance(g.free))
    labels, _ = fmm.partition(g, [(0, 0)])
    assert (labels[g.free] == 0).sum() == g.free_cells - 1


def test_travel_time_accepts_a_strided_speed_view() -> None:
    # scikit-fmm misreads non-contiguous speed arrays; the wrapper must hand it a copy.
    grid = load_scenario("tiny").grid
    speed = fmm.speed_map(grid.free)
    wide = np.zeros((grid.rows, 2 * grid.cols))
    wide[:, ::2] = speed
    big = wide[:, ::2]
    assert not big.flags["C_CONTIGUOUS"]
    strided = fmm.travel_time(grid.free, (2, 2), big)
    dense = fmm.travel_time(grid.free, (2, 2), speed)
    np.testing.assert_array_equal(strided, dense)
    assert np.isfinite(strided).sum() == grid.free.sum()
