"""Named registries: how controllers, missions and scenarios are found by name.

One pattern for every pluggable part (docs/architecture.md#extension-points)::

    CONTROLLERS = Registry("controller")

    @CONTROLLERS.register("my-law")          # a decorator ...
    def _my_law(config): ...

    CONTROLLERS.register("other", recipe)    # ... or a call, returning what it registered
    CONTROLLERS.get("my-law")                # unknown names: the error lists the known ones
    CONTROLLERS.names()                      # in registration order

The names are part of the interface (the CLI's choices, config values, campaign files),
so registering a name twice is an error rather than a silent replacement.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar, overload

T = TypeVar("T")


class Registry(Generic[T]):
    """Items of one kind by name, in registration order.

    ``kind`` names the items in messages ("unknown controller 'lqr'; known: ...");
    ``error`` is the exception :meth:`get` raises for an unknown name (a ValueError
    subclass where the caller reports it as a config error).
    """

    def __init__(self, kind: str, error: type[ValueError] = ValueError):
        self.kind = kind
        self.error = error
        self._items: dict[str, T] = {}

    @overload
    def register(self, name: str) -> Callable[[T], T]: ...

    @overload
    def register(self, name: str, item: T) -> T: ...

    def register(self, name: str, item: T | None = None) -> T | Callable[[T], T]:
        """Register ``item`` as ``name``; without ``item``, a decorator doing so."""
        if item is None:
            return lambda decorated: self.register(name, decorated)
        if name in self._items:
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._items[name] = item
        return item

    def get(self, name: str) -> T:
        """The item registered as ``name``; else ``error`` naming the known ones."""
        try:
            return self._items[name]
        except KeyError:
            raise self.error(f"unknown {self.kind} {name!r}; known: {', '.join(self._items)}") from None

    def names(self) -> tuple[str, ...]:
        return tuple(self._items)

    def __getitem__(self, name: str) -> T:
        return self.get(name)

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(self._items))

    def __len__(self) -> int:
        return len(self._items)
