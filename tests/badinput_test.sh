#!/usr/bin/env bash
# badinput_test.sh: the bad-input table of issue 8.  Hostile scene files and
# command lines never crash or hang drt, are refused with exit status 2 and a
# message "file:line:col: error: ..." naming the right file and line, leave
# no output file behind, and do not touch an output that already exists.
# The fixtures are in tests/data/bad/ (line 7 of most of them is the case:
# lines 1-6 are the same small, valid header).
#
#   bash tests/badinput_test.sh [DRT]      (default ./drt; run from the repository root)
#
# The kinds of case:
#   bad    NAME LOC REGEX ARGS...  exit 2, an error at LOC whose text matches REGEX
#                                  (grep -E, case-insensitive), no output, the kept
#                                  output unchanged, done in LIMIT seconds;
#   fast   SECS NAME LOC REGEX ARGS...  `bad`, and refused within FAST_MS of drt's
#                                  start-up (killed, as hung, after SECS);
#   warn   NAME LOC REGEX ARGS...  exit 0, a warning at LOC matching REGEX, an image;
#   either NAME LOC REGEX ARGS...  where drt may reasonably refuse (as `bad`) or
#                                  accept (exit 0 and an image); never a crash.
# LOC is FILE:LINE (the line is checked and the column must lie on that line),
# FILE (any line, or none), or - (a command-line error: "drt: error: ...").
# ARGS follow `drt render`; every run adds -o TMP/out.exr -o TMP/keep.exr
# (keep.exr is a good image made first) and, except for `warn`, --quiet.
set -u
DRT=${1:-./drt}
BAD=tests/data/bad
T=$(mktemp -d)
trap 'chmod -R u+w "$T" 2>/dev/null; rm -rf "$T"' EXIT
pass=0
fail=0
LIMIT=60        # seconds before a run counts as hung (it is killed)
FAST_MS=5000    # "quickly", for the cases that must be refused before any work: this
                # long beyond drt's own start-up (BASE_MS, measured below), as the
                # libraries drt loads take seconds to start on a loaded machine
BASE_MS=0

ms=0
say_pass() { pass=$((pass + 1)); printf 'PASS  %s [%d ms]%s\n' "$1" "$ms" "${2:+  $2}"; }
say_fail() { fail=$((fail + 1)); printf 'FAIL  %s [%d ms]: %s\n' "$1" "$ms" "$2"; }

if [ ! -x "$DRT" ]; then
    echo "badinput: $DRT is not an executable"
    echo "badinput: 0 passed, 1 failed"
    exit 1
fi

# The good image every failing run must leave alone.
"$DRT" render "$BAD/ok.pbrt" -o "$T/good.exr" --quiet >"$T/err" 2>&1
if [ ! -s "$T/good.exr" ]; then
    echo "badinput: cannot render $BAD/ok.pbrt: $(head -c 400 "$T/err")"
    echo "badinput: 0 passed, 1 failed"
    exit 1
fi
touch "$T/regular"          # a regular file, used as a directory below
mkdir "$T/dir.exr"          # a directory, used as an output file below

# run LIMIT ARGS...: runs drt render ARGS with the two outputs; sets rc, ms.
run() {
    local limit=$1
    shift
    rm -f "$T/out.exr"
    cp "$T/good.exr" "$T/keep.exr"
    local t0 t1
    t0=$(date +%s%N)
    # (in a subshell, so that the shell's "Segmentation fault" notice goes nowhere)
    (timeout -s KILL "$limit" "$DRT" render "$@" -o "$T/out.exr" -o "$T/keep.exr" >"$T/stdout" 2>"$T/err"
     exit $?) 2>/dev/null
    rc=$?
    t1=$(date +%s%N)
    ms=$(((t1 - t0) / 1000000))
}

# crashed NAME LIMIT: true (and a FAIL) when the last run died on a signal or hung.
crashed() {
    if [ "$rc" = 137 ] && [ "$ms" -ge $(($2 * 1000 - 500)) ]; then
        say_fail "$1" "hung: killed after $2 s"
        return 0
    fi
    if [ "$rc" -ge 128 ]; then
        say_fail "$1" "crashed: exit $rc (signal $((rc - 128))): $(tail -c 300 "$T/err")"
        return 0
    fi
    return 1
}

# located KIND LOC REGEX: stderr has a KIND ("error" or "warning") at LOC whose
# message matches REGEX; sets why on failure.
located() {
    local kind=$1 loc=$2 re=$3 file line lines l col text
    if [ "$loc" = - ]; then
        lines=$(grep -E "(^|: )$kind: " "$T/err")
    elif [[ $loc =~ ^(.*):([0-9]+)$ ]]; then
        file=${BASH_REMATCH[1]}
        line=${BASH_REMATCH[2]}
        lines=$(grep -F "$file:$line:" "$T/err" | grep -E "^[^ ]*:$line:[0-9]+: $kind: ")
        if [ -z "$lines" ]; then
            why="no '$file:$line:COL: $kind:' in: $(head -c 400 "$T/err")"
            return 1
        fi
        # The column must lie on the line (or just past its end).
        l=$(printf '%s\n' "$lines" | grep -iE -- "$re" | head -n 1)
        col=$(printf '%s\n' "$l" | sed -E "s|^.*:$line:([0-9]+): $kind: .*|\1|")
        text=$(sed -n "${line}p" "$file" 2>/dev/null | tr -d '\000')
        if [ -n "$l" ] && { [ "$col" -lt 1 ] || [ "$col" -gt $((${#text} + 1)) ]; }; then
            why="column $col is not on line $line (${#text} characters): $l"
            return 1
        fi
    else
        file=$loc
        lines=$(grep -F "$file" "$T/err" | grep -E "$kind: ")
        if [ -z "$lines" ]; then
            why="no $kind naming '$file' in: $(head -c 400 "$T/err")"
            return 1
        fi
    fi
    if [ -z "$lines" ]; then
        why="no '$kind:' line in: $(head -c 400 "$T/err")"
        return 1
    fi
    if ! printf '%s\n' "$lines" | grep -iqE -- "$re"; then
        why="the $kind does not match /$re/: $(printf '%s' "$lines" | head -c 400)"
        return 1
    fi
    return 0
}

# untouched: no out.exr, no temporary beside it, keep.exr as it was.
untouched() {
    if [ -e "$T/out.exr" ]; then why="an output was written for a failing run"; return 1; fi
    if ! cmp -s "$T/keep.exr" "$T/good.exr"; then why="a failing run changed an existing output"; return 1; fi
    local stray
    stray=$(ls -A "$T" | grep -vxE 'good\.exr|keep\.exr|regular|dir\.exr|err|stdout')
    if [ -n "$stray" ]; then why="left behind: $stray"; return 1; fi
    return 0
}

refused() { # NAME LOC REGEX
    why=""
    if [ "$rc" = 0 ]; then
        why="exit 0, expected 2: drt accepted it$([ -s "$T/out.exr" ] && echo " and wrote an image")"
        return 1
    fi
    if [ "$rc" != 2 ]; then why="exit $rc, expected 2: $(head -c 400 "$T/err")"; return 1; fi
    located error "$2" "$3" || return 1
    untouched || return 1
    return 0
}

bad() {
    local name=$1 loc=$2 re=$3
    shift 3
    run "$LIMIT" "$@" --quiet
    crashed "$name" "$LIMIT" && return
    if refused "$name" "$loc" "$re"; then say_pass "$name" "$(grep -m1 'error:' "$T/err")"; else say_fail "$name" "$why"; fi
}

# fast LIMIT_S NAME LOC REGEX ARGS...: `bad` that must also finish in FAST_MS
# (and is killed after LIMIT_S, for cases known to hang).
fast() {
    local limit=$1 name=$2 loc=$3 re=$4
    shift 4
    run "$limit" "$@" --quiet
    crashed "$name" "$limit" && return
    if ! refused "$name" "$loc" "$re"; then say_fail "$name" "$why"; return; fi
    if [ "$ms" -gt $((FAST_MS + BASE_MS)) ]; then
        say_fail "$name" "refused, but only after $ms ms (limit $FAST_MS ms + $BASE_MS ms start-up)"
        return
    fi
    say_pass "$name" "$(grep -m1 'error:' "$T/err")"
}

warn() {
    local name=$1 loc=$2 re=$3
    shift 3
    run "$LIMIT" "$@"
    crashed "$name" "$LIMIT" && return
    why=""
    if [ "$rc" != 0 ]; then say_fail "$name" "exit $rc, expected 0 and a warning: $(head -c 400 "$T/err")"; return; fi
    if ! located warning "$loc" "$re"; then say_fail "$name" "$why"; return; fi
    if [ ! -s "$T/out.exr" ]; then say_fail "$name" "no image written"; return; fi
    say_pass "$name" "$(grep -m1 -iE -- "$re" "$T/err")"
}

either() {
    local name=$1 loc=$2 re=$3
    shift 3
    run "$LIMIT" "$@" --quiet
    crashed "$name" "$LIMIT" && return
    if [ "$rc" = 0 ]; then
        if [ -s "$T/out.exr" ]; then say_pass "$name" "accepted, image written"; else say_fail "$name" "exit 0 but no image"; fi
        return
    fi
    if refused "$name" "$loc" "$re"; then say_pass "$name" "refused: $(grep -m1 'error:' "$T/err")"; else say_fail "$name" "$why"; fi
}

# drt's start-up: a run that fails on its first directive.
run "$LIMIT" "$BAD/unterminated_string.pbrt" --quiet
BASE_MS=$ms
echo "badinput: drt starts and refuses a scene in $BASE_MS ms"

S=$BAD
# ---- Syntax ----
bad  "unterminated string"           $S/unterminated_string.pbrt:7      "unterminated string"   $S/unterminated_string.pbrt
bad  "unterminated string at EOF"    $S/unterminated_string_eof.pbrt:8  "unterminated string"   $S/unterminated_string_eof.pbrt
bad  "unterminated bracket"          $S/unterminated_bracket.pbrt:7     "unterminated '\\['"     $S/unterminated_bracket.pbrt
bad  "unterminated bracket at EOF"   $S/unterminated_bracket_eof.pbrt:7 "unterminated '\\['"     $S/unterminated_bracket_eof.pbrt
warn "unknown directive (warning)"   $S/unknown_directive.pbrt:7        "unknown directive 'Frobnicate'" $S/unknown_directive.pbrt
bad  "UTF-16 file"                   $S/utf16.pbrt:1                    "UTF-16"                $S/utf16.pbrt
bad  "binary garbage"                $S/binary_garbage.pbrt             "error"                 $S/binary_garbage.pbrt
# An image given as the scene: today every chunk is an "unknown directive"
# warning and drt renders pbrt's default (black, 1280x720) scene with exit 0.
bad  "image file given as the scene" $S/image_as_scene.png:1           "."                     $S/image_as_scene.png --spp 1
bad  "NUL byte in a directive"       $S/nul_byte.pbrt:1                 "."                     $S/nul_byte.pbrt --spp 1
bad  "NUL byte in a string"          $S/nul_in_string.pbrt:2            "."                     $S/nul_in_string.pbrt --spp 1
warn "AttributeEnd without AttributeBegin" $S/attribute_end_unbalanced.pbrt:7 "AttributeEnd"      $S/attribute_end_unbalanced.pbrt
# ---- Types and counts ----
bad  "wrong type (float radius \"abc\")"    $S/wrong_type.pbrt:7       "expects numbers"       $S/wrong_type.pbrt
bad  "wrong declared type (string radius)"  $S/wrong_type_decl.pbrt:7  "must be float"         $S/wrong_type_decl.pbrt
bad  "wrong count (rgb with 2 values)"      $S/wrong_count.pbrt:7      "multiple of 3"         $S/wrong_count.pbrt
bad  "index count not a multiple of 3"      $S/index_count.pbrt:7      "multiple of 3"         $S/index_count.pbrt
# ---- Numbers ----
bad  "NaN parameter"                 $S/nan_param.pbrt:7                "not a number"          $S/nan_param.pbrt
bad  "NaN in rgb"                    $S/nan_rgb.pbrt:7                  "not a number"          $S/nan_rgb.pbrt
bad  "NaN in Translate"              $S/nan_translate.pbrt:7            "expects a number"      $S/nan_translate.pbrt
bad  "inf parameter"                 $S/inf_param.pbrt:7                "not a number"          $S/inf_param.pbrt
bad  "1e999 parameter"               $S/huge_param.pbrt:7               "out of range"          $S/huge_param.pbrt
bad  "1e39 (beyond float) parameter" $S/float_overflow_param.pbrt:7     "out of range"          $S/float_overflow_param.pbrt
bad  "-1e999 in Translate"           $S/huge_translate.pbrt:7           "out of range"          $S/huge_translate.pbrt
bad  "transform overflows to inf"    $S/overflow_transform.pbrt:8       "not finite|overflow"   $S/overflow_transform.pbrt
either "singular Scale 0 0 0 on a shape" $S/singular_scale.pbrt:7       "singular"              $S/singular_scale.pbrt
either "mesh vertex overflowing under Scale" $S/nan_mesh_P.pbrt         "finite|overflow"       $S/nan_mesh_P.pbrt
# An instance whose transform has no (float) inverse: Embree maps rays into
# the instance with it, and Debian's Embree asserts ray.valid() (abort).
either "instance with a singular transform" $S/instance_singular.pbrt:11 "singular|invert" $S/instance_singular.pbrt
either "instance scaled by 1e-30"    $S/instance_tiny.pbrt:11           "singular|invert"       $S/instance_tiny.pbrt
# Rays Embree refuses: its ray.valid() (asserted in Debian's build) wants
# origins and directions within +-1.8e18 (FLT_LARGE) and finite.
either "camera 1e19 from the origin"  $S/camera_far.pbrt:4              "camera|large|range"    $S/camera_far.pbrt
either "lensradius 1e30, focaldistance 1e-30" $S/lens_huge.pbrt:4       "lens|focal|large"      $S/lens_huge.pbrt
either "screenwindow +-3e38"          $S/screenwindow_huge.pbrt:4       "screenwindow|large"    $S/screenwindow_huge.pbrt
# ---- Values ----
bad  "negative sphere radius"        $S/negative_radius.pbrt:7          "negative"              $S/negative_radius.pbrt
bad  "negative disk radius"          $S/negative_disk_radius.pbrt:7     "negative"              $S/negative_disk_radius.pbrt
bad  "zero resolution"               $S/zero_resolution.pbrt:1          "resolution"            $S/zero_resolution.pbrt
bad  "negative resolution"           $S/negative_resolution.pbrt:1      "resolution"            $S/negative_resolution.pbrt
bad  "resolution beyond 32 bits"     $S/int_overflow_resolution.pbrt:1  "32-bit"                $S/int_overflow_resolution.pbrt
fast 30 "absurd resolution 1000000x1000000" $S/absurd_resolution.pbrt:1 "too large"           $S/absurd_resolution.pbrt
bad  "spp 0 in the file"             $S/spp_zero.pbrt:2                 "at least 1 sample"     $S/spp_zero.pbrt
bad  "spp 0 (stratified ysamples 0)" $S/spp_zero_stratified.pbrt:2      "at least 1 sample"     $S/spp_zero_stratified.pbrt
bad  "negative spp"                  $S/spp_negative.pbrt:2             "at least 1 sample"     $S/spp_negative.pbrt
# pixelsamples 2^31-1 is accepted and renders "forever" (SIGTERM waits for
# the tile); the CLI refuses --spp above 2^24.
fast 10 "absurd spp 2147483647 in the file" $S/spp_absurd.pbrt:2        "sample"                $S/spp_absurd.pbrt
bad  "spp 0 on the command line"     -                                  "spp"                   $S/ok.pbrt --spp 0
# maxdepth 100000 between two perfect mirrors: refuse (or clamp) it, never
# overflow the stack.
either "maxdepth 100000 between mirrors" $S/maxdepth_mirrors.pbrt:5     "maxdepth|depth"        $S/maxdepth_mirrors.pbrt
# ---- Files ----
bad  "missing Include"               $S/missing_include.pbrt:7          "no-such-file.pbrt"     $S/missing_include.pbrt
bad  "Include cycle (a -> b -> a)"   $S/include_cycle_b.pbrt:2          "cycle"                 $S/include_cycle_a.pbrt
bad  "Include of itself"             $S/include_self.pbrt:7             "cycle"                 $S/include_self.pbrt
bad  "Include of a directory"        $S/include_directory.pbrt:7        "directory"             $S/include_directory.pbrt
bad  "missing scene file"            -                                  "no-such-scene.pbrt"    $S/no-such-scene.pbrt
bad  "scene is a directory"          -                                  "directory"             $S/
# The issue's table: an empty file is refused with a clear message (exit 2).
# drt 0.1 renders pbrt's default scene: a black 1280x720 image, no warning.
bad  "empty file"                    $S/empty.pbrt                      "empty"                 $S/empty.pbrt --spp 1
either "comment-only file"           $S/comment_only.pbrt               "empty"                 $S/comment_only.pbrt --spp 1
either "WorldBegin only"             $S/world_only.pbrt                 "empty|nothing"         $S/world_only.pbrt --spp 1
# ---- Textures ----
bad  "imagemap file not an image"    $S/texture_not_image.pbrt:7        "notamesh.ply"          $S/texture_not_image.pbrt
bad  "imagemap unknown wrap mode"    $S/texture_bad_wrap.pbrt:8         "wrap mode"             $S/texture_bad_wrap.pbrt
bad  "environment map not square"    $S/envmap_not_square.pbrt:6        "square"                $S/envmap_not_square.pbrt
bad  "normal map file missing"       $S/normalmap_missing.pbrt:7        "no-such-normals.png"   $S/normalmap_missing.pbrt
bad  "normal map not an image"       $S/normalmap_not_image.pbrt:7      "notamesh.ply"          $S/normalmap_not_image.pbrt
# ---- Meshes ----
bad  "missing plymesh file"          $S/missing_plymesh.pbrt:7          "no-such-mesh.ply"      $S/missing_plymesh.pbrt
bad  "plymesh is a directory"        $S/plymesh_directory.pbrt:7        "directory"             $S/plymesh_directory.pbrt
bad  "plymesh not a PLY"             $S/plymesh_notamesh.pbrt:7         "notamesh.ply"          $S/plymesh_notamesh.pbrt
bad  "plymesh empty file"            $S/plymesh_empty.pbrt:7            "empty.ply"             $S/plymesh_empty.pbrt
bad  "plymesh index out of range"    $S/plymesh_index_range.pbrt:7      "range"                 $S/plymesh_index_range.pbrt
bad  "plymesh NaN vertex"            $S/plymesh_nan.pbrt:7              "finite"                $S/plymesh_nan.pbrt
# 99999999 vertices declared in a 170-byte file: Assimp loops (minutes, GBs).
fast 10 "plymesh header lies (truncated)" $S/plymesh_truncated.pbrt:7   "truncated.ply"         $S/plymesh_truncated.pbrt
bad  "trianglemesh index out of range" $S/index_range.pbrt:7            "out of range"          $S/index_range.pbrt
bad  "trianglemesh negative index"   $S/index_negative.pbrt:7           "out of range"          $S/index_negative.pbrt
# Degenerate (zero-area) triangles are dropped with a warning; an inline mesh
# left with none is skipped with a warning.  A PLY left with none is refused
# (mesh.h: "it holds no triangles"): both are accepted here, a crash is not.
warn "degenerate triangle dropped"   $S/degenerate_some.pbrt:7          "degenerate"            $S/degenerate_some.pbrt
warn "all triangles degenerate"      $S/degenerate_all.pbrt:7           "degenerate"            $S/degenerate_all.pbrt
either "plymesh all degenerate"      $S/plymesh_degenerate.pbrt:7       "area|degenerate"       $S/plymesh_degenerate.pbrt
# ---- Names ----
warn "unknown sampler in the file (warning)" $S/unknown_sampler.pbrt:2  "no sampler 'nosuch'"   $S/unknown_sampler.pbrt
# pbrt-v4 refuses an unknown filter; the brief asked for a warning, the issue
# for exit 2.  drt refuses it: either is accepted, with its location.
either "unknown filter in the file"  $S/unknown_filter.pbrt:3           "nosuchfilter"          $S/unknown_filter.pbrt
bad  "unknown sampler on the CLI"    -                                  "unknown sampler 'nosuch'" $S/ok.pbrt --sampler nosuch
bad  "unknown effect on the CLI"     -                                  "unknown effect 'nosuch'"  $S/ok.pbrt --effects nosuch
bad  "unknown effect in a list"      -                                  "unknown effect 'nosuch'"  $S/ok.pbrt --effects aa,nosuch
# ---- Outputs ----
bad  "output directory missing"      -                                  "cannot write"          $S/ok.pbrt -o /nonexistent/dir/x.exr
bad  "output parent is a regular file" -                                "not a directory"       $S/ok.pbrt -o "$T/regular/x.exr"
bad  "output is a directory"         -                                  "directory"             $S/ok.pbrt -o "$T/dir.exr"
bad  "output format unknown"         -                                  "unknown image format"  $S/ok.pbrt -o "$T/x.xyz"
if [ "$(id -u)" != 0 ]; then
    mkdir "$T/ro" && chmod 555 "$T/ro"
    bad "output directory read-only" -                                  "cannot write|denied"   $S/ok.pbrt -o "$T/ro/x.exr"
    chmod 755 "$T/ro" && rmdir "$T/ro"
else
    echo "SKIP  output directory read-only (running as root)"
fi

# ---- A film too big for memory: refused before the render, quickly ----
# (under a 3 GiB address-space limit; not for sanitizer builds, which reserve
# terabytes of shadow memory)
if nm -D "$DRT" 2>/dev/null | grep -q __asan_init || ldd "$DRT" 2>/dev/null | grep -q libasan; then
    echo "SKIP  film too big for memory (sanitizer build)"
else
    name="film too big for memory (16384x16384 in 3 GiB)"
    printf 'Film "rgb" "integer xresolution" 16384 "integer yresolution" 16384\nSampler "halton" "integer pixelsamples" 1\nCamera "perspective"\nWorldBegin\nShape "sphere"\n' >"$T/big.pbrt"
    cp "$T/good.exr" "$T/keep.exr"
    t0=$(date +%s%N)
    (ulimit -v 3145728 && exec timeout -s KILL 60 "$DRT" render "$T/big.pbrt" -o "$T/out.exr" -o "$T/keep.exr" --quiet) >"$T/stdout" 2>"$T/err"
    rc=$?
    ms=$((($(date +%s%N) - t0) / 1000000))
    rm -f "$T/big.pbrt"
    if crashed "$name" 60; then
        :
    elif [ "$rc" != 1 ] && [ "$rc" != 2 ]; then
        say_fail "$name" "exit $rc: $(head -c 300 "$T/err")"
    elif ! grep -qiE 'memory|too large' "$T/err"; then
        say_fail "$name" "no clear message: $(head -c 300 "$T/err")"
    elif ! untouched; then
        say_fail "$name" "$why"
    elif [ "$ms" -gt $((FAST_MS + BASE_MS)) ]; then
        say_fail "$name" "refused after $ms ms"
    else
        say_pass "$name" "$(head -n 1 "$T/err")"
    fi
fi

echo "badinput: $pass passed, $fail failed"
[ "$fail" = 0 ]
