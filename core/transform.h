/* transform.h: 4x4 affine/projective transforms and two-key animated
 * transforms (pbrt's ActiveTransform / TransformTimes).
 *
 * Matrices are row-major, m[row][col], acting on column vectors: a point p
 * maps to m * (p, 1).  Every transform carries its inverse.  Names follow
 * pbrt: world_from_object maps object space to world space. */
#ifndef DRT_CORE_TRANSFORM_H
#define DRT_CORE_TRANSFORM_H

#include <stdbool.h>

#include "vecmath.h"

struct drt_xform {
    float m[4][4];
    float inv[4][4];
};

/* Two keys: at time t0 the transform is x[0], at t1 it is x[1].  When
 * `animated` is false x[1] equals x[0] and the times are irrelevant. */
struct drt_anim_xform {
    struct drt_xform x[2];
    float t0, t1;
    bool animated;
};

struct drt_xform drt_xform_identity(void);
/* From a matrix; false (and identity in *out) when m is singular. */
bool drt_xform_from_matrix(const float m[4][4], struct drt_xform *out);
struct drt_xform drt_xform_translate(drt_vec3 d);
struct drt_xform drt_xform_scale(drt_vec3 s);          /* singular when a component is 0: inv is then 0 */
struct drt_xform drt_xform_rotate(float degrees, drt_vec3 axis);
/* pbrt's LookAt: camera_from_world.  false when up is parallel to the view
 * direction or eye == look. */
bool drt_xform_look_at(drt_vec3 eye, drt_vec3 look, drt_vec3 up, struct drt_xform *out);
struct drt_xform drt_xform_mul(const struct drt_xform *a, const struct drt_xform *b); /* a * b */
struct drt_xform drt_xform_inverse(const struct drt_xform *a);
bool drt_xform_is_identity(const struct drt_xform *a);
bool drt_xform_equal(const struct drt_xform *a, const struct drt_xform *b);
/* The determinant of the 3x3 part (the volume scale), and whether it is
 * negative (handedness flips). */
double drt_xform_det3(const struct drt_xform *a);
bool drt_xform_swaps_handedness(const struct drt_xform *a);

drt_vec3 drt_xform_point(const struct drt_xform *a, drt_vec3 p);
drt_vec3 drt_xform_vector(const struct drt_xform *a, drt_vec3 v);
drt_vec3 drt_xform_normal(const struct drt_xform *a, drt_vec3 n); /* by the inverse transpose */

/* Decomposition into translation, rotation quaternion (x, y, z, w) and a
 * 3x3 scale/shear matrix, as pbrt's AnimatedTransform::Decompose. */
struct drt_xform_parts {
    drt_vec3 t;
    float q[4];
    float s[3][3];
};
void drt_xform_decompose(const struct drt_xform *a, struct drt_xform_parts *out);
/* The transform at time `time` (clamped to [t0, t1]), interpolating
 * translation linearly, rotation by quaternion slerp, scale linearly. */
struct drt_xform drt_anim_xform_at(const struct drt_anim_xform *a, float time);
struct drt_anim_xform drt_anim_xform_static(const struct drt_xform *x);
/* Animated with two different keys: it really moves. */
bool drt_anim_xform_moves(const struct drt_anim_xform *a);

#endif
