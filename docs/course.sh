#!/bin/sh
# docs/course.sh [OUTDIR [WORKDIR]]: render every picture of the course in docs/course/.
#
# Run from the repository root after `make`:  sh docs/course.sh
#
# OUTDIR (default docs/images/course) gets the PNGs the pages embed.  WORKDIR
# (default out/course) gets everything else: EXR files for `drt diff`,
# --stats JSON files, isolate and sweep directories.  The pages show these
# same command lines, with $O for OUTDIR and $W for WORKDIR, and
# tests/course_test.sh checks that the two agree line for line.
# The run takes about two minutes on two cores.
# $O and $W stay unquoted so that each line reads exactly as on the pages;
# names with spaces are refused below.
# shellcheck disable=SC2086
set -eu
O=${1:-docs/images/course}
W=${2:-out/course}
case "$O$W" in
*[[:space:]]*) echo "docs/course.sh: OUTDIR and WORKDIR must not contain spaces" >&2; exit 2 ;;
esac
if [ ! -x ./drt ] || [ ! -d scenes ]; then
    echo "docs/course.sh: run from the repository root after make (no ./drt or scenes/ here)" >&2
    exit 2
fi
mkdir -p "$O" "$W"

echo "== 01 ray casting"
./drt render scenes/spheres.pbrt --effects none --max-depth 0 --spp 1 -o $O/raycast_visibility.png
./drt render scenes/spheres.pbrt --effects none --max-depth 1 --spp 1 --stats $W/raycast.json -o $O/raycast_shaded.png
cat $W/raycast.json

echo "== 02 Whitted ray tracing"
./drt render scenes/spheres.pbrt --effects none --max-depth 2 --spp 1 --stats $W/whitted_depth2.json -o $O/whitted_depth2.png
./drt render scenes/spheres.pbrt --effects none --spp 1 --stats $W/whitted.json -o $W/whitted.exr -o $O/whitted.png
cat $W/whitted.json
./drt render scenes/spheres.pbrt --effects none --spp 4 -o $W/whitted_4spp.exr
./drt diff $W/whitted_4spp.exr $W/whitted.exr
./drt effects

echo "== 03 area lights and soft shadows"
./drt render scenes/penumbra.pbrt --effects none --spp 1 -o $O/penumbra_off.png
./drt render scenes/penumbra.pbrt --effects area --spp 4 -o $O/penumbra_area_4spp.png
./drt render scenes/penumbra.pbrt --effects area --spp 64 --stats $W/penumbra_64spp.json -o $O/penumbra_area_64spp.png

echo "== 04 antialiasing"
./drt render scenes/course_aliasing.pbrt --effects none --spp 1 -o $O/aliasing_off.png
./drt render scenes/course_aliasing.pbrt --effects aa --spp 1 -o $O/aliasing_aa_1spp.png
./drt render scenes/course_aliasing.pbrt --effects aa --spp 16 -o $O/aliasing_aa_16spp.png

echo "== 05 motion blur"
./drt render scenes/motion.pbrt --effects none --spp 1 -o $O/motion_off.png
./drt render scenes/motion.pbrt --effects time --spp 4 -o $O/motion_time_4spp.png
./drt render scenes/motion.pbrt --effects time --spp 32 -o $O/motion_time_32spp.png

echo "== 06 depth of field"
./drt render scenes/dof.pbrt --effects none --spp 1 -o $O/dof_off.png
./drt render scenes/dof.pbrt --effects lens --spp 4 -o $O/dof_lens_4spp.png
./drt render scenes/dof.pbrt --effects lens --spp 32 -o $O/dof_lens_32spp.png

echo "== 07 glossy reflection"
./drt render scenes/course_roughness.pbrt --effects none --spp 1 -o $O/roughness_off.png
./drt render scenes/course_roughness.pbrt --effects glossy --spp 4 -o $O/roughness_glossy_4spp.png
./drt render scenes/course_roughness.pbrt --effects glossy --spp 32 -o $O/roughness_glossy_32spp.png
./drt isolate scenes/glossy.pbrt -o $W/isolate_glossy --spp 16 --effects area,glossy
cp $W/isolate_glossy/sheet.png $O/glossy_isolate.png

echo "== 08 stratified sampling"
./drt samples --sampler random --spp 16 -o $O/pattern_random.png
./drt samples --sampler stratified --spp 16 -o $O/pattern_stratified.png
./drt samples --sampler sobol --spp 16 -o $O/pattern_sobol.png
./drt render scenes/penumbra.pbrt --effects area --sampler random --spp 16 -o $O/penumbra_random_16spp.png
./drt render scenes/penumbra.pbrt --effects area --sampler stratified --spp 16 -o $O/penumbra_stratified_16spp.png
./drt render scenes/penumbra.pbrt --effects area --sampler sobol --spp 16 -o $O/penumbra_sobol_16spp.png
./drt sweep scenes/penumbra.pbrt --effects area --spp 1,2,...,64 --sampler random,stratified,sobol --ref-spp 1024 -o $W/sweep_penumbra
cp $W/sweep_penumbra/error_vs_spp.png $O/penumbra_error_vs_spp.png
./drt plan

echo "== 09 path tracing and Russian roulette"
./drt render scenes/course_cornell.pbrt --effects none --spp 1 -o $O/cornell_whitted.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 1 --spp 16 -o $O/cornell_depth1.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 2 --spp 16 -o $O/cornell_depth2.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 5 --spp 16 --stats $W/cornell_depth5.json -o $W/cornell_depth5.exr -o $O/cornell_depth5.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --rr-depth 64 --spp 16 --stats $W/cornell_norr.json -o $W/cornell_norr.exr -o $O/cornell_norr.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --rr-depth 1 --spp 16 --stats $W/cornell_rr1.json -o $W/cornell_rr1.exr -o $O/cornell_rr1.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --spp 16 --stats $W/cornell_rr3.json -o $W/cornell_rr3.exr
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --spp 256 --seed 1 -o $W/cornell_ref.exr -o $O/cornell_reference.png
./drt diff $W/cornell_depth5.exr $W/cornell_ref.exr
./drt diff $W/cornell_norr.exr $W/cornell_ref.exr
./drt diff $W/cornell_rr1.exr $W/cornell_ref.exr
./drt diff $W/cornell_rr3.exr $W/cornell_ref.exr

echo "== 10 variance and noise"
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --sampler random --spp 1 -o $W/cornell_random_1spp.exr -o $O/cornell_random_1spp.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --sampler random --spp 4 -o $W/cornell_random_4spp.exr -o $O/cornell_random_4spp.png
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --sampler random --spp 16 -o $W/cornell_random_16spp.exr -o $O/cornell_random_16spp.png
./drt diff $W/cornell_random_1spp.exr $W/cornell_ref.exr
./drt diff $W/cornell_random_4spp.exr $W/cornell_ref.exr
./drt diff $W/cornell_random_16spp.exr $W/cornell_ref.exr --heatmap $O/cornell_random_16spp_error.png --heatmap-max p99
./drt render scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --sampler random --spp 16 --aov variance -o $W/cornell_random_16spp_aov.exr
./drt sweep scenes/course_cornell.pbrt --effects aa,area,indirect --max-depth 64 --spp 1,2,...,64 --sampler random,sobol --ref $W/cornell_ref.exr -o $W/sweep_cornell
cat $W/sweep_cornell/sweep.csv
cp $W/sweep_cornell/error_vs_spp.png $O/cornell_error_vs_spp.png
cp $W/sweep_cornell/error_vs_time.png $O/cornell_error_vs_time.png

echo "course: wrote the pictures into $O and the rest into $W"
