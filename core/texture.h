/* texture.h: image textures (see core/texture.c).  Loading a scene with its
 * images is drt_scene_load (core/scene.h); this is the lookup. */
#ifndef DRT_CORE_TEXTURE_H
#define DRT_CORE_TEXTURE_H

#include "scene.h"

/* The value of imagemap texture t at surface coordinates uv (pbrt-v4's uv
 * mapping, bilinear or point filtering, wrap, scale, invert); t->value when
 * the image is not loaded. */
drt_rgb drt_texture_image_eval(const struct drt_texture *t, drt_vec2 uv);

/* Environment maps.  pbrt-v4's equal-area square (Clarberg 2008) and its
 * inverse; the direction of map point st (equal-area, or pbrt-v3's lat-long
 * map: s = phi / 2pi, t = theta / pi) and back; and the map's radiance
 * toward unit light-space direction d (nearest pixel, or bilinear for
 * lat-long). */
drt_vec3 drt_equal_area_square_to_sphere(drt_vec2 p);
drt_vec2 drt_equal_area_sphere_to_square(drt_vec3 d);
drt_vec3 drt_envmap_dir(drt_vec2 st, bool latlong);
drt_vec2 drt_envmap_st(drt_vec3 d, bool latlong); /* the inverse of drt_envmap_dir */
drt_rgb drt_envmap_lookup(const float *env, int w, int h, bool latlong, drt_vec3 d);

#endif
