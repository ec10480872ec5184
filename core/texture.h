/* texture.h: image textures (see core/texture.c).  Loading a scene with its
 * images is drt_scene_load (core/scene.h); this is the lookup. */
#ifndef DRT_CORE_TEXTURE_H
#define DRT_CORE_TEXTURE_H

#include "scene.h"

/* The value of imagemap texture t at surface coordinates uv (pbrt-v4's uv
 * mapping, bilinear or point filtering, wrap, scale, invert); t->value when
 * the image is not loaded. */
drt_rgb drt_texture_image_eval(const struct drt_texture *t, drt_vec2 uv);

#endif
