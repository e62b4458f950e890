#!/usr/bin/env bash
# mmst-sim closed loop: a small generated network, a few simulated minutes, against a real
# mmst-server on loopback. Every vehicle-step with a full history gets a prediction, the scores are
# finite, the summary's counts add up; without a server the run fails clearly.
# Usage: sim_closed_loop_test.sh BIN_DIR MODEL
source "$(dirname "$0")/test_lib.sh"
bin=$(cd "$1" && pwd)
model=$(realpath "$2")
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
cd "$work"

netgenerate --grid --grid.number 3 --grid.length 120 --default.lanenumber 2 --tls.guess --sidewalks.guess --seed 4 \
  -o g.net.xml >/dev/null 2>&1 || fail "netgenerate"
/usr/bin/python3 "$SUMO_HOME/tools/randomTrips.py" -n g.net.xml -o t.xml -e 150 -p 4 --seed 4 --fringe-factor 5 \
  --vehicle-class passenger >/dev/null 2>&1 || fail "randomTrips"

# No server: a clear message and a non-zero exit, before SUMO starts.
if "$bin/mmst-sim" --net g.net.xml --routes t.xml --target "127.0.0.1:$(port)" --seconds 10 --deadline-ms 500 \
     >out 2>err; then fail "ran without a server"; fi
grep -q "cannot reach the prediction service" err || fail "no-server message: $(cat err)"

p=$(port)
"$bin/mmst-server" --model "$model" --host 127.0.0.1 --port "$p" --metrics-port 0 --workers 2 >server.log 2>&1 &
server=$!
for _ in $(seq 1 300); do grep -q "serving" server.log && break; sleep 0.1; done
grep -q "serving" server.log || { cat server.log; fail "server did not start"; }

"$bin/mmst-sim" --net g.net.xml --routes t.xml --target "127.0.0.1:$p" --seconds 180 --k 6 --deadline-ms 5000 \
  --json sim.json --png-every 150 --png-dir png >/dev/null 2>sim.err || { cat sim.err; fail "mmst-sim"; }
ls png/*.png >/dev/null 2>&1 || fail "no step pictures"
/usr/bin/python3 - sim.json <<'PY' || fail "summary: $(cat sim.json)"
import json, math, sys
s = json.load(open(sys.argv[1]))
assert s["steps"] == 360 and s["simulated_seconds"] == 180, s["steps"]
assert s["vehicles_seen"] > 5, s["vehicles_seen"]
# Every vehicle-step with a full history got a prediction (no failures on loopback).
assert s["agents_failed"] == 0 and s["calls"]["failed"] == {} and s["calls"]["ok"] == s["calls"]["total"] > 0, s
assert s["agent_steps_with_full_history"] == s["agents_predicted"] > 0
# Each prediction was scored, could not be (vehicle left / jumped), or is waiting at the end.
assert s["agents_predicted"] == s["scored"] + sum(s["unscored"].values()) + s["pending_at_end"], s
assert s["scored"] > 100, s["scored"]
for name in ("mmst", "constant_velocity"):
    assert s[name]["samples"] == s["scored"]
for k in ("1", "5", "6"):
    for m in ("minADE", "minFDE", "missRate"):
        v = s["mmst"][m][k]
        assert v is not None and math.isfinite(v) and v >= 0, (m, k, v)
assert s["mmst"]["minADE"]["6"] <= s["mmst"]["minADE"]["1"]
assert math.isfinite(s["constant_velocity"]["minADE"]["1"]) and s["constant_velocity"]["minADE"]["6"] is None
assert 0 < s["call_latency_ms"]["p50"] <= s["call_latency_ms"]["max"]
PY
echo "sim closed loop: ok"
