#!/usr/bin/python3
"""The Python client against running daemons (python_client_test starts them):
sends fragmented samples (1000 values) to --big, whole ones (100 values) to
--small and events to --events, all under --key; reads their results at
--results under --output-key; queries each status port; then sends samples
to --small under --wrong-key and without a key. Prints one JSON object:
what it sent, the results it took per modality, the reader's counts, and the
statuses before and after the wrong keys.
"""
import argparse
import json
import time

import ratem_client as rc

BIG, SMALL, EVENTS, WRONG, UNKEYED = 30, 30, 40, 7, 3


def place_values(n, i, seed):
    place = (i // 3) % 5  # three samples at each of five places
    return [((k * 7 + place * 13 + seed) % 10) * 0.3 + 0.001 * ((i + k) % 3) for k in range(n)]


def main():
    p = argparse.ArgumentParser()
    for name in ("big", "big-status", "small", "small-status", "events", "events-status",
                 "results", "key", "output-key", "wrong-key"):
        p.add_argument("--" + name, required=True)
    a = p.parse_args()

    reader = rc.ResultReader(a.results, key=a.output_key)
    sender = rc.Sender("py-live", key=a.key)
    taken = []
    for i in range(max(BIG, SMALL, EVENTS)):
        if i < BIG:
            sender.send_sample(a.big, place_values(1000, i, 1), t_s=100.0 + 0.1 * i)
        if i < SMALL:
            sender.send_sample(a.small, place_values(100, i, 2),
                               geometry=rc.Geometry(-1.5, 0.03, 20.0))
        if i < EVENTS:
            sender.send_event(a.events, i % 4)
        taken += reader.receive_all(timeout=0.005)
    sender.check_reached()

    def status(target):
        return rc.to_dict(rc.query_status(target, timeout=0.3))

    wanted = {a.big_status: BIG, a.small_status: SMALL}
    deadline = time.monotonic() + 10.0
    while True:
        before = {t: status(t) for t in (a.big_status, a.small_status, a.events_status)}
        done = all(before[t]["samples_in"] >= n for t, n in wanted.items()) and \
            before[a.events_status]["events_in"] >= EVENTS
        if done or time.monotonic() > deadline:
            break
        taken += reader.receive_all(timeout=0.05)
    taken += reader.receive_all(timeout=0.5)

    wrong = rc.Sender("py-live-wrong", key=a.wrong_key)
    for i in range(WRONG):
        wrong.send_sample(a.small, place_values(100, i, 2))
    unkeyed = rc.Sender("py-live-unkeyed")
    for i in range(UNKEYED):
        unkeyed.send_sample(a.small, place_values(100, i, 2))
    time.sleep(0.3)
    after = status(a.small_status)

    by_modality = {}
    for r in taken:
        by_modality.setdefault(r.modality, []).append(r.sequence)
    print(json.dumps({
        "sent": {"big": BIG, "small": SMALL, "events": EVENTS, "wrong_key": WRONG,
                 "unkeyed": UNKEYED},
        "datagrams": {k: v["datagrams"] for k, v in sender.stats().items()},
        "sequences": {k: v["sequence"] for k, v in sender.stats().items()},
        "results": {m: len(s) for m, s in by_modality.items()},
        "results_in_order": {m: sorted(s) == list(range(1, len(s) + 1))
                             for m, s in by_modality.items()},
        "first_result": taken[0].as_dict() if taken else None,
        "received": reader.received, "duplicates": reader.duplicates, "lost": reader.lost,
        "refused": reader.refused,
        "status": {"big": before[a.big_status], "small": before[a.small_status],
                   "events": before[a.events_status], "small_after": after},
    }))


if __name__ == "__main__":
    main()
