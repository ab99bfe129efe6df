#!/usr/bin/env bash
# Whole-process read timing of PX4 ULog and ArduPilot DataFlash files: `mavid log-info`
# (release build) against pyulog (`ULog(path)`) and pymavlink (`DFReader_text`, every
# message received), on the repository's samples and on long files made from them
# (benches/peer/tile_ulog.py; the DataFlash excerpt's data lines repeated), best of RUNS
# wall-clock times each, with the peak memory of each.
#
# Usage: benches/read_peers.sh [ULOG_COPIES] [DATAFLASH_COPIES] [RUNS]  (default 200 20000 3)
# Needs: cargo, python3 with pyulog and pymavlink (pip install pyulog pymavlink), GNU time.
set -euo pipefail
cd "$(dirname "$0")/.."
ulog_copies=${1:-200}
df_copies=${2:-20000}
runs=${3:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
ulog=tests/data/ulog/pyulog_sample_log_small.ulg
df=tests/data/dataflash/ardupilot_LogAnalyzer_nan_log_excerpt.log

cargo build --release --quiet
python3 benches/peer/tile_ulog.py "$ulog" "$ulog_copies" > "$work/long.ulg"
python3 - "$df" "$df_copies" > "$work/long.log" <<'EOF'
import sys
lines = open(sys.argv[1]).read().splitlines(True)
def definition(l):
    return not l.strip() or "," not in l or l.split(",")[0].strip() in ("FMT", "PARM")
sys.stdout.write("".join(l for l in lines if definition(l)))
body = "".join(l for l in lines if not definition(l))
for _ in range(int(sys.argv[2])):
    sys.stdout.write(body)
EOF

source benches/measure.sh

pyulog='import sys; from pyulog import ULog; ULog(sys.argv[1])'
pymavlink='import sys
from pymavlink import DFReader
r = DFReader.DFReader_text(sys.argv[1])
while r.recv_msg() is not None:
    pass'
size() { python3 -c "import os; print(f'{os.path.getsize(\"$1\") / 1e6:.1f} MB')"; }

printf '%-44s %10s %10s %10s\n' "file" "mavid (s)" "peer (s)" "ratio"
row() {
    local label=$1 file=$2 code=$3
    read -r m_s m_mb < <(measure target/release/mavid log-info "$file")
    read -r p_s p_mb < <(measure python3 -c "$code" "$file")
    printf '%-44s %10s %10s %10s   (peak %s MB / %s MB)\n' "$label, $(size "$file")" \
        "$m_s" "$p_s" "$(python3 -c "print(f'{$p_s / max($m_s, 0.01):.0f}' if $m_s < 0.05 else f'{$p_s / $m_s:.1f}')")" "$m_mb" "$p_mb"
}
row "ULog sample vs pyulog" "$ulog" "$pyulog"
row "ULog x$ulog_copies vs pyulog" "$work/long.ulg" "$pyulog"
row "DataFlash text sample vs pymavlink" "$df" "$pymavlink"
row "DataFlash text x$df_copies vs pymavlink" "$work/long.log" "$pymavlink"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
