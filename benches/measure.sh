# Sourced by the whole-process timing scripts: `measure CMD...` prints the best wall time (s)
# and the largest peak RSS (MB) of $runs runs of CMD, timed by GNU time into $work/time.
measure() {
    local best=1e9 peak=0
    for _ in $(seq "$runs"); do
        /usr/bin/time -f "%e %M" -o "$work/time" "$@" > /dev/null
        read -r wall kb < "$work/time"
        best=$(python3 -c "print(min($best, $wall))")
        peak=$(python3 -c "print(max($peak, $kb / 1024))")
    done
    printf '%s %.0f\n' "$best" "$peak"
}
