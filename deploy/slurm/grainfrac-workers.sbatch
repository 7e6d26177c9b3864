#!/bin/bash
# grainfrac workers as a Slurm job array: each array task is one worker process that pulls
# realizations from the server until the queue stays empty, one realization per allocated core.
#
#   sbatch --export=ALL,GRAINFRAC_SERVER=http://head-node:8080 deploy/slurm/grainfrac-workers.sbatch
#   sbatch --array=0-63 --cpus-per-task=16 --export=ALL,GRAINFRAC_SERVER=... deploy/slurm/grainfrac-workers.sbatch
#
# Environment (exported by sbatch; see README.md here):
#   GRAINFRAC_SERVER        server URL (required)
#   GRAINFRAC_WORKER_TOKEN  worker token, read by the worker itself (if the server has one)
#   GRAINFRAC_WORKER_BIN    worker binary (default: grainfrac-worker on PATH)
#   GRAINFRAC_GRACE_S       seconds a running realization may take after the pre-timeout
#                           signal before it is handed back (default 90; the signal comes 120 s
#                           before the time limit, so 30 s remain to hand back)
#
#SBATCH --job-name=grainfrac-workers
#SBATCH --array=0-3
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=grainfrac-worker-%A_%a.out

set -u
: "${GRAINFRAC_SERVER:?set GRAINFRAC_SERVER=http://HOST:PORT, e.g. sbatch --export=ALL,GRAINFRAC_SERVER=...}"
worker_bin=${GRAINFRAC_WORKER_BIN:-grainfrac-worker}
cpus=${SLURM_CPUS_PER_TASK:-1}
name="slurm-${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-0}}-${SLURM_ARRAY_TASK_ID:-0}"

# --signal=B:TERM sends SIGTERM to this batch shell only: forward it to the worker, which stops
# claiming, lets running realizations finish within --grace-s, and hands the rest back to the
# queue as retryable failures (re-leased at once, not after a lease expiry).
"$worker_bin" --server "$GRAINFRAC_SERVER" \
  --concurrency "$cpus" --threads-per-job 1 \
  --until-empty --name "$name" \
  --grace-s "${GRAINFRAC_GRACE_S:-90}" &
pid=$!
trap 'kill -TERM "$pid" 2>/dev/null' TERM INT
wait "$pid"
status=$?
# A trapped signal interrupts `wait` (status > 128) while the worker is still draining.
while [ "$status" -gt 128 ] && kill -0 "$pid" 2>/dev/null; do
  wait "$pid"
  status=$?
done
echo "grainfrac worker $name exited with $status"
exit "$status"
