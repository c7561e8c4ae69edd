"""A mixin that makes a result object behave as the sequence of its parts."""

from __future__ import annotations

__all__ = ["SequenceOf"]


class SequenceOf:
    """``len``, iteration and indexing over the tuple named by ``_sequence_field``.

    Result objects such as "all manifolds of a target" read naturally as
    sequences (``len(motion)``, ``motion[0]``, ``for m in motion``) while keeping
    their other attributes.
    """

    _sequence_field: str = ""

    def _sequence(self) -> tuple:
        return getattr(self, self._sequence_field)

    def __len__(self) -> int:
        return len(self._sequence())

    def __iter__(self):
        return iter(self._sequence())

    def __getitem__(self, k):
        return self._sequence()[k]
