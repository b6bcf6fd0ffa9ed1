#!/usr/bin/env bash
# How much a noisy neighbour slows each code: sweep and Yade on core 0, each
# alone and then beside a memory-streaming hog (hog.c) on core 1, one code at
# a time, same case as run.sh (Lees–Edwards cell, phi = 0.5, equal dt).
#
#   bash bench/yade/contention.sh [OUT_DIR]
#
# Knobs: N [1000], STEPS [2000], ROUNDS [3], HOG_MB [512].
# Output: OUT_DIR/contention.json with, per code and condition, the
# preparation time (deterministic work) and every round's throughput, and
# the slowdown factors (alone / with hog) of each code. A code whose
# slowdown is larger is the one a loaded host penalises more.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${1:-$root/target/bench-contention}"
mkdir -p "$out"
N="${N:-1000}"
STEPS="${STEPS:-2000}"
ROUNDS="${ROUNDS:-3}"
HOG_MB="${HOG_MB:-512}"
export OMP_NUM_THREADS=1
command -v yade >/dev/null 2>&1 || { echo "contention.sh: yade is not installed (bench/yade/run.sh installs it)" >&2; exit 1; }
(cd "$root" && cargo build --release)
bin="$out/sweep"
cp "$root/target/release/sweep" "$bin"
cc -O2 -o "$out/hog" "$here/hog.c"

hog_pid=""
stop_hog() { if [ -n "$hog_pid" ]; then kill "$hog_pid" 2>/dev/null || true; wait "$hog_pid" 2>/dev/null || true; hog_pid=""; fi; }
trap stop_hog EXIT
for cond in alone hog; do
	if [ "$cond" = hog ]; then
		taskset -c 1 "$out/hog" "$HOG_MB" 2> "$out/hog.log" &
		hog_pid=$!
		sleep 3
	fi
	echo "== sweep N=$N, $cond" >&2
	taskset -c 0 "$bin" bench --n "$N" --steps "$STEPS" --rounds "$ROUNDS" --boundary lees_edwards --json > "$out/sweep_$cond.json"
	dt="$(python3 -c "import json,sys; print(repr(json.load(open(sys.argv[1]))[0]['dt']))" "$out/sweep_$cond.json")"
	echo "== yade N=$N, $cond" >&2
	taskset -c 0 yade -j1 -n -x "$here/shear.py" --n "$N" --dt "$dt" --warm-steps 500 --timed-steps "$STEPS" \
		--rounds "$ROUNDS" --out "$out/yade_$cond.json" > "$out/yade_$cond.log" 2>&1 || true
	stop_hog
done

python3 - "$out" "$N" <<'PY'
import json, os, sys
out = sys.argv[1]
rd = lambda f: json.load(open(os.path.join(out, f)))
res = {}
for cond in ("alone", "hog"):
    s, y = rd(f"sweep_{cond}.json")[0], rd(f"yade_{cond}.json")
    res[cond] = {
        "sweep": {"prepare_wall_s": s.get("prepare_wall_s"), "rounds_particle_steps_per_s": [1e9 / x for x in s["rounds_ns"]]},
        "yade": {"prepare_wall_s": y["prepare_wall_s"], "rounds_particle_steps_per_cpu_s": y["rounds_particle_steps_per_cpu_s"]},
    }
a, h = res["alone"], res["hog"]
res["slowdown_alone_over_hog"] = {
    "sweep_best_round": max(a["sweep"]["rounds_particle_steps_per_s"]) / max(h["sweep"]["rounds_particle_steps_per_s"]),
    "yade_best_round": max(a["yade"]["rounds_particle_steps_per_cpu_s"]) / max(h["yade"]["rounds_particle_steps_per_cpu_s"]),
    "sweep_preparation": (h["sweep"]["prepare_wall_s"] or float("nan")) / (a["sweep"]["prepare_wall_s"] or float("nan")),
    "yade_preparation": h["yade"]["prepare_wall_s"] / a["yade"]["prepare_wall_s"],
}
res["n"] = int(sys.argv[2])
json.dump(res, open(os.path.join(out, "contention.json"), "w"), indent=2)
print(json.dumps(res["slowdown_alone_over_hog"], indent=2))
PY
