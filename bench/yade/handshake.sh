#!/usr/bin/env bash
# `sweep bench --between` hook of run.sh: lets Yade run its round
# $SWEEP_BENCH_ROUND on the same core, then returns.
#   handshake.sh DIR YADE_PID
set -eu
hs="$1"
pid="$2"
r="${SWEEP_BENCH_ROUND:?}"
touch "$hs/go_$r"
while [ ! -e "$hs/done_$r" ]; do
	if ! kill -0 "$pid" 2>/dev/null; then
		echo "handshake: Yade (pid $pid) exited before finishing round $r" >&2
		exit 1
	fi
	sleep 0.2
done
