#!/usr/bin/env bash
# The full-size paper campaign: the 60 scenes of scenes/paper/ (4500 particles, dt 1e-8 s, to
# settle_speed 1e-8 m/s or t_end 0.2 s), two runs at a time at low priority, from one frozen
# binary, resumable across machines through the repository.
#
#   scripts/paper-campaign.sh start    build (once) the binary of the commit in
#                                      docs/paper/campaign-commit, restore the checkpoints of
#                                      unfinished cases from docs/paper/in-progress/, and start
#                                      `cohpack sweep` in the background (nice 19)
#   scripts/paper-campaign.sh stop     stop the sweep through its runs' checkpoints (SIGINT), wait
#   scripts/paper-campaign.sh status   the sweep's last progress line, and cases done / running / left
#   scripts/paper-campaign.sh save     copy each finished case's results into docs/paper/runs/<case>/
#                                      and each unfinished case's checkpoint into
#                                      docs/paper/in-progress/<case>/ (for the next machine)
#
# Everything runs in ${COHPACK_CAMPAIGN:-out/paper}: bin/cohpack-<commit> (kept outside build/,
# so a rebuild of build/cohpack never switches binaries under a running sweep), runs/<case>/
# (each run's full output), sweep.log. Frames are thinned to one per 1e-2 s simulated
# (`--set output.every=1e-2`: ~1.8 GB for the 60; the scenes' 1e-3 would be ~18 GB) and the physics is the
# scenes' own.
#
# Per finished case, docs/paper/runs/<case>/ holds: summary.json, analysis/*.csv, log.txt,
# final_state.csv.gz (restart from it with --set particles.initial_state=...), the final particle
# and contact frames (and, for the 75 um cases, the initial particle frame: frames/*.vtp.gz, VTK
# XML, open with ParaView after gunzip), and timeseries.csv.gz (every 10th row and the last one).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
root="${COHPACK_CAMPAIGN:-out/paper}"
commit_file=docs/paper/campaign-commit
sets=(--set output.every=1e-2)

die() { echo "paper-campaign: $*" >&2; exit 1; }

commit() {
  [ -f "$commit_file" ] || die "$commit_file is missing (it names the commit the campaign runs)"
  local c
  c=$(tr -d '[:space:]' < "$commit_file")
  git cat-file -e "$c^{commit}" 2>/dev/null || die "$commit_file names '$c', not a commit here"
  echo "$c"
}

binary() {
  local c bin src
  c=$(commit)
  bin="$root/bin/cohpack-${c:0:12}"
  if [ ! -x "$bin" ]; then
    src="$root/src-${c:0:12}"
    echo "paper-campaign: building cohpack at ${c:0:12} into $bin" >&2
    bash scripts/setup.sh >&2
    rm -rf "$src"
    mkdir -p "$src" "$root/bin"
    git archive "$c" | tar -x -C "$src"
    cmake -S "$src" -B "$src/build" -DCMAKE_BUILD_TYPE=Release >&2
    cmake --build "$src/build" -j "$(nproc)" --target cohpack >&2
    cp "$src/build/cohpack" "$bin.tmp" && mv "$bin.tmp" "$bin"
  fi
  echo "$bin"
}

sweep_pid() {
  pgrep -f -- "cohpack-[0-9a-f]* sweep scenes/paper --jobs 2 --threads-per-job 1 --runs $root/runs" |
    head -1 || true
}

stop_reason() {  # of a run folder's summary.json, or nothing
  [ -f "$1/summary.json" ] || return 0
  python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run"]["stop_reason"])' \
    "$1/summary.json" 2>/dev/null || true
}

last_frame() {  # the file of the last DataSet of a .pvd
  python3 - "$1" <<'EOF'
import re, sys
files = re.findall(r'file="([^"]+)"', open(sys.argv[1]).read())
print(files[-1] if files else "")
EOF
}

first_frame() {
  python3 - "$1" <<'EOF'
import re, sys
files = re.findall(r'file="([^"]+)"', open(sys.argv[1]).read())
print(files[0] if files else "")
EOF
}

restore() {
  local d name run
  [ -d docs/paper/in-progress ] || return 0
  for d in docs/paper/in-progress/*/; do
    [ -f "$d/checkpoint.bin.gz" ] || continue
    name=$(basename "$d")
    run="$root/runs/$name"
    if [ -f "$run/checkpoint.bin" ] || [ -n "$(stop_reason "$run")" ]; then continue; fi
    echo "paper-campaign: restoring $name from $d"
    mkdir -p "$run"
    gunzip -c "$d/checkpoint.bin.gz" > "$run/checkpoint.bin"
    gunzip -c "$d/timeseries.csv.gz" > "$run/timeseries.csv"
    for f in scene.toml log.txt console.txt; do
      if [ -f "$d/$f" ]; then cp "$d/$f" "$run/$f"; fi
    done
    if [ -f "$d/frames/particles_000000.vtp.gz" ]; then
      mkdir -p "$run/frames"
      gunzip -c "$d/frames/particles_000000.vtp.gz" > "$run/frames/particles_000000.vtp"
    fi
  done
}

case "${1:-}" in
  start)
    [ -z "$(sweep_pid)" ] || die "a sweep is already running (pid $(sweep_pid))"
    bin=$(binary)
    mkdir -p "$root/runs"
    restore
    echo "paper-campaign: $bin sweep scenes/paper --jobs 2 --runs $root/runs ${sets[*]} (nice 19)"
    OMP_WAIT_POLICY=passive nohup nice -n 19 "$bin" sweep scenes/paper --jobs 2 \
      --threads-per-job 1 --runs "$root/runs" "${sets[@]}" >> "$root/sweep.log" 2>&1 &
    echo "paper-campaign: started, pid $!; progress in $root/sweep.log"
    ;;
  stop)
    pid=$(sweep_pid)
    [ -n "$pid" ] || { echo "paper-campaign: no sweep running"; exit 0; }
    kill -INT "$pid"
    while kill -0 "$pid" 2>/dev/null; do sleep 1; done
    echo "paper-campaign: stopped (the runs wrote their checkpoints)"
    tail -n 3 "$root/sweep.log"
    ;;
  status)
    pid=$(sweep_pid)
    if [ -n "$pid" ]; then echo "sweep: running, pid $pid"; else echo "sweep: not running"; fi
    [ -f "$root/sweep.log" ] && grep "^sweep: " "$root/sweep.log" | tail -n 1
    done=0 running=0 left=0
    for s in scenes/paper/*.toml; do
      name=$(basename "$s" .toml)
      r=$(stop_reason "$root/runs/$name")
      if [ "$r" = "t_end" ] || [ "$r" = "settled" ] || [ -f "docs/paper/runs/$name/summary.json" ]; then
        done=$((done + 1))
      elif [ -f "$root/runs/$name/timeseries.csv" ] && [ "$r" != "failed" ]; then
        running=$((running + 1))
      else
        left=$((left + 1))
      fi
    done
    echo "cases: $done done, $running started (running or checkpointed), $left left (of 60)"
    ;;
  save)
    mkdir -p docs/paper/runs docs/paper/in-progress
    for run in "$root"/runs/*/; do
      name=$(basename "$run")
      r=$(stop_reason "$run")
      if [ "$r" = "t_end" ] || [ "$r" = "settled" ]; then
        dest="docs/paper/runs/$name"
        mkdir -p "$dest/frames" "$dest/analysis"
        cp "$run/summary.json" "$run/log.txt" "$dest/"
        cp "$run"/analysis/*.csv "$dest/analysis/"
        gzip -9 -n -c "$run/final_state.csv" > "$dest/final_state.csv.gz"
        frames=("$(last_frame "$run/particles.pvd")" "$(last_frame "$run/contacts.pvd")")
        # The initial bed only for the 75 um cases (the paper's Figs. 1-4): ~0.5 MB a case.
        case "$name" in *-R075*) frames+=("$(first_frame "$run/particles.pvd")") ;; esac
        for f in "${frames[@]}"; do
          if [ -f "$run/$f" ]; then
            gzip -9 -n -c "$run/$f" > "$dest/$f.gz"
          else
            echo "paper-campaign: $name: $f is not here (the run was resumed on another machine)" >&2
          fi
        done
        awk 'NR == 1 || (NR - 2) % 10 == 0 { print; next } { last = $0 } END { if (last != "") print last }' \
          "$run/timeseries.csv" | gzip -9 -n > "$dest/timeseries.csv.gz"
        rm -rf "docs/paper/in-progress/$name"
        echo "saved $name ($r)"
      elif { [ -z "$r" ] || [ "$r" = "interrupted" ]; } && [ -f "$run/checkpoint.bin" ]; then
        dest="docs/paper/in-progress/$name"
        mkdir -p "$dest"
        gzip -9 -n -c "$run/checkpoint.bin" > "$dest/checkpoint.bin.gz"
        gzip -9 -n -c "$run/timeseries.csv" > "$dest/timeseries.csv.gz"
        for f in scene.toml log.txt console.txt; do
          if [ -f "$run/$f" ]; then cp "$run/$f" "$dest/$f"; fi
        done
        # The initial bed of a 75 um case goes with it (its final save keeps it).
        f0=frames/particles_000000.vtp
        case "$name" in *-R075*)
          if [ -f "$run/$f0" ]; then mkdir -p "$dest/frames" && gzip -9 -n -c "$run/$f0" > "$dest/$f0.gz"; fi ;;
        esac
        echo "checkpoint of $name kept in $dest"
      fi
    done
    du -sh docs/paper 2>/dev/null | sed 's/^/docs\/paper: /'
    ;;
  *)
    sed -n '2,25p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
    ;;
esac
