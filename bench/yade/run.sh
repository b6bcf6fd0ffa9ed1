#!/usr/bin/env bash
# Runs the sweep-vs-Yade benchmark of docs/benchmarks.md in one go, single
# threaded on core 0, at equal time step, and writes all figures to one JSON.
#
#   bash bench/yade/run.sh [OUT_DIR]
#
# Environment knobs (defaults in brackets):
#   SIZES ["1000"]          N of the throughput runs (e.g. "1000 5000")
#   STEPS [2000]            timed steps per round (both codes)
#   ROUNDS [3]              timed rounds per code and N, interleaved on core 0
#                           (sweep, Yade, sweep, Yade, ...: both see the same
#                           machine noise); the fastest round of each is the
#                           headline, the per-round ratios are in summary.json
#   YADE_TRANSIENT [1.0]    strain sheared in Yade before averaging (N = first size)
#   YADE_AVERAGE [2.0]      strain averaged in Yade (0: throughput only)
#   OURS_MAX_STRAIN [15]    strain budget of sweep's steady-state run
#   SKIP_STEADY [0]         1: throughput only
#   WARM_STRAIN [0.5]       strain both codes shear (untimed) before the first
#                           timed round: 0.5 reaches the sheared microstructure
#                           a campaign spends its time in (both codes at ~3.1
#                           contacts per particle; docs/benchmarks.md);
#                           0 times the start of shear, where the two
#                           preparations leave different microstructures
#                           (contacts per particle of each round are in the
#                           JSON; Yade takes ~25 min per 0.5 strain at N = 5000)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${1:-$root/target/bench-yade}"
mkdir -p "$out"
SIZES="${SIZES:-1000}"
STEPS="${STEPS:-2000}"
ROUNDS="${ROUNDS:-3}"
YADE_TRANSIENT="${YADE_TRANSIENT:-1.0}"
YADE_AVERAGE="${YADE_AVERAGE:-2.0}"
OURS_MAX_STRAIN="${OURS_MAX_STRAIN:-15}"
# Boundary of our steady-state run: lees_edwards (periodic, the same cell as
# Yade's, exact phi) or plates (rough walls, bulk phi differs from nominal).
OURS_BOUNDARY="${OURS_BOUNDARY:-lees_edwards}"
SKIP_STEADY="${SKIP_STEADY:-0}"
WARM_STRAIN="${WARM_STRAIN:-0.5}"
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
	bargs=(bench --n "$n" --steps "$STEPS" --rounds "$ROUNDS" --boundary lees_edwards --warm-strain "$WARM_STRAIN" --json)
	echo "== sweep bench N=$n, 2 threads" >&2
	l0="$(load)"
	"$bin" "${bargs[@]}" --threads 2 > "$out/ours_${n}_t2.json"
	echo "{\"before\": \"$l0\", \"after\": \"$(load)\"}" > "$out/ours_${n}_t2.load.json"
	dt="$(python3 -c "import json,sys; r=json.load(open(sys.argv[1]))[0]; assert r['ns_per_particle_step'] > 1.0, 'sweep bench did not run (preparation failed?)'; print(repr(r['dt']))" "$out/ours_${n}_t2.json")"

	avg=0
	if [ "$n" = "$first" ] && [ "$SKIP_STEADY" != 1 ]; then avg="$YADE_AVERAGE"; fi
	echo "== yade N=$n at dt=$dt ($ROUNDS rounds interleaved with sweep's, then average $avg strain)" >&2
	rm -f "$out/yade_${n}.json"
	hs="$out/handshake_$n"
	rm -rf "$hs"
	mkdir -p "$hs"
	l0="$(load)"
	warm="$(python3 -c "import math,sys; print(max(500, math.ceil(float(sys.argv[1]) / float(sys.argv[2]))))" "$WARM_STRAIN" "$dt")"
	yade_run --n "$n" --dt "$dt" --warm-steps "$warm" --timed-steps "$STEPS" --rounds "$ROUNDS" --handshake "$hs" \
		--transient "$YADE_TRANSIENT" --average "$avg" --out "$out/yade_${n}.json" > "$out/yade_${n}.log" &
	ypid=$!
	while [ ! -e "$hs/ready" ]; do
		kill -0 "$ypid" 2>/dev/null || { echo "Yade exited during its preparation (see $out/yade_${n}.log)" >&2; exit 1; }
		sleep 1
	done
	echo "== sweep bench N=$n, 1 thread, interleaved with Yade" >&2
	"${pin0[@]}" "$bin" "${bargs[@]}" --threads 1 --between "bash '$here/handshake.sh' '$hs' $ypid" > "$out/ours_${n}_t1.json"
	SWEEP_BENCH_ROUND=$((ROUNDS - 1)) bash "$here/handshake.sh" "$hs" "$ypid"
	echo "{\"before\": \"$l0\", \"after_timed_rounds\": \"$(load)\"}" > "$out/yade_${n}.load.json"
	# Yade's JSON appears after its last round; then sweep's steady run may use core 1.
	while [ ! -s "$out/yade_${n}.json" ] && kill -0 "$ypid" 2>/dev/null; do sleep 2; done
	if [ "$avg" != 0 ]; then
		cat > "$out/ours_steady.toml" <<EOT
n = $n
phi = 0.5
max_strain = $OURS_MAX_STRAIN
boundary = "$OURS_BOUNDARY"
EOT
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
           "load": {"ours_2threads": rd(f"ours_{n}_t2.load.json"), "interleaved_rounds": rd(f"yade_{n}.load.json")}}
    if o1 and y:
        # Fastest round of each code (the headline), and the ratio of each
        # interleaved pair of rounds (sweep round r, then Yade round r).
        row["throughput_ratio_1core"] = o1[0]["particle_steps_per_s"] / y["particle_steps_per_wall_s"]
        row["throughput_ratio_1core_vs_yade_cpu"] = o1[0]["particle_steps_per_s"] / y["particle_steps_per_cpu_s"]
        ys = y.get("rounds_particle_steps_per_cpu_s", [y["particle_steps_per_cpu_s"]])
        pr = [1e9 / ns / yr for ns, yr in zip(o1[0]["rounds_ns"], ys)]
        row["paired_round_ratios_vs_yade_cpu"] = pr
        row["paired_round_ratio_median"] = sorted(pr)[len(pr) // 2]
        row["paired_round_ratio_min"] = min(pr)
        # Contacts per particle at the end of each round (sweep, Yade): the
        # cost per step depends on the microstructure, which evolves over rounds.
        zy = [r.get("asperity_contacts_per_particle") for r in y.get("rounds", [])]
        row["paired_round_z"] = [list(p) for p in zip(o1[0].get("rounds_z", []), zy)]
    if o1 and o2:
        row["threads_2_vs_1"] = o1[0]["ns_per_particle_step"] / o2[0]["ns_per_particle_step"]
    res["sizes"][n] = row
st = rd("ours_steady.result.json")
if st:
    res["ours_steady"] = {"result": st.get("result"), "wall_seconds": st.get("wall_seconds")}
json.dump(res, open(os.path.join(out, "summary.json"), "w"), indent=2)
print(os.path.join(out, "summary.json"))
EOF
