"""The in-memory least-recently-used store of :func:`workbench.runtime.lru.kept`."""

from __future__ import annotations

from collections import OrderedDict

from workbench.runtime.lru import kept


def test_a_hit_is_not_made_again_and_the_least_recently_used_leaves_first() -> None:
    store: OrderedDict[str, int] = OrderedDict()
    made: list[str] = []

    def make(key: str) -> int:
        made.append(key)
        return len(made)

    assert [kept(store, k, lambda k=k: make(k), 2) for k in ("a", "b")] == [1, 2]
    assert kept(store, "a", lambda: make("a"), 2) == 1  # a hit: "a" is now the most recent
    assert kept(store, "c", lambda: make("c"), 2) == 3  # so "b" leaves, not "a"
    assert list(store) == ["a", "c"] and made == ["a", "b", "c"]
    assert kept(store, "b", lambda: make("b"), 2) == 4  # made again after it left
    assert list(store) == ["c", "b"]
