#!/bin/sh
# tests/course_test.sh: check that the course pages (docs/course/*.md) and the
# script that renders their pictures (docs/course.sh) agree.  Renders nothing.
#
#  - every command line inside a fenced code block of a lesson page (a line
#    starting with ./drt, cp or cat) is a line of docs/course.sh, verbatim;
#  - every such line of docs/course.sh is shown on some page;
#  - every image a page links exists in docs/images/course/ and is written
#    by docs/course.sh (as $O/NAME.png);
#  - everything docs/course.sh writes goes to $O (a PNG some page links) or
#    $W (intermediate files: EXR, JSON, isolate and sweep directories);
#  - every PNG in docs/images/course/ is linked (no stale pictures);
#  - docs/course/README.md links every lesson page, and its links resolve.
#
# Usage: sh tests/course_test.sh   (from anywhere; it works from the repo root)
# Exit status 0 and one summary line when all is well, else 1 with one
# "file:line: message" per problem.
set -u
cd "$(dirname "$0")/.." || exit 1
script=docs/course.sh
imgdir=docs/images/course
index=docs/course/README.md
for f in "$script" "$index"; do
    [ -f "$f" ] || { echo "course: FAILED: $f is missing"; exit 1; }
done
pages=$(ls docs/course/[0-9]*.md 2>/dev/null)
[ -n "$pages" ] || { echo "course: FAILED: no lesson pages docs/course/NN-*.md"; exit 1; }

# The existing pictures, one name a line, then the script, the index and the pages.
list="${TMPDIR:-/tmp}/course_test.$$"
trap 'rm -f "$list"' EXIT
for f in "$imgdir"/*.png; do
    [ -e "$f" ] && echo "${f##*/}"
done > "$list"
# shellcheck disable=SC2086 # $pages is a list of file names without spaces

awk -v imglist="$list" -v script="$script" -v index_md="$index" -v imgdir="$imgdir" '
function trim(s) { sub(/^[ \t]+/, "", s); sub(/[ \t\r]+$/, "", s); return s }
function is_cmd(s) { return s ~ /^(\.\/drt|cp|cat)( |$)/ }
function fail(where, msg) { print where ": " msg; bad++ }
FNR == 1 { if (FILENAME == imglist) kind = "images"; else if (FILENAME == script) kind = "script";
           else if (FILENAME == index_md) kind = "index"; else { kind = "page"; npages++; pagelist[npages] = FILENAME }
           fence = 0 }
kind == "images" { exists[$0] = 1; nexist++; existlist[nexist] = $0; next }
kind == "script" {
    line = trim($0)
    if (!is_cmd(line)) next
    if (line in scriptline) fail(script ":" FNR, "the same command twice (first at line " scriptline[line] ")")
    scriptline[line] = FNR; nscript++; scriptcmd[nscript] = line
    n = split(line, tok, /[ \t]+/)
    # Where it writes: the argument of every -o / --stats / --heatmap, and the target of cp.
    for (i = 1; i <= n; i++) {
        out = ""
        if ((tok[i] == "-o" || tok[i] == "--stats" || tok[i] == "--heatmap") && i < n) out = tok[i + 1]
        if (tok[1] == "cp" && i == n) out = tok[n]
        if (out == "") continue
        if (out ~ /^\$O\//) {
            name = substr(out, 4)
            if (name !~ /^[A-Za-z0-9_.-]+\.png$/) fail(script ":" FNR, "writes " out " into $O; only PNGs the pages link belong there")
            else if (!(name in written)) { written[name] = FNR; nwritten++; writtenlist[nwritten] = name }
        } else if (out !~ /^\$W\//) {
            fail(script ":" FNR, "writes " out ", outside $O (pictures) and $W (intermediate files)")
        }
    }
    next
}
# Markdown: fences, commands inside them, and image / page links anywhere.
{
    raw = $0; line = trim(raw)
    if (line ~ /^```/) { fence = !fence; next }
    if (fence) {
        if (kind == "page" && is_cmd(line)) {
            ncmd++
            if (!(line in scriptline)) fail(FILENAME ":" FNR, "command not in " script ": " line)
            else shown[line] = 1
        }
        next
    }
    rest = raw
    while (match(rest, /!\[[^]]*\]\([^)]*\)/)) {
        link = substr(rest, RSTART, RLENGTH); rest = substr(rest, RSTART + RLENGTH)
        sub(/^!\[[^]]*\]\(/, "", link); sub(/\)$/, "", link); sub(/[ \t].*/, "", link)
        if (link !~ /^\.\.\/images\/course\/[^\/]+\.png$/) { fail(FILENAME ":" FNR, "image " link " is not ../images/course/NAME.png"); continue }
        name = substr(link, 18)
        if (!(name in linked)) { nimg++; linked[name] = FILENAME ":" FNR; linkedlist[nimg] = name }
        if (!(name in exists)) fail(FILENAME ":" FNR, "image " imgdir "/" name " does not exist (run sh docs/course.sh)")
    }
    if (kind == "index") {
        rest = raw
        while (match(rest, /\]\([0-9][0-9]-[^)]*\.md\)/)) {
            link = substr(rest, RSTART + 2, RLENGTH - 3); rest = substr(rest, RSTART + RLENGTH)
            indexed["docs/course/" link] = FNR
        }
    }
}
END {
    for (i = 1; i <= nscript; i++)
        if (!(scriptcmd[i] in shown)) fail(script ":" scriptline[scriptcmd[i]], "command shown on no page: " scriptcmd[i])
    for (i = 1; i <= nwritten; i++)
        if (!(writtenlist[i] in linked))
            fail(script ":" written[writtenlist[i]], "writes $O/" writtenlist[i] " but no page links ../images/course/" writtenlist[i])
    for (i = 1; i <= nimg; i++)
        if (!(linkedlist[i] in written)) fail(linked[linkedlist[i]], "links " linkedlist[i] ", which " script " does not write")
    for (i = 1; i <= nexist; i++)
        if (!(existlist[i] in linked)) fail(imgdir "/" existlist[i], "not linked from any page (stale?)")
    for (i = 1; i <= npages; i++)
        if (!(pagelist[i] in indexed)) fail(index_md, "does not link " pagelist[i])
    for (p in indexed) {
        found = 0
        for (i = 1; i <= npages; i++) if (pagelist[i] == p) found = 1
        if (!found) fail(index_md ":" indexed[p], "links " p ", which does not exist")
    }
    if (bad) { printf "course: FAILED, %d problem%s\n", bad, bad == 1 ? "" : "s"; exit 1 }
    printf "course: %d pages, %d commands, %d images, ok\n", npages, ncmd, nimg
}
' "$list" "$script" "$index" $pages
