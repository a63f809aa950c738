"""ratem_client: a Python client of ratemd (its sensor, output and status ports).

Needs Debian's python3-protobuf and the standard library (hmac, hashlib,
socket); the sessions of a keyed daemon need python3-nacl too (ratem_session,
beside this file). The wire format is proto/ratem.proto; this module writes
and checks it as libratem/net/codec.h and libratem/net/fragments.h do:

- every datagram is one serialised Envelope (magic "RATM", version 1) of at
  most 1366 bytes;
- to a keyed port (a daemon with input.key_file or input.sensor_keys; results
  of one with output.key_file or output.listener_keys) every datagram travels
  sealed in a session (libratem/net/session.h, ratem_session.py): a signed
  X25519 handshake first, then each Envelope, without a MAC field, sealed with
  ChaCha20-Poly1305 (32 bytes more: 1398 at most). Two ways to be known:
  `key=` (the shared-key mode: everyone holding the 32-byte key has the one
  identity derived from it, under the name given) or `identity=` (a secret
  identity file, `ratemctl keygen --identity NAME FILE`) and `accept=` (the
  public files of the daemons: FILE.pub). The Envelope's sender is the
  session's bound name (the identity's name), which a daemon checks;
- `mac_key=`: the codec's MAC mode of daemons before sessions:
  the Envelope followed by its field `mac`, the bytes 0x3A 0x20 and a 32-byte
  MAC over the Envelope before them (libsodium's crypto_auth: HMAC-SHA-512
  truncated to 32 bytes), 1400 bytes in all at most;
- a sample of more than 315 values (at most 4096) travels as SampleFragments
  of 300 values each (the last fewer), only fragment 0 with t_s and the
  geometry, each fragment a datagram of its own (net::SplitSample);
- a sender has a name, an instance (the start time in microseconds << 12 | 12
  random bits) and a sequence number per destination, +1 per datagram, from 1;
- a status request is padded to 1366 bytes: a daemon never answers with more
  bytes than it was sent.

The generated module ratem_pb2 comes from the build (proto/CMakeLists.txt
writes BUILD/proto/python/ratem_pb2.py); put that directory on PYTHONPATH, or
set RATEM_PB2_DIR, or leave it to the search of the repository's build*/
directories below.

    import ratem_client as rc
    key = rc.load_key_file(os.path.expanduser("~/.local/state/ratem/ratem.key"))
    sender = rc.Sender("lidar", key=key)           # sessions under the shared key
    # or: rc.Sender(identity="lidar.id", accept=["laser.id.pub"])  (its name: lidar)
    sender.send_sample("127.0.0.1:7512", ranges, t_s=t,
                       geometry=rc.Geometry(-math.pi / 2, math.pi / 360, 30.0))
    sender.send_event("127.0.0.1:7522", 3)         # an EventSample
    sender.check_reached()                         # NothingListens where no daemon is
    # The daemon's output.to; key=: its output.key_file, if it has one (or
    # identity= and accept=, with our public file in its output.listener_keys).
    with rc.ResultReader("127.0.0.1:7590") as results:
        for r in results.receive_all(timeout=0.5):  # new valid results, no duplicates
            print(r.as_dict())                     # the keys of ratemctl listen --json
    print(rc.query_status("127.0.0.1:7511").samples_in)  # NoReply after 2 x 0.5 s

Errors: KeyFileError (as net::LoadKeyFile: 32 bytes, mode 0600) and
IdentityFileError (as net::LoadIdentityFile), OversizeError and InvalidInput
(what a daemon would refuse), NoReply, NothingListens, NoSession (a keyed
destination that never answered the handshake), DecodeError (its `reason` as
net::DecodeErrorName); all are RatemError.
"""

from __future__ import annotations

import collections
import dataclasses
import glob
import gzip
import hashlib
import hmac
import logging
import math
import os
import secrets
import select
import socket
import stat
import sys
import time
from dataclasses import dataclass
from typing import Iterable, Iterator, NamedTuple, Optional, Sequence, Union

# --- The generated protocol module ------------------------------------------


def _import_pb2():
    try:
        import ratem_pb2  # noqa: F401 (on PYTHONPATH)
        return ratem_pb2
    except ImportError:
        pass
    here = os.path.dirname(os.path.abspath(__file__))
    repo = os.path.dirname(os.path.dirname(here))
    candidates = []
    if os.environ.get("RATEM_PB2_DIR"):
        candidates.append(os.environ["RATEM_PB2_DIR"])
    candidates.append(os.path.join(repo, "build", "proto", "python"))
    found = glob.glob(os.path.join(repo, "build*", "proto", "python", "ratem_pb2.py"))
    found.sort(key=os.path.getmtime, reverse=True)  # the newest build first
    candidates += [os.path.dirname(f) for f in found]
    for directory in candidates:
        if os.path.isfile(os.path.join(directory, "ratem_pb2.py")):
            sys.path.insert(0, directory)
            import ratem_pb2  # noqa: F811
            return ratem_pb2
    raise ImportError(
        "ratem_pb2 not found: build it (cmake --build build --target ratem_proto_python "
        "writes build/proto/python/ratem_pb2.py) and put its directory on PYTHONPATH "
        "or in RATEM_PB2_DIR")


wire = _import_pb2()

try:
    import ratem_session as rs
except ImportError:  # imported by path, its directory not on sys.path
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import ratem_session as rs

log = logging.getLogger("ratem_client")

# --- Limits (libratem/net/codec.h, libratem/net/fragments.h) ----------------

MAX_DATAGRAM = 1400          # net::kMaxDatagram
KEY_BYTES = 32               # net::kKeyBytes
MAC_BYTES = 32               # net::kMacBytes
MAC_TAG = (7 << 3) | 2       # net::kMacTag: field 7 (mac), length-delimited
MAC_TRAILER_BYTES = 2 + MAC_BYTES
MAX_ENVELOPE = MAX_DATAGRAM - MAC_TRAILER_BYTES  # 1366, net::kMaxEnvelope
STATUS_REQUEST_SIZE = MAX_ENVELOPE               # net::kStatusRequestSize
MAGIC = 0x5241544D           # "RATM"
VERSION = 1
MAX_SAMPLE_VALUES = 315      # net::kMaxSampleValues: one SensorSample
MAX_SCAN_VALUES = 4096       # net::kMaxScanValues: a sample in all
MAX_FRAGMENTS = 16           # net::kMaxFragments
FRAGMENT_VALUES = 300        # net::kFragmentValues
MAX_FIELD_STRING = 64        # net::kMaxFieldString
FLT_MAX = 3.4028234663852886e38

PREDICTION_SOURCES = {0: "none", 1: "winner", 2: "front", 3: "sibling", 4: "carried"}

# --- Errors -----------------------------------------------------------------


class RatemError(Exception):
    """Base of every error this module raises on purpose."""


class KeyFileError(RatemError):
    """A key file that cannot be used (missing, wrong size, open to others)."""


class InvalidInput(RatemError, ValueError):
    """A sample, event or name a daemon would refuse (non-finite, negative, ...)."""


class OversizeError(InvalidInput):
    """A sample of more than MAX_SCAN_VALUES values, or an envelope above MAX_ENVELOPE."""


class NoReply(RatemError, TimeoutError):
    """No status reply within the time-out."""


class NothingListens(RatemError, ConnectionError):
    """The kernel reported a port where nothing listens (ICMP port unreachable)."""


class IdentityFileError(KeyFileError, rs.IdentityFileError):
    """An identity file that cannot be used (missing, malformed, open to others)."""


class NoSession(RatemError):
    """A keyed destination that answered no handshake (is our key, or our
    public file, the one it takes?)."""


class DecodeError(RatemError):
    """A datagram that is not valid: `reason` as net::DecodeErrorName says it
    ("oversized", "bad_mac", "malformed", "wrong_magic", "unknown_version",
    "invalid")."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


# --- Keys and MACs ----------------------------------------------------------

KeyLike = Union[None, bytes, bytearray, str, os.PathLike]


def load_key_file(path: Union[str, os.PathLike]) -> bytes:
    """Reads a key file as net::LoadKeyFile does: exactly 32 bytes, not readable
    or writable by group or others (`ratemctl keygen FILE` writes one)."""
    path = os.fspath(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise KeyFileError(f"key file {path}: {e.strerror}") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_IMODE(mode) & 0o077:
            raise KeyFileError(
                f"key file {path}: mode {stat.S_IMODE(mode):04o} lets group or others read or "
                "write it: chmod 600")
        data = os.read(fd, KEY_BYTES)
        more = os.read(fd, 1) if len(data) == KEY_BYTES else b""
    finally:
        os.close(fd)
    if len(data) != KEY_BYTES or more:
        held = "more" if more else str(len(data))
        raise KeyFileError(
            f"key file {path}: must hold exactly {KEY_BYTES} bytes (ratemctl keygen writes one), "
            f"holds {held}")
    return data


def as_key(key: KeyLike) -> Optional[bytes]:
    """None, 32 raw bytes, or the path of a key file: the key, or None."""
    if key is None:
        return None
    if isinstance(key, (bytes, bytearray)):
        if len(key) != KEY_BYTES:
            raise KeyFileError(f"a key is {KEY_BYTES} bytes, this one {len(key)}")
        return bytes(key)
    return load_key_file(key)


def _loaded(value, kind: type, load):
    """value as it is when it is a kind, else load(value), its
    rs.IdentityFileError raised as IdentityFileError."""
    if isinstance(value, kind):
        return value
    try:
        return load(value)
    except rs.IdentityFileError as e:
        raise IdentityFileError(str(e)) from None


def load_identity(identity) -> "rs.Identity":
    """A secret identity file's path (as net::LoadIdentityFile: mode 0600), or
    an rs.Identity as it is."""
    return _loaded(identity, rs.Identity, rs.load_identity_file)


def load_public(public) -> "rs.PublicIdentity":
    """A public identity file's path (FILE.pub), or an rs.PublicIdentity."""
    return _loaded(public, rs.PublicIdentity, rs.load_public_file)


def write_new_identity(path, name: str) -> "rs.PublicIdentity":
    """A new identity named `name` in `path` (0600) and `path`.pub (0644), as
    `ratemctl keygen --identity NAME FILE`; refuses to overwrite either."""
    try:
        return rs.write_new_identity(path, name)
    except rs.IdentityFileError as e:
        raise IdentityFileError(str(e)) from None


def _session_parties(name: Optional[str], key: KeyLike, identity, accept, default_name: str):
    """(our identity, whom we accept) for key= or identity= and accept=, or
    None for neither; raises InvalidInput for a mixture, RatemError without
    PyNaCl."""
    try:
        return _parties(name, key, identity, accept, default_name)
    except IdentityFileError:
        raise
    except rs.SessionError as e:  # no PyNaCl
        raise RatemError(str(e)) from None


def _parties(name, key, identity, accept, default_name):
    if key is not None and identity is not None:
        raise InvalidInput("give key= (the shared-key mode) or identity= and accept=, not both")
    if identity is None:
        if accept:
            raise InvalidInput("accept= goes with identity=")
        if key is None:
            return None
        name = default_name if name is None else name
        if not valid_name(name):
            raise InvalidInput(f"name {name!r} is not a valid modality name "
                               "(1 to 32 of A-Z a-z 0-9 _ . -)")
        k = as_key(key)
        return rs.shared_identity(k, name), rs.shared_accepted(k)
    me = load_identity(identity)
    if name is not None and name != me.name:
        raise InvalidInput(f"the name is the identity's ({me.name!r}), not {name!r}: a daemon "
                           "checks that the sender is the name the session is bound to")
    if isinstance(accept, (str, bytes, os.PathLike, rs.PublicIdentity)):
        accept = [accept]
    accepted = [load_public(a) for a in (accept or [])]
    if not accepted:
        raise InvalidInput("identity= needs accept=: the public files of the daemons "
                           "(their identity.key_file's FILE.pub)")
    return me, accepted


def _new_sessions(parties, session_options, role: int, emit) -> Optional["rs.Sessions"]:
    """Sessions under parties (as _session_parties returns) for one role,
    sending through emit and logging as warnings; None when parties is
    None."""
    if parties is None:
        return None
    options = dataclasses.replace(session_options or rs.SessionOptions(), role=role)
    return rs.Sessions(parties[0], parties[1], options, emit,
                       lambda line: log.warning("%s", line))


def mac(key: bytes, data: bytes) -> bytes:
    """crypto_auth (HMAC-SHA-512-256): HMAC-SHA-512 truncated to 32 bytes."""
    return hmac.new(key, data, hashlib.sha512).digest()[:MAC_BYTES]


# --- Names, addresses, instances --------------------------------------------

_NAME_CHARS = frozenset(b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")


def valid_name(name: Union[str, bytes]) -> bool:
    """A modality name: 1 to 32 of [A-Za-z0-9_.-] (common/names.h)."""
    b = name.encode("ascii", "replace") if isinstance(name, str) else bytes(name)
    return 1 <= len(b) <= 32 and all(c in _NAME_CHARS for c in b)


def parse_host_port(text: str) -> tuple:
    """"host:port" split at its last colon, "[::1]:7000" gives ("::1", 7000);
    raises InvalidInput as net::ParseHostPort refuses."""
    host, sep, digits = text.rpartition(":")
    if not sep or not digits.isdigit() or len(digits) > 5 or not 1 <= int(digits) <= 65535:
        raise InvalidInput(f"'{text}' is not HOST:PORT")
    if len(host) >= 2 and host[0] == "[" and host[-1] == "]":
        host = host[1:-1]
    elif ":" in host or "[" in host or "]" in host:
        raise InvalidInput(f"'{text}' is not HOST:PORT (an IPv6 address goes in brackets)")
    if not host or any(not 0x20 < ord(c) <= 0x7E for c in host):
        raise InvalidInput(f"'{text}' is not HOST:PORT")
    return host, int(digits)


def resolve(text: str) -> tuple:
    """(family, sockaddr) of "host:port", IPv4 preferred."""
    host, port = parse_host_port(text)
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    except socket.gaierror as e:
        raise InvalidInput(f"cannot resolve '{host}' of '{text}': {e.strerror}") from None
    infos.sort(key=lambda i: i[0] != socket.AF_INET)
    return infos[0][0], infos[0][4]


def new_instance() -> int:
    """As net::NewInstance: wall clock in microseconds << 12 | 12 random bits,
    never 0, so that a later start has a larger id."""
    us = time.time_ns() // 1000
    v = ((us << 12) | secrets.randbits(12)) & 0xFFFFFFFFFFFFFFFF
    return v or 1


# --- Envelopes --------------------------------------------------------------


class Geometry(NamedTuple):
    """A range scan's beams: beam i at first_angle_rad + i * increment_rad (x
    ahead, counter-clockwise); a range at or beyond max_range_m is no return."""
    first_angle_rad: float
    increment_rad: float
    max_range_m: float


def _finite(value: float, field: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise InvalidInput(f"{field} is not finite ({value})")
    return value


def _set_geometry(target, geometry) -> None:
    if isinstance(geometry, wire.ScanGeometry):
        g = (geometry.first_angle_rad, geometry.increment_rad, geometry.max_range_m)
    elif isinstance(geometry, dict):
        g = (geometry["first_angle_rad"], geometry["increment_rad"], geometry["max_range_m"])
    else:
        g = tuple(geometry)
        if len(g) != 3:
            raise InvalidInput("a geometry is (first_angle_rad, increment_rad, max_range_m)")
    target.first_angle_rad = _finite(g[0], "geometry.first_angle_rad")
    target.increment_rad = _finite(g[1], "geometry.increment_rad")
    target.max_range_m = _finite(g[2], "geometry.max_range_m")


def _floats(values: Iterable[float]) -> list:
    out = [float(v) for v in values]
    for i, v in enumerate(out):
        # A float32 on the wire: what does not fit is infinite, and refused.
        if not math.isfinite(v) or abs(v) > FLT_MAX:
            raise InvalidInput(f"value {i} of the sample is not a finite float ({v})")
    return out


def split_sample(values: Sequence[float], t_s: Optional[float] = None, geometry=None,
                 sample: int = 1) -> list:
    """The payloads of one sample, as net::SplitSample: one SensorSample for at
    most 315 values, else SampleFragments of 300 values (the last fewer) numbered
    `sample`, only fragment 0 with t_s and the geometry. Each Envelope has only
    its payload: sender, instance and sequence are the caller's."""
    values = _floats(values)
    if not values or len(values) > MAX_SCAN_VALUES:
        raise OversizeError(f"a sample of {len(values)} values: a sample has 1 to "
                            f"{MAX_SCAN_VALUES}")
    if t_s is not None:
        t_s = _finite(t_s, "t_s")
    out = []
    if len(values) <= MAX_SAMPLE_VALUES:
        e = wire.Envelope()
        s = e.sensor_sample
        s.values.extend(values)
        if t_s is not None:
            s.t_s = t_s
        if geometry is not None:
            _set_geometry(s.geometry, geometry)
        return [e]
    if sample < 1:
        raise InvalidInput("SampleFragment.sample counts from 1")
    count = (len(values) + FRAGMENT_VALUES - 1) // FRAGMENT_VALUES
    for i in range(count):
        e = wire.Envelope()
        f = e.sample_fragment
        begin = i * FRAGMENT_VALUES
        end = min(len(values), begin + FRAGMENT_VALUES)
        f.sample = sample
        f.index = i
        f.count = count
        f.offset = begin
        f.total = len(values)
        f.values.extend(values[begin:end])
        if i == 0 and t_s is not None:
            f.t_s = t_s
        if i == 0 and geometry is not None:
            _set_geometry(f.geometry, geometry)
        out.append(e)
    return out


def encode(envelope, key: Optional[bytes] = None) -> bytes:
    """As net::Encode: sets magic and version, serialises, and with a key
    appends the MAC field. Raises InvalidInput for a bad sender or receiver
    name, OversizeError above MAX_ENVELOPE bytes."""
    envelope.magic = MAGIC
    envelope.version = VERSION
    if not valid_name(envelope.sender):
        raise InvalidInput(f"sender {envelope.sender!r} is not a valid modality name "
                           "(1 to 32 of A-Z a-z 0-9 _ . -)")
    if envelope.receiver and not valid_name(envelope.receiver):
        raise InvalidInput(f"receiver {envelope.receiver!r} is not a valid modality name")
    if envelope.mac:
        raise InvalidInput("the envelope holds a MAC field: only encode writes one")
    if envelope.WhichOneof("payload") is None:
        raise InvalidInput("the envelope has no payload")
    data = envelope.SerializeToString()
    if len(data) > MAX_ENVELOPE:
        raise OversizeError(f"envelope of {len(data)} bytes, more than {MAX_ENVELOPE}")
    if key is not None:
        data += bytes((MAC_TAG, MAC_BYTES)) + mac(key, data)
    return data


def encode_status_request(sender: str, instance: int, nonce: int) -> bytes:
    """A StatusRequest padded to STATUS_REQUEST_SIZE bytes, byte for byte as
    net::EncodeStatusRequest writes it (sequence 1, no key)."""
    e = wire.Envelope(magic=MAGIC, version=VERSION, sender=_b(sender), instance=instance,
                      sequence=1)
    e.status_request.nonce = nonce
    bare = e.ByteSize()
    n = STATUS_REQUEST_SIZE - bare - 3 if STATUS_REQUEST_SIZE > bare + 3 else 0
    e.status_request.padding = bytes(n)
    while e.ByteSize() < STATUS_REQUEST_SIZE:
        n += 1
        e.status_request.padding = bytes(n)
    while e.ByteSize() > STATUS_REQUEST_SIZE and n > 0:
        n -= 1
        e.status_request.padding = bytes(n)
    return encode(e)


def _b(text: Union[str, bytes]) -> bytes:
    return text.encode("ascii") if isinstance(text, str) else bytes(text)


def _check_result(r) -> Optional[str]:
    """What net::Decode says of a Result that is not valid; None when valid."""
    for name in ("activity", "t_s", "predicted_t_s", "predicted_tolerance_s", "confidence", "h",
                 "wall_time_s"):
        if not math.isfinite(getattr(r, name)):
            return f"result.{name} is not finite"
    if r.HasField("alignment"):
        a = r.alignment
        for name in ("dx_m", "dy_m", "dtheta_rad", "quality"):
            if not math.isfinite(getattr(a, name)):
                return f"result.alignment.{name} is not finite"
        if not 0.0 <= a.quality <= 1.0:
            return "result.alignment.quality is outside [0, 1]"
    if r.event < 0 or r.predicted_event < 0 or (r.HasField("forecast_event")
                                                and r.forecast_event < 0):
        return "result: a negative event"
    if not 0.0 <= r.activity <= 1.0:
        return "result.activity outside [0, 1]"
    if not 0.0 <= r.confidence <= 1.0:
        return "result.confidence outside [0, 1]"
    if not 0.0 <= r.h <= 1.0:
        return "result.h outside [0, 1]"
    if r.predicted_tolerance_s < 0.0:
        return "result.predicted_tolerance_s is negative"
    if r.prediction_source not in PREDICTION_SOURCES:
        return "result.prediction_source unknown"
    if not r.predicted and r.prediction_source != 0:
        return "result.prediction_source given without a prediction"
    return None


def decode(data: bytes, key: Optional[bytes] = None):
    """Parses and checks one datagram in net::Decode's order: size, with a key
    the MAC (before any parsing, in constant time), protobuf, without a key a
    MAC field, magic, version, sender; and a Result's or StatusReply's
    content. Returns the Envelope; raises DecodeError."""
    if len(data) > MAX_DATAGRAM:
        raise DecodeError("oversized", f"datagram of {len(data)} bytes, more than {MAX_DATAGRAM}")
    body = data
    if key is not None:
        if len(data) < MAC_TRAILER_BYTES:
            raise DecodeError("bad_mac", "shorter than a MAC")
        body = data[:-MAC_TRAILER_BYTES]
        trailer = data[-MAC_TRAILER_BYTES:]
        if trailer[0] != MAC_TAG or trailer[1] != MAC_BYTES:
            raise DecodeError("bad_mac", "no MAC at the end")
        if not hmac.compare_digest(trailer[2:], mac(key, body)):
            raise DecodeError("bad_mac", "MAC does not match")
    e = wire.Envelope()
    try:
        e.ParseFromString(body)
    except Exception as ex:  # google.protobuf.message.DecodeError and kin
        raise DecodeError("malformed", f"not a protobuf Envelope: {ex}") from None
    if e.mac:
        if key is None:
            raise DecodeError("bad_mac", "a keyed datagram, and no key to check it with")
        raise DecodeError("invalid", "a MAC field inside the envelope")
    if e.magic != MAGIC:
        raise DecodeError("wrong_magic", "wrong magic number")
    if e.version != VERSION:
        raise DecodeError("unknown_version", f"protocol version {e.version}")
    if not valid_name(e.sender):
        raise DecodeError("invalid", "sender is not a valid modality name")
    if e.receiver and not valid_name(e.receiver):
        raise DecodeError("invalid", "receiver is not a valid modality name")
    kind = e.WhichOneof("payload")
    if kind is None:
        raise DecodeError("invalid", "no payload")
    if kind == "result":
        problem = _check_result(e.result)
        if problem:
            raise DecodeError("invalid", problem)
    return e


# --- Sending samples and events ---------------------------------------------


class _Destination:
    def __init__(self, address: str):
        self.address = address
        family, self.sockaddr = resolve(address)
        self.endpoint = rs.normalise(self.sockaddr)
        self.socket = socket.socket(family, socket.SOCK_DGRAM)
        # Connected: the kernel reports an ICMP port unreachable for an earlier
        # datagram as ECONNREFUSED on a later send (ratem-feed does the same),
        # and only the destination's answers (the handshake's) come in.
        self.socket.connect(self.sockaddr)
        self.sequence = 0
        self.datagrams = 0
        self.refused = 0
        self.errors = 0
        self.refused_seen = False  # a refusal since the last datagram that came from it
        self.waited = False        # a handshake wait ran out; not waited for again until one works


class Sender:
    """A sensor's client of one or more sensor ports (input.listen).

    `name` is the sender's modality name in every envelope (ratem-feed sends
    as "ratem-feed"). To a keyed daemon every datagram goes in a session
    (role: sensor port): `key` (its input.key_file: 32 bytes or a key file's
    path) for the shared-key mode, under `name`; or `identity` (a secret
    identity file, or an rs.Identity) and `accept` (the daemons' public
    files), under the identity's name (`name` may be left out). Without
    either, plain Envelopes (a daemon without a key). `mac_key`: the MAC
    codec of daemons before sessions. `instance` defaults to a new one per
    Sender, as a feeder's start makes it (a daemon refuses input from an older
    instance of a name it heard, so two live Senders should not share a
    name). Each destination has its own sequence numbers, +1 per datagram,
    from 1.

    In a session, the first datagram to a destination starts the handshake
    and waits for it up to `handshake_wait` seconds (the datagrams sent
    meanwhile are held, at most 32); each send first takes what came back
    (Responses of rekeys, every rekey_after_s; a daemon's Unknown after its
    restart, which starts a new handshake). A long-running sender that pauses
    may call service()."""

    def __init__(self, name: Optional[str] = None, key: KeyLike = None,
                 instance: Optional[int] = None, *, identity=None, accept=None,
                 mac_key: KeyLike = None, session_options: Optional["rs.SessionOptions"] = None,
                 handshake_wait: float = 2.0):
        if mac_key is not None and (key is not None or identity is not None):
            raise InvalidInput("mac_key= (the codec's MAC, daemons before sessions) goes alone")
        parties = _session_parties(name, key, identity, accept, "ratem-python")
        if parties is not None:
            name = parties[0].name
        elif name is None:
            name = "ratem-python"
        if not valid_name(name):
            raise InvalidInput(f"sender name {name!r} is not a valid modality name "
                               "(1 to 32 of A-Z a-z 0-9 _ . -)")
        self.name = name
        self.mac_key = as_key(mac_key)
        self.instance = new_instance() if instance is None else int(instance)
        if not 0 < self.instance < 1 << 64:
            raise InvalidInput("an instance is a nonzero 64-bit number")
        self.samples_split = 0  # SampleFragment.sample of the last fragmented sample
        self.handshake_wait = handshake_wait
        self._destinations = {}
        self._by_endpoint = {}
        self._last_tick = 0.0
        self.sessions = _new_sessions(parties, session_options, rs.ROLE_SENSOR, self._emit)

    @property
    def key(self) -> Optional[bytes]:
        """The MAC key (mac_key=), or None."""
        return self.mac_key

    def destination(self, to: str) -> _Destination:
        d = self._destinations.get(to)
        if d is None:
            d = _Destination(to)
            # Two spellings of one endpoint share its sequence numbers.
            for other in self._destinations.values():
                if other.sockaddr == d.sockaddr:
                    d.socket.close()
                    d = other
                    break
            self._destinations[to] = d
            self._by_endpoint.setdefault(d.endpoint, d)
        return d

    def _seal(self, d: _Destination, envelopes: list) -> list:
        out = []
        for e in envelopes:
            e.sender = self.name.encode("ascii")
            e.instance = self.instance
            d.sequence += 1
            e.sequence = d.sequence
            out.append(encode(e, self.mac_key))
        return out

    def sample_datagrams(self, to: str, values: Sequence[float], t_s: Optional[float] = None,
                         geometry=None) -> list:
        """The datagrams of one sample to `to` (sequence numbers taken, with
        mac_key the MAC written; in a session, the Envelopes that go into it),
        not sent: one for at most 315 values, else 2 to 14 fragments."""
        n = len(values)
        fragmented = MAX_SAMPLE_VALUES < n <= MAX_SCAN_VALUES
        envelopes = split_sample(values, t_s, geometry, self.samples_split + 1)
        if fragmented:
            self.samples_split += 1
        return self._seal(self.destination(to), envelopes)

    def event_datagram(self, to: str, event: int, t_s: Optional[float] = None) -> bytes:
        if int(event) != event or event < 0 or event >= 1 << 63:
            raise InvalidInput(f"an event is an integer in [0, 2^63), not {event!r}")
        e = wire.Envelope()
        e.event_sample.event = int(event)
        if t_s is not None:
            e.event_sample.t_s = _finite(t_s, "t_s")
        return self._seal(self.destination(to), [e])[0]

    def send_sample(self, to: str, values: Sequence[float], t_s: Optional[float] = None,
                    geometry=None) -> int:
        """Sends one sensor sample (1 to 4096 values) to the sensor port `to`
        ("host:port"), with its own timestamp `t_s` (seconds; used by a daemon
        with input.use_sample_time) and a range scan's `geometry` (Geometry,
        a 3-tuple or a dict) when given. Returns the datagrams sent."""
        datagrams = self.sample_datagrams(to, values, t_s, geometry)
        d = self.destination(to)
        for data in datagrams:
            self._send(d, data)
        return len(datagrams)

    def send_event(self, to: str, event: int, t_s: Optional[float] = None) -> None:
        """Sends an EventSample: an event id (>= 0) a sensor clustered itself."""
        data = self.event_datagram(to, event, t_s)
        self._send(self.destination(to), data)

    def _send(self, d: _Destination, data: bytes) -> bool:
        d.datagrams += 1
        if self.sessions is None:
            return self._send_raw(d, data)
        self._service(d)
        self.sessions.send(d.endpoint, data, time.monotonic(), time.time())
        if self.sessions.has_session(d.endpoint, time.monotonic()):
            d.waited = False
        elif not d.waited:
            self._await_session(d, self.handshake_wait)
        return True

    def _emit(self, to: "rs.Endpoint", data: bytes) -> None:
        d = self._by_endpoint.get(to)
        if d is not None:
            self._send_raw(d, data)

    def _send_raw(self, d: _Destination, data: bytes) -> bool:
        try:
            d.socket.send(data)
            return True
        except ConnectionRefusedError:
            # An ICMP port unreachable for an earlier datagram, reported
            # instead of sending this one: it goes again (as ratem-feed does;
            # its own refusal, if any, comes back later).
            d.refused_seen = True
            try:
                d.socket.send(data)
            except OSError:
                pass
            if d.refused == 0:
                log.warning("nothing listens on %s (connection refused): is the daemon running, "
                            "and is that its input.listen?", d.address)
            d.refused += 1
        except OSError as e:
            if d.errors == 0:
                log.warning("sending to %s: %s", d.address, e.strerror)
            d.errors += 1
        return False

    def _service(self, d: _Destination) -> None:
        """Takes what `d` sent back (handshake answers, Unknown notes), then
        the Sessions' retries and rotation (at most every 50 ms)."""
        while True:
            try:
                data = d.socket.recv(MAX_DATAGRAM + 1, socket.MSG_DONTWAIT)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                d.refused_seen = True
                d.refused += 1
                continue
            except OSError:
                break
            d.refused_seen = False
            self.sessions.receive(d.endpoint, data, time.monotonic(), time.time())
        now = time.monotonic()
        if now - self._last_tick >= 0.05:
            self._last_tick = now
            self.sessions.tick(now, time.time())

    def _await_session(self, d: _Destination, wait: float) -> bool:
        deadline = time.monotonic() + wait
        while not self.sessions.has_session(d.endpoint, time.monotonic()):
            left = deadline - time.monotonic()
            if left <= 0 or d.refused_seen:
                d.waited = True
                if not d.refused_seen:
                    log.warning("no session with %s within %.1f s: %d handshakes unanswered (is "
                                "our key, or our public file, the one it takes?)", d.address,
                                wait, self.sessions.counters.handshakes_initiated)
                return False
            select.select([d.socket], [], [], min(left, 0.05))
            self._service(d)
        d.waited = False
        return True

    def service(self, timeout: float = 0.0) -> None:
        """In sessions: takes what the destinations sent back for `timeout`
        seconds (at least once), with the retries and rotation."""
        if self.sessions is None:
            return
        deadline = time.monotonic() + timeout
        while True:
            destinations = list(set(self._destinations.values()))
            for d in destinations:
                self._service(d)
            left = deadline - time.monotonic()
            if left <= 0 or not destinations:
                return
            select.select([d.socket for d in destinations], [], [], min(left, 0.05))

    def has_session(self, to: str) -> bool:
        """In sessions: whether `to` has a confirmed session with us."""
        return self.sessions is not None and \
            self.sessions.has_session(self.destination(to).endpoint, time.monotonic())

    def check_reached(self, wait: float = 0.1) -> None:
        """After the last send: waits `wait` seconds for the kernel to report a
        port where nothing listens, then raises NothingListens naming each
        destination whose last datagram was refused. In sessions, waits for
        the handshakes still running too (up to handshake_wait), and raises
        NoSession for a destination that answered none."""
        if self.sessions is not None:
            self._check_sessions(wait)
            return
        time.sleep(wait)
        unreached = []
        for d in set(self._destinations.values()):
            if d.datagrams == 0:
                continue
            d.socket.setblocking(False)
            try:
                d.socket.recv(1)
            except ConnectionRefusedError:
                d.refused += 1
                unreached.append(d)
            except (BlockingIOError, OSError):
                pass
            finally:
                d.socket.setblocking(True)
        self._raise_unreached(unreached)

    def _check_sessions(self, wait: float) -> None:
        used = [d for d in set(self._destinations.values()) if d.datagrams > 0]
        deadline = time.monotonic() + max(wait, self.handshake_wait)
        self.service(wait)
        while time.monotonic() < deadline and any(
                not d.refused_seen and not self.has_session(d.address) for d in used):
            self.service(0.05)
        unreached = [d for d in used if d.refused_seen]
        if unreached:
            raise NothingListens("; ".join(
                f"nothing listens on {d.address}: connection refused ({d.refused} times, for "
                f"{d.datagrams} datagrams in sessions and their handshakes)" for d in unreached))
        silent = [d for d in used if not self.has_session(d.address)]
        if silent:
            raise NoSession("; ".join(
                f"no session with {d.address}: our handshakes went unanswered (is the daemon "
                "keyed with our key, or our public file in its input.sensor_keys, and its own in "
                "our accept=?)" for d in silent))

    @staticmethod
    def _raise_unreached(unreached) -> None:
        if unreached:
            raise NothingListens("; ".join(
                f"nothing listens on {d.address}: {d.refused} of {d.datagrams} datagrams refused "
                "(connection refused), the last one among them" for d in unreached))

    def stats(self) -> dict:
        out = {}
        for d in set(self._destinations.values()):
            out[d.address] = {"sequence": d.sequence, "datagrams": d.datagrams,
                              "refused": d.refused, "errors": d.errors}
            if self.sessions is not None:
                out[d.address]["session"] = self.sessions.has_session(d.endpoint,
                                                                      time.monotonic())
        return out

    def session_counters(self) -> Optional[dict]:
        """The Sessions' counters (net::SessionCounters), None without sessions."""
        return None if self.sessions is None else self.sessions.counters.as_dict()

    def close(self) -> None:
        for d in set(self._destinations.values()):
            d.socket.close()
        self._destinations.clear()
        self._by_endpoint.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --- Reading results --------------------------------------------------------


def _source_name(source: int) -> str:
    """As ratemctl names a prediction's source; "unknown" from a daemon older
    than the field (NONE with a prediction)."""
    return PREDICTION_SOURCES.get(source, "unknown") if source else "unknown"


def _hex(v: int) -> str:
    return f"{v:016x}"


@dataclass
class Result:
    """One Result datagram: the daemon's modality, instance and sequence (one
    count over all its results: a gap is a loss) and the wire.Result."""
    modality: str
    instance: int
    sequence: int
    result: object  # wire.Result

    def __getattr__(self, name):  # r.event, r.predicted_event, ... of the wire.Result
        if name == "result":
            raise AttributeError(name)
        return getattr(self.result, name)

    def as_dict(self) -> dict:
        """The keys of `ratemctl listen --json`, in its order (instance and
        map_id as 16 hex digits), with wall_time_s after t_s."""
        r = self.result
        j = {"modality": self.modality, "instance": _hex(self.instance),
             "sequence": self.sequence, "event": r.event, "receptor": r.receptor,
             "activity": r.activity, "recognised": r.recognised, "t_s": r.t_s,
             "wall_time_s": r.wall_time_s, "map_id": _hex(r.map_id), "predicted": r.predicted}
        if r.predicted:
            j.update(predicted_receptor=r.predicted_receptor, predicted_event=r.predicted_event,
                     predicted_t_s=r.predicted_t_s,
                     predicted_tolerance_s=r.predicted_tolerance_s, confidence=r.confidence,
                     prediction_source=_source_name(r.prediction_source))
        if r.HasField("forecast_event"):
            j["forecast_event"] = r.forecast_event
        if r.HasField("alignment"):
            a = r.alignment
            j.update(dx_m=a.dx_m, dy_m=a.dy_m, dtheta_rad=a.dtheta_rad, match_quality=a.quality)
        j["h"] = r.h
        return j


class ResultFilter:
    """Decodes Result datagrams: checks the MAC under `key` (the codec's MAC
    mode, daemons before sessions) when given, drops what is not a valid
    Result (counted in `refused`, the last reason in `last_error`) and
    duplicates by (modality, instance, sequence) (counted in `duplicates`).
    `lost` counts the sequence numbers not seen between the first and the
    highest of each stream. feed_opened() takes the plaintext of a session
    instead, whose Result must come from the name the session is bound to."""

    WINDOW = 4096     # sequence numbers remembered per stream; older ones are dropped
    MAX_STREAMS = 64  # (modality, instance) pairs remembered

    def __init__(self, key: KeyLike = None):
        self.key = as_key(key)
        self.received = 0
        self.duplicates = 0
        self.refused = 0
        self.last_error = ""
        # (modality, instance) -> [first, highest, seen, count]
        self._streams = collections.OrderedDict()

    def _fresh(self, m: Result) -> bool:
        k = (m.modality, m.instance)
        s = self._streams.get(k)
        if s is None:
            self._streams[k] = [m.sequence, m.sequence, {m.sequence}, 1]
            if len(self._streams) > self.MAX_STREAMS:
                self._streams.popitem(last=False)
            return True
        self._streams.move_to_end(k)
        first, highest, seen, _ = s
        if m.sequence in seen or m.sequence + self.WINDOW <= highest:
            return False
        seen.add(m.sequence)
        s[3] += 1
        s[0] = min(first, m.sequence)
        if m.sequence > highest:
            s[1] = m.sequence
            if len(seen) > 2 * self.WINDOW:
                s[2] = {q for q in seen if q + self.WINDOW > m.sequence}
        return True

    @property
    def lost(self) -> int:
        return sum(max(0, highest - first + 1 - n) for first, highest, _, n in
                   self._streams.values())

    def _refuse(self, ex: DecodeError) -> None:
        if self.refused == 0:
            hint = (" (is the key the daemon's output.key_file?)"
                    if ex.reason == "bad_mac" else "")
            log.warning("dropped a datagram that is not a result: %s%s", ex, hint)
        self.refused += 1
        self.last_error = str(ex)

    def _take(self, data: bytes, key: Optional[bytes], bound: Optional[str]) -> Optional[Result]:
        try:
            e = decode(data, key)
            if e.WhichOneof("payload") != "result":
                raise DecodeError("invalid", "not a Result")
            if bound is not None and e.sender.decode("ascii") != bound:
                raise DecodeError("invalid", f"sender {e.sender.decode('ascii')!r} in a session "
                                  f"bound to {bound!r}")
        except DecodeError as ex:
            self._refuse(ex)
            return None
        m = Result(e.sender.decode("ascii"), e.instance, e.sequence, e.result)
        if not self._fresh(m):
            self.duplicates += 1
            return None
        self.received += 1
        return m

    def feed(self, data: bytes) -> Optional[Result]:
        """The Result in `data`, or None: not a valid Result, or a duplicate."""
        return self._take(data, self.key, None)

    def feed_opened(self, plaintext: bytes, name: str) -> Optional[Result]:
        """The Result a session opened (no MAC), sent by `name` (the
        session's bound name), or None."""
        return self._take(plaintext, None, name)


class ResultReader(ResultFilter):
    """Receives the results a daemon publishes to `listen` (its output.to,
    "host:port", bound here; a multicast group, joined on `interface`): new
    valid results only.

    From a keyed daemon they come in sessions it starts (role: results port),
    which this reader answers: `key` (its output.key_file) for the shared-key
    mode, under `name`; or `identity` (a secret identity file whose public
    half is in the daemon's output.listener_keys) and `accept` (the daemons'
    public files). A session needs unicast. Without either, plain Envelopes;
    `mac_key`: the MAC codec of daemons before sessions."""

    def __init__(self, listen: str, key: KeyLike = None, interface: str = "127.0.0.1", *,
                 identity=None, accept=None, name: Optional[str] = None,
                 mac_key: KeyLike = None, session_options: Optional["rs.SessionOptions"] = None):
        if mac_key is not None and (key is not None or identity is not None):
            raise InvalidInput("mac_key= (the codec's MAC, daemons before sessions) goes alone")
        parties = _session_parties(name, key, identity, accept, "ratem-python")
        super().__init__(mac_key)
        family, sockaddr = resolve(listen)
        ip = sockaddr[0]
        multicast = family == socket.AF_INET and 224 <= int(ip.split(".")[0]) <= 239
        if multicast and parties is not None:
            raise InvalidInput(f"{listen} is a multicast group: results in sessions go to one "
                               "listener each (a unicast output.to)")
        self.socket = socket.socket(family, socket.SOCK_DGRAM)
        try:
            if multicast:
                self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self.socket.bind(sockaddr)
                self.socket.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                                       socket.inet_aton(ip) + socket.inet_aton(interface))
            else:
                self.socket.bind(sockaddr)
        except OSError as e:
            self.socket.close()
            raise RatemError(f"cannot listen on {listen}: {e.strerror}") from None
        self.address = "%s:%d" % self.socket.getsockname()[:2]
        self.name = None if parties is None else parties[0].name
        self.plain_refused = 0  # plain datagrams that came to a sessions reader
        self._ready = collections.deque()
        self._last_tick = 0.0
        self.sessions = _new_sessions(parties, session_options, rs.ROLE_RESULTS, self._emit)

    def _emit(self, to: "rs.Endpoint", data: bytes) -> None:
        host, port = to
        if self.socket.family == socket.AF_INET6 and ":" not in host:
            host = "::ffff:" + host
        try:
            self.socket.sendto(data, (host, port))
        except OSError:
            pass  # as any datagram lost: the initiator retries

    def _tick(self) -> None:
        now = time.monotonic()
        if self.sessions is not None and now - self._last_tick >= 0.05:
            self._last_tick = now
            self.sessions.tick(now, time.time())

    def _take_datagram(self, data: bytes, source) -> Optional[Result]:
        if self.sessions is None:
            return self.feed(data)
        if not rs.is_session_datagram(data):
            self.plain_refused += 1
            self._refuse(DecodeError("invalid", "not sealed in a session (a daemon without "
                                     "output.key_file or output.listener_keys?)"))
            return None
        self.sessions.receive(source, data, time.monotonic(), time.time(),
                              lambda o: self._ready.append(self.feed_opened(o.plaintext, o.name)))
        while self._ready:
            m = self._ready.popleft()
            if m is not None:
                return m
        return None

    def receive(self, timeout: Optional[float] = None) -> Optional[Result]:
        """The next new valid result, or None when none came within `timeout`
        seconds (None: wait for ever; 0: only what is already there)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            self._tick()
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            if self.sessions is not None:  # wake up to tick
                left = 0.05 if left is None else min(left, 0.05)
            self.socket.settimeout(left)
            try:
                data, source = self.socket.recvfrom(MAX_DATAGRAM + 1)
            except (socket.timeout, BlockingIOError):
                if deadline is None or time.monotonic() < deadline:
                    continue
                return None
            except ConnectionRefusedError:
                continue
            m = self._take_datagram(data, source)
            if m is not None:
                return m

    def receive_all(self, timeout: float = 0.0) -> list:
        """Every new result until none came for `timeout` seconds."""
        out = []
        while (m := self.receive(timeout)) is not None:
            out.append(m)
        return out

    def session_counters(self) -> Optional[dict]:
        """The Sessions' counters (net::SessionCounters), None without sessions."""
        return None if self.sessions is None else self.sessions.counters.as_dict()

    def __iter__(self) -> Iterator[Result]:
        while True:
            m = self.receive()
            if m is not None:
                yield m

    def close(self) -> None:
        self.socket.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --- Status -----------------------------------------------------------------


def query_status(target: str, timeout: float = 0.5, tries: int = 2, sender: str = "ratemctl"):
    """Queries a daemon's status port (status.listen, "host:port") as
    `ratemctl status` does: a request padded to 1366 bytes with a random
    nonce, up to `tries` times, `timeout` seconds each. Returns the
    wire.StatusReply that carries the nonce; raises NoReply."""
    family, sockaddr = resolve(target)
    local = {socket.AF_INET: "127.0.0.1" if sockaddr[0].startswith("127.") else "0.0.0.0",
             socket.AF_INET6: "::1" if sockaddr[0] == "::1" else "::"}[family]
    instance = secrets.randbits(64) or 1
    refused = False
    with socket.socket(family, socket.SOCK_DGRAM) as s:
        s.bind((local, 0))
        s.connect(sockaddr)  # so that a port where nothing listens is reported
        for _ in range(max(1, tries)):
            nonce = secrets.randbits(64)
            try:
                s.send(encode_status_request(sender, instance, nonce))
            except ConnectionRefusedError:
                refused = True
                continue
            deadline = time.monotonic() + timeout
            while (left := deadline - time.monotonic()) > 0:
                s.settimeout(left)
                try:
                    data = s.recv(MAX_DATAGRAM + 1)
                except socket.timeout:
                    break
                except ConnectionRefusedError:
                    refused = True
                    break
                try:
                    e = decode(data)
                except DecodeError:
                    continue
                if e.WhichOneof("payload") == "status_reply" and e.status_reply.nonce == nonce:
                    return e.status_reply
    why = ("nothing listens there (connection refused)" if refused else
           f"none within {int(timeout * 1000)} ms ({max(1, tries)} tries)")
    raise NoReply(f"no status reply from {target}: {why}; is ratemd running, and is that its "
                  "status.listen?")


def to_dict(message) -> dict:
    """A protobuf message as a dict of its fields by name, each present (proto3
    defaults too); bytes as text, repeated fields as lists, messages as dicts."""
    out = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        if field.label == field.LABEL_REPEATED:
            value = [to_dict(v) if field.message_type else _plain(v) for v in value]
        elif field.message_type:
            if not message.HasField(field.name):
                continue
            value = to_dict(value)
        elif field.has_presence and not message.HasField(field.name):
            continue
        else:
            value = _plain(value)
        out[field.name] = value
    return out


def _plain(v):
    return v.decode("ascii", "replace") if isinstance(v, bytes) else v


# --- Scan sources for drivers and tests -------------------------------------


def carmen_scans(path: str):
    """The laser scans of a CARMEN log (plain or gzip) as (ts, ranges,
    Geometry), in file order: FLASER lines with CARMEN's convention (first
    beam at -90 degrees, 180 / n degrees apart, the log's largest reading as
    the maximum range), ROBOTLASER1 lines with their own geometry."""
    with open(path, "rb") as f:
        opener = gzip.open if f.read(2) == b"\x1f\x8b" else open
    with opener(path, "rt") as f:
        lines = [line.split() for line in f]
    scans = []
    for t in lines:
        try:
            if t and t[0] == "FLASER":
                n = int(t[1])
                scans.append((float(t[2 + n + 6]), [float(v) for v in t[2:2 + n]], None))
            elif t and t[0] == "ROBOTLASER1":
                n = int(t[8])
                g = Geometry(float(t[2]), float(t[4]), float(t[5]))
                m = int(t[9 + n])
                scans.append((float(t[9 + n + 1 + m + 11]), [float(v) for v in t[9:9 + n]], g))
        except (ValueError, IndexError):
            continue  # a malformed line, as ratem-feed skips it
    flaser = [s for s in scans if s[2] is None]
    if flaser:
        top = max(max(s[1]) for s in flaser)
        n = len(flaser[0][1])
        g = Geometry(-math.pi / 2, math.pi / n, top)
        scans = [(ts, r, g if geo is None else geo) for ts, r, geo in scans]
    return scans


def synthetic_scans(count: int, beams: int = 720, places: int = 4, seed: int = 1):
    """`count` range scans of `beams` beams over 360 degrees (a full-circle
    lidar), the robot visiting `places` rooms in turn, three scans in each:
    (ts, ranges, Geometry) at 10 Hz."""
    import random
    rng = random.Random(seed)
    g = Geometry(-math.pi, 2 * math.pi / beams, 30.0)
    rooms = [(2.0 + 1.5 * p, 1.5 + 0.7 * (p % 3)) for p in range(places)]  # half sizes, metres
    out = []
    for i in range(count):
        a_half, b_half = rooms[(i // 3) % places]
        ranges = []
        for k in range(beams):
            th = g.first_angle_rad + k * g.increment_rad
            c, s = abs(math.cos(th)), abs(math.sin(th))
            r = min(a_half / c if c > 1e-9 else 1e9, b_half / s if s > 1e-9 else 1e9)
            ranges.append(min(g.max_range_m, r + rng.gauss(0.0, 0.01)))
        out.append((0.1 * i, ranges, g))
    return out
