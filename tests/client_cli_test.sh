#!/usr/bin/env bash
# mmst-client and mmst-load against a real mmst-server on loopback: health is NOT_SERVING during
# warm-up and SERVING after; requests built from a dataset sample, a nuScenes key and a SUMO
# vehicle; PNG output; a saved request replays to the same answer; the load tester's request mix
# from a dataset. Usage: client_cli_test.sh BIN_DIR MODEL TEST_DATA_DIR
source "$(dirname "$0")/test_lib.sh"
bin=$(cd "$1" && pwd)
model=$(realpath "$2")
data=$(realpath "$3")
cd "$work"

# Not running: a clear failure, not a hang.
none="127.0.0.1:$(port)"
if "$bin/mmst-client" health --target "$none" --deadline-ms 500 >out 2>err; then fail "health of no server"; fi
for call in info models; do
  rc=0
  timeout 30 "$bin/mmst-client" "$call" --target "$none" --deadline-ms 500 --attempts 1 >out 2>err || rc=$?
  [[ $rc == 1 ]] || fail "$call of no server: exit $rc (1 expected; 124: it hung)"
  grep -q "UNAVAILABLE" err || fail "$call of no server: $(cat err)"
done

# A long warm-up (the pool's passes at real shapes) so the NOT_SERVING window can be seen.
p=$(port)
"$bin/mmst-server" --model "$model" --host 127.0.0.1 --port "$p" --metrics-port 0 --workers 1 --warmup-passes 150 \
  >server.log 2>&1 &
server=$!
t="127.0.0.1:$p"
seen_not_serving=0
for _ in $(seq 1 600); do
  # The server logs "serving" just after it sets health SERVING: a log line read before the call
  # means the call must see SERVING (read after it, the line may have come in between).
  logged=0
  grep -q "serving" server.log && logged=1
  status=$("$bin/mmst-client" health --target "$t" --deadline-ms 500 2>/dev/null || true)
  if [[ "$status" == NOT_SERVING ]]; then
    seen_not_serving=1
    ((logged)) && fail "the server said serving before health said NOT_SERVING"
  fi
  [[ "$status" == SERVING ]] && break
  sleep 0.05
done
[[ "$status" == SERVING ]] || { cat server.log; fail "never SERVING"; }
[[ $seen_not_serving == 1 ]] || fail "health was never NOT_SERVING during warm-up"
# ... and logs it once the pool is warm (a moment after health turned SERVING).
for _ in $(seq 1 100); do grep -q "serving" server.log && break; sleep 0.05; done
grep -q "serving" server.log || fail "health SERVING but the server never said it was serving"

# A dataset (the nuScenes fixture through the real tool) and a request from one of its samples.
"$bin/mmst" data nuscenes --dataroot "$data/nuscenes_tiny" --version v1.0-tiny --split all --out ds >/dev/null 2>&1 \
  || fail "mmst data"
n=$(wc -l <ds/samples.jsonl)
"$bin/mmst-client" predict --target "$t" --dataset ds --index 0 --k 6 --seed 5 --png ds.png --save-request req.json \
  >ds.json || fail "predict --dataset"
[[ -s ds.png && -s req.json ]] || fail "no PNG or saved request"
[[ $(grep -c '"trajectories"' ds.json) -eq 1 && $(grep -c '"probability"' ds.json) -eq 6 ]] || fail "not 6 trajectories"
grep -q '"raster"' req.json || fail "dataset requests carry raster patches"
# The saved request with the same seed gives the same answer.
"$bin/mmst-client" predict --target "$t" --request req.json --seed 5 >replay.json || fail "replay"
cmp -s ds.json replay.json || fail "saved request replayed to a different answer"
if "$bin/mmst-client" predict --target "$t" --dataset ds --index 99 2>err; then fail "index past the end"; fi
grep -q "past the $n samples" err || fail "index message: $(cat err)"

# nuScenes key: vector patch from the map expansion.
key=$(/usr/bin/python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["key"])' ds/samples.jsonl)
"$bin/mmst-client" predict --target "$t" --nuscenes "$data/nuscenes_tiny" --version v1.0-tiny --key "$key" --k 3 \
  --png nu.png --save-request nureq.json >nu.json || fail "predict --nuscenes"
grep -q '"vector"' nureq.json && [[ -s nu.png ]] || fail "nuScenes request"
if "$bin/mmst-client" predict --target "$t" --nuscenes "$data/nuscenes_tiny" --version v1.0-tiny --key nope_nope \
     2>err >/dev/null; then fail "unknown key accepted"; fi

# SUMO vehicle at a time: vector patch from the .net.xml.
if command -v netgenerate >/dev/null && command -v sumo >/dev/null; then
  netgenerate --grid --grid.number 3 --grid.length 100 --seed 2 -o g.net.xml >/dev/null 2>&1
  cat >r.xml <<'ROUTES'
<routes><vehicle id="car" depart="0"><route edges="A0A1 A1A2"/></vehicle></routes>
ROUTES
  sumo -n g.net.xml -r r.xml --step-length 0.5 --end 40 --fcd-output f.xml --no-step-log --no-warnings >/dev/null 2>&1
  "$bin/mmst-client" predict --target "$t" --sumo-net g.net.xml --sumo-fcd f.xml --vehicle car --time 5 --k 4 \
    --png sumo.png >sumo.json || fail "predict --sumo-fcd"
  [[ $(grep -c '"probability"' sumo.json) -eq 4 && -s sumo.png ]] || fail "SUMO prediction"
  if "$bin/mmst-client" predict --target "$t" --sumo-net g.net.xml --sumo-fcd f.xml --vehicle car --time 0.5 \
       2>err >/dev/null; then fail "a time without a full history accepted"; fi
  grep -q "has no 5 points" err || fail "SUMO history message: $(cat err)"
fi

# The load tester with a request mix from the dataset.
"$bin/mmst-load" --target "$t" --dataset ds --mix 8 --concurrency 2 --duration 1 --k 4 --json load.json >/dev/null \
  || fail "mmst-load --dataset"
/usr/bin/python3 - load.json "$n" <<'PY' || fail "load report: $(cat load.json)"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["ok"] > 0 and r["ok"] == r["requests"] and r["errors"] == {}, r
assert r["mix"] == min(8, int(sys.argv[2])), r
assert abs(r["trajectories_per_s"] - 4 * r["rps"]) < 1e-6 * r["rps"] + 1e-9, r
assert 0 < r["latency_ms"]["p50"] <= r["latency_ms"]["p99"] <= r["latency_ms"]["max"], r
PY
echo "client CLI: ok"
