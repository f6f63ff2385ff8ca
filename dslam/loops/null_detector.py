"""Loop detection switched off (``loops.enabled: false``): a null object that takes every grid and
forgets it, so a robot never asks whether it has a loop detector."""

from __future__ import annotations


class NullLoopDetector:
    """No loop detection: grids are taken and forgotten, no loop is ever accepted, sent or taken."""

    pcm: dict = {}
    refused: dict = {}
    name = ""

    def add_own(self, *a, **k) -> None: ...
    def add_peer(self, *a, **k) -> None: ...
    def add_shared(self, *a) -> None: ...
    def take_outbox(self) -> list: return []
    def unfit_shared(self, *a) -> tuple[str, str]: return "LoopsOff", "a loop, with loop detection off"
    def accepted(self, peer: str) -> list: return []
