# Sourced by the bench scripts: median_ms CMD... runs CMD $runs times (output discarded) and
# prints the median whole-process wall time in milliseconds, to 0.1 ms.
median_ms() {
    local times=() start end
    for ((r = 0; r < runs; ++r)); do
        start=$(date +%s%N)
        "$@" > /dev/null 2>&1
        end=$(date +%s%N)
        times+=($(((end - start) / 1000)))
    done
    printf "%s\n" "${times[@]}" | sort -n | awk '{a[NR] = $1} END {printf "%.1f", a[int((NR + 1) / 2)] / 1000}'
}
