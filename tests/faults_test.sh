#!/usr/bin/env bash
# Fault injection against the real binaries:
#   - a worker whose model throws answers that request INTERNAL and keeps serving;
#   - SIGTERM under load loses no accepted request (every answer is OK, or UNAVAILABLE for calls
#     that arrived after the listener closed) and the server exits 0;
#   - a missing, truncated, corrupt or wrong-kind checkpoint stops the server at start with a message
#     naming the file and a non-zero exit;
#   - a training run killed with SIGKILL mid-epoch resumes from its last complete checkpoint; no file
#     under a final name is ever half-written, and the killed writer's temporaries are cleaned up;
#   - --device cuda on a LibTorch without CUDA stops the trainer, eval and the server, naming it.
# Usage: faults_test.sh BIN_DIR MODEL
source "$(dirname "$0")/test_lib.sh"
bin=$(cd "$1" && pwd)
model=$(realpath "$2")
cleanup() {  # a server left by a failed check is killed outright (the faults here include hung ones)
  if [[ -n "$server" ]]; then kill -9 "$server" 2>/dev/null || true; fi
  rm -rf "$work"
}
start() {  # start EXTRA_FLAGS...
  p=$(port); m=$(port)
  "$bin/mmst-server" --model "$model" --host 127.0.0.1 --port "$p" --metrics-port "$m" "$@" >server.log 2>&1 &
  server=$!
  for _ in $(seq 1 300); do grep -q "serving" server.log && return; sleep 0.1; done
  cat server.log; fail "server did not start"
}
req=$(cd "$(dirname "$0")/.." && pwd)/client/examples/request.json
cd "$work"

# 1. Every 2nd batch throws inside the model: those calls get INTERNAL, the others OK, and it goes on.
start --workers 1 --max-batch 1 --inject-model-fault-every 2
ok=0; internal=0
for i in 1 2 3 4 5 6; do
  if "$bin/mmst-client" predict --target "127.0.0.1:$p" --request "$req" --k 3 --attempts 1 >out 2>err; then
    ok=$((ok + 1))
  else
    grep -q "^mmst-client: INTERNAL model failure: injected fault" err || fail "fault answer: $(cat err)"
    internal=$((internal + 1))
  fi
done
[[ $ok -eq 3 && $internal -eq 3 ]] || fail "expected 3 OK and 3 INTERNAL, got $ok and $internal"
[[ $("$bin/mmst-client" health --target "127.0.0.1:$p") == SERVING ]] || fail "not serving after faults"
curl -sf "http://127.0.0.1:$m/metrics" >metrics.txt || fail "scrape /metrics"
grep -q 'mmst_requests_total{code="INTERNAL",method="PredictTrajectories",model="MMST",version="[^"]*"} 3$' metrics.txt \
  || fail "INTERNAL not counted: $(grep 'mmst_requests_total{.*PredictTrajectories' metrics.txt | grep -v ' 0$')"
kill -TERM "$server"; wait "$server" || fail "exit code after faults"; server=""

# 1b. A model whose output holds NaN: INTERNAL saying so and counted, never an answer with NaN.
start --workers 1 --max-batch 1 --inject-model-fault-every 2 --inject-model-fault nonfinite
ok=0; internal=0
for i in 1 2 3 4; do
  if "$bin/mmst-client" predict --target "127.0.0.1:$p" --request "$req" --k 3 --attempts 1 >out 2>err; then
    grep -qi "nan" out && fail "an answer held NaN"
    ok=$((ok + 1))
  else
    grep -q "^mmst-client: INTERNAL the model produced a non-finite trajectory for agent 'car-42'" err \
      || fail "non-finite answer: $(cat err)"
    internal=$((internal + 1))
  fi
done
[[ $ok -eq 2 && $internal -eq 2 ]] || fail "expected 2 OK and 2 INTERNAL, got $ok and $internal"
curl -sf "http://127.0.0.1:$m/metrics" >metrics.txt || fail "scrape /metrics"
grep -q '^mmst_nonfinite_answers_total 2$' metrics.txt || fail "non-finite answers not counted: $(grep nonfinite metrics.txt)"
kill -TERM "$server"; wait "$server" || fail "exit code after non-finite faults"; server=""

# 2. SIGTERM under load: no accepted request lost.
start --workers 2 --grace-period-s 10
"$bin/mmst-load" --target "127.0.0.1:$p" --concurrency 8 --duration 6 --k 50 --deadline-ms 8000 --json load.json \
  >/dev/null 2>&1 &
load=$!
sleep 2
kill -TERM "$server"
wait "$server" && rc=0 || rc=$?
server=""
wait "$load" || true
[[ $rc -eq 0 ]] || fail "server exit code $rc after SIGTERM under load"
# Every request a handler accepted was answered, and answered OK: the server's own count (logged
# when it stops) equals the callers' OK count and holds no other code. The callers may also see
# UNAVAILABLE (after the listener closed) and CANCELLED: gRPC core cancels calls that had arrived but
# never reached a handler when shutdown began (grpc/grpc#41785); those were never accepted.
/usr/bin/python3 - load.json server.log <<'PY' || fail "load during SIGTERM: $(cat load.json) $(tail -2 server.log)"
import json, re, sys
r = json.load(open(sys.argv[1]))
answered = re.search(r"stopped; requests answered: (.*)", open(sys.argv[2]).read()).group(1).split()
answered = dict(zip(answered[::2], map(int, answered[1::2])))
assert r["ok"] > 0, r
assert set(r["errors"]) <= {"UNAVAILABLE", "CANCELLED"}, r["errors"]
assert answered == {"OK": r["ok"]}, (answered, r["ok"])
PY

# 3. Checkpoints that cannot be served stop the server at start, naming the file.
refuse() {  # refuse FILE EXPECTED_TEXT
  if "$bin/mmst-server" --model "$1" --host 127.0.0.1 --port "$(port)" --metrics-port 0 >bad.log 2>&1; then
    fail "server started with $1"
  fi
  grep -q "cannot load the model" bad.log && grep -q "$2" bad.log || fail "message for $1: $(cat bad.log)"
}
refuse "$work/none.mmst" "does not exist"
head -c 100000 "$model" >truncated.mmst
refuse "$work/truncated.mmst" "truncated.mmst"
head -c 4096 /dev/urandom >garbage.mmst
refuse "$work/garbage.mmst" "garbage.mmst"

# A tiny SUMO dataset for the training faults (and a checkpoint of the wrong kind).
netgenerate --grid --grid.number 3 --grid.length 100 --seed 2 -o g.net.xml >/dev/null 2>&1
/usr/bin/python3 /usr/share/sumo/tools/randomTrips.py -n g.net.xml -o t.xml -e 60 -p 2 --seed 2 >/dev/null 2>&1
SUMO_HOME=/usr/share/sumo sumo -n g.net.xml -r t.xml --step-length 0.5 --end 120 --seed 2 --fcd-output f.xml \
  --ignore-route-errors --no-step-log --no-warnings >/dev/null 2>&1
"$bin/mmst" data sumo --net g.net.xml --fcd f.xml --out ds --stride-steps 1 >/dev/null 2>&1 || fail "dataset"
"$bin/mmst" train --kind mtp --backbone-width 4 --hidden 8 --modes 2 --data ds --out mtp.mmst --epochs 1 --max-steps 1 \
  --batch 4 --optimizer adam >/dev/null 2>&1 || fail "tiny MTP"
refuse "$work/mtp.mmst" "mmst-baseline-v1 file, not an mmst-checkpoint-v1"

# 4. SIGKILL mid-epoch, then resume.
"$bin/mmst" train --data ds --preset cpu --out m.mmst --epochs 3 --max-steps 12 --batch 8 --n 4 --threads 1 \
  --loader-threads 1 --seed 3 >train1.log 2>&1 &
trainer=$!
for _ in $(seq 1 1200); do [[ -s m.mmst.log.jsonl ]] && break; sleep 0.1; done
[[ -s m.mmst.log.jsonl ]] || { kill -9 $trainer; cat train1.log; fail "no first epoch"; }
sleep 0.3  # into the second epoch (an epoch here takes over a second; two more must not finish)
kill -9 $trainer 2>/dev/null || fail "the run finished before it could be killed (make it longer)"
wait $trainer 2>/dev/null || true
epochs_before=$(wc -l <m.mmst.log.jsonl)
[[ $epochs_before -ge 1 && $epochs_before -lt 3 ]] || fail "killed run logged $epochs_before epochs"
for f in m.mmst m.mmst.state; do "$bin/mmst" info --model "$f" >/dev/null || fail "$f is not a whole checkpoint"; done
# A writer killed mid-write leaves at most a temporary, never a half file under a final name.
echo garbage >m.mmst.state.tmp.12345
"$bin/mmst" train --data ds --preset cpu --out m.mmst --epochs 3 --max-steps 12 --batch 8 --n 4 --threads 1 \
  --loader-threads 1 --seed 3 --resume >train2.log 2>&1 || { cat train2.log; fail "resume"; }
# The planted one, and any the kill itself left (it may land while the run writes a checkpoint).
grep -Eq "removed [1-9][0-9]* temporary file" train2.log || fail "stale temporary not removed: $(cat train2.log)"
[[ ! -e m.mmst.state.tmp.12345 ]] || fail "stale temporary still there"
[[ $(wc -l <m.mmst.log.jsonl) -eq 3 ]] || fail "resumed run should have 3 epochs: $(cat m.mmst.log.jsonl)"
/usr/bin/python3 - m.mmst.log.jsonl <<'PY' || fail "epoch numbering after resume"
import json, sys
epochs = [json.loads(l)["epoch"] for l in open(sys.argv[1])]
assert epochs == [1, 2, 3], epochs
PY

# 5. An accelerator this LibTorch lacks is refused by the trainer, eval and the server, naming it.
cuda_refused() {  # cuda_refused LOG COMMAND...
  local log=$1; shift
  if "$@" >"$log" 2>&1; then fail "$* ran with --device cuda"; fi
  grep -q "device 'cuda:0'" "$log" && grep -q "has no CUDA" "$log" || fail "message for $*: $(cat "$log")"
}
cuda_refused cuda-train.log "$bin/mmst" train --data ds --preset cpu --out cuda.mmst --epochs 1 --device cuda:0
[[ ! -e cuda.mmst ]] || fail "a refused run wrote cuda.mmst"
cuda_refused cuda-eval.log "$bin/mmst" eval --model "$model" --data ds --k 1 --device cuda:0
cuda_refused cuda-server.log "$bin/mmst-server" --model "$model" --host 127.0.0.1 --port "$(port)" --metrics-port 0 \
  --device cuda:0
echo "faults: ok"
