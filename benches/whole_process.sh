#!/usr/bin/env bash
# Whole-process timing of equation-error identification of a 1,000,000-sample CSV: mavid
# (release build) against the same job written with pandas + numpy (benches/peer), side by
# side in one run, best of RUNS wall-clock times each, with the peak memory of each.
#
# Usage: benches/whole_process.sh [SAMPLES] [RUNS]     (default 1000000 and 3)
# Needs: cargo, python3 with pandas and numpy (pip install pandas numpy), GNU time.
set -euo pipefail
cd "$(dirname "$0")/.."
samples=${1:-1000000}
runs=${2:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
aircraft=flight_logs/avcaaf/avcaaf_truth.toml
log="$work/long.csv"

cargo build --release --quiet
python3 benches/peer/tile_log.py flight_logs/avcaaf/clean.csv.gz "$samples" > "$log"
size_mb=$(python3 -c "import os; print(f'{os.path.getsize(\"$log\") / 1e6:.0f}')")

source benches/measure.sh

read -r mavid_s mavid_mb < <(measure target/release/mavid identify "$aircraft" --log "$log" --method ee --json)
read -r peer_s peer_mb < <(measure python3 benches/peer/identify_ee.py "$aircraft" "$log")
ratio=$(python3 -c "print(f'{$peer_s / $mavid_s:.1f}')")
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')

printf '%-28s %10s %10s\n' "job ($samples samples, $size_mb MB)" "wall (s)" "peak (MB)"
printf '%-28s %10s %10s\n' "mavid identify --method ee" "$mavid_s" "$mavid_mb"
printf '%-28s %10s %10s\n' "pandas + numpy" "$peer_s" "$peer_mb"
echo "peer time / mavid time: ${ratio}; machine: $(nproc) cores, $cpu"
