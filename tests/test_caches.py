"""The process-wide caches: one bounded LRU type, each cache with its owner and stated size."""

from __future__ import annotations

import numpy as np
import pytest

from gatherzoo.planner import cache, configurations, estimate
from gatherzoo.planner.options import PlannerOptions
from gatherzoo.policies import planned
from gatherzoo.scenario.config import load_scenario
from gatherzoo.utils.caching import LRUCache


def test_lru_evicts_the_least_recently_used_entry():
    lru: LRUCache[str, int] = LRUCache(2, "test values")
    lru.put("a", 1)
    lru.put("b", 2)
    assert lru.get("a") == 1  # "a" is now the most recently used
    lru.put("c", 3)
    assert len(lru) == 2 and "b" not in lru and "a" in lru and "c" in lru
    assert lru.get("b") is None
    assert repr(lru) == "LRUCache('test values', 2/2)"
    lru.clear()
    assert len(lru) == 0


def test_get_or_compute_computes_each_key_once_while_it_is_kept():
    calls: list[int] = []
    lru: LRUCache[int, int] = LRUCache(1, "squares")

    def square(x: int) -> int:
        calls.append(x)
        return x * x

    assert lru.get_or_compute(3, lambda: square(3)) == 9
    assert lru.get_or_compute(3, lambda: square(3)) == 9
    assert calls == [3]
    assert lru.get_or_compute(4, lambda: square(4)) == 16  # evicts 3
    assert lru.get_or_compute(3, lambda: square(3)) == 9
    assert calls == [3, 4, 3]


@pytest.mark.parametrize("size", [0, -1, 1.5, True, None])
def test_a_cache_size_must_be_a_positive_integer(size):
    with pytest.raises(ValueError, match=r"LRUCache 'x' maxsize .*expected an integer >= 1"):
        LRUCache(size, "x")  # type: ignore[arg-type]


def test_every_cache_has_its_stated_size():
    assert cache.SEARCHES.maxsize == cache.SEARCH_CACHE_SIZE == 8
    assert configurations._OC_FIELDS.maxsize == configurations.OC_FIELD_CACHE_SIZE == 4
    assert planned._POLICIES.maxsize == planned.POLICY_CACHE_SIZE == 4
    assert estimate.ROUTES.maxsize == estimate.ROUTE_CACHE_SIZE == 2048


def test_d_oc_is_kept_per_map_and_oc():
    sc = load_scenario("tiny")
    field = configurations._d_oc(sc)
    # other fields than the map and the OC share the field
    assert configurations._d_oc(sc.replace(n_agents=5, n_goals=9)) is field
    other = configurations._d_oc(sc.replace(oc=(sc.oc[0], sc.oc[1] + 1)))
    assert other is not field and other.shape == field.shape
    assert float(field[sc.oc]) == pytest.approx(0.0, abs=1.0)


def test_a_repeated_segment_reuses_its_route_bit_for_bit():
    free = load_scenario("small-rooms").mission[0]
    piece = free[2:22, 3:28]
    assert piece.sum() > 50
    rows, cols = piece.shape

    def placed(r0: int, c0: int) -> np.ndarray:
        mask = np.zeros((rows + 12, cols + 12), dtype=bool)
        mask[r0 : r0 + rows, c0 : c0 + cols] = piece
        return mask

    centroid = tuple(int(x) for x in np.argwhere(piece)[len(np.argwhere(piece)) // 2])
    steps = PlannerOptions().goal_steps
    estimate.ROUTES.clear()
    goals, length = estimate._segment_route(
        placed(1, 2), (centroid[0] + 1, centroid[1] + 2), 6, steps
    )
    assert len(estimate.ROUTES) == 1 and len(goals) == 6
    goals[:] = -1  # the caller's copy: the kept route is not touched
    # the same cells at another offset: served from the cache, shifted
    moved, again = estimate._segment_route(
        placed(7, 9), (centroid[0] + 7, centroid[1] + 9), 6, steps
    )
    assert len(estimate.ROUTES) == 1 and again == length
    # a cold computation gives the same route
    estimate.ROUTES.clear()
    cold, cold_length = estimate._segment_route(
        placed(7, 9), (centroid[0] + 7, centroid[1] + 9), 6, steps
    )
    assert np.array_equal(cold, moved) and cold_length == length
    assert (moved >= (7, 9)).all()
    # another k or another start is another entry
    estimate._segment_route(placed(7, 9), (centroid[0] + 7, centroid[1] + 9), 5, steps)
    estimate._segment_route(placed(7, 9), (centroid[0] + 8, centroid[1] + 9), 6, steps)
    assert len(estimate.ROUTES) == 3
