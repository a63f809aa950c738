"""ratem_session: the session layer of ratem (libratem/net/session.h) in Python.

Byte for byte what libratem/net/session.cc and libratem/net/identity.cc do, so
that a Python sensor or results listener talks to a keyed ratemd:

- identities: a name bound to an Ed25519 key pair, read from the files
  `ratemctl keygen --identity NAME FILE` writes (secret, mode 0600:
  "ratem-identity 1 NAME BASE64-SEED"; public, FILE.pub:
  "ratem-public 1 NAME BASE64-KEY"); the shared-key mode derives one identity
  from a 32-byte key (keyed BLAKE2b, personalised "ratem-psk-id-v1"), its
  accepted list that one public key under any name;
- the handshake (signed ephemeral X25519, two messages: Init 194 bytes,
  Response 173), the Cookie (24 bytes) a loaded responder asks for, the
  Unknown note (8 bytes) of a responder that restarted;
- Data: a 16-byte header, the datagram sealed with ChaCha20-Poly1305-IETF
  (the counter as nonce, the header as associated data), a 16-byte tag; a
  replay window of 2048 counters per session; rotation after rekey_after_s
  (120 s), no use after reject_after_s (180 s).

Sessions is pure (no sockets, the times are parameters), like net::Sessions;
SessionSocket runs it over one UDP socket. Needs python3-nacl (PyNaCl: the
X25519, Ed25519ph and AEAD of libsodium) and hashlib's BLAKE2b.

Every message of the handshake is signed with libsodium's multi-part
crypto_sign_init/update/final_create, which is Ed25519ph (the message
prehashed with SHA-512): PyNaCl's crypto_sign_ed25519ph_* here.
"""

from __future__ import annotations

import base64
import collections
import hashlib
import hmac
import logging
import os
import secrets
import select
import socket
import stat
import time
from dataclasses import dataclass, field, fields
from typing import Callable, List, NamedTuple, Optional, Sequence, Tuple

try:
    import nacl.bindings as _nacl
    import nacl.exceptions as _nacl_errors
except ImportError:  # pragma: no cover (the plain mode of ratem_client needs none of it)
    _nacl = None
    _nacl_errors = None

log = logging.getLogger("ratem_session")

# --- Errors -----------------------------------------------------------------


class SessionError(Exception):
    """Base of the errors of this module."""


class IdentityFileError(SessionError):
    """An identity file that cannot be used (missing, malformed, open to others)."""


def _need_nacl() -> None:
    if _nacl is None:
        raise SessionError("sessions need PyNaCl: apt-get install python3-nacl "
                           "(scripts/deps.sh installs it)")


# --- Wire constants (libratem/net/session.cc) --------------------------------

INIT, RESPONSE, COOKIE, DATA, UNKNOWN = 0xF1, 0xF2, 0xF3, 0xF4, 0xF5
SESSION_VERSION = 1
HEADER_BYTES = 16   # a Data datagram's: type, "RT", version, index, counter
TAG_BYTES = 16      # crypto_aead_chacha20poly1305_ietf_ABYTES
SEAL_OVERHEAD = HEADER_BYTES + TAG_BYTES  # net::kSealOverhead
INIT_BYTES = 194
RESPONSE_BYTES = 173
COOKIE_BYTES = 24
UNKNOWN_BYTES = 8
SIGNATURE_BYTES = 64

# Init layout.
_INIT_INDEX, _INIT_KEY, _INIT_EPHEMERAL, _INIT_TIME = 4, 8, 40, 72
_INIT_NAME, _INIT_ROLE, _INIT_SIGNED, _INIT_MAC = 80, 113, 114, 178
# Response layout.
_RESP_INDEX, _RESP_THEIRS, _RESP_KEY, _RESP_EPHEMERAL, _RESP_NAME, _RESP_SIGNED = \
    4, 8, 12, 44, 76, 109
assert _INIT_MAC + 16 == INIT_BYTES
assert _RESP_SIGNED + SIGNATURE_BYTES == RESPONSE_BYTES

COOKIE_PERIOD = 120.0
QUEUE_AGE = 2.0  # a held datagram older than this is dropped, not sent late
SESSIONS_PER_REMOTE = 4

_INIT_CONTEXT = b"ratem init 1"
_RESPONSE_CONTEXT = b"ratem response 1"
_KEYS_CONTEXT = b"ratem session 1"
_PSK_PERSONAL = b"ratem-psk-id-v1"  # with its NUL: the 16 bytes of BLAKE2b's personal

ROLE_PEER, ROLE_SENSOR, ROLE_RESULTS = 1, 2, 3
ROLE_NAMES = {ROLE_PEER: "peer", ROLE_SENSOR: "sensor", ROLE_RESULTS: "results"}


def role_name(role: int) -> str:
    return ROLE_NAMES.get(role, "unknown")


def is_session_datagram(data: bytes) -> bool:
    """True when `data` is one of the session layer's (by its 4-byte header)."""
    return len(data) >= 4 and INIT <= data[0] <= UNKNOWN and data[1] == 0x52 and data[2] == 0x54


# --- Names and identities ----------------------------------------------------

_NAME_CHARS = frozenset(b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")


def valid_name(name) -> bool:
    """A modality name: 1 to 32 of [A-Za-z0-9_.-] (common/names.h)."""
    b = name.encode("ascii", "replace") if isinstance(name, str) else bytes(name)
    return 1 <= len(b) <= 32 and all(c in _NAME_CHARS for c in b)


@dataclass(frozen=True)
class PublicIdentity:
    """Someone a port accepts: a name bound to an Ed25519 public key. An empty
    name (only the shared-key mode has one) accepts whatever name the
    handshake claims."""
    name: str
    public_key: bytes


@dataclass(frozen=True)
class Identity:
    """A party's own identity: its name and Ed25519 key pair (`secret` is
    libsodium's 64-byte secret key: the seed, then the public key)."""
    name: str
    public_key: bytes
    secret: bytes = field(repr=False)

    def public(self) -> PublicIdentity:
        return PublicIdentity(self.name, self.public_key)


def short_key(key: bytes) -> str:
    """The short text of a public key for logs: its first 8 bytes in hex."""
    return key[:8].hex()


def _from_base64(text: str) -> Optional[bytes]:
    """Exactly 32 bytes of padded base64 (libsodium's ORIGINAL variant, which
    refuses non-zero bits after the last byte), or None."""
    try:
        raw = text.encode("ascii")
        data = base64.b64decode(raw, validate=True)
    except (UnicodeEncodeError, ValueError):
        return None
    if len(data) != 32 or base64.b64encode(data) != raw:
        return None
    return data


def _parse_line(text: str, tag: str) -> Tuple[str, bytes]:
    """"TAG 1 NAME BASE64" (one line, one trailing newline allowed): name and
    key; raises ValueError saying what is wrong (identity.cc's ParseLine)."""
    if text.endswith("\n"):
        text = text[:-1]
    if "\n" in text:
        raise ValueError("must be one line")
    words = []
    while text:  # as the C++ splits: a trailing space adds no empty word
        word, sep, rest = text.partition(" ")
        words.append(word)
        text = rest if sep else ""
    if len(words) != 4 or words[0] != tag or words[1] != "1":
        raise ValueError(f'must read "{tag} 1 NAME KEY" (ratemctl keygen --identity writes it)')
    if not valid_name(words[2]):
        raise ValueError(f'name "{words[2]}" is not 1 to 32 of [A-Za-z0-9_.-]')
    key = _from_base64(words[3])
    if key is None:
        raise ValueError("the key is not 32 bytes of base64")
    return words[2], key


def _read_small_file(path: str, secret: bool, what: str) -> str:
    def fail(why):
        raise IdentityFileError(f"{what} {path}: {why}")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        fail(e.strerror)
    try:
        mode = os.fstat(fd).st_mode
        if secret and stat.S_IMODE(mode) & 0o077:
            fail(f"mode {stat.S_IMODE(mode):04o} lets group or others read or write it: chmod 600")
        try:
            data = os.read(fd, 512)
        except OSError:
            fail("cannot read it")
    finally:
        os.close(fd)
    if len(data) == 512:
        fail("is too long for an identity file")
    return data.decode("latin-1")


def parse_public(text: str) -> PublicIdentity:
    """The text of a public identity file; raises ValueError."""
    name, key = _parse_line(text, "ratem-public")
    return PublicIdentity(name, key)


def format_public(pub: PublicIdentity) -> str:
    """The line of a public identity file."""
    return f"ratem-public 1 {pub.name} {base64.b64encode(pub.public_key).decode()}\n"


def _identity_from_seed(name: str, seed: bytes) -> Identity:
    _need_nacl()
    public_key, secret = _nacl.crypto_sign_seed_keypair(bytes(seed))
    return Identity(name, public_key, secret)


def load_identity_file(path) -> Identity:
    """A secret identity file, not readable or writable by group or others.
    Raises IdentityFileError naming the file and what is wrong."""
    path = os.fspath(path)
    text = _read_small_file(path, True, "identity file")
    try:
        name, seed = _parse_line(text, "ratem-identity")
    except ValueError as e:
        raise IdentityFileError(f"identity file {path}: {e}") from None
    return _identity_from_seed(name, seed)


def load_public_file(path) -> PublicIdentity:
    """A public identity file (FILE.pub). Raises IdentityFileError."""
    path = os.fspath(path)
    text = _read_small_file(path, False, "public identity file")
    try:
        return parse_public(text)
    except ValueError as e:
        raise IdentityFileError(f"public identity file {path}: {e}") from None


def _write_exclusive(path: str, text: str, mode: int, what: str) -> None:
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0),
                     mode)
    except OSError as e:
        raise IdentityFileError(f"{what} {path}: {e.strerror}") from None
    try:
        data = text.encode("ascii")
        ok = os.write(fd, data) == len(data)
        os.fsync(fd)
    except OSError:
        ok = False
    finally:
        os.close(fd)
    if not ok:
        os.unlink(path)
        raise IdentityFileError(f"{what} {path}: cannot write it")


def write_new_identity(path, name: str) -> PublicIdentity:
    """As net::WriteNewIdentity: a new identity named `name` in `path` (mode
    0600) and its public half in `path`.pub (0644); refuses to overwrite
    either, and an invalid name. Returns the public half."""
    _need_nacl()
    path = os.fspath(path)
    if not valid_name(name):
        raise IdentityFileError(f'identity name "{name}" is not 1 to 32 of [A-Za-z0-9_.-]')
    public_path = path + ".pub"
    if os.path.exists(public_path):
        raise IdentityFileError(f"public identity file {public_path}: File exists")
    seed = secrets.token_bytes(32)
    identity = _identity_from_seed(name, seed)
    _write_exclusive(path, f"ratem-identity 1 {name} {base64.b64encode(seed).decode()}\n", 0o600,
                     "identity file")
    try:
        _write_exclusive(public_path, format_public(identity.public()), 0o644,
                         "public identity file")
    except IdentityFileError:
        os.unlink(path)
        raise
    return identity.public()


def shared_identity(key: bytes, name: str) -> Identity:
    """The shared-key mode: every holder of the 32-byte `key` has the same
    key pair, its seed BLAKE2b keyed with `key` over nothing, personalised
    "ratem-psk-id-v1" (net::SharedIdentity), under the name given."""
    if len(key) != 32:
        raise SessionError(f"a shared key is 32 bytes, this one {len(key)}")
    seed = hashlib.blake2b(b"", digest_size=32, key=bytes(key), person=_PSK_PERSONAL).digest()
    return _identity_from_seed(name, seed)


def shared_accepted(key: bytes) -> List[PublicIdentity]:
    """Whom the shared-key mode accepts: the key's one public key, any name."""
    return [PublicIdentity("", shared_identity(key, "x").public_key)]


# --- Pieces of net:: ---------------------------------------------------------


class ReplayWindow:
    """net::ReplayWindow (libratem/net/peers.h), RFC 6479 style: the last 2048
    counters as bits in 32 words of 64."""
    SIZE = 2048
    RESTART_JUMP = 1 << 16
    FRESH, RESTART, REPLAYED, TOO_OLD = "fresh", "restart", "replayed", "too_old"
    _WORDS = SIZE // 64

    def __init__(self):
        self._bits = [0] * self._WORDS
        self.greatest = 0  # 0: nothing seen
        self._first = 0
        self.lost = 0

    def _test(self, s):
        return (self._bits[(s // 64) % self._WORDS] >> (s % 64)) & 1

    def _set(self, s):
        self._bits[(s // 64) % self._WORDS] |= 1 << (s % 64)

    def _clear(self, s):
        self._bits[(s // 64) % self._WORDS] &= ~(1 << (s % 64))

    def _start_at(self, s):
        self._bits = [0] * self._WORDS
        self.greatest = s
        self._first = s
        self._set(s)

    def accept(self, s: int) -> str:
        """Checks counter `s` and records it when fresh."""
        if s == 0:
            return self.TOO_OLD
        if self.greatest == 0:
            self._start_at(s)
            return self.FRESH
        if s > self.greatest:
            jump = s - self.greatest
            if jump > self.RESTART_JUMP:
                self._start_at(s)
                return self.RESTART
            self.lost += jump - 1
            if jump >= self.SIZE:
                self._bits = [0] * self._WORDS
            else:
                for k in range(self.greatest + 1, s):
                    self._clear(k)
            self._clear(s)
            self._set(s)
            self.greatest = s
            return self.FRESH
        if self.greatest - s >= self.SIZE:
            return self.TOO_OLD
        if self._test(s):
            return self.REPLAYED
        self._set(s)
        if s > self._first and self.lost > 0:
            self.lost -= 1
        return self.FRESH


class RateLimiter:
    """net::RateLimiter: a token bucket of `rate` per source address, at most
    `max_sources` tracked (the one idle longest makes room)."""

    def __init__(self, rate: float, max_sources: int):
        self.rate = rate
        self.max = max_sources
        self._sources = collections.OrderedDict()  # address -> [tokens, last]

    def allow(self, source, now: float) -> bool:
        s = self._sources.get(source)
        if s is None:
            if len(self._sources) >= self.max:
                idle = min(self._sources, key=lambda a: self._sources[a][1])
                del self._sources[idle]
            s = self._sources[source] = [self.rate, now]
        s[0] = min(self.rate, s[0] + (now - s[1]) * self.rate)
        s[1] = now
        if s[0] < 1.0:
            return False
        s[0] -= 1.0
        return True


class _LogLimit:
    def __init__(self, period: float):
        self.period = period
        self.last = -float("inf")
        self.held = 0

    def allow(self, now: float):
        if now - self.last < self.period:
            self.held += 1
            return None
        held, self.held, self.last = self.held, 0, now
        return held


# --- Endpoints ---------------------------------------------------------------

Endpoint = Tuple[str, int]  # (numeric host, port), IPv4-mapped IPv6 as IPv4


def normalise(address) -> Endpoint:
    """A socket address as Sessions keys it: (host, port); an IPv4-mapped IPv6
    address (::ffff:a.b.c.d) as the IPv4 address it is (net::Normalise)."""
    host, port = address[0], int(address[1])
    if host.lower().startswith("::ffff:") and "." in host:
        host = host[7:]
    return host, port


def _address_bytes(host: str) -> bytes:
    try:
        return socket.inet_pton(socket.AF_INET, host) + bytes(12) + b"\x00"
    except OSError:
        return socket.inet_pton(socket.AF_INET6, host.split("%")[0]) + b"\x01"


# --- Sessions ----------------------------------------------------------------


@dataclass
class SessionOptions:
    """net::SessionOptions, with its defaults."""
    role: int = ROLE_PEER
    rekey_after_s: float = 120.0   # the initiator starts a new handshake
    reject_after_s: float = 180.0  # a session is used no longer
    rekey_after_messages: int = 1 << 60
    handshake_retry_s: float = 1.0   # an unanswered Init is sent again
    max_clock_skew_s: float = 300.0  # an Init's time this far from our wall clock is refused
    max_remotes: int = 128           # addresses with session state; the idle longest makes room
    max_queued: int = 32             # datagrams held per address while a handshake runs
    handshake_rate_hz: float = 50.0  # Inits checked (a signature each) per second, all sources
    source_rate_hz: float = 5.0      # Inits checked per second per source address
    max_sources: int = 256           # source addresses that rate is tracked for

    def validate(self) -> None:
        """Raises SessionError naming the bad field (SessionOptions::Validate)."""
        import math
        for name in ("rekey_after_s", "reject_after_s", "handshake_retry_s", "max_clock_skew_s",
                     "handshake_rate_hz", "source_rate_hz"):
            v = getattr(self, name)
            if not (v > 0.0) or not math.isfinite(v):
                raise SessionError(f"session {name} must be positive")
        if not self.reject_after_s > self.rekey_after_s:
            raise SessionError("session reject_after_s must exceed rekey_after_s")
        if self.rekey_after_messages < 1:
            raise SessionError("session rekey_after_messages must be at least 1")
        if self.max_remotes < 1 or self.max_queued < 1 or self.max_sources < 1:
            raise SessionError("session caps must be at least 1")
        if self.role not in ROLE_NAMES:
            raise SessionError(f"session role {self.role} is none of {sorted(ROLE_NAMES)}")


@dataclass
class SessionCounters:
    """net::SessionCounters."""
    handshakes_initiated: int = 0  # Inits sent, retries included
    handshakes_answered: int = 0   # Responses sent
    handshakes_completed: int = 0  # sessions confirmed, either side
    handshakes_refused: int = 0    # unknown key, bad signature, stale time, wrong role
    handshakes_limited: int = 0    # over the rate limits, or without a needed cookie
    cookies_sent: int = 0
    sealed_unknown: int = 0   # Data for no session we have
    sealed_bad: int = 0       # Data that does not open (forged, or not for us)
    sealed_replayed: int = 0
    sealed_expired: int = 0   # Data of a session older than reject_after_s
    queue_dropped: int = 0    # held datagrams dropped: queue full or never sent
    remotes_evicted: int = 0
    malformed: int = 0        # session datagrams of the wrong size

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Opened(NamedTuple):
    """A datagram opened: who sent it (its address, the name its session is
    bound to, its key) and the plaintext."""
    source: Endpoint
    name: str
    key: bytes
    plaintext: bytes


def _put32(v: int) -> bytes:
    return (v & 0xFFFFFFFF).to_bytes(4, "little")


def _put64(v: int) -> bytes:
    return (v & 0xFFFFFFFFFFFFFFFF).to_bytes(8, "little")


def _get32(b, at: int) -> int:
    return int.from_bytes(b[at:at + 4], "little")


def _get64(b, at: int) -> int:
    return int.from_bytes(b[at:at + 8], "little")


def _header(kind: int) -> bytes:
    return bytes((kind, 0x52, 0x54, SESSION_VERSION))


def _put_name(name: str) -> bytes:
    raw = name.encode("ascii")
    return bytes((len(raw),)) + raw + bytes(32 - len(raw))


def _get_name(b, at: int) -> Optional[str]:
    n = b[at]
    if n == 0 or n > 32:
        return None
    raw = bytes(b[at + 1:at + 1 + n])
    if not valid_name(raw):
        return None
    if any(b[at + 1 + i] for i in range(n, 32)):
        return None
    return raw.decode("ascii")


def _sign(context: bytes, prefix: bytes, data: bytes, secret: bytes) -> bytes:
    """Ed25519ph over context || prefix || data (crypto_sign_init/update/final_create)."""
    state = _nacl.crypto_sign_ed25519ph_state()
    for part in (context, prefix, data):
        if part:
            _nacl.crypto_sign_ed25519ph_update(state, bytes(part))
    return _nacl.crypto_sign_ed25519ph_final_create(state, secret)


def _verify(signature: bytes, context: bytes, prefix: bytes, data: bytes, key: bytes) -> bool:
    state = _nacl.crypto_sign_ed25519ph_state()
    for part in (context, prefix, data):
        if part:
            _nacl.crypto_sign_ed25519ph_update(state, bytes(part))
    try:
        return _nacl.crypto_sign_ed25519ph_final_verify(state, bytes(signature), bytes(key))
    except _nacl_errors.BadSignatureError:
        return False


def _init_hash(init) -> bytes:
    """The hash of an Init's signed part: what a Response signs, what the keys mix."""
    return hashlib.blake2b(bytes(init[:_INIT_SIGNED]), digest_size=32).digest()


def _derive_keys(our_secret: bytes, their_public: bytes, init, response):
    """The two direction keys (initiator to responder, then back), or None for
    a low-order point."""
    try:
        shared = _nacl.crypto_scalarmult(bytes(our_secret), bytes(their_public))
    except _nacl_errors.RuntimeError:
        return None
    h = hashlib.blake2b(digest_size=64, key=shared)
    h.update(_KEYS_CONTEXT)
    h.update(bytes(init[:_INIT_SIGNED]))
    h.update(bytes(response[:_RESP_SIGNED]))
    out = h.digest()
    return out[:32], out[32:]


def _mac16(key: bytes, data) -> bytes:
    return hashlib.blake2b(bytes(data), digest_size=16, key=bytes(key)).digest()


def _nonce(counter: int) -> bytes:
    return bytes(4) + _put64(counter)


class _Session:
    __slots__ = ("local_index", "remote_index", "send_key", "receive_key", "sent", "window",
                 "created", "confirmed", "initiator", "name", "key")

    def __init__(self):
        self.local_index = 0
        self.remote_index = 0
        self.send_key = b""
        self.receive_key = b""
        self.sent = 0  # the last counter sent
        self.window = ReplayWindow()
        self.created = 0.0
        self.confirmed = False
        self.initiator = False
        self.name = ""
        self.key = b""


class _Pending:  # our Init, waiting for its Response
    __slots__ = ("local_index", "ephemeral_secret", "init", "sent")

    def __init__(self):
        self.local_index = 0
        self.ephemeral_secret = b""
        self.init = b""
        self.sent = 0.0


class _Remote:
    __slots__ = ("sessions", "pending", "cookie", "cookie_time", "queue", "last_active",
                 "last_unknown")

    def __init__(self):
        self.sessions: List[_Session] = []
        self.pending: Optional[_Pending] = None
        self.cookie: Optional[bytes] = None
        self.cookie_time = 0.0
        self.queue = collections.deque()  # (bytes, at)
        self.last_active = 0.0
        self.last_unknown = -1e300


_U64_MAX = (1 << 64) - 1


class Sessions:
    """The sessions of one port with every address it talks to: net::Sessions
    in Python. `emit(to, data)` sends what the layer makes (`to` an Endpoint
    as normalise() gives it); `log(line)` takes its notes (at most one per 10
    s per reason). `now` is a monotonic time in seconds, `wall` the wall
    clock (time.time())."""

    def __init__(self, identity: Identity, accepted: Sequence[PublicIdentity],
                 options: Optional[SessionOptions] = None,
                 emit: Optional[Callable[[Endpoint, bytes], None]] = None,
                 log_line: Optional[Callable[[str], None]] = None):
        _need_nacl()
        self.options = options or SessionOptions()
        self.options.validate()
        self.accepted = list(accepted)  # none yet: accept() adds them
        if not valid_name(identity.name):
            raise SessionError(f'identity name "{identity.name}" is not a modality name')
        self.identity = identity
        self._emit = emit or (lambda to, data: None)
        self._log = log_line
        self.counters = SessionCounters()
        self._remotes = {}   # Endpoint -> _Remote
        self._indices = {}   # our local index -> Endpoint
        self._init_times = {}  # (key, name) -> the greatest Init time taken
        self._source_limit = RateLimiter(self.options.source_rate_hz, self.options.max_sources)
        self._tokens = self.options.handshake_rate_hz
        self._tokens_time = 0.0
        self._cookie_secret = secrets.token_bytes(32)
        self._previous_cookie_secret = secrets.token_bytes(32)
        self._cookie_secret_time = None
        self._log_limits = {}

    # -- helpers

    def _accepted_party(self, b: bytes, name_at: int, key_at: int, what: str, at: str,
                        now: float) -> Optional[tuple]:
        """(name, key) of a handshake datagram b, named at name_at with its
        key at key_at, when this end accepts them; else None, counted as a
        refused handshake and noted as "<what> refused: ... is not accepted
        <at> the <role> port"."""
        name = _get_name(b, name_at)
        key = bytes(b[key_at:key_at + 32])
        if name is None or self._accepts(key, name) is None:
            self.counters.handshakes_refused += 1
            self._note("key", f"{what} refused: key {short_key(key)} as \"{name or '?'}\" is not "
                       f"accepted {at} the {role_name(self.options.role)} port", now)
            return None
        return name, key

    def _accepts(self, key: bytes, name: str) -> Optional[PublicIdentity]:
        for a in self.accepted:
            if hmac.compare_digest(a.public_key, key) and (not a.name or a.name == name):
                return a
        return None

    def _note(self, reason: str, line: str, now: float) -> None:
        if self._log is None:
            return
        limit = self._log_limits.setdefault(reason, _LogLimit(10.0))
        held = limit.allow(now)
        if held is None:
            return
        self._log(f"{line} (and {held} more like it)" if held > 0 else line)

    def _new_index(self) -> int:
        while True:
            i = secrets.randbits(32)
            if i != 0 and i not in self._indices:
                return i

    def _remote_for(self, at: Endpoint, now: float) -> _Remote:
        r = self._remotes.get(at)
        if r is None:
            if len(self._remotes) >= self.options.max_remotes:
                idle_at = min(self._remotes, key=lambda a: self._remotes[a].last_active)
                idle = self._remotes.pop(idle_at)
                for s in idle.sessions:
                    self._indices.pop(s.local_index, None)
                if idle.pending:
                    self._indices.pop(idle.pending.local_index, None)
                self.counters.queue_dropped += len(idle.queue)
                self.counters.remotes_evicted += 1
            r = self._remotes[at] = _Remote()
        r.last_active = now
        return r

    def _refill(self, now: float) -> None:
        rate = self.options.handshake_rate_hz
        self._tokens = min(rate, self._tokens + max(0.0, now - self._tokens_time) * rate)
        self._tokens_time = now

    def _take_handshake_token(self, now: float) -> bool:
        self._refill(now)
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True

    def _cookie_for(self, source: Endpoint, now: float, previous: bool = False) -> bytes:
        if self._cookie_secret_time is None:
            self._cookie_secret_time = now
        elif now - self._cookie_secret_time >= COOKIE_PERIOD:
            self._previous_cookie_secret = self._cookie_secret
            self._cookie_secret = secrets.token_bytes(32)
            self._cookie_secret_time = now
        who = _address_bytes(source[0])[:16] + bytes((source[1] & 0xFF, source[1] >> 8)) + \
            _address_bytes(source[0])[16:]
        secret = self._previous_cookie_secret if previous else self._cookie_secret
        return _mac16(secret, who)

    def _current(self, r: _Remote, now: float) -> Optional[_Session]:
        best = None
        for s in r.sessions:
            if not s.confirmed or now - s.created >= self.options.reject_after_s or \
                    s.sent >= _U64_MAX - 1:
                continue
            if best is None or s.created > best.created:
                best = s
        return best

    def _forget(self, s: _Session) -> None:
        self._indices.pop(s.local_index, None)
        s.send_key = s.receive_key = b""

    def _keyed(self, s: _Session, keys, initiator: bool, name: str, key: bytes,
               now: float) -> bool:
        """Completes s of a handshake that derived keys (the initiator's send
        key first), as the initiator (confirmed then) or the responder;
        False, counted as a refused handshake, when keys is None."""
        if keys is None:
            self.counters.handshakes_refused += 1
            return False
        if initiator:
            s.send_key, s.receive_key = keys
        else:
            s.receive_key, s.send_key = keys
        s.created = now
        s.confirmed = initiator
        s.initiator = initiator
        s.name = name
        s.key = key
        return True

    def _add_session(self, r: _Remote, s: _Session) -> None:
        if len(r.sessions) >= SESSIONS_PER_REMOTE:
            # Make room: the oldest unconfirmed first; never the newest confirmed.
            victim = None
            for x in r.sessions:
                if not x.confirmed and (victim is None or x.created < victim.created):
                    victim = x
            if victim is None:
                newest = r.sessions[0]
                for x in r.sessions:
                    if x.created > newest.created:
                        newest = x
                for x in r.sessions:
                    if x is not newest and (victim is None or x.created < victim.created):
                        victim = x
            self._forget(victim)
            r.sessions.remove(victim)
        r.sessions.append(s)

    def _seal(self, to: Endpoint, s: _Session, plaintext: bytes) -> None:
        s.sent += 1
        header = _header(DATA) + _put32(s.remote_index) + _put64(s.sent)
        sealed = _nacl.crypto_aead_chacha20poly1305_ietf_encrypt(
            bytes(plaintext), header, _nonce(s.sent), s.send_key)
        self._emit(to, header + sealed)

    def _start_handshake(self, to: Endpoint, r: _Remote, now: float, wall: float) -> None:
        if r.pending:
            self._indices.pop(r.pending.local_index, None)
        p = _Pending()
        p.local_index = self._new_index()
        p.sent = now
        p.ephemeral_secret = secrets.token_bytes(32)
        ns = max(0.0, wall) * 1e9
        b = bytearray(_header(INIT))
        b += _put32(p.local_index)
        b += self.identity.public_key
        b += _nacl.crypto_scalarmult_base(p.ephemeral_secret)
        b += _put64(0 if ns >= 1.8e19 else int(ns))
        b += _put_name(self.identity.name)
        b.append(self.options.role)
        b += _sign(_INIT_CONTEXT, b"", b[:_INIT_SIGNED], self.identity.secret)
        if r.cookie is not None and now - r.cookie_time < COOKIE_PERIOD:
            b += _mac16(r.cookie, b[:_INIT_MAC])
        else:
            b += bytes(16)
        assert len(b) == INIT_BYTES
        p.init = bytes(b)
        self._indices[p.local_index] = to
        self.counters.handshakes_initiated += 1
        self._emit(to, p.init)
        r.pending = p

    def _flush(self, to: Endpoint, r: _Remote, now: float) -> None:
        if not r.queue:
            return
        s = self._current(r, now)
        if s is None:
            return
        while r.queue:
            data, at = r.queue.popleft()
            if now - at > QUEUE_AGE:
                self.counters.queue_dropped += 1
                continue
            self._seal(to, s, data)

    # -- the interface of net::Sessions

    def send(self, to, plaintext: bytes, now: float, wall: float) -> None:
        """Seals `plaintext` for `to` under the newest confirmed session, or
        holds it (at most max_queued, the oldest dropped) and starts a
        handshake."""
        to = normalise(to)
        o = self.options
        r = self._remote_for(to, now)
        s = self._current(r, now)
        if s is not None:
            self._seal(to, s, plaintext)
            age = now - s.created
            due = (age >= o.rekey_after_s or s.sent >= o.rekey_after_messages) if s.initiator \
                else age >= o.rekey_after_s + 2 * o.handshake_retry_s
            if due and (r.pending is None or now - r.pending.sent >= o.handshake_retry_s):
                self._start_handshake(to, r, now, wall)
            return
        if len(r.queue) >= o.max_queued:
            r.queue.popleft()
            self.counters.queue_dropped += 1
        r.queue.append((bytes(plaintext), now))
        if r.pending is None or now - r.pending.sent >= o.handshake_retry_s:
            self._start_handshake(to, r, now, wall)

    def receive(self, source, data: bytes, now: float, wall: float,
                deliver: Optional[Callable[[Opened], None]] = None) -> bool:
        """One datagram from the wire: a handshake message is answered, a Data
        datagram opened and handed to `deliver`. Anything else is counted and
        dropped. False when it was not a session datagram at all."""
        if not is_session_datagram(data):
            return False
        source = normalise(source)
        if data[3] != SESSION_VERSION:
            self.counters.malformed += 1
            return True
        kind = data[0]
        if kind == INIT:
            self._on_init(source, data, now, wall)
        elif kind == RESPONSE:
            self._on_response(source, data, now)
        elif kind == COOKIE:
            self._on_cookie(source, data, now, wall)
        elif kind == DATA:
            self._on_data(source, data, now, deliver)
        elif kind == UNKNOWN:
            self._on_unknown(source, data, now, wall)
        return True

    def tick(self, now: float, wall: float) -> None:
        """Retries, rotation, expiry: call every heartbeat or so."""
        o = self.options
        for at in list(self._remotes):
            r = self._remotes[at]
            for s in list(r.sessions):
                if now - s.created >= o.reject_after_s:
                    self._forget(s)
                    r.sessions.remove(s)
            while r.queue and now - r.queue[0][1] > QUEUE_AGE:
                r.queue.popleft()
                self.counters.queue_dropped += 1
            if r.pending and now - r.pending.sent >= o.handshake_retry_s:
                if r.queue:
                    self._start_handshake(at, r, now, wall)
                elif now - r.pending.sent >= 3 * o.handshake_retry_s:
                    self._indices.pop(r.pending.local_index, None)
                    r.pending = None
            if not r.sessions and r.pending is None and not r.queue and \
                    now - r.last_active >= o.reject_after_s:
                del self._remotes[at]

    def accept(self, pub: PublicIdentity) -> None:
        """Accepts `pub` from now on, beside the others."""
        self.accepted.append(pub)

    def drop(self, to) -> None:
        """Forgets every session with `to`."""
        r = self._remotes.pop(normalise(to), None)
        if r is None:
            return
        for s in r.sessions:
            self._indices.pop(s.local_index, None)
        if r.pending:
            self._indices.pop(r.pending.local_index, None)

    def sessions_active(self, now: float) -> int:
        """Addresses with a confirmed, unexpired session."""
        return sum(1 for at in self._remotes if self.has_session(at, now))

    def has_session(self, to, now: float) -> bool:
        r = self._remotes.get(normalise(to))
        return r is not None and any(
            s.confirmed and now - s.created < self.options.reject_after_s for s in r.sessions)

    def handshaking(self, to) -> bool:
        """True while an Init to `to` waits for its Response."""
        r = self._remotes.get(normalise(to))
        return r is not None and r.pending is not None

    @property
    def remotes(self) -> int:
        return len(self._remotes)

    # -- the messages

    def _on_init(self, source: Endpoint, b: bytes, now: float, wall: float) -> None:
        o = self.options
        if len(b) != INIT_BYTES:
            self.counters.malformed += 1
            return
        who = _text(source)
        if b[_INIT_ROLE] != o.role:
            self.counters.handshakes_refused += 1
            self._note("role", f"handshake from {who} refused: it is for another port than the "
                       f"{role_name(o.role)} port", now)
            return
        party = self._accepted_party(b, _INIT_NAME, _INIT_KEY, f"handshake from {who}", "on", now)
        if party is None:
            return
        name, key = party
        # Under load (half the handshake budget spent), only an Init that
        # carries the cookie of its source address is checked; others get
        # the cookie.
        self._refill(now)
        if self._tokens < o.handshake_rate_hz / 2:
            expect = self._cookie_for(source, now)
            expect_old = self._cookie_for(source, now, True)
            given = bytes(b[_INIT_MAC:_INIT_MAC + 16])
            if not hmac.compare_digest(_mac16(expect, b[:_INIT_MAC]), given) and \
                    not hmac.compare_digest(_mac16(expect_old, b[:_INIT_MAC]), given):
                self.counters.handshakes_limited += 1
                reply = _header(COOKIE) + bytes(b[_INIT_INDEX:_INIT_INDEX + 4]) + expect
                self.counters.cookies_sent += 1
                self._emit(source, reply)
                return
        if not self._source_limit.allow(source[0], now) or not self._take_handshake_token(now):
            self.counters.handshakes_limited += 1
            self._note("limit", f"handshakes from {who} over the rate limit: dropped", now)
            return
        if not _verify(b[_INIT_SIGNED:_INIT_MAC], _INIT_CONTEXT, b"", b[:_INIT_SIGNED], key):
            self.counters.handshakes_refused += 1
            self._note("signature", f"handshake from {who} refused: bad signature", now)
            return
        t = _get64(b, _INIT_TIME)
        skew = t / 1e9 - wall
        if not abs(skew) <= o.max_clock_skew_s:
            self.counters.handshakes_refused += 1
            self._note("clock", f"handshake from {who} (\"{name}\") refused: its clock is "
                       f"{int(skew)} s from ours (more than {int(o.max_clock_skew_s)} s)", now)
            return
        last = self._init_times.setdefault((key, name), 0)
        if t <= last:
            self.counters.handshakes_refused += 1
            self._note("replayed", f"handshake from {who} (\"{name}\") refused: replayed or older",
                       now)
            return
        self._init_times[(key, name)] = t
        if len(self._init_times) > 4 * o.max_remotes:
            oldest = min(self._init_times, key=lambda k: self._init_times[k])
            del self._init_times[oldest]

        ephemeral = secrets.token_bytes(32)
        s = _Session()
        s.local_index = self._new_index()
        s.remote_index = _get32(b, _INIT_INDEX)
        out = bytearray(_header(RESPONSE))
        out += _put32(s.local_index)
        out += _put32(s.remote_index)
        out += self.identity.public_key
        out += _nacl.crypto_scalarmult_base(ephemeral)
        out += _put_name(self.identity.name)
        out += _sign(_RESPONSE_CONTEXT, _init_hash(b), out[:_RESP_SIGNED], self.identity.secret)
        assert len(out) == RESPONSE_BYTES
        keys = _derive_keys(ephemeral, b[_INIT_EPHEMERAL:_INIT_EPHEMERAL + 32], b, out)
        if not self._keyed(s, keys, False, name, key, now):
            return
        r = self._remote_for(source, now)
        self._indices[s.local_index] = source
        self._add_session(r, s)
        self.counters.handshakes_answered += 1
        self._emit(source, bytes(out))

    def _on_response(self, source: Endpoint, b: bytes, now: float) -> None:
        if len(b) != RESPONSE_BYTES:
            self.counters.malformed += 1
            return
        index = _get32(b, _RESP_THEIRS)
        where = self._indices.get(index)
        r = self._remotes.get(where) if where is not None else None
        if r is None or where != source or r.pending is None or r.pending.local_index != index:
            self.counters.sealed_unknown += 1
            return
        party = self._accepted_party(b, _RESP_NAME, _RESP_KEY,
                                     f"handshake answer from {_text(source)}", "for", now)
        if party is None:
            return
        name, key = party
        if not _verify(b[_RESP_SIGNED:], _RESPONSE_CONTEXT, _init_hash(r.pending.init),
                       b[:_RESP_SIGNED], key):
            self.counters.handshakes_refused += 1
            self._note("signature",
                       f"handshake answer from {_text(source)} refused: bad signature", now)
            return
        s = _Session()
        s.local_index = r.pending.local_index
        s.remote_index = _get32(b, _RESP_INDEX)
        keys = _derive_keys(r.pending.ephemeral_secret, b[_RESP_EPHEMERAL:_RESP_EPHEMERAL + 32],
                            r.pending.init, b)
        if not self._keyed(s, keys, True, name, key, now):
            return
        r.pending = None
        self._add_session(r, s)
        self.counters.handshakes_completed += 1
        current = self._current(r, now)
        if not r.queue and current is not None:
            self._seal(source, current, b"")  # confirms the session at the responder
        self._flush(source, r, now)

    def _on_cookie(self, source: Endpoint, b: bytes, now: float, wall: float) -> None:
        if len(b) != COOKIE_BYTES:
            self.counters.malformed += 1
            return
        r = self._remotes.get(source)
        if r is None or r.pending is None or r.pending.local_index != _get32(b, 4):
            self.counters.sealed_unknown += 1
            return
        first = r.cookie is None or now - r.cookie_time >= 1.0
        r.cookie = bytes(b[8:24])
        r.cookie_time = now
        if first:  # once per cookie: the Init again, now with its MAC
            self._start_handshake(source, r, now, wall)

    def _on_unknown(self, source: Endpoint, b: bytes, now: float, wall: float) -> None:
        if len(b) != UNKNOWN_BYTES:
            self.counters.malformed += 1
            return
        r = self._remotes.get(source)
        if r is None:
            return
        index = _get32(b, 4)
        retry = self.options.handshake_retry_s
        ours = any(s.remote_index == index for s in r.sessions)
        if not ours or now - r.last_unknown < retry or \
                (r.pending is not None and now - r.pending.sent < retry):
            return
        r.last_unknown = now
        self._note("unknown", f"session with {_text(source)} unknown there (it restarted?): "
                   "new handshake", now)
        self._start_handshake(source, r, now, wall)

    def _on_data(self, source: Endpoint, b: bytes, now: float, deliver) -> None:
        if len(b) < SEAL_OVERHEAD:
            self.counters.malformed += 1
            return
        index = _get32(b, 4)
        where = self._indices.get(index)
        r = self._remotes.get(where) if where is not None else None
        s = None
        if r is not None and where == source:
            for candidate in r.sessions:
                if candidate.local_index == index:
                    s = candidate
        if s is None:
            self.counters.sealed_unknown += 1
            # Tell the sender, within the per-source limit: an 8-byte answer
            # to a datagram of at least 32.
            if self._source_limit.allow(source[0], now):
                self._emit(source, _header(UNKNOWN) + _put32(index))
            return
        if now - s.created >= self.options.reject_after_s:
            self.counters.sealed_expired += 1
            return
        counter = _get64(b, 8)
        try:
            plaintext = _nacl.crypto_aead_chacha20poly1305_ietf_decrypt(
                bytes(b[HEADER_BYTES:]), bytes(b[:HEADER_BYTES]), _nonce(counter), s.receive_key)
        except _nacl_errors.CryptoError:
            self.counters.sealed_bad += 1
            return
        v = s.window.accept(counter)
        if v in (ReplayWindow.REPLAYED, ReplayWindow.TOO_OLD):
            self.counters.sealed_replayed += 1
            return
        r.last_active = now
        if not s.confirmed:
            s.confirmed = True
            self.counters.handshakes_completed += 1
        if plaintext and deliver is not None:
            deliver(Opened(source, s.name, s.key, plaintext))
        again = self._remotes.get(source)
        if again is not None:
            self._flush(source, again, now)


def _text(e: Endpoint) -> str:
    return f"[{e[0]}]:{e[1]}" if ":" in e[0] else f"{e[0]}:{e[1]}"


# --- Over a socket -----------------------------------------------------------


class SessionSocket:
    """Sessions over one UDP socket (bound, not connected): send() seals or
    holds, poll() receives, answers handshakes and returns what opened.
    Datagrams that are not session datagrams are counted in `plain` and
    dropped. Times: time.monotonic() and time.time()."""

    def __init__(self, sock: socket.socket, identity: Identity,
                 accepted: Sequence[PublicIdentity], options: Optional[SessionOptions] = None,
                 log_line: Optional[Callable[[str], None]] = None):
        self.socket = sock
        self.family = sock.family
        self.plain = 0
        self.send_errors = 0
        self.wall_offset = 0.0  # added to time.time(): a test's clock far from the others'
        self.received: Optional[list] = None  # a list: every (source, datagram) received
        self.emitted: Optional[list] = None   # a list: every (to, datagram) sent
        self.sessions = Sessions(identity, accepted, options, self._emit,
                                 log_line or (lambda line: log.warning("%s", line)))

    def _wall(self) -> float:
        return time.time() + self.wall_offset

    def _sockaddr(self, to: Endpoint):
        host, port = to
        if self.family == socket.AF_INET6 and ":" not in host:
            host = "::ffff:" + host
        return host, port

    def _emit(self, to: Endpoint, data: bytes) -> None:
        if self.emitted is not None:
            self.emitted.append((to, data))
        try:
            self.socket.sendto(data, self._sockaddr(to))
        except OSError:
            self.send_errors += 1

    def send(self, to, plaintext: bytes) -> None:
        self.sessions.send(to, plaintext, time.monotonic(), self._wall())

    def has_session(self, to) -> bool:
        return self.sessions.has_session(to, time.monotonic())

    def tick(self) -> None:
        self.sessions.tick(time.monotonic(), self._wall())

    def feed(self, source, data: bytes) -> List[Opened]:
        """One datagram that came from `source`: what it opened."""
        if self.received is not None:
            self.received.append((normalise(source), data))
        opened = []
        if not self.sessions.receive(source, data, time.monotonic(), self._wall(),
                                     opened.append):
            self.plain += 1
        return opened

    def poll(self, timeout: float = 0.0, until: Optional[Callable[[], bool]] = None,
             max_datagrams: Optional[int] = None) -> List[Opened]:
        """Receives for `timeout` seconds (0: what is there), or until
        `until()` holds or max_datagrams opened; ticks every 50 ms at most."""
        opened = []
        deadline = time.monotonic() + timeout
        last_tick = 0.0
        while True:
            now = time.monotonic()
            if now - last_tick >= 0.05:
                self.tick()
                last_tick = now
            if until is not None and until():
                return opened
            if max_datagrams is not None and len(opened) >= max_datagrams:
                return opened
            left = deadline - now
            ready, _, _ = select.select([self.socket], [], [], max(0.0, min(left, 0.05)))
            if ready:
                try:
                    data, source = self.socket.recvfrom(65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except ConnectionRefusedError:
                    continue
                opened += self.feed(source, data)
                continue
            if left <= 0:
                return opened

    def close(self) -> None:
        self.socket.close()
