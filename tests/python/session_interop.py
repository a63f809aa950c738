#!/usr/bin/python3
"""The Python session layer (scripts/python/ratem_session.py) against the C++
one (net::Sessions in ratem-session-peer), both ways, over real UDP on
loopback; tests/daemons/python_session_test.cc runs one case per test:

  session_interop.py TOOL DIR CASE

TOOL: ratem-session-peer; DIR: a directory of its own for the identity and
key files; CASE: files, py_to_cpp, cpp_to_py, replay, shared_key, refused,
cookies, restart, rekey, client. Prints "ok NAME: figures" per check, or
"FAILED NAME: what", and exits 1 if one failed.
"""
import json
import os
import secrets
import socket
import subprocess
import sys
import time

import ratem_client as rc
import ratem_session as rs

TOOL, DIR, CASE = sys.argv[1], sys.argv[2], sys.argv[3]
failed = 0


def check(name, condition, detail=""):
    global failed
    if condition:
        print(f"ok {name}" + (f": {detail}" if detail else ""))
    else:
        print(f"FAILED {name}" + (f": {detail}" if detail else ""))
        failed += 1
    sys.stdout.flush()
    return condition


def path(name):
    return os.path.join(DIR, name)


def run_tool(*args):
    p = subprocess.run([TOOL, *args], capture_output=True, text=True, timeout=30)
    return p.returncode, p.stdout, p.stderr


def keygen(name):
    """A C++-written identity (net::WriteNewIdentity): its secret file's path."""
    f = path(name + ".id")
    code, _, err = run_tool("keygen", name, f)
    assert code == 0, err
    return f


def py_identity(name):
    """A Python-written identity: its secret file's path."""
    f = path(name + ".id")
    rs.write_new_identity(f, name)
    return f


def key_file(name):
    f = path(name)
    fd = os.open(f, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.write(fd, secrets.token_bytes(32))
    os.close(fd)
    return f


def read_key(f):
    with open(f, "rb") as k:
        return k.read()


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Tool:
    """A running ratem-session-peer: its first line gives its address."""

    def __init__(self, *args):
        self.args = args
        self.p = subprocess.Popen([TOOL, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        first = self.p.stdout.readline().split()
        if len(first) != 2:
            _, err = self.p.communicate(timeout=10)
            raise RuntimeError(f"{TOOL} {' '.join(args)}: {first} {err}")
        host, port = first[1].rsplit(":", 1)
        self.address = (host, int(port))
        self.text = first[1]

    def finish(self, timeout=30):
        """Waits for the exit: (code, opened or got [(name, bytes)], counters, stderr)."""
        out, err = self.p.communicate(timeout=timeout)
        lines, counters = [], {}
        for line in out.splitlines():
            words = line.split(" ", 2)
            if words[0] in ("opened", "got"):
                lines.append((words[1], bytes.fromhex(words[2]) if len(words) > 2 else b""))
            elif words[0] == "counters":
                counters = json.loads(line.split(" ", 1)[1])
        return self.p.returncode, lines, counters, err


def py_socket(port=0):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    return s


def py_party(identity, accepted, role, port=0, **options):
    return rs.SessionSocket(py_socket(port), identity, accepted,
                            rs.SessionOptions(role=role, **options), log_line=lambda line: None)


def send_all(party, to, plaintexts, wait=5.0, interval=0.0):
    """Sends in a session: the first starts the handshake, the rest wait for
    it; the socket polled between sends. Returns the handshake's seconds."""
    t0 = time.monotonic()
    handshake = None
    for i, p in enumerate(plaintexts):
        party.send(to, p)
        if handshake is None:
            party.poll(wait, until=lambda: party.has_session(to))
            handshake = time.monotonic() - t0
        party.poll(interval)
    party.poll(0.05)
    return handshake


def receive(party, n, timeout, ack=False):
    """What `party` opens until n came or `timeout`; with ack, answers each
    with b"ack:" + the plaintext in its session."""
    opened = []
    deadline = time.monotonic() + timeout
    while len(opened) < n and time.monotonic() < deadline:
        for o in party.poll(min(0.05, max(0.0, deadline - time.monotonic()))):
            opened.append(o)
            if ack:
                party.send(o.source, b"ack:" + o.plaintext)
    return opened


def payloads(prefix, n):
    """n plaintexts of up to 1366 bytes (the largest Envelope), the last that long."""
    out = []
    for i in range(n):
        size = 1366 if i == n - 1 else 1 + (i * 137) % 1366
        head = f"{prefix}-{i + 1}:".encode()
        out.append((head + secrets.token_bytes(size))[:max(size, len(head))])
    return out


def idpair(name, writer=py_identity):
    f = writer(name)
    return f, rs.load_identity_file(f), rs.load_public_file(f + ".pub")


# --- Cases --------------------------------------------------------------------


def case_files():
    cpp = keygen("cpp-daemon")
    py = py_identity("py-sensor")
    with open(py + ".pub") as f:
        py_pub_text = f.read()
    code, out, err = run_tool("public", "--identity", py)
    check("C++ reads a Python identity", code == 0 and out == py_pub_text,
          f"{out.strip()} (the .pub Python wrote: {py_pub_text.strip()}) {err}")
    ident = rs.load_identity_file(cpp)
    pub = rs.load_public_file(cpp + ".pub")
    code, out, _ = run_tool("public", "--identity", cpp)
    check("Python reads a C++ identity", ident.public_key == pub.public_key and
          ident.name == pub.name == "cpp-daemon" and rs.format_public(ident.public()) == out,
          out.strip())
    check("modes", os.stat(py).st_mode & 0o777 == 0o600 and
          os.stat(py + ".pub").st_mode & 0o777 == 0o644,
          f"{os.stat(py).st_mode & 0o777:o} and {os.stat(py + '.pub').st_mode & 0o777:o}")
    k = key_file("psk.key")
    code, out, _ = run_tool("public", "--key", k, "--name", "psk-a")
    mine = rs.format_public(rs.shared_identity(read_key(k), "psk-a").public())
    check("the shared-key identity as net::SharedIdentity derives it", out == mine, out.strip())

    # Refusals, with the C++ one's words.
    os.chmod(py, 0o640)
    try:
        rs.load_identity_file(py)
        check("a group-readable identity refused", False)
    except rs.IdentityFileError as e:
        code, _, err = run_tool("public", "--identity", py)
        check("a group-readable identity refused", code == 2 and "chmod 600" in str(e) and
              err.strip() == f"ratem-session-peer: {e}", str(e))
    os.chmod(py, 0o600)
    try:
        rc.Sender(identity=py, accept=[cpp + ".pub"])  # fine
        os.chmod(py, 0o604)
        rc.Sender(identity=py, accept=[cpp + ".pub"])
        check("the client refuses it too, as a KeyFileError", False)
    except rc.KeyFileError as e:
        check("the client refuses it too, as a KeyFileError",
              isinstance(e, rc.IdentityFileError) and "mode 0604" in str(e), str(e))
    os.chmod(py, 0o600)
    key64 = py_pub_text.split()[3]
    bad_bits = key64[:42] + chr(ord(key64[42]) ^ 1) + "="  # a set bit past the 32 bytes
    texts = {
        "short key": "ratem-public 1 laser AAAA\n",
        "version 2": f"ratem-public 2 laser {key64}\n",
        "a secret's tag": f"ratem-identity 1 laser {key64}\n",
        "bad name": f"ratem-public 1 la/ser {key64}\n",
        "two lines": f"ratem-public 1 laser {key64}\n\n",
        "two spaces": f"ratem-public 1  laser {key64}\n",
        "bits past the key": f"ratem-public 1 laser {bad_bits}\n",
        "one trailing space": f"ratem-public 1 laser {key64} \n",
        "no newline": f"ratem-public 1 laser {key64}",
    }
    for what, text in texts.items():
        f = path("bad.pub")
        with open(f, "w") as out_file:
            out_file.write(text)
        try:
            p = rs.load_public_file(f)
            mine = f"taken as {p.name}"
        except rs.IdentityFileError as e:
            mine = str(e)
        code, _, err = run_tool("respond", "--identity", cpp, "--accept", f, "--timeout", "0")
        theirs = err.strip().removeprefix("ratem-session-peer: ") if code == 2 else "taken as laser"
        check(f"public file, {what}: as the C++ says", mine == theirs, mine)
    try:
        rs.write_new_identity(py, "py-sensor")
        check("an identity is never overwritten", False)
    except rs.IdentityFileError as e:
        check("an identity is never overwritten", "File exists" in str(e), str(e))

    # The client's arguments.
    def refused(what, call, needle):
        try:
            call()
            check(what, False, "no error")
        except rc.RatemError as e:
            check(what, needle in str(e), str(e))
    refused("identity= without accept=", lambda: rc.Sender(identity=py), "needs accept=")
    refused("a name that is not the identity's",
            lambda: rc.Sender("other", identity=py, accept=cpp + ".pub"), "the identity's")
    refused("key= and identity=", lambda: rc.Sender(key=k, identity=py, accept=cpp + ".pub"),
            "not both")
    refused("accept= alone", lambda: rc.ResultReader("127.0.0.1:0", accept=[cpp + ".pub"]),
            "goes with identity=")
    refused("sessions to a multicast group", lambda: rc.ResultReader("239.1.2.3:7590", key=k),
            "multicast")
    refused("mac_key= with key=", lambda: rc.Sender(key=k, mac_key=k), "goes alone")


def case_py_to_cpp():
    cpp = keygen("cpp-daemon")
    _, me, _ = idpair("py-sensor")
    t = Tool("respond", "--identity", cpp, "--accept", path("py-sensor.id.pub"), "--role",
             "sensor", "--count", "100", "--timeout", "20")
    party = py_party(me, [rs.load_public_file(cpp + ".pub")], rs.ROLE_SENSOR)
    party.emitted = []
    sent = payloads("py", 100)
    t0 = time.monotonic()
    handshake = send_all(party, t.address, sent)
    code, opened, counters, err = t.finish()
    elapsed = time.monotonic() - t0
    names = {n for n, _ in opened}
    check("py -> C++: all arrive, under the bound name", code == 0 and
          [p for _, p in opened] == sent and names == {"py-sensor"},
          f"{len(opened)} of {len(sent)} opened in order under {sorted(names)} in "
          f"{elapsed * 1000:.0f} ms, the handshake {handshake * 1000:.1f} ms")
    check("py -> C++: one handshake, nothing bad", counters.get("handshakes_answered") == 1 and
          counters.get("handshakes_completed") == 1 and counters.get("sealed_bad") == 0 and
          counters.get("sealed_replayed") == 0 and counters.get("malformed") == 0 and
          party.sessions.counters.handshakes_initiated == 1, json.dumps(counters))
    sealed = [len(d) for _, d in party.emitted if d[0] == rs.DATA]
    check("py -> C++: each sealed datagram 32 bytes longer than its plaintext",
          sealed == [len(p) + rs.SEAL_OVERHEAD for p in sent] and
          [len(d) for _, d in party.emitted if d[0] == rs.INIT] == [rs.INIT_BYTES],
          f"plaintexts of {min(map(len, sent))} to {max(map(len, sent))} bytes, sealed "
          f"{min(sealed)} to {max(sealed)}; the Init {rs.INIT_BYTES} bytes")
    if err.strip():
        print(err.strip())


def case_cpp_to_py():
    cpp = keygen("cpp-daemon")
    _, me, _ = idpair("py-listener")
    party = py_party(me, [rs.load_public_file(cpp + ".pub")], rs.ROLE_RESULTS)
    t0 = time.monotonic()
    t = Tool("send", "--to", "127.0.0.1:%d" % party.socket.getsockname()[1], "--identity", cpp,
             "--accept", path("py-listener.id.pub"), "--role", "results", "--count", "100",
             "--acks", "100", "--timeout", "20")
    opened = receive(party, 100, 20.0, ack=True)
    code, got, counters, err = t.finish()
    elapsed = time.monotonic() - t0
    expect = [f"cpp-daemon-{i}".encode() for i in range(1, 101)]
    check("C++ -> py: all arrive, under the bound name",
          [o.plaintext for o in opened] == expect and {o.name for o in opened} == {"cpp-daemon"},
          f"{len(opened)} of 100 opened in order under {sorted({o.name for o in opened})}")
    check("C++ -> py: the Python responder's answers in its session reach the C++ initiator",
          code == 0 and [p for _, p in got] == [b"ack:" + e for e in expect] and
          {n for n, _ in got} == {"py-listener"},
          f"{len(got)} acks under {sorted({n for n, _ in got})}, {elapsed * 1000:.0f} ms in all")
    c = party.sessions.counters
    check("C++ -> py: one handshake, nothing bad", c.handshakes_answered == 1 and
          c.handshakes_completed == 1 and c.sealed_bad == 0 and c.sealed_replayed == 0 and
          counters.get("handshakes_completed") == 1, json.dumps(c.as_dict()))


def case_replay():
    cpp = keygen("cpp-daemon")
    _, me, _ = idpair("py-sensor")
    accepted = [rs.load_public_file(cpp + ".pub")]
    party = py_party(me, accepted, rs.ROLE_SENSOR)
    port = party.socket.getsockname()[1]
    party.received = []
    t = Tool("send", "--to", f"127.0.0.1:{port}", "--identity", cpp, "--accept",
             path("py-sensor.id.pub"), "--role", "sensor", "--count", "50", "--timeout", "10")
    first = receive(party, 50, 10.0)
    code, _, _, _ = t.finish()
    captured = list(party.received)
    kinds = [d[0] for _, d in captured]
    check("captured a session", code == 0 and len(first) == 50 and
          kinds.count(rs.INIT) == 1 and kinds.count(rs.DATA) == 50,
          f"{len(first)} opened; captured {kinds.count(rs.INIT)} Init and "
          f"{kinds.count(rs.DATA)} sealed datagrams")
    source = captured[0][0]

    def replay(target_party):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as r:
            r.bind(source)  # the sender's own address: it has exited
            for _, data in captured:
                r.sendto(data, ("127.0.0.1", port))
            got = target_party.poll(0.5)
            answers = []
            r.settimeout(0.2)
            try:
                while True:
                    answers.append(r.recv(2000))
            except socket.timeout:
                pass
        return got, answers

    before = party.sessions.counters.as_dict()
    got, answers = replay(party)
    c = party.sessions.counters
    check("replayed into the live responder: refused", not got and
          c.handshakes_refused - before["handshakes_refused"] == 1 and
          c.sealed_replayed - before["sealed_replayed"] == 50 and
          c.handshakes_answered == before["handshakes_answered"],
          f"0 of 51 delivered: the Init refused (its time does not grow), "
          f"{c.sealed_replayed - before['sealed_replayed']} sealed as replays")

    party.close()  # the responder restarts on its port, knowing nothing
    party = py_party(me, accepted, rs.ROLE_SENSOR, port)
    got, answers = replay(party)
    c = party.sessions.counters
    check("replayed after the responder restarted: nothing delivered", not got and
          c.handshakes_answered == 1 and c.handshakes_completed == 0 and
          c.sealed_unknown == 50 and not party.has_session(source),
          f"0 of 51 delivered: the Init answered ({sum(a[0] == rs.RESPONSE for a in answers)} "
          f"Response nobody can use), never confirmed; {c.sealed_unknown} sealed for no session "
          f"({sum(a[0] == rs.UNKNOWN for a in answers)} Unknown notes, rate-limited)")

    t = Tool("send", "--to", f"127.0.0.1:{port}", "--identity", cpp, "--accept",
             path("py-sensor.id.pub"), "--role", "sensor", "--count", "10", "--timeout", "10")
    fresh = receive(party, 10, 10.0)
    code, _, _, _ = t.finish()
    got, _ = replay(party)
    check("a new session after the restart; the old captures still open nothing",
          code == 0 and len(fresh) == 10 and not got, f"{len(fresh)} of 10 new, 0 replayed")


def case_shared_key():
    k = key_file("psk.key")
    key = read_key(k)
    # Python initiator, C++ responder.
    t = Tool("respond", "--key", k, "--name", "cpp-psk", "--role", "sensor", "--count", "20",
             "--timeout", "10")
    party = py_party(rs.shared_identity(key, "py-psk"), rs.shared_accepted(key), rs.ROLE_SENSOR)
    sent = payloads("psk", 20)
    send_all(party, t.address, sent)
    code, opened, counters, _ = t.finish()
    check("shared key, py -> C++", code == 0 and [p for _, p in opened] == sent and
          {n for n, _ in opened} == {"py-psk"},
          f"{len(opened)} of 20 under {sorted({n for n, _ in opened})}; "
          f"{counters.get('handshakes_completed')} handshake")
    # C++ initiator, Python responder.
    party = py_party(rs.shared_identity(key, "py-psk"), rs.shared_accepted(key), rs.ROLE_RESULTS)
    t = Tool("send", "--to", "127.0.0.1:%d" % party.socket.getsockname()[1], "--key", k,
             "--name", "cpp-psk", "--role", "results", "--count", "20", "--acks", "20",
             "--timeout", "10")
    opened = receive(party, 20, 10.0, ack=True)
    code, got, _, _ = t.finish()
    check("shared key, C++ -> py", code == 0 and len(opened) == 20 and
          {o.name for o in opened} == {"cpp-psk"} and len(got) == 20 and
          {n for n, _ in got} == {"py-psk"},
          f"{len(opened)} of 20 under {sorted({o.name for o in opened})}, {len(got)} acks under "
          f"{sorted({n for n, _ in got})}")


def case_refused():
    cpp = keygen("cpp-daemon")
    _, me, _ = idpair("py-sensor")
    _, stranger, stranger_pub = idpair("py-stranger")
    cpp_pub = rs.load_public_file(cpp + ".pub")
    k = key_file("psk.key")
    wrong = key_file("wrong.key")

    def tries(party, to, seconds=1.3):
        party.send(to, b"let me in")
        party.poll(seconds)
        return party.has_session(to)

    # A wrong shared key, either way.
    t = Tool("respond", "--key", k, "--name", "cpp-psk", "--role", "sensor", "--timeout", "2")
    wrong_party = py_party(rs.shared_identity(read_key(wrong), "py-psk"),
                           rs.shared_accepted(read_key(wrong)), rs.ROLE_SENSOR)
    session = tries(wrong_party, t.address)
    code, opened, counters, err = t.finish()
    check("a wrong shared key: the C++ responder refuses the Python", not session and not opened
          and counters.get("handshakes_refused", 0) >= 1 and
          counters.get("handshakes_answered") == 0,
          f"{counters.get('handshakes_refused')} Inits refused, 0 answered: "
          f"{err.strip().splitlines()[0] if err.strip() else ''}")
    party = py_party(rs.shared_identity(read_key(k), "py-psk"), rs.shared_accepted(read_key(k)),
                     rs.ROLE_RESULTS)
    logs = []
    party.sessions._log = logs.append
    t = Tool("send", "--to", "127.0.0.1:%d" % party.socket.getsockname()[1], "--key", wrong,
             "--name", "cpp-psk", "--role", "results", "--count", "1", "--timeout", "1.5")
    opened = receive(party, 1, 1.8)
    code, _, _, _ = t.finish()
    c = party.sessions.counters
    check("a wrong shared key: the Python responder refuses the C++", code == 1 and not opened and
          c.handshakes_refused >= 1 and c.handshakes_answered == 0,
          f"{c.handshakes_refused} Inits refused: {logs[0] if logs else ''}")

    # Identities: a key it does not list, a listed key under another name, the
    # wrong port, a clock 1000 s ahead; and bytes altered on the way.
    t = Tool("respond", "--identity", cpp, "--accept", path("py-sensor.id.pub"), "--role",
             "sensor", "--count", "1", "--timeout", "10")
    results = {}
    results["stranger"] = tries(py_party(stranger, [cpp_pub], rs.ROLE_SENSOR), t.address)
    posing = rs.Identity("py-other", me.public_key, me.secret)
    results["posing"] = tries(py_party(posing, [cpp_pub], rs.ROLE_SENSOR), t.address)
    results["role"] = tries(py_party(me, [cpp_pub], rs.ROLE_RESULTS), t.address)
    ahead = py_party(me, [cpp_pub], rs.ROLE_SENSOR)
    ahead.wall_offset = 1000.0
    results["clock"] = tries(ahead, t.address)
    good = py_party(me, [cpp_pub], rs.ROLE_SENSOR)
    good.emitted = []
    good_session = tries(good, t.address, 0.3)
    code, opened, counters, err = t.finish()
    check("refused: an unlisted key, a listed key under another name, the wrong port, a far "
          "clock", not any(results.values()) and good_session and
          [n for n, _ in opened] == ["py-sensor"] and counters.get("handshakes_refused", 0) >= 4,
          f"{counters.get('handshakes_refused')} Inits refused, then the real one taken")
    # (One line per reason each 10 s: the posing key's is held back.)
    # (Its clock is 1000 s ahead less the time on the way: 999.99... s, said as 999.)
    for needle in ("key " + rs.short_key(stranger.public_key) + ' as "py-stranger" is not accepted',
                   "is for another port than the sensor port", "its clock is 999 s from ours"):
        check(f"the C++ responder says why: {needle}", needle in err, "")

    # An initiator refuses a responder whose key it does not list.
    t = Tool("respond", "--identity", cpp, "--accept", path("py-sensor.id.pub"), "--role",
             "sensor", "--timeout", "1.5")
    picky = py_party(me, [stranger_pub], rs.ROLE_SENSOR)
    session = tries(picky, t.address)
    code, _, counters, _ = t.finish()
    check("the Python initiator refuses an unlisted responder", not session and
          picky.sessions.counters.handshakes_refused >= 1 and
          counters.get("handshakes_answered", 0) >= 1,
          f"{picky.sessions.counters.handshakes_refused} Responses refused")

    # Altered, truncated and misdirected sealed datagrams.
    t = Tool("respond", "--identity", cpp, "--accept", path("py-sensor.id.pub"), "--role",
             "sensor", "--timeout", "1")
    good = py_party(me, [cpp_pub], rs.ROLE_SENSOR)
    good.emitted = []
    send_all(good, t.address, [b"payload"])
    data = [d for _, d in good.emitted if d[0] == rs.DATA][-1]
    flipped = bytearray(data)
    flipped[20] ^= 1
    good.socket.sendto(bytes(flipped), t.address)
    good.socket.sendto(data[:20], t.address)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as other:
        other.sendto(data, t.address)
    time.sleep(0.1)
    code, opened, counters, _ = t.finish()
    check("altered, cut or misdirected sealed datagrams are counted, never delivered",
          [p for _, p in opened] == [b"payload"] and counters.get("sealed_bad") == 1 and
          counters.get("malformed") == 1 and counters.get("sealed_unknown") == 1,
          f"bad {counters.get('sealed_bad')}, malformed {counters.get('malformed')}, unknown "
          f"{counters.get('sealed_unknown')}")

    # The Python responder refuses a clock far from its own.
    party = py_party(me, [cpp_pub], rs.ROLE_RESULTS)
    logs = []
    party.sessions._log = logs.append
    party.wall_offset = -1000.0
    t = Tool("send", "--to", "127.0.0.1:%d" % party.socket.getsockname()[1], "--identity", cpp,
             "--accept", path("py-sensor.id.pub"), "--role", "results", "--count", "1",
             "--timeout", "1.2")
    opened = receive(party, 1, 1.5)
    code, _, _, _ = t.finish()
    check("the Python responder refuses a far clock", code == 1 and not opened and
          any("its clock is 999 s from ours" in line for line in logs), logs[0] if logs else "")


def case_cookies():
    cpp = keygen("cpp-daemon")
    _, me, _ = idpair("py-sensor")
    cpp_pub = rs.load_public_file(cpp + ".pub")
    # The C++ responder checks 1 handshake a second: a second one right after
    # the first gets a cookie, must send it back (mac2), and is then taken
    # within a retry.
    t = Tool("respond", "--identity", cpp, "--accept", path("py-sensor.id.pub"), "--role",
             "sensor", "--handshake-rate", "1", "--count", "2", "--timeout", "6")
    a = py_party(me, [cpp_pub], rs.ROLE_SENSOR)
    send_all(a, t.address, [b"first"])
    b = py_party(me, [cpp_pub], rs.ROLE_SENSOR)
    b.emitted = []
    t0 = time.monotonic()
    send_all(b, t.address, [b"second"], wait=4.0)
    waited = time.monotonic() - t0
    code, opened, counters, _ = t.finish()
    inits = [d for _, d in b.emitted if d[0] == rs.INIT]
    check("the Python initiator answers a C++ cookie", code == 0 and
          [p for _, p in opened] == [b"first", b"second"] and counters.get("cookies_sent") == 1
          and counters.get("handshakes_limited") == 2 and len(inits) == 3 and
          inits[0][178:] == bytes(16) and inits[1][178:] != bytes(16),
          f"1 cookie, {len(inits)} Inits (the 2nd and 3rd with its MAC), the session after "
          f"{waited:.2f} s; C++ limited {counters.get('handshakes_limited')}")
    # The mirror: a Python responder under the same load, C++ initiators.
    party = py_party(me, [cpp_pub], rs.ROLE_SENSOR, handshake_rate_hz=1.0)
    port = party.socket.getsockname()[1]
    # Two at once: whichever comes second gets the cookie.
    tools = [Tool("send", "--to", f"127.0.0.1:{port}", "--identity", cpp, "--accept",
                  path("py-sensor.id.pub"), "--role", "sensor", "--hex", name.encode().hex(),
                  "--timeout", "5") for name in ("one", "two")]
    opened = receive(party, 2, 5.0)
    codes = [t.finish()[0] for t in tools]
    c = party.sessions.counters
    check("the C++ initiator answers a Python cookie", codes == [0, 0] and
          sorted(o.plaintext for o in opened) == [b"one", b"two"] and c.cookies_sent == 1 and
          c.handshakes_limited == 2 and c.handshakes_answered == 2,
          f"1 cookie, limited {c.handshakes_limited}, answered {c.handshakes_answered}")


def case_restart():
    cpp = keygen("cpp-daemon")
    _, me, _ = idpair("py-sensor")
    cpp_pub = rs.load_public_file(cpp + ".pub")
    port = free_port()
    common = ["--identity", cpp, "--accept", path("py-sensor.id.pub"), "--role", "sensor"]
    t1 = Tool("respond", "--listen", f"127.0.0.1:{port}", *common, "--count", "10",
              "--timeout", "10")
    party = py_party(me, [cpp_pub], rs.ROLE_SENSOR)
    send_all(party, t1.address, [b"before-%d" % i for i in range(1, 11)])
    code1, first, _, _ = t1.finish()
    t2 = Tool("respond", "--listen", f"127.0.0.1:{port}", *common, "--timeout", "2.5")
    after = [b"after-%d" % i for i in range(1, 51)]
    for p in after:
        party.send(t2.address, p)
        party.poll(0.02)
    code2, second, counters, _ = t2.finish()
    got = [p for _, p in second]
    lost = [p for p in after if p not in got]
    check("the Python initiator reaches a restarted C++ responder again", code1 == 0 and
          len(first) == 10 and len(got) >= 45 and got == after[len(after) - len(got):] and
          party.sessions.counters.handshakes_initiated >= 2,
          f"{len(got)} of {len(after)} after the restart ({len(lost)} sealed under the old "
          f"session before its Unknown came back); {counters.get('sealed_unknown')} unknown there")

    port = free_port()
    party = py_party(me, [cpp_pub], rs.ROLE_SENSOR, port)
    t = Tool("send", "--to", f"127.0.0.1:{port}", *common, "--count", "60", "--interval-ms", "25",
             "--timeout", "10")
    opened = receive(party, 10, 5.0)
    party.close()
    party = py_party(me, [cpp_pub], rs.ROLE_SENSOR, port)
    opened2 = receive(party, 60 - len(opened), 2.5)
    code, _, counters, _ = t.finish()
    c = party.sessions.counters
    check("the C++ initiator reaches a restarted Python responder again", code == 0 and
          len(opened) >= 10 and len(opened) + len(opened2) >= 55 and c.sealed_unknown >= 1 and
          c.handshakes_answered >= 1 and counters.get("handshakes_initiated", 0) >= 2,
          f"{len(opened2)} of {60 - len(opened)} after the restart; {c.sealed_unknown} sealed "
          "for no session "
          f"answered with an Unknown, {counters.get('handshakes_initiated', 0) - 1} new handshake "
          f"(exit {code}, {len(opened)} before)")


def case_rekey():
    cpp = keygen("cpp-daemon")
    _, me, _ = idpair("py-sensor")
    cpp_pub = rs.load_public_file(cpp + ".pub")
    common = ["--identity", cpp, "--accept", path("py-sensor.id.pub"), "--role", "sensor"]
    t = Tool("respond", *common, "--count", "60", "--timeout", "10")
    party = py_party(me, [cpp_pub], rs.ROLE_SENSOR, rekey_after_s=0.5, reject_after_s=1.5)
    sent = [b"r-%d" % i for i in range(60)]
    send_all(party, t.address, sent, interval=0.05)
    code, opened, counters, _ = t.finish()
    c = party.sessions.counters
    check("the Python initiator rotates its sessions, nothing lost", code == 0 and
          [p for _, p in opened] == sent and c.handshakes_completed >= 5 and
          counters.get("handshakes_answered") == c.handshakes_completed,
          f"60 of 60 over {c.handshakes_completed} sessions in 3 s (rekey after 0.5 s)")
    party = py_party(me, [cpp_pub], rs.ROLE_SENSOR)
    t = Tool("send", "--to", "127.0.0.1:%d" % party.socket.getsockname()[1], *common,
             "--count", "60", "--interval-ms", "50", "--rekey-after", "0.5", "--reject-after",
             "1.5", "--timeout", "10")
    opened = receive(party, 60, 8.0)
    code, _, counters, _ = t.finish()
    c = party.sessions.counters
    check("the Python responder follows the C++ rotation, nothing lost", code == 0 and
          len(opened) == 60 and c.handshakes_answered >= 5 and
          c.handshakes_completed == c.handshakes_answered,
          f"60 of 60 over {c.handshakes_answered} sessions")


def result_envelope(sender, sequence, instance=0x00000A0B0C0D0E0F, event=None):
    e = rc.wire.Envelope()
    e.sender = sender.encode()
    e.instance = instance
    e.sequence = sequence
    if event is not None:
        e.event_sample.event = event
    else:
        r = e.result
        r.event = 10 + sequence
        r.receptor = 40 + sequence
        r.activity = 0.5
        r.t_s = 100.0 + sequence
        r.h = 0.25
    return rc.encode(e)


def case_client():
    cpp = keygen("cpp-daemon")
    py = py_identity("py-sensor")
    k = key_file("psk.key")
    # The Sender, identity mode: fragments and events in one session.
    t = Tool("respond", "--identity", cpp, "--accept", py + ".pub", "--role", "sensor",
             "--count", "25", "--timeout", "10")
    s = rc.Sender(identity=py, accept=[cpp + ".pub"])
    for i in range(5):
        s.send_sample(t.text, [1.0 + 0.001 * j for j in range(1000)], t_s=10.0 + i)
        s.send_event(t.text, i)
    s.check_reached()
    stats = s.stats()[t.text]
    code, opened, counters, _ = t.finish()
    envelopes = [rc.decode(p) for _, p in opened]
    check("Sender(identity=, accept=): samples and events in a session", code == 0 and
          len(envelopes) == 25 and {n for n, _ in opened} == {"py-sensor"} and
          all(e.sender == b"py-sensor" and e.instance == s.instance for e in envelopes) and
          [e.sequence for e in envelopes] == list(range(1, 26)) and stats["session"] and
          stats["datagrams"] == 25 and max(len(p) for _, p in opened) <= rc.MAX_ENVELOPE,
          f"25 of 25 (5 samples of 4 fragments, 5 events), sender and bound name py-sensor, "
          f"sequences 1-25, the largest Envelope {max(len(p) for _, p in opened)} bytes")
    s.close()
    # The Sender, shared-key mode.
    t = Tool("respond", "--key", k, "--name", "cpp-psk", "--role", "sensor", "--count", "3",
             "--timeout", "10")
    with rc.Sender("py-feed", key=k) as s:
        for i in range(3):
            s.send_event(t.text, i)
        s.check_reached()
    code, opened, _, _ = t.finish()
    check("Sender(name, key=): the shared-key mode", code == 0 and len(opened) == 3 and
          {n for n, _ in opened} == {"py-feed"} and
          all(rc.decode(p).sender == b"py-feed" for _, p in opened), "3 of 3 under py-feed")
    # No session: an initiator nobody answers, and a port where nothing listens.
    stranger = py_identity("py-stranger")
    t = Tool("respond", "--identity", cpp, "--accept", stranger + ".pub", "--role", "sensor",
             "--timeout", "2")
    s = rc.Sender(identity=py, accept=[cpp + ".pub"], handshake_wait=0.5)
    s.send_event(t.text, 1)
    try:
        s.check_reached()
        check("NoSession where the handshake goes unanswered", False)
    except rc.NoSession as e:
        check("NoSession where the handshake goes unanswered", "no session with" in str(e), str(e))
    t.finish()
    nowhere = "127.0.0.1:%d" % free_port()
    s = rc.Sender("py-feed", key=k)
    t0 = time.monotonic()
    s.send_sample(nowhere, [1.0] * 400)
    s.send_event(nowhere, 1)
    try:
        s.check_reached()
        check("NothingListens in sessions too", False)
    except rc.NothingListens as e:
        check("NothingListens in sessions too", f"nothing listens on {nowhere}" in str(e) and
              time.monotonic() - t0 < 1.5, f"{str(e)} ({time.monotonic() - t0:.2f} s)")

    # The ResultReader, identity mode: the daemon starts the sessions.
    listener = py_identity("py-listener")
    reader = rc.ResultReader("127.0.0.1:%d" % free_port(), identity=listener,
                             accept=[cpp + ".pub"])
    hexes = [result_envelope("cpp-daemon", q).hex() for q in (1, 2, 3, 3, 4, 5)]
    hexes.append(result_envelope("intruder", 6).hex())      # not the bound name
    hexes.append(result_envelope("cpp-daemon", 7, event=1).hex())  # not a Result
    t = Tool("send", "--to", reader.address, "--identity", cpp, "--accept", listener + ".pub",
             "--role", "results", "--timeout", "5", "--linger", "0.3", *sum(
                 (["--hex", h] for h in hexes), []))
    taken = reader.receive_all(timeout=1.0)
    code, _, _, _ = t.finish()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as plain:
        plain.sendto(result_envelope("cpp-daemon", 8),
                     ("127.0.0.1", int(reader.address.rsplit(":", 1)[1])))
    taken += reader.receive_all(timeout=0.3)
    check("ResultReader(identity=, accept=): results in sessions", code == 0 and
          [m.sequence for m in taken] == [1, 2, 3, 4, 5] and
          {m.modality for m in taken} == {"cpp-daemon"} and reader.duplicates == 1 and
          reader.refused == 3 and reader.plain_refused == 1 and
          reader.session_counters()["handshakes_answered"] == 1,
          f"received {reader.received}, duplicates {reader.duplicates}, refused "
          f"{reader.refused} (another sender than the bound name, not a Result, a plain "
          f"datagram): {reader.last_error}")
    reader.close()
    # The ResultReader, shared-key mode.
    reader = rc.ResultReader("127.0.0.1:%d" % free_port(), key=k)
    t = Tool("send", "--to", reader.address, "--key", k, "--name", "cpp-psk", "--role",
             "results", "--timeout", "5", "--linger", "0.2", *sum(
                 (["--hex", result_envelope("cpp-psk", q).hex()] for q in (1, 2, 3)), []))
    taken = reader.receive_all(timeout=1.0)
    code, _, _, _ = t.finish()
    check("ResultReader(key=): the shared-key mode", code == 0 and
          [m.sequence for m in taken] == [1, 2, 3] and reader.refused == 0,
          f"received {reader.received}")
    reader.close()


CASES = {name[5:]: f for name, f in globals().items() if name.startswith("case_")}
if CASE not in CASES:
    sys.exit(f"no case {CASE}: {sorted(CASES)}")
CASES[CASE]()
sys.exit(1 if failed else 0)
