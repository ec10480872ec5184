/* vecmath.h: small value types and inline maths used everywhere in drt.
 *
 * drt_vec2, drt_vec3 and drt_rgb are plain float structs passed by value.
 * Frames map between world space and a local shading space whose z axis is
 * the normal.  Sample mappings (disk, hemisphere) take canonical uniform
 * samples u in [0,1)^2 and are pure functions of them. */
#ifndef DRT_CORE_VECMATH_H
#define DRT_CORE_VECMATH_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#define DRT_PI 3.14159265358979323846f
#define DRT_INV_PI 0.31830988618379067154f
#define DRT_ONE_MINUS_EPS 0x1.fffffep-1f /* largest float below 1 */

typedef struct drt_vec2 { float x, y; } drt_vec2;
typedef struct drt_vec3 { float x, y, z; } drt_vec3;
typedef struct drt_rgb { float r, g, b; } drt_rgb;

static inline drt_vec2 drt_v2(float x, float y) { return (drt_vec2){x, y}; }
static inline drt_vec3 drt_v3(float x, float y, float z) { return (drt_vec3){x, y, z}; }
static inline drt_vec3 drt_add(drt_vec3 a, drt_vec3 b) { return drt_v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline drt_vec3 drt_sub(drt_vec3 a, drt_vec3 b) { return drt_v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline drt_vec3 drt_mul(drt_vec3 a, float s) { return drt_v3(a.x * s, a.y * s, a.z * s); }
static inline drt_vec3 drt_neg(drt_vec3 a) { return drt_v3(-a.x, -a.y, -a.z); }
static inline drt_vec3 drt_madd(drt_vec3 a, drt_vec3 b, float s) { return drt_v3(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s); }
static inline float drt_dot(drt_vec3 a, drt_vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline drt_vec3 drt_cross(drt_vec3 a, drt_vec3 b)
{
    return drt_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float drt_length(drt_vec3 a) { return sqrtf(drt_dot(a, a)); }
static inline drt_vec3 drt_normalize(drt_vec3 a)
{
    float l = drt_length(a);
    return l > 0 ? drt_mul(a, 1.0f / l) : a;
}
static inline drt_vec3 drt_lerp3(float t, drt_vec3 a, drt_vec3 b) { return drt_add(drt_mul(a, 1 - t), drt_mul(b, t)); }
static inline float drt_clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }
static inline float drt_sqr(float v) { return v * v; }
static inline float drt_safe_sqrt(float v) { return sqrtf(v > 0 ? v : 0); }

static inline drt_rgb drt_rgb_make(float r, float g, float b) { return (drt_rgb){r, g, b}; }
static inline drt_rgb drt_rgb_all(float v) { return (drt_rgb){v, v, v}; }
static inline drt_rgb drt_rgb_add(drt_rgb a, drt_rgb b) { return (drt_rgb){a.r + b.r, a.g + b.g, a.b + b.b}; }
static inline drt_rgb drt_rgb_mul(drt_rgb a, drt_rgb b) { return (drt_rgb){a.r * b.r, a.g * b.g, a.b * b.b}; }
static inline drt_rgb drt_rgb_scale(drt_rgb a, float s) { return (drt_rgb){a.r * s, a.g * s, a.b * s}; }
static inline drt_rgb drt_rgb_madd(drt_rgb acc, drt_rgb a, drt_rgb b)
{
    return (drt_rgb){acc.r + a.r * b.r, acc.g + a.g * b.g, acc.b + a.b * b.b};
}
static inline drt_rgb drt_rgb_clamp01(drt_rgb a)
{
    return (drt_rgb){drt_clampf(a.r, 0, 1), drt_clampf(a.g, 0, 1), drt_clampf(a.b, 0, 1)};
}
/* Veach's power heuristic a^2 / (a^2 + b^2) for pdfs a, b, written as a
 * ratio of the smaller to the larger so that no square overflows (pdfs of
 * 1e20 and more come from huge or grazing emitters). */
static inline float drt_power_heuristic(float a, float b)
{
    if (!(a > 0))
        return 0;
    if (!(b > 0))
        return 1;
    if (isinf(a))
        return isinf(b) ? 0.5f : 1;
    if (a >= b) {
        float r = b / a;
        return 1 / (1 + r * r);
    }
    float r = a / b;
    return r * r / (1 + r * r);
}
static inline bool drt_rgb_is_black(drt_rgb a) { return a.r == 0 && a.g == 0 && a.b == 0; }
static inline float drt_rgb_max(drt_rgb a) { return fmaxf(a.r, fmaxf(a.g, a.b)); }
static inline float drt_rgb_avg(drt_rgb a) { return (a.r + a.g + a.b) * (1.0f / 3.0f); }
static inline float drt_rgb_luminance(drt_rgb a) { return 0.2126f * a.r + 0.7152f * a.g + 0.0722f * a.b; }
static inline bool drt_rgb_is_finite(drt_rgb a) { return isfinite(a.r) && isfinite(a.g) && isfinite(a.b); }

/* An orthonormal frame; to_local/from_local map directions between world and
 * the frame (z = n).  Built with Duff et al. 2017, "Building an orthonormal
 * basis, revisited". */
struct drt_frame { drt_vec3 s, t, n; };

static inline struct drt_frame drt_frame_from_z(drt_vec3 n)
{
    float sign = copysignf(1.0f, n.z);
    float a = -1.0f / (sign + n.z);
    float b = n.x * n.y * a;
    struct drt_frame f;
    f.s = drt_v3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
    f.t = drt_v3(b, sign + n.y * n.y * a, -n.y);
    f.n = n;
    return f;
}
static inline drt_vec3 drt_frame_to_local(const struct drt_frame *f, drt_vec3 v)
{
    return drt_v3(drt_dot(v, f->s), drt_dot(v, f->t), drt_dot(v, f->n));
}
static inline drt_vec3 drt_frame_from_local(const struct drt_frame *f, drt_vec3 v)
{
    return drt_add(drt_add(drt_mul(f->s, v.x), drt_mul(f->t, v.y)), drt_mul(f->n, v.z));
}

/* Shirley and Chiu's concentric map of [0,1)^2 onto the unit disk. */
static inline drt_vec2 drt_sample_disk_concentric(drt_vec2 u)
{
    float ox = 2 * u.x - 1, oy = 2 * u.y - 1;
    if (ox == 0 && oy == 0)
        return drt_v2(0, 0);
    float r, theta;
    if (fabsf(ox) > fabsf(oy)) {
        r = ox;
        theta = (DRT_PI / 4) * (oy / ox);
    } else {
        r = oy;
        theta = DRT_PI / 2 - (DRT_PI / 4) * (ox / oy);
    }
    return drt_v2(r * cosf(theta), r * sinf(theta));
}

/* Cosine-weighted hemisphere about +z (Malley's method); pdf = cos/pi. */
static inline drt_vec3 drt_sample_cosine_hemisphere(drt_vec2 u)
{
    drt_vec2 d = drt_sample_disk_concentric(u);
    float z = drt_safe_sqrt(1 - d.x * d.x - d.y * d.y);
    return drt_v3(d.x, d.y, z);
}

/* Uniform direction on the unit sphere; pdf = 1/(4 pi). */
static inline drt_vec3 drt_sample_uniform_sphere(drt_vec2 u)
{
    float z = 1 - 2 * u.x;
    float r = drt_safe_sqrt(1 - z * z);
    float phi = 2 * DRT_PI * u.y;
    return drt_v3(r * cosf(phi), r * sinf(phi), z);
}

/* Uniform point on a triangle as barycentrics (b0, b1), b2 = 1 - b0 - b1
 * (pbrt-v4's area-preserving warp, Heitz 2019 variant). */
static inline drt_vec2 drt_sample_triangle(drt_vec2 u)
{
    float b0, b1;
    if (u.x < u.y) {
        b0 = u.x / 2;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2;
        b0 = u.x - b1;
    }
    return drt_v2(b0, b1);
}

static inline drt_vec3 drt_reflect(drt_vec3 wo, drt_vec3 n) { return drt_sub(drt_mul(n, 2 * drt_dot(wo, n)), wo); }

#endif
