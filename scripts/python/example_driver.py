#!/usr/bin/python3
"""Feeds range scans to a ratemd, prints its results as they come, then its status.

  example_driver.py --to 127.0.0.1:7512 --results 127.0.0.1:7590 --status 127.0.0.1:7511 \\
      --key-file ~/.local/state/ratem/ratem.key [--carmen LOG | --synthetic N] [--rate HZ]
  example_driver.py ... --identity feeder.id --accept laser.id.pub [--listener-identity L.id]

The scans: a CARMEN log's (FLASER, ROBOTLASER1; plain or .gz), or N synthetic
720-beam scans. The daemon publishes its results to --results (its output.to).
To a keyed daemon everything travels in sessions: with --key-file (its
input.key_file; --output-key-file for its output.key_file) in the shared-key
mode, or with --identity (our secret identity file, `ratemctl keygen --identity
NAME FILE`, whose FILE.pub is in its input.sensor_keys and
output.listener_keys) and --accept (its identity.key_file's public file),
under the identity's name; --listener-identity when its output.listener_keys
lists another identity (the shipped configs: feeder.id.pub to send,
listener.id.pub for the results).
"""
import argparse
import sys
import time

import ratem_client as rc

p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
p.add_argument("--to", required=True, help="HOST:PORT of the daemon's sensor port (input.listen)")
p.add_argument("--results", help="HOST:PORT to receive its results on (its output.to)")
p.add_argument("--status", help="HOST:PORT of its status port (status.listen)")
p.add_argument("--key-file", help="the daemon's input.key_file (the shared-key mode)")
p.add_argument("--output-key-file", help="its output.key_file, if it has one")
p.add_argument("--identity", help="our secret identity file (instead of --key-file)")
p.add_argument("--accept", action="append", default=[],
               help="a public identity file of the daemon (repeatable; with --identity)")
p.add_argument("--listener-identity",
               help="our identity for the results (default: --identity)")
p.add_argument("--carmen", help="a CARMEN log")
p.add_argument("--synthetic", type=int, default=200, help="synthetic scans (without --carmen)")
p.add_argument("--rate", type=float, default=20.0, help="scans per second")
a = p.parse_args()
if a.identity and (a.key_file or a.output_key_file):
    p.error("--identity goes without --key-file and --output-key-file")
if bool(a.identity) != bool(a.accept):
    p.error("--identity and --accept go together")
if a.listener_identity and not a.identity:
    p.error("--listener-identity goes with --identity")

scans = rc.carmen_scans(a.carmen) if a.carmen else rc.synthetic_scans(a.synthetic)
try:
    if a.identity:
        sender = rc.Sender(identity=a.identity, accept=a.accept)
        results = (rc.ResultReader(a.results, identity=a.listener_identity or a.identity,
                                   accept=a.accept) if a.results else None)
    else:
        sender = rc.Sender("example-driver", key=a.key_file)
        results = (rc.ResultReader(a.results, key=a.output_key_file, name="example-driver")
                   if a.results else None)
except rc.RatemError as e:
    sys.exit(f"example_driver: {e}")


def show(r):
    print(f"result {r.modality} #{r.sequence}: event {r.event}, recognised {r.recognised}, "
          f"predicts {r.predicted_event if r.predicted else '-'}")


next_due = time.monotonic()
for t_s, ranges, geometry in scans:
    sender.send_sample(a.to, ranges, t_s=t_s, geometry=geometry)  # fragments above 315 beams
    next_due += 1.0 / a.rate
    while results and (r := results.receive(max(0.0, next_due - time.monotonic()))):
        show(r)
    time.sleep(max(0.0, next_due - time.monotonic()))
try:
    # NothingListens: the kernel refused the last datagram; NoSession: a keyed
    # daemon answered no handshake.
    sender.check_reached()
except rc.RatemError as e:
    sys.exit(f"example_driver: {e}")
if results:
    for r in results.receive_all(timeout=0.5):
        show(r)
    print(f"results: {results.received}, lost {results.lost}, refused {results.refused}")
print(f"sent {len(scans)} scans ({sender.stats()[a.to]['datagrams']} datagrams)")
if a.status:
    s = rc.query_status(a.status)
    print(f"status of {s.name.decode()}: samples_in {s.samples_in}, reassembled "
          f"{s.samples_reassembled}, cells {s.cells}, receptors {s.receptors}, "
          f"bad MAC {s.dropped_bad_mac}, rejected {s.inputs_rejected}")
sender.close()
if results:
    results.close()
