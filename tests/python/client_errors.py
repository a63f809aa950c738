#!/usr/bin/python3
"""The Python client's errors, without a daemon: bad keys, oversize and
invalid inputs, no status reply, nothing listening. Prints a line per check
("ok NAME: the message") and exits 1 if one failed.
  client_errors.py DIR     (a directory of its own for the key files)
"""
import os
import socket
import sys
import time

import ratem_client as rc

failed = 0


def expect(name, error, call, needle):
    global failed
    try:
        call()
    except error as e:
        if needle in str(e):
            print(f"ok {name}: {e}")
            return
        print(f"FAILED {name}: {type(e).__name__} without '{needle}': {e}")
    except Exception as e:  # noqa: BLE001 (any other error is a failure)
        print(f"FAILED {name}: {type(e).__name__} instead of {error.__name__}: {e}")
    else:
        print(f"FAILED {name}: no {error.__name__}")
    failed += 1


def key_file(path, data, mode):
    with open(path, "wb") as f:
        f.write(data)
    os.chmod(path, mode)
    return path


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


d = sys.argv[1]
good = key_file(os.path.join(d, "good.key"), os.urandom(32), 0o600)
open_key = key_file(os.path.join(d, "open.key"), os.urandom(32), 0o644)
short = key_file(os.path.join(d, "short.key"), os.urandom(31), 0o600)
long_key = key_file(os.path.join(d, "long.key"), os.urandom(33), 0o600)
assert len(rc.load_key_file(good)) == 32

expect("key readable by others", rc.KeyFileError, lambda: rc.Sender(key=open_key),
       "mode 0644 lets group or others read or write it: chmod 600")
expect("key of 31 bytes", rc.KeyFileError, lambda: rc.load_key_file(short),
       "must hold exactly 32 bytes (ratemctl keygen writes one), holds 31")
expect("key of 33 bytes", rc.KeyFileError, lambda: rc.ResultReader("127.0.0.1:0", key=long_key),
       "holds more")
expect("no key file", rc.KeyFileError, lambda: rc.load_key_file(os.path.join(d, "none")),
       "No such file or directory")
expect("raw key of 16 bytes", rc.KeyFileError, lambda: rc.Sender(key=bytes(16)),
       "a key is 32 bytes")

s = rc.Sender("errors", key=good)
to = f"127.0.0.1:{free_port()}"
expect("4097 values", rc.OversizeError, lambda: s.send_sample(to, [1.0] * 4097),
       "a sample of 4097 values: a sample has 1 to 4096")
expect("no values", rc.OversizeError, lambda: s.send_sample(to, []), "a sample of 0 values")
expect("a NaN", rc.InvalidInput, lambda: s.send_sample(to, [1.0, float("nan")]),
       "value 1 of the sample is not a finite float")
expect("beyond float", rc.InvalidInput, lambda: s.send_sample(to, [1e39]), "not a finite float")
expect("infinite t_s", rc.InvalidInput, lambda: s.send_sample(to, [1.0], t_s=float("inf")),
       "t_s is not finite")
expect("negative event", rc.InvalidInput, lambda: s.send_event(to, -1), "an event is an integer")
expect("bad sender name", rc.InvalidInput, lambda: rc.Sender("no spaces"),
       "is not a valid modality name")
expect("bad address", rc.InvalidInput, lambda: s.send_event("localhost", 1), "is not HOST:PORT")
assert s.stats() == {}, s.stats()  # nothing refused took a sequence number

# Nothing listens: a sample and an event to a free port.
s.send_sample(to, [1.0] * 400)
s.send_event(to, 1)
expect("nothing listens", rc.NothingListens, s.check_reached, f"nothing listens on {to}")

expect("no status port", rc.NoReply, lambda: rc.query_status(f"127.0.0.1:{free_port()}"),
       "nothing listens there (connection refused)")
with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
    silent.bind(("127.0.0.1", 0))
    target = "127.0.0.1:%d" % silent.getsockname()[1]
    t0 = time.monotonic()
    expect("silent status port", rc.NoReply, lambda: rc.query_status(target, timeout=0.2),
           "none within 200 ms (2 tries)")
    elapsed = time.monotonic() - t0
    requests = []
    silent.settimeout(0)
    try:
        while True:
            requests.append(silent.recv(2000))
    except BlockingIOError:
        pass
    if not (0.35 < elapsed < 1.5 and len(requests) == 2 and
            all(len(r) == rc.STATUS_REQUEST_SIZE for r in requests)):
        print(f"FAILED status tries: {elapsed:.2f} s, {[len(r) for r in requests]}")
        failed += 1
    else:
        print(f"ok status tries: 2 requests of {rc.STATUS_REQUEST_SIZE} bytes in {elapsed:.2f} s")
    expect("results port in use", rc.RatemError, lambda: rc.ResultReader(target),
           f"cannot listen on {target}")

sys.exit(1 if failed else 0)
