"""Loop detection switched off (``loops.enabled: false``): a null object that takes every grid and
forgets it, so a robot never asks whether it has a loop detector."""

from __future__ import annotations


class NullLoopDetector:
    """No loop detection: grids are taken and forgotten, no loop is ever accepted."""

    pcm: dict = {}
    name = ""

    def add_own(self, *a) -> None: ...
    def add_peer(self, *a) -> None: ...
    def accepted(self, peer: str) -> list: return []
