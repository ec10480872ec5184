/* texture_test.c: imagemap textures (core/texture.c) against closed forms.
 *
 *   - 8-bit images are decoded by their encoding: sRGB is IEC 61966-2-1's
 *     curve (c / 12.92 up to 0.04045, else ((c + 0.055) / 1.055)^2.4),
 *     "gamma G" is c^G, "linear" is c; float (EXR) images are never decoded;
 *   - lookups follow pbrt-v4: st = (u us + ud, v vs + vd), the image read at
 *     (s, 1 - t) with row 0 on top, texel centres at half-integers, bilinear
 *     weights from the distances to them, the wrap mode outside [0,1)^2,
 *     then scale, then invert;
 *   - in a render, a Lambertian quad with that texture under a uniform
 *     environment L (Whitted's ambient: rho L) shows the image upright and
 *     unmirrored through pbrt's camera.
 * Images are written by the test through OpenImageIO (core/imageio.h) into
 * /tmp; 8-bit values are chosen as k/255 so that they are stored exactly. */
#include <criterion/criterion.h>

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "../core/imageio.h"
#include "../core/render.h"
#include "../core/texture.h"

static void write_image(const char *path, const float *px, int w, int h)
{
    struct drt_diag d = {0};
    cr_assert_eq(drt_image_write(path, px, w, h, 3, NULL, NULL, 0, 0, &d), DRT_OK, "%s", d.msg);
}

static struct drt_scene *scene_with(const char *texture_params)
{
    char text[1024];
    snprintf(text, sizeof text,
             "WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" %s\n"
             "Material \"diffuse\" \"texture reflectance\" \"t\"\n"
             "Shape \"sphere\"\n",
             texture_params);
    struct drt_scene *s = NULL;
    struct drt_diag d = {0};
    cr_assert_eq(drt_scene_load_string(text, "texture_test", &s, &d), DRT_OK, "%s:%d:%d: %s", d.file, d.line, d.col,
                 d.msg);
    cr_assert_eq(s->ntextures, 1);
    cr_assert_not_null(s->textures[0].px, "the image was loaded");
    return s;
}

static double srgb_decode(double c) { return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4); }

Test(texture, eight_bit_images_are_decoded_by_their_encoding)
{
    const int bytes[4][3] = {{0, 5, 10}, {11, 64, 128}, {200, 254, 255}, {1, 2, 3}};
    float px[12];
    for (int i = 0; i < 12; i++)
        px[i] = (float)bytes[i / 3][i % 3] / 255.0f;
    write_image("/tmp/drt_texture_test.png", px, 4, 1);
    const char *params[3] = {"\"string filename\" \"/tmp/drt_texture_test.png\"",
                             "\"string filename\" \"/tmp/drt_texture_test.png\" \"string encoding\" \"gamma 2.2\"",
                             "\"string filename\" \"/tmp/drt_texture_test.png\" \"string encoding\" \"linear\""};
    for (int e = 0; e < 3; e++) {
        struct drt_scene *s = scene_with(params[e]);
        const struct drt_texture *t = &s->textures[0];
        cr_assert_eq(t->w, 4);
        cr_assert_eq(t->h, 1);
        for (int i = 0; i < 12; i++) {
            double c = bytes[i / 3][i % 3] / 255.0;
            double want = e == 0 ? srgb_decode(c) : e == 1 ? pow(c, 2.2) : c;
            /* OpenColorIO's CPU pow is exact to float rounding here (measured < 1e-6) */
            cr_expect(fabs(t->px[i] - want) <= 2e-6 + 1e-5 * want, "encoding %d, byte %d: %.8g, want %.8g", e,
                      bytes[i / 3][i % 3], (double)t->px[i], want);
        }
        drt_scene_destroy(s);
    }
    remove("/tmp/drt_texture_test.png");
}

/* A 2x2 float image: top row (1,0,0) (0,1,0), bottom row (0,0,1) (1,1,1). */
static const float k_quad[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1};

static void expect_rgb(drt_rgb got, double r, double g, double b, const char *what)
{
    cr_expect(fabs(got.r - r) < 1e-6 && fabs(got.g - g) < 1e-6 && fabs(got.b - b) < 1e-6,
              "%s: (%.7g %.7g %.7g), want (%.7g %.7g %.7g)", what, (double)got.r, (double)got.g, (double)got.b, r, g,
              b);
}

Test(texture, lookups_follow_pbrt)
{
    write_image("/tmp/drt_texture_test.exr", k_quad, 2, 2);
    const char *file = "\"string filename\" \"/tmp/drt_texture_test.exr\"";
    char params[512];
    struct drt_scene *s = scene_with(file);
    const struct drt_texture *t = &s->textures[0];
    /* Texel centres: uv (0.25, 0.75) is the top-left texel, (0.75, 0.25) the bottom-right. */
    expect_rgb(drt_texture_image_eval(t, drt_v2(0.25f, 0.75f)), 1, 0, 0, "top-left centre");
    expect_rgb(drt_texture_image_eval(t, drt_v2(0.75f, 0.75f)), 0, 1, 0, "top-right centre");
    expect_rgb(drt_texture_image_eval(t, drt_v2(0.25f, 0.25f)), 0, 0, 1, "bottom-left centre");
    expect_rgb(drt_texture_image_eval(t, drt_v2(0.75f, 0.25f)), 1, 1, 1, "bottom-right centre");
    /* The image centre is the mean of the four texels. */
    expect_rgb(drt_texture_image_eval(t, drt_v2(0.5f, 0.5f)), 0.5, 0.5, 0.5, "centre");
    /* Halfway between the top texels, 1/4 of the way down to the bottom ones:
     * x = 0.5 texel from each top centre; y weights 3/4 top, 1/4 bottom. */
    expect_rgb(drt_texture_image_eval(t, drt_v2(0.5f, 0.625f)), 0.75 * 0.5 + 0.25 * 0.5, 0.75 * 0.5 + 0.25 * 0.5,
               0.25 * 1, "bilinear");
    /* Repeat (the default): u 1.25 is u 0.25 and v -0.75 is v 0.25; at
     * u = 0 the left and right columns blend half and half. */
    expect_rgb(drt_texture_image_eval(t, drt_v2(1.25f, -0.75f)), 0, 0, 1, "repeat");
    expect_rgb(drt_texture_image_eval(t, drt_v2(0.0f, 0.75f)), 0.5, 0.5, 0, "repeat across the seam");
    drt_scene_destroy(s);

    snprintf(params, sizeof params, "%s \"string wrap\" \"clamp\"", file);
    s = scene_with(params);
    expect_rgb(drt_texture_image_eval(&s->textures[0], drt_v2(-3.0f, 0.75f)), 1, 0, 0, "clamp");
    drt_scene_destroy(s);

    snprintf(params, sizeof params, "%s \"string wrap\" \"black\"", file);
    s = scene_with(params);
    expect_rgb(drt_texture_image_eval(&s->textures[0], drt_v2(-3.0f, 0.75f)), 0, 0, 0, "black outside");
    expect_rgb(drt_texture_image_eval(&s->textures[0], drt_v2(0.0f, 0.75f)), 0.5, 0, 0, "black: half a texel in");
    drt_scene_destroy(s);

    snprintf(params, sizeof params, "%s \"string filter\" \"point\" \"float scale\" 0.5 \"bool invert\" true", file);
    s = scene_with(params);
    /* point: the texel the point falls in; then 1 - 0.5 value */
    expect_rgb(drt_texture_image_eval(&s->textures[0], drt_v2(0.49f, 0.51f)), 0.5, 1, 1, "point, scale, invert");
    drt_scene_destroy(s);

    snprintf(params, sizeof params, "%s \"float uscale\" 2 \"float udelta\" 0.5 \"string filter\" \"point\"", file);
    s = scene_with(params);
    /* s = 2 u + 0.5: u = 0.1 -> s = 0.7 (right column) */
    expect_rgb(drt_texture_image_eval(&s->textures[0], drt_v2(0.1f, 0.9f)), 0, 1, 0, "uscale, udelta");
    drt_scene_destroy(s);
    remove("/tmp/drt_texture_test.exr");
}

/* The quad z = 0, uv (0,0) at (-1,-1) to (1,1) at (1,1), seen from z = -5
 * looking along +z with up +y: pbrt's camera x is world +x, raster y grows
 * down, so the image's top-left pixel sees uv near (0, 1): the texture's
 * top-left texel.  Point filtering, 8x8 pixels inside the quad. */
Test(texture, rendered_upright_under_an_environment)
{
    write_image("/tmp/drt_texture_render.exr", k_quad, 2, 2);
    const double L = 2;
    char text[1024];
    snprintf(text, sizeof text,
             "LookAt 0 0 -5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" [20]\n"
             "Film \"rgb\" \"integer xresolution\" [8] \"integer yresolution\" [8]\n"
             "WorldBegin\nLightSource \"infinite\" \"rgb L\" [%g %g %g]\n"
             "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"/tmp/drt_texture_render.exr\" "
             "\"string filter\" \"point\"\n"
             "Material \"diffuse\" \"texture reflectance\" \"t\"\n"
             "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point3 P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0]"
             " \"point2 uv\" [0 0  1 0  1 1  0 1]\n",
             L, L, L);
    struct drt_scene *s = NULL;
    struct drt_diag d = {0};
    cr_assert_eq(drt_scene_load_string(text, "texture_test", &s, &d), DRT_OK, "%s", d.msg);
    struct drt_render_opts o;
    drt_render_opts_default(&o);
    o.effects = 0;
    o.spp = 1;
    struct drt_image img;
    struct drt_render_stats st;
    cr_assert_eq(drt_render(s, &o, &img, &st, &d), DRT_OK, "%s", d.msg);
    for (int j = 0; j < 8; j++)
        for (int i = 0; i < 8; i++) {
            const float *p = &img.px[((size_t)j * 8 + (size_t)i) * 3];
            const float *want = &k_quad[3 * ((j >= 4) * 2 + (i >= 4))];
            for (int c = 0; c < 3; c++)
                cr_expect(fabs(p[c] - L * want[c]) < 1e-5, "pixel (%d,%d) ch %d: %g, want %g", i, j, c, (double)p[c],
                          L * want[c]);
        }
    drt_image_free(&img);
    drt_scene_destroy(s);
    remove("/tmp/drt_texture_render.exr");
}

Test(texture, unreadable_image_is_an_error_at_the_directive)
{
    FILE *f = fopen("/tmp/drt_texture_bad.png", "wb");
    cr_assert_not_null(f);
    fputs("not a png", f);
    fclose(f);
    struct drt_scene *s = NULL;
    struct drt_diag d = {0};
    drt_status st = drt_scene_load_string(
        "WorldBegin\n\n  Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"/tmp/drt_texture_bad.png\"\n",
        "texture_test", &s, &d);
    cr_assert_eq(st, DRT_ERR_IO, "%s", d.msg);
    cr_assert_null(s);
    cr_expect_eq(d.line, 3);
    cr_expect_eq(d.col, 3);
    cr_expect(strstr(d.msg, "drt_texture_bad.png") != NULL, "%s", d.msg);
    remove("/tmp/drt_texture_bad.png");
}
