#!/usr/bin/env bash
# Check that Debian 12's own ParaView (5.11, with Debian's current libexpat1) reads a cohpack
# run's ParaView output, and take a screenshot with the run's open_in_paraview.py.
#
#   bash scripts/check-paraview.sh [OUTDIR [SCREENSHOT.png]]
#   bash scripts/check-paraview.sh --setup-only      # only create / update the ParaView root
#
# OUTDIR is the output folder of a cohpack run (default out/demo in the repository; a relative
# OUTDIR or SCREENSHOT.png is relative to the current folder). When OUTDIR does not exist, as
# scripts/demo.sh does: the missing build packages are installed (scripts/setup.sh), cohpack is
# built into ${COHPACK_BUILD:-build} (only the cohpack target, ${COHPACK_JOBS:-$(nproc)} jobs)
# and `cohpack run scenes/demo.toml --out OUTDIR` is run. SCREENSHOT.png defaults to
# OUTDIR/renders/paraview.png.
#
# Debian's paraview / python3-paraview conflict with libvtk9-dev / python3-vtk9, which cohpack
# builds against, so ParaView lives in a separate Debian root made with debootstrap (minbase,
# bookworm), by default /var/tmp/cohpack-paraview-root (env COHPACK_PV_ROOT). It
# gets the host's Debian mirror and, when the host has them, bookworm-updates and
# bookworm-security, so it has the current libexpat1 (2.5.0-1+deb12u*), on which the bug depends.
# The first run creates it (needs root, or sudo, and network; about 4 min and 2.4 GB); later runs
# only install what is missing (COHPACK_PV_UPDATE=1: also apt-get upgrade the root).
#
# In that root (chroot, with /proc, /dev and OUTDIR bind-mounted, OUTDIR read-only; unmounted on
# exit) it
#   1. opens particles.pvd, contacts.pvd and box.vtp with pvpython and prints the time steps,
#      the points and cells of every time step and the arrays with their ranges for the first
#      and last ones; it fails on any VTK/ParaView reader error, a frame listed in a .pvd that
#      does not exist, or a particle time step with no points;
#   2. runs OUTDIR/open_in_paraview.py under `xvfb-run -a pvpython ... --screenshot FILE` (plain
#      --force-offscreen-rendering segfaults in Debian's build) and fails on any reader error,
#      a non-zero exit or a missing screenshot.
# It prints a summary and exits 0 only when all is well (1: a check failed; 2: bad usage).
#
# Environment: COHPACK_PV_ROOT (the root), COHPACK_PV_UPDATE, COHPACK_BUILD (default build),
# COHPACK_JOBS (build jobs), COHPACK_PV_SIZE (the Xvfb screen, WxH, default 1600x1200).
# shellcheck disable=SC2016,SC2317  # dpkg-query formats are literal; cleanup runs from the trap
set -euo pipefail

caller="$(pwd)"
cd "$(dirname "$0")/.."
repo="$(pwd)"
root="${COHPACK_PV_ROOT:-/var/tmp/cohpack-paraview-root}"
build="${COHPACK_BUILD:-build}"
packages=(paraview python3-paraview xvfb xauth)

setup_only=0
if [[ "${1:-}" == "--setup-only" ]]; then
  setup_only=1
  shift
fi
if [[ "${1:-}" == -h || "${1:-}" == --help ]]; then
  sed -n '2,/^set -euo/p' "$0" | sed '/shellcheck/d; $d; s/^# \{0,1\}//'
  exit 0
fi
if (($# > 2)); then
  echo "usage: $0 [OUTDIR [SCREENSHOT.png]] | --setup-only" >&2
  exit 2
fi
outdir="${1:-$repo/out/demo}"
shot="${2:-}"
case "$outdir" in /*) ;; *) outdir="$caller/$outdir" ;; esac
case "$shot" in /* | "") ;; *) shot="$caller/$shot" ;; esac

as_root=()
if ((EUID != 0)); then
  if ! command -v sudo > /dev/null; then
    echo "error: needs root (or sudo) for debootstrap and chroot" >&2
    exit 2
  fi
  as_root=(sudo)
fi
# Commands run as root inside the ParaView root.
in_root() {
  "${as_root[@]}" chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive "$@"
}

log() { printf '== %s\n' "$*"; }
# Error lines without vtkLogger's time stamps and object addresses, counted.
tidy_errors() {
  sed -E 's/^\( *[0-9.]+s\) \[[^]]*\] *//; s/0x[0-9a-f]+/0x../g' | sort | uniq -c | head -20
}
failures=()
fail() { failures+=("$*"); printf 'FAIL: %s\n' "$*"; }

# ---------------------------------------------------------------------------------------------
# Mounts: bind-mounted into the root for the chroot commands and unmounted on exit.
mounted=()
made_dirs=()  # mount points this script created (removed again once unmounted, if empty)
cleanup() {
  local i d
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do
    "${as_root[@]}" umount "${mounted[i]}" 2> /dev/null ||
      "${as_root[@]}" umount -l "${mounted[i]}" ||
      echo "warning: could not unmount ${mounted[i]}" >&2
  done
  mounted=()
  for ((i = ${#made_dirs[@]} - 1; i >= 0; i--)); do
    d="${made_dirs[i]}"
    mountpoint -q "$d" || "${as_root[@]}" rmdir "$d" 2> /dev/null || true
  done
  made_dirs=()
  [[ -n "${work:-}" && -d "$work" ]] && "${as_root[@]}" rm -rf -- "$work"
  return 0
}
trap cleanup EXIT
trap 'exit 130' INT TERM

bind() {  # bind SRC [ro]: mount SRC at the same path inside the root
  local src="$1" dst="$root$1" p="$root$1" new=()
  while [[ "$p" != "$root" && ! -e "$p" ]]; do
    new=("$p" "${new[@]}")
    p="$(dirname "$p")"
  done
  for p in "${new[@]}"; do
    "${as_root[@]}" mkdir "$p"
    made_dirs+=("$p")
  done
  if mountpoint -q "$dst"; then return 0; fi  # already there (another run of this script)
  "${as_root[@]}" mount --bind "$src" "$dst"
  mounted+=("$dst")
  if [[ "${2:-}" == ro ]]; then "${as_root[@]}" mount -o remount,bind,ro "$dst"; fi
}

# ---------------------------------------------------------------------------------------------
# The host's Debian sources: "URI SUITE" for bookworm, bookworm-updates and bookworm-security,
# from one-line (sources.list, *.list) and deb822 (*.sources) files.
host_sources() {
  local f
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [[ -f "$f" ]] || continue
    awk '$1 == "deb" { i = 2; if ($2 ~ /^\[/) while ($i !~ /\]$/) i++; if ($2 ~ /^\[/) i++;
                       print $i, $(i + 1) }' "$f"
  done
  for f in /etc/apt/sources.list.d/*.sources; do
    [[ -f "$f" ]] || continue
    awk 'function flush() { if (types ~ /(^| )deb( |$)/ && enabled != "no")
                              for (u in uris) for (s in suites) print uris[u], suites[s];
                            types = ""; enabled = ""; delete uris; delete suites }
         /^[ \t]*#/ { next }
         /^[ \t]*$/ { flush(); next }
         { key = tolower($1); sub(/:$/, "", key) }
         key == "types" { types = ""; for (i = 2; i <= NF; i++) types = types " " $i " " }
         key == "enabled" { enabled = tolower($2) }
         key == "uris" { for (i = 2; i <= NF; i++) uris[i] = $i }
         key == "suites" { for (i = 2; i <= NF; i++) suites[i] = $i }
         END { flush() }' "$f"
  done
}

write_root_sources() {
  local mirror="" updates="" security="" uri suite
  while read -r uri suite; do
    case "$suite" in
      bookworm) [[ -z "$mirror" ]] && mirror="$uri" ;;
      bookworm-updates) [[ -z "$updates" ]] && updates="$uri" ;;
      bookworm-security | bookworm/updates) [[ -z "$security" ]] && security="$uri" ;;
    esac
  done < <(host_sources | sort -u)
  mirror="${mirror:-http://deb.debian.org/debian}"
  {
    echo "# written by cohpack scripts/check-paraview.sh from the host's /etc/apt/sources.list*"
    echo "deb $mirror bookworm main"
    [[ -n "$updates" ]] && echo "deb $updates bookworm-updates main"
    [[ -n "$security" ]] && echo "deb $security bookworm-security main"
  } | "${as_root[@]}" tee "$root/etc/apt/sources.list" > /dev/null
  echo "$mirror"
}

setup_root() {
  local t0=$SECONDS mirror
  if [[ ! -f "$root/.cohpack-debootstrap-done" ]]; then
    if [[ -d "$root" && -n "$(ls -A "$root" 2> /dev/null)" && ! -x "$root/usr/bin/apt-get" ]]; then
      echo "error: $root exists but is not a finished debootstrap root; remove it" \
        "(check nothing is mounted under it: findmnt -R $root) and run again" >&2
      exit 1
    fi
    if ! command -v debootstrap > /dev/null; then
      log "installing debootstrap on the host"
      "${as_root[@]}" apt-get update -q
      "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap
    fi
    mirror="$(host_sources | awk '$2 == "bookworm" { print $1; exit }')"
    mirror="${mirror:-http://deb.debian.org/debian}"
    log "debootstrap --variant=minbase bookworm $root $mirror"
    "${as_root[@]}" mkdir -p "$root"
    "${as_root[@]}" debootstrap --variant=minbase bookworm "$root" "$mirror"
    "${as_root[@]}" touch "$root/.cohpack-debootstrap-done"
  fi
  bind /proc
  bind /dev
  mirror="$(write_root_sources)"
  "${as_root[@]}" cp -L /etc/resolv.conf "$root/etc/resolv.conf" 2> /dev/null || true
  # No daemons are started by package scripts inside the root.
  printf '#!/bin/sh\nexit 101\n' | "${as_root[@]}" tee "$root/usr/sbin/policy-rc.d" > /dev/null
  "${as_root[@]}" chmod 755 "$root/usr/sbin/policy-rc.d"

  local missing=() p
  for p in "${packages[@]}"; do
    [[ "$(in_root dpkg-query -W -f='${Status}' "$p" 2> /dev/null || true)" == "install ok installed" ]] ||
      missing+=("$p")
  done
  if ((${#missing[@]})) || [[ ! -f "$root/.cohpack-paraview-done" || -n "${COHPACK_PV_UPDATE:-}" ]]; then
    log "installing in the root: ${missing[*]:-(updates)}"
    in_root apt-get update -q
    in_root apt-get -y -q upgrade  # debootstrap's base packages to the current point release
    if ((${#missing[@]})); then
      in_root apt-get install -y -q --no-install-recommends "${missing[@]}"
    fi
    in_root apt-get clean
    "${as_root[@]}" touch "$root/.cohpack-paraview-done"
    log "root ready in $((SECONDS - t0)) s"
  fi
  log "ParaView root: $root (mirror $mirror)"
  printf '   %s\n' "$(grep -v '^#' "$root/etc/apt/sources.list" | paste -sd ';' -)"
  in_root dpkg-query -W -f='   root: ${Package} ${Version}\n' paraview libexpat1 2> /dev/null || true
  dpkg-query -W -f='   host: ${Package} ${Version}\n' libexpat1 2> /dev/null || true
}

setup_root
if ((setup_only)); then exit 0; fi

# ---------------------------------------------------------------------------------------------
# The run to check.
if [[ ! -d "$outdir" ]]; then
  log "$outdir does not exist: building cohpack into $build and running scenes/demo.toml"
  bash scripts/setup.sh
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
  cmake --build "$build" --target cohpack -j "${COHPACK_JOBS:-$(nproc)}"
  "$build/cohpack" run scenes/demo.toml --out "$outdir"
fi
outdir="$(cd "$outdir" && pwd -P)"
[[ -z "$shot" ]] && shot="$outdir/renders/paraview.png"
for f in particles.pvd open_in_paraview.py; do
  if [[ ! -f "$outdir/$f" ]]; then
    echo "error: $outdir/$f does not exist: not a cohpack run folder" >&2
    exit 2
  fi
done
bind "$outdir" ro
work="$(mktemp -d "$root/tmp/cohpack-pv-check.XXXXXX")"
chmod 755 "$work"
wroot="${work#"$root"}"  # the same folder as seen inside the root

# Reader errors in pvpython's console output: VTK's "ERROR: In ..." and vtkLogger "ERR|" lines,
# expat's "Error parsing XML", any vtkXML*Reader/Parser message, crashes and Python tracebacks.
error_pattern='ERROR|ERR\||Error parsing|vtkXML[A-Za-z]*(Reader|Parser)|Segmentation fault'
error_pattern+='|core dumped|Traceback|[Cc]annot read'

cat > "$work/check_series.py" << 'PY'
# Opens a cohpack run's ParaView files with ParaView's readers; prints what ParaView sees.
import os
import sys
import xml.etree.ElementTree as ET

from paraview.simple import *
from paraview import servermanager
from paraview.vtk import vtkCommand, vtkOutputWindow  # noqa: F401

out = sys.argv[1]
problems = []
errors = []
summary = []


def on_error(obj, event, *args):
    errors.append(event)


try:  # VTK's error messages, wherever they come from (they are also on stderr)
    win = vtkOutputWindow.GetInstance()
    win.AddObserver('ErrorEvent', on_error)
except Exception as e:  # noqa: BLE001
    print('note: cannot observe vtkOutputWindow:', e)


def fmt(x):
    return '%.6g' % x


def describe_arrays(data):
    lines = []
    for kind, fields in (('point', data.GetPointData()), ('cell', data.GetCellData()),
                         ('field', data.GetFieldData())):
        for i in range(fields.GetNumberOfArrays()):
            a = fields.GetAbstractArray(i)
            name = a.GetName()
            nc = a.GetNumberOfComponents()
            if hasattr(a, 'GetRange') and a.GetNumberOfTuples() > 0:
                if nc == 1:
                    r = a.GetRange(0)
                    rng = '[%s, %s]' % (fmt(r[0]), fmt(r[1]))
                else:
                    comps = ', '.join('[%s, %s]' % (fmt(a.GetRange(c)[0]), fmt(a.GetRange(c)[1]))
                                      for c in range(nc))
                    m = a.GetRange(-1)
                    rng = '|.| [%s, %s]; components %s' % (fmt(m[0]), fmt(m[1]), comps)
            else:
                rng = '(empty)' if a.GetNumberOfTuples() == 0 else ''
            lines.append('      %-5s %-18s %s x%d %s %s' % (kind, name, a.GetDataTypeAsString(), nc,
                                                           a.GetNumberOfTuples(), rng))
    return lines


def leaves(data):
    if data is None:
        return []
    if data.IsA('vtkCompositeDataSet'):
        it = data.NewIterator()
        it.InitTraversal()
        out = []
        while not it.IsDoneWithTraversal():
            out.append(it.GetCurrentDataObject())
            it.GoToNextItem()
        return out
    return [data]


def pvd_entries(pvd):
    root = ET.parse(pvd).getroot()
    return [(float(d.get('timestep')), d.get('file')) for d in root.iter('DataSet')]


def check_series(name, need_points):
    pvd = os.path.join(out, name)
    if not os.path.exists(pvd):
        problems.append('%s does not exist' % pvd)
        return
    entries = pvd_entries(pvd)
    missing = [f for _, f in entries if not os.path.exists(os.path.join(out, f))]
    for f in missing:
        problems.append('%s lists %s, which does not exist' % (name, f))
    n_err = len(errors)
    reader = PVDReader(FileName=pvd)
    times = list(reader.TimestepValues) if hasattr(reader.TimestepValues, '__len__') else \
        [reader.TimestepValues]
    print('%s: %d entries in the file, %d time steps in ParaView'
          % (name, len(entries), len(times)))
    print('  times [s]:', ' '.join(fmt(t) for t in times))
    if len(times) != len(entries):
        problems.append('%s: %d entries but ParaView sees %d time steps' % (name, len(entries),
                                                                            len(times)))
    algo = reader.GetClientSideObject()
    points, cells = [], []
    for k, t in enumerate(times):
        reader.UpdatePipeline(t)
        data = leaves(algo.GetOutputDataObject(0))
        npts = sum(d.GetNumberOfPoints() for d in data)
        ncells = sum(d.GetNumberOfCells() for d in data)
        dtime = ''
        for d in data:
            fd = d.GetFieldData().GetArray('TimeValue')
            if fd is not None:
                dtime = ' (TimeValue %s)' % fmt(fd.GetTuple1(0))
        points.append(npts)
        cells.append(ncells)
        print('  step %3d  t = %-10s %6d points %6d cells%s' % (k, fmt(t), npts, ncells, dtime))
        if k in (0, len(times) - 1):
            for d in data:
                for line in describe_arrays(d):
                    print(line)
        if need_points and npts == 0:
            problems.append('%s: time step %d (t = %s) has no points' % (name, k, fmt(t)))
    if len(errors) > n_err:
        problems.append('%s: %d VTK error message(s) while reading' % (name, len(errors) - n_err))
    if times:
        summary.append('%s: %d time steps, t = %s..%s s, points %d..%d, cells %d..%d'
                       % (name, len(times), fmt(times[0]), fmt(times[-1]), min(points),
                          max(points), min(cells), max(cells)))
    Delete(reader)


check_series('particles.pvd', True)
check_series('contacts.pvd', False)

box = os.path.join(out, 'box.vtp')
if os.path.exists(box):
    n_err = len(errors)
    r = XMLPolyDataReader(FileName=[box])
    r.UpdatePipeline()
    d = r.GetClientSideObject().GetOutputDataObject(0)
    print('box.vtp: %d points %d cells' % (d.GetNumberOfPoints(), d.GetNumberOfCells()))
    for line in describe_arrays(d):
        print(line)
    b = d.GetBounds()
    print('  bounds [m]: x %s..%s y %s..%s z %s..%s' % tuple(fmt(v) for v in b))
    summary.append('box.vtp: %d points, %d cells, %s x %s x %s m'
                   % (d.GetNumberOfPoints(), d.GetNumberOfCells(), fmt(b[1] - b[0]),
                      fmt(b[3] - b[2]), fmt(b[5] - b[4])))
    if d.GetNumberOfPoints() == 0:
        problems.append('box.vtp has no points')
    if len(errors) > n_err:
        problems.append('box.vtp: VTK error message(s) while reading')
else:
    problems.append('box.vtp does not exist')

for line in summary:
    print('SUMMARY', line)
for p in problems:
    print('PROBLEM:', p)
sys.exit(1 if problems else 0)
PY

# ---------------------------------------------------------------------------------------------
log "1. reading $outdir with ParaView's readers (pvpython)"
set +e
in_root pvpython --no-mpi "$wroot/check_series.py" "$outdir" 2> >(tee "$work/read.err" >&2) |
  tee "$work/read.out"
read_rc=${PIPESTATUS[0]}
set -e
if ((read_rc != 0)); then fail "reading the series: pvpython exited with $read_rc"; fi
if grep -Eq "$error_pattern" "$work/read.err" "$work/read.out"; then
  fail "reader error messages while reading the series:"
  grep -Eh "$error_pattern" "$work/read.err" "$work/read.out" | tidy_errors
fi

log "2. $outdir/open_in_paraview.py under xvfb-run -a pvpython --screenshot"
size="${COHPACK_PV_SIZE:-1600x1200}"
# On a loaded machine pvpython can reach for the display before Xvfb is up ("bad X server
# connection", seen while CI ran beside it): that, and only that, is tried again, up to 3 times.
for attempt in 1 2 3; do
  set +e
  in_root xvfb-run -a -s "-screen 0 ${size}x24" pvpython --no-mpi "$outdir/open_in_paraview.py" \
    --screenshot "$wroot/shot.png" > >(tee "$work/shot.out") 2> >(tee "$work/shot.err" >&2)
  shot_rc=$?
  set -e
  sleep 0.2  # let the tee processes finish
  if ((shot_rc == 0)) || ! grep -q "bad X server connection" "$work/shot.err" "$work/shot.out"; then
    break
  fi
  echo "(X server not ready for pvpython, attempt $attempt of 3)"
  sleep 2
done
if ((shot_rc != 0)); then fail "open_in_paraview.py exited with $shot_rc"; fi
if grep -Eq "$error_pattern" "$work/shot.err" "$work/shot.out"; then
  fail "reader error messages in open_in_paraview.py:"
  grep -Eh "$error_pattern" "$work/shot.err" "$work/shot.out" | tidy_errors
fi
shot_info="none"
if [[ -s "$work/shot.png" ]]; then
  mkdir -p "$(dirname "$shot")"
  cp "$work/shot.png" "$shot"
  shot_info="$shot ($(stat -c %s "$shot") bytes$(command -v file > /dev/null && file -b "$shot" |
    grep -o '[0-9]* x [0-9]*' | sed 's/^/, /'))"
else
  fail "open_in_paraview.py saved no screenshot"
fi

# ---------------------------------------------------------------------------------------------
echo
log "summary for $outdir"
sed -n 's/^SUMMARY /   /p' "$work/read.out"
echo "   ParaView $(in_root dpkg-query -W -f='${Version}' paraview)," \
  "libexpat1 $(in_root dpkg-query -W -f='${Version}' libexpat1) (in $root)"
echo "   screenshot: $shot_info"
if ((${#failures[@]})); then
  echo "   FAILED (${#failures[@]}):"
  printf '     - %s\n' "${failures[@]}"
  exit 1
fi
echo "   OK: ParaView reads every frame, and open_in_paraview.py ran cleanly"
exit 0
