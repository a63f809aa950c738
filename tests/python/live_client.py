#!/usr/bin/python3
"""The Python client against running daemons (python_client_test starts them):
sends fragmented samples (1000 values) to --big, whole ones (100 values) to
--small and events to --events, all in sessions; reads their results at
--results, in sessions the daemons start; queries each status port; then
tries --small with what it must refuse. Prints one JSON object: what it sent,
the results it took per modality, the reader's and the sessions' counts, and
the statuses before and after the refused tries.

Two modes, as the daemons are keyed:
  --key IN.key --output-key OUT.key --wrong-key OTHER.key
      the shared-key mode (input.key_file, output.key_file); the refused: a
      sender under another key;
  --identity PY.id --accept D.id.pub... --wrong-identity STRANGER.id
      identities (the daemons' input.sensor_keys and output.listener_keys
      hold PY.id.pub; their identity.key_file's FILE.pub are the --accept);
      the refused: a key they do not list, and ours under another name.
Both then send plain Envelopes (no session), and Envelopes in a session of
ours under another sender name than the session's (dropped_refused).
"""
import argparse
import json
import os
import socket
import time

import ratem_client as rc
import ratem_session as rs

BIG, SMALL, EVENTS, WRONG, UNKEYED, MISNAMED = 30, 30, 40, 7, 3, 2


def place_values(n, i, seed):
    place = (i // 3) % 5  # three samples at each of five places
    return [((k * 7 + place * 13 + seed) % 10) * 0.3 + 0.001 * ((i + k) % 3) for k in range(n)]


def posing(identity_file, directory):
    """Our key under another name: a secret file of our seed named py-posing."""
    with open(identity_file) as f:
        words = f.read().split()
    path = os.path.join(directory, "posing.id")
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.write(fd, f"ratem-identity 1 py-posing {words[3]}\n".encode())
    os.close(fd)
    return path


def main():
    p = argparse.ArgumentParser()
    for name in ("big", "big-status", "small", "small-status", "events", "events-status",
                 "results"):
        p.add_argument("--" + name, required=True)
    for name in ("key", "output-key", "wrong-key", "identity", "wrong-identity"):
        p.add_argument("--" + name)
    p.add_argument("--accept", action="append", default=[])
    a = p.parse_args()
    identities = a.identity is not None

    if identities:
        reader = rc.ResultReader(a.results, identity=a.identity, accept=a.accept)
        sender = rc.Sender(identity=a.identity, accept=a.accept)
    else:
        reader = rc.ResultReader(a.results, key=a.output_key, name="py-live")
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

    # What the small daemon must refuse.
    refused = {}
    wrongs = ([rc.Sender(identity=a.wrong_identity, accept=a.accept, handshake_wait=0.5),
               rc.Sender(identity=posing(a.identity, os.path.dirname(a.wrong_identity)),
                         accept=a.accept, handshake_wait=0.5)]
              if identities else [rc.Sender("py-live-wrong", key=a.wrong_key, handshake_wait=0.5)])
    for wrong in wrongs:
        for i in range(WRONG):
            wrong.send_sample(a.small, place_values(100, i, 2))
        try:
            wrong.check_reached()
            refused[wrong.name] = "taken"
        except rc.NoSession as e:
            refused[wrong.name] = str(e)
        wrong.close()
    unkeyed = rc.Sender("py-live-unkeyed")
    for i in range(UNKEYED):
        unkeyed.send_sample(a.small, place_values(100, i, 2))
    # A session of ours, whose Envelopes claim another sender.
    me = rc.load_identity(a.identity) if identities else \
        rs.shared_identity(rc.load_key_file(a.key), "py-live-session")
    accepted = [rc.load_public(f) for f in a.accept] if identities else \
        rs.shared_accepted(rc.load_key_file(a.key))
    host, port = a.small.rsplit(":", 1)
    raw = rs.SessionSocket(socket.socket(socket.AF_INET, socket.SOCK_DGRAM), me, accepted,
                           rs.SessionOptions(role=rs.ROLE_SENSOR))
    raw.socket.bind(("127.0.0.1", 0))
    small_at = (host, int(port))
    for i in range(MISNAMED):
        e = rc.split_sample(place_values(100, i, 2))[0]
        e.sender = b"py-someone-else"
        e.instance = rc.new_instance()
        e.sequence = i + 1
        raw.send(small_at, rc.encode(e))
        raw.poll(1.0 if i == 0 else 0.05, until=lambda: raw.has_session(small_at))
    raw.poll(0.1)
    time.sleep(0.3)
    after = status(a.small_status)

    by_modality = {}
    for r in taken:
        by_modality.setdefault(r.modality, []).append(r.sequence)
    print(json.dumps({
        "sent": {"big": BIG, "small": SMALL, "events": EVENTS, "wrong_key": WRONG,
                 "unkeyed": UNKEYED, "misnamed": MISNAMED},
        "name": sender.name,
        "datagrams": {k: v["datagrams"] for k, v in sender.stats().items()},
        "sequences": {k: v["sequence"] for k, v in sender.stats().items()},
        "in_session": {k: v["session"] for k, v in sender.stats().items()},
        "results": {m: len(s) for m, s in by_modality.items()},
        "results_in_order": {m: sorted(s) == list(range(1, len(s) + 1))
                             for m, s in by_modality.items()},
        "first_result": taken[0].as_dict() if taken else None,
        "received": reader.received, "duplicates": reader.duplicates, "lost": reader.lost,
        "refused": reader.refused,
        "reader_sessions": reader.session_counters(),
        "sender_sessions": sender.session_counters(),
        "misnamed_session": raw.has_session(small_at),
        "wrong": refused,
        "status": {"big": before[a.big_status], "small": before[a.small_status],
                   "events": before[a.events_status], "small_after": after},
    }))


if __name__ == "__main__":
    main()
