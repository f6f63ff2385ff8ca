from dslam.comm.bus import BusStats, Record, Status


def _rec(k, sender="a", receiver="b", status=Status.DELIVERED):
    return Record(k, "submap/2.5d", sender, receiver, 100 + k, float(k), float(k) + 0.1, status)


def test_a_networked_bus_keeps_its_first_records_and_only_counts_the_rest():
    """Issue 18: a peer flooding valid messages grows no log without bound; the counts stay whole."""
    stats = BusStats(max_records=3)
    for k in range(5):
        stats.add(_rec(k))
    stats.add(_rec(5, sender="b", receiver="*", status=Status.PENDING))
    assert len(stats.records) == 3 and stats.not_kept == 3
    assert stats.by_topic()["submap/2.5d"] == {"messages": 6, "bytes": 615, "delivered": 5}
    assert stats.by_robot()["a"] == {"sent_bytes": 510, "received_bytes": 0, "sent": 5, "received": 0}
    assert stats.by_robot()["b"] == {"sent_bytes": 105, "received_bytes": 510, "sent": 1, "received": 5}
    assert stats.by_status() == {"delivered": 5, "pending": 1}


def test_records_appended_directly_are_counted_as_they_stand():
    stats = BusStats()
    rec = _rec(0, status=Status.PENDING)
    stats.records.append(rec)  # an in-process bus settles a record's status later
    rec.status = Status.LOST
    assert stats.by_status() == {"lost": 1} and stats.not_kept == 0
