"""The process-wide caches: one bounded LRU type, each cache with its owner and stated size."""

from __future__ import annotations

import pytest

from gatherzoo.caching import LRUCache
from gatherzoo.planner import cache, configurations
from gatherzoo.policies import planned
from gatherzoo.scenario import load_scenario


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


def test_d_oc_is_kept_per_map_and_oc():
    sc = load_scenario("tiny")
    field = configurations._d_oc(sc)
    # other fields than the map and the OC share the field
    assert configurations._d_oc(sc.replace(n_agents=5, n_goals=9)) is field
    other = configurations._d_oc(sc.replace(oc=(sc.oc[0], sc.oc[1] + 1)))
    assert other is not field and other.shape == field.shape
    assert float(field[sc.oc]) == pytest.approx(0.0, abs=1.0)
