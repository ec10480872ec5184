#!/usr/bin/env bash
# cli_test.sh: the command line end to end: exit codes, messages with
# file:line:col, no output file on bad input, outputs that are not
# overwritten by a failed run, and determinism across thread counts.
set -u
DRT=${1:-./drt}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }

# expect STATUS PATTERN -- command...: exit status and a stderr pattern
expect() {
    local want=$1 pat=$2
    shift 2
    "$@" >"$T/out" 2>"$T/err"
    local got=$?
    if [ "$got" != "$want" ]; then bad "$* exited $got, expected $want: $(head -c 300 "$T/err")"; return; fi
    if [ -n "$pat" ] && ! grep -Eq "$pat" "$T/err"; then bad "$*: stderr lacks /$pat/: $(head -c 300 "$T/err")"; return; fi
    ok
}

cat >"$T/good.pbrt" <<'SCENE'
Film "rgb" "integer xresolution" 32 "integer yresolution" 24
Sampler "stratified" "integer pixelsamples" 4
LookAt 0 0 -3 0 0 0 0 1 0
Camera "perspective" "float fov" 45
WorldBegin
LightSource "point" "rgb I" [5 5 5] "point3 from" [0 2 -2]
AreaLightSource "diffuse" "rgb L" [2 2 2]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point3 P" [-0.5 1.5 -0.5 0.5 1.5 -0.5 0.5 1.5 0.5 -0.5 1.5 0.5]
AttributeBegin
Material "diffuse"
Shape "sphere" "float radius" 1
AttributeEnd
SCENE

# A good render writes every output and the stats.
expect 0 "" "$DRT" render "$T/good.pbrt" -o "$T/a.exr" -o "$T/a.png" --stats "$T/a.json" --quiet
[ -s "$T/a.exr" ] && [ -s "$T/a.png" ] && grep -q '"mrays_per_second"' "$T/a.json" && ok || bad "outputs missing"

# Bit-identical for 1 and 2 threads.
expect 0 "" "$DRT" render "$T/good.pbrt" -o "$T/t1.exr" --threads 1 --quiet
expect 0 "" "$DRT" render "$T/good.pbrt" -o "$T/t2.exr" --threads 2 --quiet
# the files differ in their render-time metadata; the pixels must not
same_pixels() { "$DRT" diff "$1" "$2" 2>/dev/null | grep -qx 'max_abs: 0'; }
same_pixels "$T/t1.exr" "$T/t2.exr" && ok || bad "1 and 2 threads differ"

# diff compares colour: a render with --aov variance (9 channels) against
# the same render without (3) reads as equal, with a note on what was left out.
expect 0 "" "$DRT" render "$T/good.pbrt" -o "$T/aov.exr" --threads 1 --aov variance --quiet
expect 0 "6 other channels of '.*aov.exr' left out" "$DRT" diff "$T/aov.exr" "$T/t1.exr"
grep -qx 'max_abs: 0' "$T/out" && ok || bad "diff of an AOV image with its plain render: $(cat "$T/out")"
expect 2 "the channel counts differ" "$DRT" diff --all-channels "$T/aov.exr" "$T/t1.exr"

# Bad input: file:line:col, status 2, the good output untouched.
cp "$T/a.exr" "$T/keep.exr"
printf 'WorldBegin\nShape "sphere" "float radius" -1\n' >"$T/neg.pbrt"
expect 2 "neg.pbrt:2:[0-9]+: error" "$DRT" render "$T/neg.pbrt" -o "$T/a.exr"
cmp -s "$T/a.exr" "$T/keep.exr" && ok || bad "a failed render changed the output"
printf 'WorldBegin\nShape "sphere" "float radius" [1\n' >"$T/open.pbrt"
expect 2 "open.pbrt:2:[0-9]+: error" "$DRT" render "$T/open.pbrt" -o "$T/x.exr"
[ ! -e "$T/x.exr" ] && ok || bad "output written for a bad scene"
expect 2 "nothere.pbrt" "$DRT" render "$T/nothere.pbrt" -o "$T/x.exr"
expect 2 "unknown sampler" "$DRT" render "$T/good.pbrt" -o "$T/x.exr" --sampler nosuch
expect 2 "unknown effect" "$DRT" render "$T/good.pbrt" -o "$T/x.exr" --effects aa,nosuch
expect 2 "empty effect name" "$DRT" render "$T/good.pbrt" -o "$T/x.exr" --effects ""
expect 2 "empty effect name" "$DRT" render "$T/good.pbrt" -o "$T/x.exr" --effects aa,,area
expect 2 "spp" "$DRT" render "$T/good.pbrt" -o "$T/x.exr" --spp 0
expect 2 "cannot write" "$DRT" render "$T/good.pbrt" -o "$T/no/such/dir/x.exr"
# Kill -9 at a random moment, resume: bit-identical pixels to an uninterrupted render.
cat >"$T/slow.pbrt" <<'SCENE'
Film "rgb" "integer xresolution" 240 "integer yresolution" 180
Sampler "sobol" "integer pixelsamples" 64
Integrator "path"
LookAt 0 0 -3 0 0 0 0 1 0
Camera "perspective" "float fov" 45
WorldBegin
LightSource "point" "rgb I" [3 3 3] "point3 from" [1 1.5 -2]
AttributeBegin
AreaLightSource "diffuse" "rgb L" [4 4 4]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point3 P" [-0.5 1.5 -0.5 0.5 1.5 -0.5 0.5 1.5 0.5 -0.5 1.5 0.5]
AttributeEnd
Material "diffuse"
Shape "sphere" "float radius" 1
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point3 P" [-4 -1 -4 -4 -1 4 4 -1 4 4 -1 -4]
SCENE
"$DRT" render "$T/slow.pbrt" -o "$T/full.exr" --threads 2 --quiet
"$DRT" render "$T/slow.pbrt" -o "$T/k.exr" --threads 2 --quiet --checkpoint "$T/k.ckpt" --checkpoint-every 0.1 &
pid=$!
# wait for the first checkpoint, then kill at a random moment after it
for _ in $(seq 300); do [ -s "$T/k.ckpt" ] && break; sleep 0.1; done
sleep "0.$((RANDOM % 10))"
kill -9 "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
if [ -s "$T/k.ckpt" ]; then
    expect 0 "" "$DRT" render "$T/slow.pbrt" -o "$T/k.exr" --threads 1 --quiet --resume "$T/k.ckpt" --checkpoint "$T/k.ckpt"
    same_pixels "$T/full.exr" "$T/k.exr" && ok || bad "kill -9 and resume differs from the uninterrupted render"
else
    bad "no checkpoint written before kill -9"
fi
# A checkpoint from other settings is refused.
expect 2 "another scene or other settings" "$DRT" render "$T/slow.pbrt" -o "$T/k2.exr" --spp 8 --resume "$T/k.ckpt"
# SIGINT: stop within a sample, write a partial image and the checkpoint, exit non-zero.
"$DRT" render "$T/slow.pbrt" -o "$T/int.exr" --quiet --checkpoint "$T/int.ckpt" --checkpoint-every 0.1 2>"$T/interr" &
pid=$!
for _ in $(seq 300); do [ -s "$T/int.ckpt" ] && break; sleep 0.1; done
kill -INT "$pid"
wait "$pid"
st=$?
[ "$st" = 1 ] && [ -s "$T/int.exr" ] && [ -s "$T/int.ckpt" ] && grep -q "interrupted" "$T/interr" && ok ||
    bad "SIGINT: status $st, $(cat "$T/interr")"
if command -v iinfo >/dev/null; then
    iinfo -v "$T/int.exr" | grep -q 'drt:partial: "1"' && ok || bad "partial image not marked partial"
fi
expect 0 "" "$DRT" render "$T/slow.pbrt" -o "$T/int.exr" --quiet --resume "$T/int.ckpt"
same_pixels "$T/full.exr" "$T/int.exr" && ok || bad "SIGINT and resume differs from the uninterrupted render"

# SIGINT in the middle of one huge tile (a 16x16 image at 2^22 spp: minutes of
# work in that tile) stops within a sample, not at the end of the tile.  The
# limit, 30 s, is a hang detector, not a speed measurement.
sed 's/"integer xresolution" 240 "integer yresolution" 180/"integer xresolution" 16 "integer yresolution" 16/' \
    "$T/slow.pbrt" >"$T/tiny.pbrt"
# The signal is sent once the render runs (its first checkpoint is written):
# a background job of a non-interactive shell starts with SIGINT ignored, so
# one sent before drt installs its handler would be lost on a loaded machine.
"$DRT" render "$T/tiny.pbrt" -o "$T/huge.exr" --spp 4194304 --threads 1 --quiet \
    --checkpoint "$T/huge.ckpt" --checkpoint-every 0.1 2>"$T/hugeerr" &
pid=$!
for _ in $(seq 300); do [ -s "$T/huge.ckpt" ] && break; sleep 0.1; done
kill -INT "$pid"
t0=$(date +%s)
for _ in $(seq 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
t1=$(date +%s)
if kill -0 "$pid" 2>/dev/null; then
    kill -9 "$pid"
    bad "SIGINT inside a huge tile: still running after $((t1 - t0)) s"
else
    wait "$pid"
    st=$?
    [ "$st" = 1 ] && ok || bad "SIGINT inside a huge tile: status $st, $(cat "$T/hugeerr")"
fi

expect 2 "unknown command" "$DRT" frobnicate
expect 0 "" "$DRT" info
expect 0 "" "$DRT" effects
expect 0 "" "$DRT" plan

echo "cli: $pass passed, $fail failed"
[ "$fail" = 0 ]
