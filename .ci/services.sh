#!/usr/bin/env bash
# .ci/services.sh -- real PostgreSQL 15 and a one-node Slurm 22.05 cluster on
# loopback, for CI (.ci/run) and for the Rust integration tests' set-up.
#
# Usage:
#   .ci/services.sh install
#       apt-get install what is missing (postgresql, slurm-wlm, munge).
#       Fast no-op when everything is present.
#   .ci/services.sh start DIR [--postgres-only | --slurm-only]
#       Start the services with all their state under DIR (created if
#       missing; a fresh `mktemp -d` is fine). Writes DIR/env and prints the
#       same lines on stdout:
#         export SWEEP_TEST_PG_URL=postgres://postgres@127.0.0.1:PORT/sweep_test
#         export SLURM_CONF=DIR/slurm/slurm.conf
#         export SWEEP_TEST_SLURM_CONF=DIR/slurm/slurm.conf
#         export SWEEP_TEST_SERVICES_DIR=DIR
#       Values are never quoted (DIR is restricted to [A-Za-z0-9._/+:@%=-]),
#       so the file can be sourced by sh or parsed as KEY=VALUE lines.
#       Services already running under DIR are reused, not restarted.
#       On failure the daemon logs are printed to stderr, everything under
#       DIR is stopped again and the exit status is non-zero.
#   .ci/services.sh stop DIR
#       Stop everything started under DIR (Slurm jobs are killed first).
#       Idempotent; exits 0 when nothing runs.
#
# Only stdout carries the env lines; all diagnostics go to stderr.
#
# Layout under DIR:
#   pg/          PostgreSQL data directory (owned by postgres, 0700)
#   pgsock/      PostgreSQL unix socket directory
#   pglog/       PostgreSQL server log (postgres.log)
#   munge/       private munged: socket, pid, log, seed (owned by munge)
#   slurm/       slurm.conf, state/, spool/, pid and log files
#   env          the export lines described above
#
# Design notes:
#   * Each DIR gets its own munged (own socket, shared /etc/munge/munge.key),
#     its own slurmctld/slurmd on free ports, and its own postmaster, so
#     several DIRs can run side by side and the system-wide services
#     (/run/munge, port 5432, /etc/slurm) are never touched.
#   * Port selection and daemon start-up are serialised with flock(1) on a
#     lock file in /tmp, so concurrent `start`s (e.g. nextest processes) do
#     not pick the same port. Daemons are started with the lock fd closed.
#   * Slurm needs root (slurmd runs jobs as the submitting user); PostgreSQL
#     also works when the script is run as an ordinary user.

set -euo pipefail

readonly PG_MAJOR=15
readonly PG_DB=sweep_test
readonly PG_PORT_BASE=55432
readonly SLURM_PORT_BASE=56817
readonly LOCK_FILE=/tmp/.sweep-ci-services.lock
# Seconds to wait for each service to come up (override for slow machines).
readonly START_TIMEOUT=${SWEEP_SERVICES_TIMEOUT:-60}
# Slurm credential lifetime, which is also the delay before a requeued job
# may start again (Slurm's default is 120 s).
readonly CRED_EXPIRE=${SWEEP_SERVICES_CRED_EXPIRE:-10}

[[ $START_TIMEOUT =~ ^[0-9]+$ && $CRED_EXPIRE =~ ^[0-9]+$ ]] || {
    echo "services.sh: SWEEP_SERVICES_TIMEOUT / SWEEP_SERVICES_CRED_EXPIRE must be integers" >&2
    exit 2
}

log() { printf 'services.sh: %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }

usage() {
    cat >&2 <<'EOF'
usage: .ci/services.sh install
       .ci/services.sh start DIR [--postgres-only | --slurm-only]
       .ci/services.sh stop DIR
EOF
    exit 2
}

is_root() { [[ $(id -u) -eq 0 ]]; }

# Run a command as USER (root only). runuser avoids su's quoting problems;
# su is the fallback for systems without util-linux's runuser.
as_user() {
    local user=$1
    shift
    # cd / first: the caller's cwd (e.g. /root) may be closed to USER.
    if ! is_root; then
        "$@"
    elif command -v runuser >/dev/null 2>&1; then
        (cd / && runuser -u "$user" -- "$@")
    else
        (cd / && su "$user" -s /bin/sh -c "$(printf '%q ' "$@")")
    fi
}

# True if something listens on TCP PORT (any address).
port_in_use() {
    local port=$1
    if command -v ss >/dev/null 2>&1; then
        [[ -n $(ss -Htln "sport = :$port" 2>/dev/null) ]]
    else
        # No iproute2 (minimal images): try to connect on loopback.
        (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null
    fi
}

# Print the first free port >= $1, skipping any listed in the remaining args.
free_port() {
    local port=$1
    shift
    local limit=$((port + 500)) taken
    while ((port < limit)); do
        taken=0
        for p in "$@"; do [[ $p == "$port" ]] && taken=1; done
        if ((taken == 0)) && ! port_in_use "$port"; then
            echo "$port"
            return 0
        fi
        port=$((port + 1))
    done
    die "no free TCP port in [$1, $limit)"
}

# True if PID (possibly empty) is alive and its command line contains NEEDLE.
# The needle (normally DIR) guards against recycled pids.
pid_matches() {
    local pid=$1 needle=$2
    [[ $pid =~ ^[0-9]+$ ]] || return 1
    [[ -r /proc/$pid/cmdline ]] || return 1
    tr '\0' ' ' <"/proc/$pid/cmdline" | grep -qF -- "$needle"
}

# First line of pid file $1, digits only; empty if the file is missing.
read_pid() {
    if [[ -s $1 ]]; then head -n1 "$1" | tr -dc '0-9'; fi
}

# SIGTERM, wait up to $2 seconds, then SIGKILL.
kill_wait() {
    local pid=$1 secs=${2:-10} i
    kill -TERM "$pid" 2>/dev/null || return 0
    for ((i = 0; i < secs * 10; i++)); do
        kill -0 "$pid" 2>/dev/null || return 0
        sleep 0.1
    done
    log "pid $pid ignored SIGTERM for ${secs}s; sending SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
}

# ---------------------------------------------------------------- install --

pkg_installed() {
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q '^install ok installed$'
}

cmd_install() {
    local missing=()
    # PostgreSQL: accept any existing PG 15 server binaries (this machine has
    # them under /usr/lib/postgresql/15/bin plus /usr/local/bin symlinks);
    # otherwise install the Debian package.
    if ! find_pg_bin >/dev/null 2>&1 || ! getent passwd postgres >/dev/null; then
        missing+=(postgresql postgresql-client)
    fi
    command -v munged >/dev/null 2>&1 || missing+=(munge)
    # slurm-wlm is a metapackage; check for the commands and for its pieces.
    local c need_slurm=0
    for c in slurmctld slurmd sbatch; do
        command -v "$c" >/dev/null 2>&1 || need_slurm=1
    done
    for c in slurmctld slurmd slurm-client slurm-wlm-basic-plugins; do
        pkg_installed "$c" || need_slurm=1
    done
    ((need_slurm == 0)) || missing+=(slurm-wlm)
    if ((${#missing[@]} == 0)); then
        log "install: everything already present"
        return 0
    fi
    is_root || die "install needs root (missing: ${missing[*]})"
    log "install: apt-get install ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    # Keep package postinst scripts from starting the system-wide daemons
    # (postgresql@15-main on 5432, munge, slurmd, slurmctld): we run our own.
    local made_policy=0
    if [[ ! -e /usr/sbin/policy-rc.d ]]; then
        printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
        chmod 755 /usr/sbin/policy-rc.d
        made_policy=1
        # shellcheck disable=SC2064 # expand now, the variable is local
        trap "rm -f /usr/sbin/policy-rc.d" EXIT
    fi
    # apt/dpkg chatter goes to a log that is shown only on failure.
    local apt_log
    apt_log=$(mktemp /tmp/services-apt.XXXXXX)
    # --no-install-recommends: slurm-wlm-basic-plugins recommends the
    # slurm-wlm-plugins metapackage (hdf5, influxdb, rsmi ...); not needed.
    if ! { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${missing[@]}"; } >"$apt_log" 2>&1; then
        tail -n 40 "$apt_log" >&2
        die "install: apt-get failed (full log: $apt_log)"
    fi
    rm -f "$apt_log"
    if ((made_policy)); then
        rm -f /usr/sbin/policy-rc.d
        trap - EXIT
    fi
    find_pg_bin >/dev/null || die "install: PostgreSQL $PG_MAJOR binaries still missing"
    command -v munged >/dev/null || die "install: munged still missing"
    command -v slurmctld >/dev/null || die "install: slurmctld still missing"
    log "install: done"
}

# ---------------------------------------------------------------- postgres --

# Directory holding initdb/pg_ctl/postgres. Debian does not put initdb on
# PATH (pg_wrapper only wraps client tools), so look in the versioned
# directory first, then fall back to PATH (e.g. /usr/local/bin symlinks).
find_pg_bin() {
    local d
    for d in "/usr/lib/postgresql/$PG_MAJOR/bin" /usr/lib/postgresql/*/bin; do
        if [[ -x $d/initdb && -x $d/pg_ctl && -x $d/postgres ]]; then
            echo "$d"
            return 0
        fi
    done
    d=$(command -v initdb 2>/dev/null) || return 1
    d=$(dirname "$(readlink -f "$d")")
    [[ -x $d/pg_ctl && -x $d/postgres ]] || return 1
    echo "$d"
}

pg_user() { if is_root; then echo postgres; else id -un; fi; }

# Port of the postmaster running on DIR/pg, or nothing.
pg_running_port() {
    local pidfile=$DIR/pg/postmaster.pid pid
    pid=$(read_pid "$pidfile")
    pid_matches "$pid" "$DIR/pg" || return 0
    sed -n 4p "$pidfile"
}

pg_psql() {
    # $1 = port, rest = psql args. TCP + trust auth, so root needs no su.
    local port=$1
    shift
    local psql=$PG_BIN/psql
    [[ -x $psql ]] || psql=psql
    "$psql" -X -q -h 127.0.0.1 -p "$port" -U postgres "$@"
}

start_postgres() {
    PG_BIN=$(find_pg_bin) || die "PostgreSQL binaries not found; run '$0 install'"
    local user port
    user=$(pg_user)
    port=$(pg_running_port)
    if [[ -n $port ]]; then
        log "postgres: already running on port $port (reused)"
    else
        mkdir -p "$DIR/pg" "$DIR/pgsock" "$DIR/pglog"
        if is_root; then
            chown "$user:" "$DIR/pg" "$DIR/pgsock" "$DIR/pglog"
            as_user "$user" test -x "$DIR" ||
                die "user $user cannot traverse $DIR; make its parents o+x"
        fi
        chmod 700 "$DIR/pg"
        if [[ ! -s $DIR/pg/PG_VERSION ]]; then
            log "postgres: initdb $DIR/pg"
            # C locale + UTF8: works on minimal machines without locales.
            # --no-sync: a throw-away test cluster need not fsync.
            as_user "$user" "$PG_BIN/initdb" -D "$DIR/pg" -U postgres \
                --auth=trust -E UTF8 --locale=C --no-sync >"$DIR/pglog/initdb.log" 2>&1 ||
                { cat "$DIR/pglog/initdb.log" >&2; die "initdb failed"; }
        fi
        port=$(free_port "$PG_PORT_BASE")
        log "postgres: starting on 127.0.0.1:$port"
        # fsync etc. off: test data is disposable, and it keeps CI fast.
        as_user "$user" "$PG_BIN/pg_ctl" -D "$DIR/pg" -l "$DIR/pglog/postgres.log" -w -t "$START_TIMEOUT" \
            -o "-p $port -c listen_addresses=127.0.0.1 -k $DIR/pgsock -c fsync=off -c synchronous_commit=off -c full_page_writes=off" \
            start >"$DIR/pglog/pg_ctl.log" 2>&1 9>&- ||
            { cat "$DIR/pglog/pg_ctl.log" >&2; tail -n 30 "$DIR/pglog/postgres.log" >&2 || true; die "pg_ctl start failed"; }
    fi
    if [[ -z $(pg_psql "$port" -d postgres -tAc "select 1 from pg_database where datname = '$PG_DB'") ]]; then
        pg_psql "$port" -d postgres -c "create database $PG_DB" >&2
    fi
}

stop_postgres() {
    local pid
    pid=$(read_pid "$DIR/pg/postmaster.pid")
    pid_matches "$pid" "$DIR/pg" || return 0
    log "postgres: stopping (pid $pid)"
    PG_BIN=$(find_pg_bin) || { kill_wait "$pid" 30; return 0; }
    as_user "$(pg_user)" "$PG_BIN/pg_ctl" -D "$DIR/pg" -m fast -w -t 30 stop >&2 ||
        kill_wait "$pid" 10
}

# ------------------------------------------------------------------- munge --

readonly MUNGE_KEY=/etc/munge/munge.key

ensure_munge_key() {
    if [[ -s $MUNGE_KEY ]]; then
        return 0
    fi
    log "munge: creating $MUNGE_KEY"
    install -d -o munge -g munge -m 0700 /etc/munge
    if command -v mungekey >/dev/null 2>&1; then
        mungekey --create --keyfile="$MUNGE_KEY" >&2
    else
        dd if=/dev/urandom of="$MUNGE_KEY" bs=1024 count=1 status=none
    fi
    chown munge:munge "$MUNGE_KEY"
    chmod 0400 "$MUNGE_KEY"
}

munge_socket() { echo "$DIR/munge/munge.socket"; }

start_munge() {
    local pid
    pid=$(read_pid "$DIR/munge/munged.pid")
    if pid_matches "$pid" "$DIR/munge"; then
        log "munge: already running (pid $pid, reused)"
        return 0
    fi
    getent passwd munge >/dev/null || die "no munge user; run '$0 install'"
    ensure_munge_key
    install -d -o munge -g munge -m 0755 "$DIR/munge"
    rm -f "$DIR/munge/munged.pid"
    # A private munged: own socket/pid/log/seed under DIR, the shared key.
    # It daemonises itself once its socket is ready.
    as_user munge "$(command -v munged)" \
        --socket="$(munge_socket)" \
        --pid-file="$DIR/munge/munged.pid" \
        --log-file="$DIR/munge/munged.log" \
        --seed-file="$DIR/munge/munged.seed" \
        --key-file="$MUNGE_KEY" 9>&- >&2 ||
        { tail -n 20 "$DIR/munge/munged.log" >&2 || true; die "munged failed to start"; }
    # Smoke test: a credential round trip through our socket.
    munge --socket="$(munge_socket)" -n | unmunge --socket="$(munge_socket)" >/dev/null ||
        die "munge round trip through $(munge_socket) failed"
}

stop_munge() {
    local pid
    pid=$(read_pid "$DIR/munge/munged.pid")
    pid_matches "$pid" "$DIR/munge" || return 0
    log "munge: stopping (pid $pid)"
    kill_wait "$pid" 10
}

# ------------------------------------------------------------------- slurm --

slurm_conf() { echo "$DIR/slurm/slurm.conf"; }

slurm_env() { SLURM_CONF=$(slurm_conf) "$@"; }

slurmctld_alive() { pid_matches "$(read_pid "$DIR/slurm/slurmctld.pid")" "$(slurm_conf)"; }
slurmd_alive() { pid_matches "$(read_pid "$DIR/slurm/slurmd.pid")" "$(slurm_conf)"; }

slurm_logs() {
    local f
    for f in "$DIR/munge/munged.log" "$DIR/slurm/slurmctld.log" "$DIR/slurm/slurmd.log"; do
        [[ -s $f ]] || continue
        printf '==> %s (last 25 lines) <==\n' "$f" >&2
        tail -n 25 "$f" >&2
    done
}

write_slurm_conf() {
    local ctld_port=$1 slurmd_port=$2 cpus mem_mb
    cpus=$(nproc)
    # RealMemory must not exceed what slurmd detects, else the node is
    # drained as "Low RealMemory"; memory is not a consumable (CR_Core), so
    # half of the currently available memory is plenty.
    mem_mb=$(awk '/^MemAvailable:/ { printf "%d", $2 / 1024 / 2 }' /proc/meminfo)
    ((mem_mb >= 100)) || mem_mb=100
    cat >"$(slurm_conf)" <<EOF
# Generated by .ci/services.sh -- one-node test cluster, loopback only.
ClusterName=sweeptest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire also sets how long a requeued job waits (reason BeginTime)
# before it may run again: 120 s by default, shortened for tests.
AuthInfo=socket=$(munge_socket),cred_expire=$CRED_EXPIRE
StateSaveLocation=$DIR/slurm/state
SlurmdSpoolDir=$DIR/slurm/spool
SlurmctldPidFile=$DIR/slurm/slurmctld.pid
SlurmdPidFile=$DIR/slurm/slurmd.pid
SlurmctldLogFile=$DIR/slurm/slurmctld.log
SlurmdLogFile=$DIR/slurm/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
# Trust the topology below (one core per CPU) even on SMT hardware, so that
# every CPU can run its own single-CPU job under CR_Core.
SlurmdParameters=config_overrides
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
PreemptType=preempt/none
ReturnToService=2
# On time limit / scancel: SIGTERM, then SIGKILL after KillWait seconds.
KillWait=30
InactiveLimit=0
MinJobAge=300
SchedulerType=sched/backfill
# Schedule promptly: the default 60 s main loop / 30 s backfill interval
# delays e.g. requeued jobs well past their BeginTime.
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0,sched_interval=2,bf_interval=5
NodeName=localhost NodeAddr=127.0.0.1 NodeHostname=localhost CPUs=$cpus Boards=1 SocketsPerBoard=1 CoresPerSocket=$cpus ThreadsPerCore=1 RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
}

start_slurm() {
    is_root || die "the Slurm cluster needs root"
    command -v slurmctld >/dev/null 2>&1 || die "slurmctld not found; run '$0 install'"
    start_munge
    if slurmctld_alive && slurmd_alive; then
        log "slurm: already running (reused)"
    else
        # Half-running leftovers (e.g. slurmd died): restart both cleanly.
        stop_slurm_daemons
        mkdir -p "$DIR/slurm/state" "$DIR/slurm/spool"
        chmod 755 "$DIR/slurm"
        local ctld_port slurmd_port
        ctld_port=$(free_port "$SLURM_PORT_BASE")
        slurmd_port=$(free_port "$((ctld_port + 1))" "$ctld_port")
        write_slurm_conf "$ctld_port" "$slurmd_port"
        log "slurm: starting slurmctld on :$ctld_port, slurmd on :$slurmd_port"
        rm -f "$DIR/slurm/slurmctld.pid" "$DIR/slurm/slurmd.pid"
        # Both daemonise themselves (no -D).
        slurmctld -f "$(slurm_conf)" 9>&- >>"$DIR/slurm/slurmctld.out" 2>&1 ||
            { slurm_logs; die "slurmctld failed to start"; }
        slurmd -f "$(slurm_conf)" -N localhost 9>&- >>"$DIR/slurm/slurmd.out" 2>&1 ||
            { slurm_logs; die "slurmd failed to start"; }
    fi
    # Wait for the node to register and become schedulable.
    local state="" i
    for ((i = 0; i < START_TIMEOUT * 2; i++)); do
        state=$(slurm_env sinfo -h -N -n localhost -o '%T' 2>/dev/null || true)
        case $state in
            idle | mixed | allocated | completing) break ;;
        esac
        sleep 0.5
    done
    case $state in
        idle | mixed | allocated | completing) log "slurm: node localhost is $state" ;;
        *)
            slurm_logs
            slurm_env sinfo -N -l >&2 2>&1 || true
            die "slurm node not ready after ${START_TIMEOUT}s (state '${state:-unknown}')"
            ;;
    esac
    # slurmctld runs its first main scheduling cycle ~3 s after start-up;
    # until then submitted jobs just pend. Wait for it, so that a job
    # submitted right after `start` runs at once.
    local cycles scheduling=0
    for ((i = 0; i < START_TIMEOUT * 4; i++)); do
        cycles=$(slurm_env sdiag 2>/dev/null |
            awk '/^Main schedule statistics/ { m = 1 } m && /Total cycles:/ { print $3; exit }' || true)
        if [[ $cycles =~ ^[0-9]+$ ]] && ((cycles > 0)); then
            scheduling=1
            break
        fi
        sleep 0.25
    done
    if ((scheduling == 0)); then
        slurm_logs
        die "slurmctld scheduler did not run within ${START_TIMEOUT}s"
    fi
}

# Kill jobs (their slurmstepd outlive slurmd), then the daemons.
stop_slurm() {
    if [[ -s $(slurm_conf) ]] && slurmctld_alive; then
        local jobs
        jobs=$(slurm_env squeue -h -o '%A' 2>/dev/null | sort -u | tr '\n' ' ' || true)
        if [[ -n ${jobs// /} ]]; then
            log "slurm: killing jobs $jobs"
            # shellcheck disable=SC2086 # word splitting intended
            slurm_env scancel --signal=KILL $jobs 2>/dev/null || true
            # shellcheck disable=SC2086
            slurm_env scancel $jobs 2>/dev/null || true
            local i
            for ((i = 0; i < 50; i++)); do
                [[ -z $(slurm_env squeue -h -t R,CG,S -o '%A' 2>/dev/null) ]] && break
                sleep 0.2
            done
        fi
    fi
    stop_slurm_daemons
    stop_munge
}

stop_slurm_daemons() {
    local pid name
    for name in slurmd slurmctld; do
        pid=$(read_pid "$DIR/slurm/$name.pid")
        if pid_matches "$pid" "$(slurm_conf)"; then
            log "slurm: stopping $name (pid $pid)"
            kill_wait "$pid" 15
        fi
    done
    # Normally nothing is left now. But if the daemons died with jobs
    # running (or the jobs outlived `scancel`), slurmstepd and the job's
    # processes are orphans. Recognise them and SIGKILL them:
    #   * slurmstepd keeps our slurmd log open;
    #   * job processes carry SLURM_CONF=<our conf> and SLURM_JOB_ID in their
    #     environment (slurmstepd sets both, even with --export=NONE).
    #     Requiring SLURM_JOB_ID spares shells that merely sourced DIR/env.
    local fd env_file
    for pid in $(pgrep -x slurmstepd 2>/dev/null || true); do
        for fd in /proc/"$pid"/fd/*; do
            if [[ $(readlink "$fd" 2>/dev/null) == "$DIR"/slurm/* ]]; then
                log "slurm: killing stray slurmstepd $pid"
                kill -KILL "$pid" 2>/dev/null || true
                break
            fi
        done
    done
    for env_file in /proc/[0-9]*/environ; do
        pid=${env_file#/proc/}
        pid=${pid%/environ}
        [[ $pid != "$$" && $pid != "$BASHPID" ]] || continue
        # environ is NUL-separated; unreadable or vanished files are skipped.
        if { tr '\0' '\n' <"$env_file"; } 2>/dev/null |
            awk -v conf="SLURM_CONF=$(slurm_conf)" \
                '$0 == conf { c = 1 } /^SLURM_JOB_ID=/ { j = 1 } END { exit !(c && j) }'; then
            log "slurm: killing stray job process $pid ($({ tr '\0' ' ' <"/proc/$pid/cmdline"; } 2>/dev/null | cut -c1-60))"
            kill -KILL "$pid" 2>/dev/null || true
        fi
    done
}

# ---------------------------------------------------------------- commands --

# Make DIR absolute and check it is safe to write unquoted into config files.
set_dir() {
    [[ -n ${1:-} ]] || usage
    mkdir -p -- "$1"
    DIR=$(cd -- "$1" && pwd -P)
    [[ $DIR =~ ^[A-Za-z0-9._/+:@%=-]+$ ]] ||
        die "DIR '$DIR' contains characters unsafe for config files"
}

write_env() {
    local lines=()
    [[ -n $(pg_running_port) ]] &&
        lines+=("export SWEEP_TEST_PG_URL=postgres://postgres@127.0.0.1:$(pg_running_port)/$PG_DB")
    if [[ -s $(slurm_conf) ]] && slurmctld_alive; then
        lines+=("export SLURM_CONF=$(slurm_conf)")
        lines+=("export SWEEP_TEST_SLURM_CONF=$(slurm_conf)")
    fi
    lines+=("export SWEEP_TEST_SERVICES_DIR=$DIR")
    printf '%s\n' "${lines[@]}" >"$DIR/env.tmp"
    mv -f "$DIR/env.tmp" "$DIR/env"
    cat "$DIR/env"
}

cmd_start() {
    local want_pg=1 want_slurm=1 arg
    set_dir "${1:-}"
    shift
    for arg in "$@"; do
        case $arg in
            --postgres-only) want_slurm=0 ;;
            --slurm-only) want_pg=0 ;;
            *) usage ;;
        esac
    done
    ((want_pg || want_slurm)) || die "--postgres-only and --slurm-only exclude each other"
    chmod 755 "$DIR" # mktemp -d gives 0700; postgres and munge must get in.

    # Serialise concurrent starts (port picking). fd 9 is closed for daemons.
    exec 9>"$LOCK_FILE"
    flock -w 300 9 || die "could not lock $LOCK_FILE"

    # On any failure stop whatever runs under DIR, so nothing leaks.
    trap 'rc=$?; if ((rc != 0)); then log "start failed; stopping services under $DIR"; cmd_stop_dir >/dev/null 2>&1 || true; fi' EXIT

    local t0=$SECONDS
    if ((want_pg)); then start_postgres; fi
    if ((want_slurm)); then start_slurm; fi
    exec 9>&-
    trap - EXIT
    log "start: ready in $((SECONDS - t0))s"
    write_env
}

cmd_stop_dir() {
    stop_slurm
    stop_postgres
    rm -f "$DIR/env"
}

cmd_stop() {
    [[ -n ${1:-} ]] || usage
    if [[ ! -d $1 ]]; then
        log "stop: $1 does not exist; nothing to do"
        return 0
    fi
    set_dir "$1"
    cmd_stop_dir
    log "stop: done"
}

main() {
    local cmd=${1:-}
    [[ $# -gt 0 ]] && shift
    case $cmd in
        install) cmd_install ;;
        start) cmd_start "$@" ;;
        stop) cmd_stop "$@" ;;
        *) usage ;;
    esac
}

main "$@"
