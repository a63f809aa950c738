#!/usr/bin/python3
"""The Python client's side of python_client_test's codec checks
(tests/daemons/python_client_test.cc holds the C++ side and the same cases).

  codec_vectors.py encode KEY_FILE
      Prints the datagrams ratem_client writes for the cases below under the
      codec's MAC (mac_key=), one per line: "DESTINATION HEX". The test builds
      the same with net::SplitSample and net::Encode and compares the bytes.
  codec_vectors.py decode KEY_FILE HEX_FILE
      Feeds the datagrams of HEX_FILE (one hex string a line) to a
      ResultFilter under the key (the MAC); prints each result taken as a
      JSON object, then one line of counts {"received", "duplicates", "lost",
      "refused", "errors"}.
"""
import json
import math
import sys

import ratem_client as rc

INSTANCE = 0x0123456789ABCDEF
STATUS_INSTANCE = 0xFEDCBA9876543210
STATUS_NONCE = 0x1122334455667788
GEOMETRY = rc.Geometry(-math.pi / 2, math.pi / 360, 30.0)
A = "127.0.0.1:9"
B = "127.0.0.1:10"


def values(n, case):
    return [0.5 + 0.01 * k + case for k in range(n)]


def encode(key_file):
    key = rc.load_key_file(key_file)
    s = rc.Sender("py-vectors", mac_key=key, instance=INSTANCE)
    out = []  # (destination, datagram)
    out += [(A, d) for d in s.sample_datagrams(A, values(5, 1))]
    out += [(A, d) for d in s.sample_datagrams(A, values(315, 2), t_s=12.5, geometry=GEOMETRY)]
    out += [(A, d) for d in s.sample_datagrams(A, values(316, 3), t_s=0.0)]
    out += [(A, d) for d in s.sample_datagrams(A, values(4096, 4), t_s=1e9 + 0.123,
                                               geometry=GEOMETRY)]
    out.append((A, s.event_datagram(A, 3, t_s=2.25)))
    out.append((B, s.event_datagram(B, 7)))  # another destination: its own sequence from 1
    out.append((A, s.event_datagram(A, 0)))
    out += [(A, d) for d in s.sample_datagrams(A, values(600, 5), geometry=GEOMETRY)]
    out += [(B, d) for d in s.sample_datagrams(B, values(900, 6), t_s=-4.0)]
    out.append(("status", rc.encode_status_request("ratemctl", STATUS_INSTANCE, STATUS_NONCE)))
    for destination, data in out:
        print(destination, data.hex())


def decode(key_file, hex_file):
    f = rc.ResultFilter(rc.load_key_file(key_file))
    errors = []
    with open(hex_file) as lines:
        for line in lines:
            if not line.strip():
                continue
            refused = f.refused
            r = f.feed(bytes.fromhex(line.strip()))
            if r is not None:
                print(json.dumps(r.as_dict()))
            elif f.refused > refused:
                errors.append(f.last_error)
    print(json.dumps({"received": f.received, "duplicates": f.duplicates, "lost": f.lost,
                      "refused": f.refused, "errors": errors}))


if __name__ == "__main__":
    if sys.argv[1] == "encode":
        encode(sys.argv[2])
    else:
        decode(sys.argv[2], sys.argv[3])
