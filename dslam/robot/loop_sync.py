"""The link from loop detection to the back end: the back end's loops are kept equal to PCM's accepted set.

After every change to the loop detector, :meth:`LoopSync.sync` adds the loops PCM newly accepts and
removes those it dropped (a loop can be removed only while its factor is still in the graph; the back
end says whether it was). A loop whose own keyframe the back end has not seen yet waits. Its config
sections are ``loops`` and ``backend``: with either switched off, :class:`NullLoopSync` stands in.
"""

from __future__ import annotations

LoopKey = tuple[str, int, int]  # (peer, own keyframe i, peer keyframe j); peer is the robot itself for its
# own loops (the detector's ``name``), i then the older keyframe and j the newer


class LoopSync:
    def __init__(self, loops, backend):
        self.loops, self.backend = loops, backend
        self.fed: set[LoopKey] = set()
        self.removed = 0

    def sync(self) -> None:
        accepted = {}
        for peer in list(self.loops.pcm):
            for loop in self.loops.accepted(peer):
                accepted[(peer, loop.i, loop.j)] = loop
        for key in sorted(self.fed - accepted.keys()):
            self.fed.discard(key)
            self.removed += self.backend.remove_loop(key)
        own = self.loops.name
        for key, loop in accepted.items():
            if key in self.fed or loop.i not in self.backend.estimate:
                continue
            if key[0] == own:  # along the own path: both keyframes are ours
                if loop.j not in self.backend.estimate:
                    continue
                self.backend.add_own_loop(loop.i, loop.j, loop.T_own_peer, loop_id=key)
            else:
                self.backend.add_loop(key[0], loop.i, loop.T_odom_peer, loop.T_own_peer, j=loop.j,
                                      loop_id=key)
            self.fed.add(key)

    def counts(self) -> dict:
        return {"loops_in_backend": len(self.fed),
                "loops_accepted": sorted([peer, int(i), int(j)] for peer, i, j in self.fed),
                "loops_removed_from_backend": self.removed}


class NullLoopSync(LoopSync):
    """Loops or back end switched off: nothing to keep in step."""

    def __init__(self) -> None:
        self.fed, self.removed = set(), 0

    def sync(self) -> None: ...


def make_loop_sync(loops_enabled: bool, backend_enabled: bool, loops, backend) -> LoopSync:
    return LoopSync(loops, backend) if loops_enabled and backend_enabled else NullLoopSync()
