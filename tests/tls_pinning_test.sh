#!/usr/bin/env bash
# mmst-server with TLS and mutual TLS (certificates made here with openssl), and its workers pinned
# to distinct CPUs of the allowed set (read back from /proc). Usage: tls_pinning_test.sh BIN_DIR MODEL
source "$(dirname "$0")/test_lib.sh"
bin=$(cd "$1" && pwd)
model=$(realpath "$2")

cd "$work"
openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 2 -subj "/CN=mmst-test-ca" 2>/dev/null
for who in server client; do
  openssl req -newkey rsa:2048 -nodes -keyout $who.key -out $who.csr -subj "/CN=localhost" 2>/dev/null
  printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\n' >$who.ext
  openssl x509 -req -in $who.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out $who.pem -days 2 -extfile $who.ext 2>/dev/null
done

start() {  # start EXTRA_FLAGS...
  p=$(port)
  "$bin/mmst-server" --model "$model" --host 127.0.0.1 --port "$p" --metrics-port 0 "$@" >server.log 2>&1 &
  server=$!
  for _ in $(seq 1 300); do grep -q "serving" server.log && return; sleep 0.1; done
  cat server.log; fail "server did not start"
}
stop() { kill -TERM "$server"; wait "$server" || fail "server exit code $?"; server=""; }

# TLS: a client that trusts the CA connects; a plaintext client and one without the CA do not.
start --tls-cert server.pem --tls-key server.key --workers 2
"$bin/mmst-client" info --target "127.0.0.1:$p" --tls-ca ca.pem --tls-server-name localhost --attempts 1 >/dev/null \
  || fail "TLS client with the CA was refused"
if "$bin/mmst-client" info --target "127.0.0.1:$p" --attempts 1 --deadline-ms 1500 >/dev/null 2>&1; then
  fail "a plaintext client reached a TLS server"
fi
openssl req -x509 -newkey rsa:2048 -nodes -keyout other.key -out other.pem -days 2 -subj "/CN=other" 2>/dev/null
if "$bin/mmst-client" info --target "127.0.0.1:$p" --tls-ca other.pem --tls-server-name localhost --attempts 1 \
     --deadline-ms 1500 >/dev/null 2>&1; then
  fail "a client trusting another CA accepted the server"
fi

# Pinning: each worker thread (named mmst-worker-N; threads it starts inherit name and CPU) is bound
# to one CPU, and different workers to different CPUs when the process may use enough of them.
/usr/bin/python3 - "$server" <<'PY' || fail "worker pinning"
import glob, os, sys
pid = sys.argv[1]
cpus = {}
for task in glob.glob(f"/proc/{pid}/task/*"):
    name = open(f"{task}/comm").read().strip()
    if name.startswith("mmst-worker-"):
        allowed = [l.split()[1] for l in open(f"{task}/status") if l.startswith("Cpus_allowed_list")][0]
        cpus.setdefault(name, set()).add(allowed)
assert len(cpus) == 2, f"expected 2 workers, saw {cpus}"
for name, sets in cpus.items():
    assert len(sets) == 1 and next(iter(sets)).isdigit(), f"{name} is not pinned to one CPU: {sets}"
if len(os.sched_getaffinity(0)) >= 2:
    assert len({next(iter(s)) for s in cpus.values()}) == 2, f"workers share a CPU: {cpus}"
print("pinned:", {n: next(iter(s)) for n, s in sorted(cpus.items())})
PY
stop

# Mutual TLS: the server requires a client certificate signed by the CA.
start --tls-cert server.pem --tls-key server.key --tls-client-ca ca.pem --workers 1
if "$bin/mmst-client" info --target "127.0.0.1:$p" --tls-ca ca.pem --tls-server-name localhost --attempts 1 \
     --deadline-ms 1500 >/dev/null 2>&1; then
  fail "mTLS server accepted a client without a certificate"
fi
"$bin/mmst-client" info --target "127.0.0.1:$p" --tls-ca ca.pem --tls-cert client.pem --tls-key client.key \
  --tls-server-name localhost --attempts 1 >/dev/null || fail "mTLS client with a certificate was refused"
stop

# A metrics port already taken stops the server at start with a clear message.
busy=$(port)
/usr/bin/python3 -c "import socket,time; s=socket.socket(); s.bind(('127.0.0.1', $busy)); s.listen(); time.sleep(30)" &
holder=$!
sleep 0.5
if "$bin/mmst-server" --model "$model" --host 127.0.0.1 --port "$(port)" --metrics-port "$busy" >taken.log 2>&1; then
  kill $holder; fail "server started on a taken metrics port"
fi
kill $holder
grep -q "cannot serve metrics on 127.0.0.1:$busy" taken.log || fail "taken-port message: $(cat taken.log)"
echo "tls_pinning_test: all checks passed"
