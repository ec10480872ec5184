/* fuzz_parse.c: a libFuzzer target for the scene parser (core/parse.c).
 *
 * Each input is a scene: it is handed to drt_scene_parse_string() under the
 * name "fuzz.pbrt" and the result destroyed.  The target then checks the
 * parser's contract (core/scene.h) and traps when it is broken, so that
 * libFuzzer records the input like any other crash:
 *   - on failure: *out is NULL, the status is one the header documents
 *     (PARSE, SCENE, IO, NOMEM), the message is not empty, and a PARSE or
 *     SCENE error names a file and a line (the CLI prints file:line:col);
 *   - on success: every index the scene holds is in range, mesh indices are
 *     below nverts, positions are finite, and the film and sampler hold
 *     values the renderer can use (resolution >= 1 and within the parser's
 *     pixel limit, spp >= 1).
 * Sanitizers (address, undefined, leak) catch the rest.
 *
 * Includes and mesh files.  Relative paths in a string scene resolve from
 * the current directory, so LLVMFuzzerInitialize makes a private temporary
 * directory, fills it with a small fixed set of files (scenes to Include,
 * an Include cycle, a file that includes itself, good and bad PLY and OBJ
 * meshes, an empty file) and changes into it.  To keep every path inside
 * that directory, each '/' of the input is replaced by '_' before parsing:
 * no absolute path and no "../x" can be formed, so the fuzzer never opens
 * /dev/zero, a FIFO or the user's files.  The directory is removed at exit.
 * DRT_FUZZ_SEEDS=DIR in the environment writes a set of seed scenes that
 * name those files (and reach the rarer directives) into DIR and exits.
 *
 * The same file is compiled into tests/fuzz_regress_test.c, which replays
 * tests/fuzz_regress/ through LLVMFuzzerTestOneInput without libFuzzer. */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/log.h"
#include "../core/scene.h"
#include "../core/status.h"

/* The limits the parser enforces (core/parse.c MAX_FILM_PIXELS, MAX_SPP;
 * the second is also the CLI's bound on --spp). */
#define FUZZ_MAX_FILM_PIXELS ((uint64_t)1 << 28)
#define FUZZ_MAX_SPP (1 << 24)

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Report a broken contract and trap: libFuzzer saves the input. */
#define FUZZ_CHECK(cond, ...)                                                                    \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            fprintf(stderr, "fuzz_parse: contract broken: %s: ", #cond);                         \
            fprintf(stderr, __VA_ARGS__);                                                        \
            fputc('\n', stderr);                                                                 \
            abort();                                                                             \
        }                                                                                        \
    } while (0)

/* ---- The private directory the input may name files in ---- */

static char fuzz_dir[4096];

/* A binary little-endian PLY: one triangle. */
static const unsigned char tri_bin_ply_header[] =
    "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
    "property float y\nproperty float z\nelement face 1\nproperty list uchar int "
    "vertex_indices\nend_header\n";

static const struct {
    const char *name;
    const char *text;
} fuzz_files[] = {
    /* Includes: a plain one, a cycle (a -> b -> a), a file including itself, an empty file */
    {"inc.pbrt", "Material \"diffuse\" \"rgb reflectance\" [0.5 0.5 0.5]\n"
                 "Shape \"sphere\" \"float radius\" 0.5\n"},
    {"a.pbrt", "Shape \"sphere\"\nInclude \"b.pbrt\"\n"},
    {"b.pbrt", "Include \"a.pbrt\"\n"},
    {"self.pbrt", "Include \"self.pbrt\"\n"},
    {"empty.pbrt", ""},
    {"bad.pbrt", "Shape \"sphere\" \"float radius\" [1\n"},
    {"opts.pbrt", "Film \"rgb\" \"integer xresolution\" 8 \"integer yresolution\" 8\n"
                  "Sampler \"stratified\" \"integer pixelsamples\" 1\n"},
    /* Meshes: ASCII PLY (a quad), an out-of-range index, a degenerate face, OBJ, garbage */
    {"quad.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                 "property float z\nproperty float u\nproperty float v\nelement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n"
                 "0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n4 0 1 2 3\n"},
    /* The seed scenes/mesh.pbrt names knot.ply: here it is a small tetrahedron. */
    {"knot.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                 "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                 "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
                 "0 0 0 0 0 -1\n1 0 0 0 0 -1\n0 1 0 0 0 -1\n0 0 1 0 0 1\n"
                 "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n"},
    {"range.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"},
    {"degen.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n1 1 1\n1 1 1\n1 1 1\n3 0 1 2\n"},
    {"tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"},
    {"garbage.ply", "ply\nformat ascii 1.0\nelement vertex 99999999\nend_header\n1 2\n"},
    {"notamesh.ply", "hello\n"},
    /* A header that declares far more than the file holds (Assimp once looped for minutes) */
    {"lies.ply", "ply\nformat ascii 1.0\nelement vertex 99999999\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                 "0 0 0\n"},
    /* What the seeds from tests/data name, with '/' read as '_' */
    {"sub_geometry.pbrt", "Shape \"trianglemesh\" \"integer indices\" [0 1 2] \"point3 P\" [0 0 0 1 0 0 0 1 0]\n"
                          "Include \"sub_leaf.pbrt\"\n"},
    {"sub_leaf.pbrt", "AttributeBegin\nTranslate 0 1 0\nShape \"disk\" \"float radius\" 2\nAttributeEnd\n"},
};

/* Seeds written by `DRT_FUZZ_SEEDS=DIR fuzz_parse` (tests/fuzz.mk does it
 * before each run): short scenes that reach the parts of the parser a
 * mutation rarely finds on its own, above all the files above. */
static const char *const fuzz_seeds[] = {
    "WorldBegin\n"
    "Include \"inc.pbrt\"\n"
    "Import \"inc.pbrt\"\n"
    "AttributeBegin\n"
    "Import \"sub_geometry.pbrt\"\n"
    "AttributeEnd\n"
    "Include \"inc.pbrt\"\n"
    "Include \"empty.pbrt\"\n"
    "Include \"a.pbrt\"\n",
    "Include \"opts.pbrt\"\n"
    "WorldBegin\n"
    "Include \"self.pbrt\"\n",
    "WorldBegin\n"
    "Include \"bad.pbrt\"\n",
    "WorldBegin\n"
    "Include \"garbage.ply\"\n",
    "WorldBegin\n"
    "Include \"nosuch.pbrt\"\n",
    "WorldBegin\n"
    "Import \"opts.pbrt\"\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"quad.ply\"\n"
    "Shape \"plymesh\" \"string filename\" \"knot.ply\"\n"
    "Shape \"plymesh\" \"string filename\" \"tri.obj\"\n"
    "Shape \"plymesh\" \"string filename\" \"tri_bin.ply\"\n"
    "AreaLightSource \"diffuse\" \"float power\" 3\n"
    "Shape \"plymesh\" \"string filename\" \"quad.ply\" \"float alpha\" 1\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"lies.ply\"\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"degen.ply\"\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"range.ply\"\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"garbage.ply\"\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"notamesh.ply\"\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"nosuch.ply\"\n",
    "WorldBegin\n"
    "Shape \"plymesh\" \"string filename\" \"inc.pbrt\"\n",
    "LookAt 0 0 -5 0 0 0 0 1 0\n"
    "Camera \"perspective\" \"float fov\" 30 \"float lensradius\" 0.1 \"float focaldistance\" 5 \"float screenwindow\" [-1 1 -0.75 0.75] \"float frameaspectratio\" 1.5 \"integer blades\" 6 \"float bladerotation\" 10 \"float shutteropen\" 0 \"float shutterclose\" 1\n"
    "Film \"rgb\" \"integer xresolution\" 64 \"integer yresolution\" 48 \"float cropwindow\" [0.1 0.9 0.2 0.8] \"string filename\" \"x.exr\" \"string sensor\" \"canon_eos_100d\" \"float iso\" 100 \"float whitebalance\" 6500\n"
    "Sampler \"stratified\" \"integer xsamples\" 3 \"integer ysamples\" 5 \"bool jitter\" false\n"
    "PixelFilter \"gaussian\" \"float xradius\" 1.5 \"float yradius\" 1.5 \"float sigma\" 0.5\n"
    "Integrator \"whitted\" \"integer maxdepth\" 7\n"
    "WorldBegin\n"
    "Shape \"sphere\"\n",
    "Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8 \"float cropwindow\" [0 0.5 0 1] \"float scale\" 2\n"
    "PixelFilter \"mitchell\" \"float xwidth\" 2 \"float ywidth\" 2 \"float B\" 0.3 \"float C\" 0.3\n"
    "Sampler \"halton\" \"integer pixelsamples\" 64\n"
    "Sampler \"sobol\" \"integer pixelsamples\" 8\n"
    "Sampler \"random\"\n"
    "Sampler \"zsobol\"\n"
    "Sampler \"pmj02bn\"\n"
    "Sampler \"lowdiscrepancy\" \"integer pixelsamples\" 4\n"
    "PixelFilter \"sinc\" \"float tau\" 3\n"
    "PixelFilter \"triangle\"\n"
    "PixelFilter \"box\"\n"
    "ColorSpace \"srgb\"\n"
    "Option \"bool wavefront\" false\n"
    "Accelerator \"bvh\"\n"
    "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\"\n"
    "MediumInterface \"fog\" \"\"\n"
    "SurfaceIntegrator \"whitted\"\n"
    "WorldBegin\n",
    "Camera \"perspective\" \"float fov\" 180\n",
    "Camera \"orthographic\"\n",
    "Camera \"perspective\" \"integer blades\" 2\n",
    "Integrator \"path\" \"integer maxdepth\" -1\n",
    "Sampler \"halton\" \"integer pixelsamples\" 16777217\n",
    "Sampler \"stratified\" \"integer xsamples\" 65536 \"integer ysamples\" 65536\n",
    "Film \"rgb\" \"integer xresolution\" 16384 \"integer yresolution\" 16385\n",
    "PixelFilter \"box\" \"float xradius\" 0\n",
    "PixelFilter \"gaussian\" \"float sigma\" 0\n",
    "Translate 1 2 3\n"
    "Scale 2 2 2\n"
    "Rotate 30 0 1 0\n"
    "Identity\n"
    "Transform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1]\n"
    "ConcatTransform [1 0 0 0 0 1 0 0 0 0 1 0 1 2 3 1]\n"
    "CoordinateSystem \"c\"\n"
    "CoordSysTransform \"c\"\n"
    "TransformTimes 0 1\n"
    "ActiveTransform EndTime\n"
    "Translate 0 0 1\n"
    "ActiveTransform StartTime\n"
    "ActiveTransform All\n"
    "LookAt 0 0 0 0 0 1 0 1 0\n"
    "Camera \"perspective\"\n"
    "WorldBegin\n"
    "CoordSysTransform \"camera\"\n"
    "TransformBegin\n"
    "Transform [0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 1]\n"
    "Shape \"sphere\"\n"
    "TransformEnd\n"
    "ActiveTransform EndTime\n"
    "Rotate 90 1 0 0\n"
    "ActiveTransform All\n"
    "Shape \"sphere\"\n"
    "CoordSysTransform \"nosuch\"\n",
    "Rotate 10 0 0 0\n",
    "WorldBegin\n"
    "Scale 1e20 1e20 1e20\n"
    "Scale 1e20 1e20 1e20\n",
    "WorldBegin\n"
    "TransformEnd\n"
    "AttributeEnd\n"
    "ObjectEnd\n"
    "WorldEnd\n"
    "Shape \"sphere\"\n",
    "WorldBegin\n"
    "AttributeBegin\n"
    "TransformBegin\n"
    "AttributeEnd\n",
    "Scale 0 0 0\n"
    "Camera \"perspective\"\n",
    "LookAt 0 0 0 0 0 0 0 1 0\n",
    "WorldBegin\n"
    "Texture \"c\" \"spectrum\" \"checkerboard\" \"float uscale\" 4 \"float vscale\" 4 \"float udelta\" 0.5 \"rgb tex1\" [1 0 0] \"rgb tex2\" [0 0 1] \"string mapping\" \"uv\"\n"
    "Texture \"c3\" \"spectrum\" \"checkerboard\" \"integer dimension\" 3\n"
    "Texture \"k\" \"spectrum\" \"constant\" \"rgb value\" [0.2 0.3 0.4]\n"
    "Texture \"f\" \"float\" \"constant\" \"float value\" 0.1\n"
    "Texture \"g\" \"float\" \"scale\" \"float scale\" 2\n"
    "Texture \"i\" \"spectrum\" \"imagemap\" \"string filename\" \"grid.png\" \"float scale\" 2 \"bool invert\" true \"string encoding\" \"linear\" \"string wrap\" \"clamp\" \"float gamma\" 2.2 \"string mapping\" \"spherical\"\n"
    "Texture \"m\" \"spectrum\" \"mix\" \"texture tex1\" \"c\" \"texture amount\" \"f\"\n"
    "Texture \"w\" \"color\" \"wrinkled\"\n"
    "Material \"diffuse\" \"texture reflectance\" \"c\"\n"
    "Shape \"sphere\"\n"
    "Material \"diffuse\" \"texture reflectance\" \"i\"\n"
    "Shape \"sphere\"\n"
    "Material \"coateddiffuse\" \"texture reflectance\" \"k\" \"texture roughness\" \"f\" \"float thickness\" 0.1 \"rgb albedo\" [0.5 0.5 0.5] \"float g\" 0.3\n"
    "Shape \"sphere\"\n"
    "Material \"coatedconductor\"\n"
    "Shape \"sphere\"\n"
    "Material \"conductor\" \"spectrum eta\" \"metal-Au-eta\" \"spectrum k\" \"metal-Au-k\" \"float uroughness\" 0.1 \"float vroughness\" 0.2 \"bool remaproughness\" false\n"
    "Shape \"sphere\"\n"
    "Material \"conductor\" \"spectrum eta\" [400 1.5 700 1.6] \"rgb k\" [3 3 3] \"texture roughness\" \"g\"\n"
    "Shape \"sphere\"\n"
    "Material \"conductor\" \"rgb reflectance\" [0.9 0.9 0.9]\n"
    "Shape \"sphere\"\n"
    "Material \"dielectric\" \"spectrum eta\" \"glass-BK7\" \"float roughness\" 0.3\n"
    "Shape \"sphere\"\n"
    "Material \"thindielectric\" \"float eta\" 0\n"
    "Shape \"sphere\"\n"
    "Material \"interface\"\n"
    "Shape \"sphere\"\n"
    "Material \"diffusetransmission\"\n"
    "Shape \"sphere\"\n"
    "Material \"measured\" \"string filename\" \"x\"\n"
    "Shape \"sphere\"\n"
    "Material \"phong\" \"float exponent\" 10 \"rgb specular\" [0.5 0.5 0.5]\n"
    "Shape \"sphere\"\n"
    "Material \"diffuse\" \"texture reflectance\" \"f\"\n",
    "WorldBegin\n"
    "Material \"matte\" \"color Kd\" [0.5 0.5 0.5] \"float sigma\" 20\n"
    "Shape \"sphere\"\n"
    "Material \"metal\" \"float roughness\" 0.01\n"
    "Shape \"sphere\"\n"
    "Material \"glass\" \"color Kr\" [1 1 1] \"color Kt\" [1 1 1] \"float index\" 1.33\n"
    "Shape \"sphere\"\n"
    "Material \"mirror\" \"color Kr\" [0.9 0.9 0.9]\n"
    "Shape \"sphere\"\n"
    "Material \"plastic\" \"color Ks\" [0.2 0.2 0.2] \"float roughness\" 0.1\n"
    "Shape \"sphere\"\n"
    "Material \"uber\" \"color opacity\" [0.5 0.5 0.5]\n"
    "Shape \"sphere\"\n"
    "Material \"substrate\"\n"
    "Shape \"sphere\"\n"
    "Material \"disney\"\n"
    "Shape \"sphere\"\n"
    "Material \"kdsubsurface\"\n"
    "Shape \"sphere\"\n"
    "Material \"translucent\"\n"
    "Shape \"sphere\"\n"
    "Material \"subsurface\"\n"
    "Material \"fourier\"\n"
    "Material \"hair\"\n"
    "Material \"\"\n"
    "Shape \"sphere\"\n"
    "Material \"nosuch\"\n"
    "Shape \"sphere\"\n",
    "WorldBegin\n"
    "MakeNamedMaterial \"a\" \"string type\" \"diffuse\"\n"
    "MakeNamedMaterial \"b\" \"string type\" \"conductor\"\n"
    "MakeNamedMaterial \"m\" \"string type\" \"mix\" \"string materials\" [\"a\" \"b\"] \"float amount\" 0.7\n"
    "MakeNamedMaterial \"n\" \"string type\" \"mix\" \"string namedmaterial1\" \"a\" \"string namedmaterial2\" \"m\"\n"
    "NamedMaterial \"m\"\n"
    "Shape \"sphere\"\n"
    "NamedMaterial \"later\"\n"
    "Shape \"sphere\"\n"
    "MakeNamedMaterial \"later\" \"string type\" \"dielectric\"\n"
    "MakeNamedMaterial \"a\" \"string type\" \"coateddiffuse\"\n"
    "NamedMaterial \"never\"\n"
    "Shape \"disk\"\n",
    "WorldBegin\n"
    "Material \"phong\" \"float exponent\" -1\n",
    "WorldBegin\n"
    "Material \"conductor\" \"rgb reflectance\" [1 1 1] \"rgb eta\" [1 1 1]\n",
    "WorldBegin\n"
    "Texture \"f\" \"float\" \"constant\" \"float value\" 1\n"
    "Material \"diffuse\" \"texture reflectance\" \"f\"\n",
    "WorldBegin\n"
    "Material \"diffuse\" \"texture reflectance\" \"nosuch\"\n",
    "WorldBegin\n"
    "LightSource \"point\" \"blackbody I\" 5500 \"float power\" 10 \"point3 from\" [0 1 0]\n"
    "LightSource \"point\" \"blackbody I\" [3000 2]\n"
    "LightSource \"point\" \"xyz I\" [1 1 1]\n"
    "LightSource \"point\" \"spectrum I\" [300 1 400 2 500 3 800 1]\n"
    "LightSource \"point\" \"spectrum I\" \"stdillum-D65\"\n"
    "LightSource \"point\" \"spectrum I\" \"metal-Cu-eta\"\n"
    "LightSource \"point\" \"float I\" 3\n"
    "LightSource \"point\" \"spectrum I\" \"nosuch\"\n"
    "Material \"conductor\" \"blackbody eta\" 3000\n"
    "Material \"conductor\" \"spectrum eta\" \"stdillum-D65\"\n"
    "Material \"diffuse\" \"rgb reflectance\" [2 2 2]\n"
    "Material \"diffuse\" \"spectrum reflectance\" [400 0.5 500 0.6 700 0.9]\n"
    "LightSource \"point\" \"spectrum I\" [500 1 400 2]\n",
    "WorldBegin\n"
    "LightSource \"point\" \"rgb I\" [-1 0 0]\n",
    "WorldBegin\n"
    "LightSource \"point\" \"blackbody I\" 0\n",
    "WorldBegin\n"
    "Material \"diffuse\" \"float reflectance\" -1\n",
    "WorldBegin\n"
    "LightSource \"spot\" \"point3 from\" [0 4 0] \"point3 to\" [0 0 0] \"float coneangle\" 40 \"float conedeltaangle\" 10 \"float power\" 100 \"float scale\" 2\n"
    "LightSource \"distant\" \"point3 from\" [0 0 0] \"point3 to\" [0 0 1] \"rgb L\" [1 1 1] \"float illuminance\" 3\n"
    "LightSource \"infinite\" \"rgb L\" [0.1 0.1 0.1]\n"
    "LightSource \"infinite\" \"string filename\" \"sky.exr\" \"float illuminance\" 2\n"
    "LightSource \"infinite\" \"float illuminance\" 1\n"
    "LightSource \"goniometric\"\n"
    "LightSource \"projection\"\n"
    "AttributeBegin\n"
    "AreaLightSource \"diffuse\" \"rgb L\" [4 4 4] \"bool twosided\" true \"float power\" 10 \"float scale\" 2 \"string filename\" \"e.exr\"\n"
    "Shape \"sphere\" \"float radius\" 0.5\n"
    "Shape \"disk\" \"float radius\" 1 \"float innerradius\" 0.5 \"float height\" 1 \"float phimax\" 90\n"
    "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]\n"
    "AttributeEnd\n"
    "LightSource \"nosuch\"\n",
    "WorldBegin\n"
    "LightSource \"distant\" \"point3 from\" [1 1 1] \"point3 to\" [1 1 1]\n",
    "WorldBegin\n"
    "AreaLightSource \"nosuch\"\n"
    "Shape \"sphere\"\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"float radius\" 2 \"float zmin\" -1 \"float zmax\" 1 \"float phimax\" 180 \"float alpha\" 0.5\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 2 3 0] \"point3 P\" [0 0 0 1 0 0 1 1 0 0 1 0] \"normal N\" [0 0 1 0 0 1 0 0 1 0 0 1] \"point2 uv\" [0 0 1 0 1 1 0 1]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2] \"point3 P\" [0 0 0 1 0 0 1 1 0] \"float st\" [0 0 1 0 1 1]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 0 0] \"point3 P\" [0 0 0 1 0 0 1 1 0]\n"
    "Shape \"bilinearmesh\" \"point3 P\" [-1 -1 0 1 -1 0 -1 1 0 1 1 0]\n"
    "Shape \"bilinearmesh\" \"integer indices\" [0 1 2 3] \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]\n"
    "Shape \"loopsubdiv\" \"integer levels\" 2 \"integer indices\" [0 1 2] \"point3 P\" [0 0 0 1 0 0 0 1 0]\n"
    "Shape \"loopsubdiv\" \"integer nlevels\" 2 \"point3 P\" [0 0 0 1 0 0 0 1 0]\n"
    "Shape \"cylinder\"\n"
    "Shape \"curve\"\n"
    "Shape \"heightfield\"\n"
    "Shape \"nosuch\"\n",
    "WorldBegin\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2] \"point3 P\" [0 0 0 1 0 0 1 1 0] \"normal N\" [0 0 1]\n",
    "WorldBegin\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2] \"point3 P\" [0 0 0 1 0 0 1 1 0] \"point2 uv\" [0 0]\n",
    "WorldBegin\n"
    "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 1 1 0 2 2 2]\n",
    "WorldBegin\n"
    "Shape \"bilinearmesh\" \"integer indices\" [0 1 2] \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]\n",
    "WorldBegin\n"
    "Shape \"disk\" \"float radius\" 1 \"float innerradius\" 2\n",
    "WorldBegin\n"
    "ObjectBegin \"o\"\n"
    "Shape \"sphere\"\n"
    "AreaLightSource \"diffuse\"\n"
    "Shape \"disk\"\n"
    "ObjectEnd\n"
    "ObjectInstance \"o\"\n"
    "Translate 1 0 0\n"
    "ObjectInstance \"o\"\n"
    "ObjectInstance \"later\"\n"
    "ObjectBegin \"later\"\n"
    "Shape \"sphere\"\n"
    "ObjectEnd\n"
    "ObjectBegin \"o\"\n"
    "ObjectEnd\n"
    "ObjectInstance \"never\"\n",
    "WorldBegin\n"
    "ObjectBegin \"a\"\n"
    "ObjectBegin \"b\"\n",
    "WorldBegin\n"
    "ObjectBegin \"a\"\n"
    "Shape \"sphere\"\n",
    "WorldBegin\n"
    "ObjectInstance \"a\"\n"
    "ObjectBegin \"a\"\n"
    "ObjectInstance \"a\"\n"
    "ObjectEnd\n",
    "WorldBegin\n"
    "Attribute \"shape\" \"float radius\" 0.25\n"
    "Attribute \"light\" \"rgb L\" [1 1 1]\n"
    "Attribute \"material\" \"rgb reflectance\" [0.1 0.2 0.3]\n"
    "Attribute \"texture\" \"float uscale\" 2\n"
    "Attribute \"medium\" \"float sigma\" 1\n"
    "Attribute \"shape\"\n"
    "AttributeBegin\n"
    "ReverseOrientation\n"
    "Material \"diffuse\"\n"
    "Shape \"sphere\"\n"
    "AttributeEnd\n"
    "Shape \"sphere\"\n"
    "LightSource \"point\"\n"
    "AreaLightSource \"diffuse\"\n"
    "Shape \"disk\"\n"
    "Attribute \"nosuch\" \"float x\" 1\n",
    "# comment\r\n"
    "WorldBegin\r\n"
    "Shape \"sphere\" \"float radius\" [ 0x1p-2 ]\t\"string x\" \"a\\tb\\n\\\\\\\"c\\'\"\n"
    "Shape \"sphere\" \"bool b\" \"true\" \"bool c\" [true false] \"integer n\" [1 2 3] \"float r\" [-0.0 +1e-3 .5 5.]\n"
    "Shape \"sphere\" \"bool d\" \"maybe\"\n",
    "\xef""\xbb""\xbf""WorldBegin\n"
    "Shape \"sphere\" \"float  radius\" 1 \"   float   radius  \" 2\n"
    "Shape \"sphere\" \"nosuch radius\" 1\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"float radius\" [1 \"x\"]\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"integer n\" 1.5\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"integer n\" 4294967296\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"float\" 1\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"string s\" \"a\\qb\"\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"float radius\" 0x1p999\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"float radius\" [\n",
    "WorldBegin\n"
    "Shape \"sphere\" \"float radius\"\n",
    "WorldBegin\n"
    "Shape\n",
    "WorldBegin\n"
    "Shape 1\n",
    "WorldBegin\n"
    "Translate 1 2\n",
    "WorldBegin\n"
    "Transform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0]\n",
    "WorldBegin\n"
    "Frobnicate \"x\" 1 [2 3] true\n"
    "Shape \"sphere\"\n",
};

static void discard(void *ctx, enum drt_log_level level, const char *msg)
{
    (void)ctx;
    (void)level;
    (void)msg;
}

/* tests/data/grid.png: a 2x2 PNG, for "imagemap" textures. */
static const unsigned char grid_png[] = {
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44,
    0x52, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x02, 0x08, 0x02, 0x00, 0x00, 0x00, 0xfd,
    0xd4, 0x9a, 0x73, 0x00, 0x00, 0x00, 0x10, 0x49, 0x44, 0x41, 0x54, 0x78, 0x9c, 0x63, 0xf8,
    0xff, 0xff, 0x3f, 0x03, 0x04, 0x00, 0x59, 0x00, 0x29, 0xe4, 0x05, 0xfb, 0x5e, 0x20, 0xf7,
    0x4b, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82,
};

static bool write_file(const char *dir, const char *name, const void *data, size_t n)
{
    char path[8192];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (!f)
        return false;
    bool ok = fwrite(data, 1, n, f) == n;
    return fclose(f) == 0 && ok;
}

static void remove_fuzz_dir(void)
{
    if (!fuzz_dir[0])
        return;
    char path[8192];
    for (size_t i = 0; i < sizeof fuzz_files / sizeof fuzz_files[0]; ++i) {
        snprintf(path, sizeof path, "%s/%s", fuzz_dir, fuzz_files[i].name);
        remove(path);
    }
    snprintf(path, sizeof path, "%s/tri_bin.ply", fuzz_dir);
    remove(path);
    snprintf(path, sizeof path, "%s/grid.png", fuzz_dir);
    remove(path);
    /* We may be inside it; leave first (the directory must be empty to go). */
    if (chdir("/") == 0)
        rmdir(fuzz_dir);
    fuzz_dir[0] = '\0';
}

/* DRT_FUZZ_SEEDS=DIR: write the seeds into DIR (a corpus) and exit. */
static void write_seeds(const char *dir)
{
    for (size_t i = 0; i < sizeof fuzz_seeds / sizeof fuzz_seeds[0]; ++i) {
        char name[64];
        snprintf(name, sizeof name, "builtin-seed-%02zu.pbrt", i);
        if (!write_file(dir, name, fuzz_seeds[i], strlen(fuzz_seeds[i]))) {
            fprintf(stderr, "fuzz_parse: cannot write seeds into %s: %s\n", dir, strerror(errno));
            exit(1);
        }
    }
    exit(0);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    if (fuzz_dir[0])
        return 0;
    const char *seeds = getenv("DRT_FUZZ_SEEDS");
    if (seeds && seeds[0])
        write_seeds(seeds);
    const char *tmp = getenv("TMPDIR");
    snprintf(fuzz_dir, sizeof fuzz_dir, "%s/drt-fuzz-XXXXXX", tmp && tmp[0] ? tmp : "/tmp");
    if (!mkdtemp(fuzz_dir)) {
        fprintf(stderr, "fuzz_parse: cannot create %s: %s\n", fuzz_dir, strerror(errno));
        exit(1);
    }
    atexit(remove_fuzz_dir);
    bool ok = true;
    for (size_t i = 0; i < sizeof fuzz_files / sizeof fuzz_files[0]; ++i)
        ok &= write_file(fuzz_dir, fuzz_files[i].name, fuzz_files[i].text, strlen(fuzz_files[i].text));
    {
        unsigned char buf[512];
        size_t n = sizeof tri_bin_ply_header - 1;
        memcpy(buf, tri_bin_ply_header, n);
        const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
        memcpy(buf + n, v, sizeof v);
        n += sizeof v;
        buf[n++] = 3;
        const int32_t idx[3] = {0, 1, 2}; /* little-endian on every machine this runs on */
        memcpy(buf + n, idx, sizeof idx);
        n += sizeof idx;
        ok &= write_file(fuzz_dir, "tri_bin.ply", buf, n);
    }
    ok &= write_file(fuzz_dir, "grid.png", grid_png, sizeof grid_png);
    if (!ok || chdir(fuzz_dir) != 0) {
        fprintf(stderr, "fuzz_parse: cannot set up %s: %s\n", fuzz_dir, strerror(errno));
        exit(1);
    }
    /* Warnings are formatted (that code is fuzzed too) but not printed. */
    drt_log_set_sink(discard, NULL);
    drt_log_set_level(DRT_LOG_DEBUG);
    return 0;
}

/* ---- Contract checks ---- */

static bool loc_ok(const struct drt_loc *l)
{
    return l->file != NULL && l->line >= 0 && l->col >= 0;
}

static bool finite3(const float *v) { return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]); }

static void check_scene(const struct drt_scene *s)
{
    FUZZ_CHECK(s->film.xres >= 1 && s->film.yres >= 1, "film %d x %d", s->film.xres, s->film.yres);
    FUZZ_CHECK((uint64_t)s->film.xres * (uint64_t)s->film.yres <= FUZZ_MAX_FILM_PIXELS,
               "film %d x %d", s->film.xres, s->film.yres);
    FUZZ_CHECK(s->sampler.spp >= 1 && s->sampler.spp <= FUZZ_MAX_SPP, "spp %d", s->sampler.spp);
    FUZZ_CHECK(isfinite(s->camera.fov), "fov %g", (double)s->camera.fov);
    FUZZ_CHECK(s->nmaterials >= 0 && s->nshapes >= 0 && s->narea_lights >= 0 &&
                   s->nlights >= 0 && s->nobjects >= 0 && s->ninstances >= 0 &&
                   s->ntextures >= 0,
               "negative count");
    FUZZ_CHECK(loc_ok(&s->camera.loc) && loc_ok(&s->film.loc), "camera/film loc");
    for (int i = 0; i < s->nmaterials; ++i) {
        const struct drt_material *m = &s->materials[i];
        FUZZ_CHECK(m->reflectance.tex >= -1 && m->reflectance.tex < s->ntextures,
                   "material %d texture %d of %d", i, m->reflectance.tex, s->ntextures);
        FUZZ_CHECK(loc_ok(&m->loc), "material %d loc", i);
    }
    for (int i = 0; i < s->nshapes; ++i) {
        const struct drt_shape *sh = &s->shapes[i];
        FUZZ_CHECK(sh->material >= 0 && sh->material < s->nmaterials, "shape %d material %d of %d",
                   i, sh->material, s->nmaterials);
        FUZZ_CHECK(sh->light >= -1 && sh->light < s->narea_lights, "shape %d light %d of %d", i,
                   sh->light, s->narea_lights);
        FUZZ_CHECK(sh->object >= -1 && sh->object < s->nobjects, "shape %d object %d of %d", i,
                   sh->object, s->nobjects);
        FUZZ_CHECK(loc_ok(&sh->loc), "shape %d loc", i);
        if (sh->kind != DRT_SHAPE_MESH)
            continue;
        FUZZ_CHECK(sh->ntris == 0 || (sh->P && sh->indices), "shape %d arrays", i);
        for (uint64_t k = 0; k < 3 * (uint64_t)sh->ntris; ++k)
            FUZZ_CHECK(sh->indices[k] < sh->nverts, "shape %d index %u of %u", i,
                       sh->indices[k], sh->nverts);
        for (uint64_t k = 0; k < sh->nverts; ++k)
            FUZZ_CHECK(finite3(sh->P + 3 * k), "shape %d vertex %llu not finite", i,
                       (unsigned long long)k);
    }
    for (int i = 0; i < s->narea_lights; ++i)
        FUZZ_CHECK(s->area_lights[i].shape >= 0 && s->area_lights[i].shape < s->nshapes,
                   "area light %d shape %d of %d", i, s->area_lights[i].shape, s->nshapes);
    for (int i = 0; i < s->ninstances; ++i)
        FUZZ_CHECK(s->instances[i].object >= 0 && s->instances[i].object < s->nobjects,
                   "instance %d object %d of %d", i, s->instances[i].object, s->nobjects);
}

static void check_failure(drt_status st, const struct drt_scene *s, const struct drt_diag *d)
{
    FUZZ_CHECK(s == NULL, "status %d (%s) but a scene", (int)st, drt_status_str(st));
    FUZZ_CHECK(st == DRT_ERR_PARSE || st == DRT_ERR_SCENE || st == DRT_ERR_IO ||
                   st == DRT_ERR_NOMEM,
               "undocumented status %d (%s): %s", (int)st, drt_status_str(st), d->msg);
    FUZZ_CHECK(d->msg[0] != '\0', "status %s with an empty message", drt_status_str(st));
    if (st == DRT_ERR_PARSE || st == DRT_ERR_SCENE)
        FUZZ_CHECK(d->file[0] != '\0' && d->line >= 1 && d->col >= 0,
                   "%s without file:line (\"%s\":%d:%d: %s)", drt_status_str(st), d->file,
                   d->line, d->col, d->msg);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!fuzz_dir[0])
        LLVMFuzzerInitialize(NULL, NULL);

    /* A NUL-terminated copy with every path kept inside fuzz_dir. */
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    for (size_t i = 0; i < size; ++i)
        text[i] = data[i] == '/' ? '_' : (char)data[i];
    text[size] = '\0';

    struct drt_diag d;
    memset(&d, 0, sizeof d);
    struct drt_scene *s = NULL;
    drt_status st = drt_scene_parse_string(text, "fuzz.pbrt", &s, &d);
    if (st == DRT_OK) {
        FUZZ_CHECK(s != NULL, "DRT_OK without a scene");
        check_scene(s);
    } else {
        check_failure(st, s, &d);
    }
    drt_scene_destroy(s);
    free(text);
    return 0;
}
