#!/usr/bin/env bash
# Runs the sweep-vs-Yade benchmark of docs/benchmarks.md in one go, single
# threaded on core 0, at equal time step, and writes all figures to one JSON.
#
#   bash bench/yade/run.sh [OUT_DIR]
#
# Environment knobs (defaults in brackets):
#   SIZES ["1000"]          N of the throughput runs (e.g. "1000 5000")
#   STEPS [2000]            timed steps per run (both codes)
#   YADE_TRANSIENT [1.0]    strain sheared in Yade before averaging (N = first size)
#   YADE_AVERAGE [2.0]      strain averaged in Yade (0: throughput only)
#   OURS_MAX_STRAIN [15]    strain budget of sweep's steady-state run
#   SKIP_STEADY [0]         1: throughput only
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${1:-$root/target/bench-yade}"
mkdir -p "$out"
SIZES="${SIZES:-1000}"
STEPS="${STEPS:-2000}"
YADE_TRANSIENT="${YADE_TRANSIENT:-1.0}"
YADE_AVERAGE="${YADE_AVERAGE:-2.0}"
OURS_MAX_STRAIN="${OURS_MAX_STRAIN:-15}"
# Boundary of our steady-state run: lees_edwards (periodic, the same cell as
# Yade's, exact phi) or plates (rough walls, bulk phi differs from nominal).
OURS_BOUNDARY="${OURS_BOUNDARY:-lees_edwards}"
SKIP_STEADY="${SKIP_STEADY:-0}"
export OMP_NUM_THREADS=1

if ! command -v yade >/dev/null 2>&1; then
	apt-get update
	DEBIAN_FRONTEND=noninteractive apt-get install -y yade
fi
pin0=()
pin1=()
if command -v taskset >/dev/null 2>&1; then
	pin0=(taskset -c 0)
	pin1=(taskset -c 1)
fi
load() { cut -d' ' -f1-3 /proc/loadavg; }
# Yade's log is capped: a failing law can print warnings without end.
yade_run() { "${pin0[@]}" yade -j1 -n -x "$here/shear.py" "$@" 2>&1 | head -c 5000000 || true; }

# Our binary, built once and copied so that a concurrent rebuild cannot change it.
(cd "$root" && for i in 1 2 3 4 5; do cargo build --release && break; echo "build failed, retrying in 30 s" >&2; sleep 30; done)
bin="$out/sweep"
cp "$root/target/release/sweep" "$bin"
rev="$(cd "$root" && git rev-parse --short HEAD 2>/dev/null || echo unknown)$(cd "$root" && git diff --quiet -- sim-core src 2>/dev/null || echo -dirty)"

first=""
for n in $SIZES; do
	first="${first:-$n}"
	echo "== sweep bench N=$n, 1 thread" >&2
	l0="$(load)"
	"${pin0[@]}" "$bin" bench --n "$n" --steps "$STEPS" --threads 1 --json > "$out/ours_${n}_t1.json"
	echo "{\"before\": \"$l0\", \"after\": \"$(load)\"}" > "$out/ours_${n}_t1.load.json"
	dt="$(python3 -c "import json,sys; r=json.load(open(sys.argv[1]))[0]; assert r['ns_per_particle_step'] > 1.0, 'sweep bench did not run (preparation failed?)'; print(repr(r['dt']))" "$out/ours_${n}_t1.json")"
	echo "== sweep bench N=$n, 2 threads" >&2
	l0="$(load)"
	"$bin" bench --n "$n" --steps "$STEPS" --threads 2 --json > "$out/ours_${n}_t2.json"
	echo "{\"before\": \"$l0\", \"after\": \"$(load)\"}" > "$out/ours_${n}_t2.load.json"

	avg=0
	if [ "$n" = "$first" ] && [ "$SKIP_STEADY" != 1 ]; then avg="$YADE_AVERAGE"; fi
	echo "== yade N=$n at dt=$dt (average $avg strain)" >&2
	rm -f "$out/yade_${n}.json"
	l0="$(load)"
	yade_run --n "$n" --dt "$dt" --warm-steps 500 --timed-steps "$STEPS" --transient "$YADE_TRANSIENT" --average "$avg" \
		--out "$out/yade_${n}.json" > "$out/yade_${n}.log" &
	ypid=$!
	# The timed window ends when the JSON first appears; then sweep's steady run may use core 1.
	while [ ! -s "$out/yade_${n}.json" ] && kill -0 "$ypid" 2>/dev/null; do sleep 2; done
	echo "{\"before\": \"$l0\", \"after_timed_window\": \"$(load)\"}" > "$out/yade_${n}.load.json"
	if [ "$avg" != 0 ]; then
		cat > "$out/ours_steady.toml" <<EOF
n = $n
phi = 0.5
max_strain = $OURS_MAX_STRAIN
boundary = "$OURS_BOUNDARY"
EOF
		echo "== sweep run N=$n (steady state, core 1)" >&2
		"${pin1[@]}" "$bin" run "$out/ours_steady.toml" -q --out "$out/ours_steady.result.json" || true
	fi
	wait "$ypid" || true
done

python3 - "$out" "$rev" "$SIZES" <<'EOF'
import json, os, sys
out, rev, sizes = sys.argv[1], sys.argv[2], sys.argv[3].split()
def rd(p):
    p = os.path.join(out, p)
    return json.load(open(p)) if os.path.exists(p) else None
res = {"sweep_revision": rev, "sizes": {}}
for n in sizes:
    o1, o2, y = rd(f"ours_{n}_t1.json"), rd(f"ours_{n}_t2.json"), rd(f"yade_{n}.json")
    row = {"ours_1thread": o1 and o1[0], "ours_2threads": o2 and o2[0], "yade": y,
           "load": {"ours_1thread": rd(f"ours_{n}_t1.load.json"), "ours_2threads": rd(f"ours_{n}_t2.load.json"), "yade": rd(f"yade_{n}.load.json")}}
    if o1 and y:
        row["throughput_ratio_1core"] = o1[0]["particle_steps_per_s"] / y["particle_steps_per_wall_s"]
        row["throughput_ratio_1core_vs_yade_cpu"] = o1[0]["particle_steps_per_s"] / y["particle_steps_per_cpu_s"]
    res["sizes"][n] = row
st = rd("ours_steady.result.json")
if st:
    res["ours_steady"] = {"result": st.get("result"), "wall_seconds": st.get("wall_seconds")}
json.dump(res, open(os.path.join(out, "summary.json"), "w"), indent=2)
print(os.path.join(out, "summary.json"))
EOF
