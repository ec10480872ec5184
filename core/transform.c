/* transform.c: 4x4 transforms and two-key animated transforms, computed as
 * pbrt-v4 computes them (src/pbrt/util/transform.{h,cpp}).
 *
 * Storage is float; products, inverses and decompositions are computed in
 * double and rounded once, so that a chain of directives loses as little as
 * possible. */
#include "transform.h"

#include <math.h>
#include <string.h>

typedef double dmat4[4][4];

static void to_double(const float m[4][4], dmat4 out)
{
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            out[i][j] = m[i][j];
}

static void to_float(dmat4 m, float out[4][4])
{
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            out[i][j] = (float)m[i][j];
}

static void dmat_identity(dmat4 m)
{
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            m[i][j] = i == j ? 1.0 : 0.0;
}

static void dmat_mul(dmat4 a, dmat4 b, dmat4 out)
{
    dmat4 r;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0;
            for (int k = 0; k < 4; ++k)
                s += a[i][k] * b[k][j];
            r[i][j] = s;
        }
    memcpy(out, r, sizeof r);
}

/* Gauss-Jordan elimination with full pivoting (Numerical Recipes' gaussj, the
 * algorithm of pbrt-v4's Inverse(SquareMatrix<4>)).  false when singular. */
static bool dmat_inverse(dmat4 m, dmat4 out)
{
    int indxc[4], indxr[4], ipiv[4] = {0, 0, 0, 0};
    dmat4 minv;
    memcpy(minv, m, sizeof minv);
    for (int i = 0; i < 4; ++i) {
        int irow = 0, icol = 0;
        double big = 0;
        /* Choose pivot */
        for (int j = 0; j < 4; ++j) {
            if (ipiv[j] == 1)
                continue;
            for (int k = 0; k < 4; ++k) {
                if (ipiv[k] == 0) {
                    if (fabs(minv[j][k]) >= big) {
                        big = fabs(minv[j][k]);
                        irow = j;
                        icol = k;
                    }
                } else if (ipiv[k] > 1) {
                    return false;
                }
            }
        }
        ++ipiv[icol];
        /* Swap rows irow and icol for pivot */
        if (irow != icol)
            for (int k = 0; k < 4; ++k) {
                double t = minv[irow][k];
                minv[irow][k] = minv[icol][k];
                minv[icol][k] = t;
            }
        indxr[i] = irow;
        indxc[i] = icol;
        if (minv[icol][icol] == 0)
            return false;
        /* Set m[icol][icol] to one by scaling row icol appropriately */
        double pivinv = 1.0 / minv[icol][icol];
        minv[icol][icol] = 1.0;
        for (int j = 0; j < 4; ++j)
            minv[icol][j] *= pivinv;
        /* Subtract this row from others to zero out their columns */
        for (int j = 0; j < 4; ++j) {
            if (j == icol)
                continue;
            double save = minv[j][icol];
            minv[j][icol] = 0;
            for (int k = 0; k < 4; ++k)
                minv[j][k] -= minv[icol][k] * save;
        }
    }
    /* Swap columns to reflect permutation */
    for (int j = 3; j >= 0; --j) {
        if (indxr[j] == indxc[j])
            continue;
        for (int k = 0; k < 4; ++k) {
            double t = minv[k][indxr[j]];
            minv[k][indxr[j]] = minv[k][indxc[j]];
            minv[k][indxc[j]] = t;
        }
    }
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!isfinite(minv[i][j]))
                return false;
    memcpy(out, minv, sizeof minv);
    return true;
}

/* A transform from a double matrix; the inverse is zero when m is singular. */
static struct drt_xform xform_from_dmat(dmat4 m)
{
    struct drt_xform x;
    dmat4 inv;
    to_float(m, x.m);
    if (dmat_inverse(m, inv))
        to_float(inv, x.inv);
    else
        memset(x.inv, 0, sizeof x.inv);
    return x;
}

struct drt_xform drt_xform_identity(void)
{
    struct drt_xform x;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            x.m[i][j] = x.inv[i][j] = i == j ? 1.0f : 0.0f;
    return x;
}

bool drt_xform_from_matrix(const float m[4][4], struct drt_xform *out)
{
    dmat4 dm, inv;
    to_double(m, dm);
    if (!dmat_inverse(dm, inv)) {
        *out = drt_xform_identity();
        return false;
    }
    memcpy(out->m, m, sizeof out->m);
    to_float(inv, out->inv);
    return true;
}

struct drt_xform drt_xform_translate(drt_vec3 d)
{
    struct drt_xform x = drt_xform_identity();
    x.m[0][3] = d.x;
    x.m[1][3] = d.y;
    x.m[2][3] = d.z;
    x.inv[0][3] = -d.x;
    x.inv[1][3] = -d.y;
    x.inv[2][3] = -d.z;
    return x;
}

struct drt_xform drt_xform_scale(drt_vec3 s)
{
    struct drt_xform x = drt_xform_identity();
    x.m[0][0] = s.x;
    x.m[1][1] = s.y;
    x.m[2][2] = s.z;
    if (s.x == 0 || s.y == 0 || s.z == 0) {
        memset(x.inv, 0, sizeof x.inv);
    } else {
        x.inv[0][0] = 1.0f / s.x;
        x.inv[1][1] = 1.0f / s.y;
        x.inv[2][2] = 1.0f / s.z;
    }
    return x;
}

/* pbrt-v4's Rotate(sinTheta, cosTheta, axis): Rodrigues' formula about the
 * normalised axis; the inverse is the transpose. */
struct drt_xform drt_xform_rotate(float degrees, drt_vec3 axis)
{
    double len = sqrt((double)axis.x * axis.x + (double)axis.y * axis.y + (double)axis.z * axis.z);
    if (!(len > 0))
        return drt_xform_identity();
    double ax = axis.x / len, ay = axis.y / len, az = axis.z / len;
    double theta = degrees * (3.14159265358979323846 / 180.0);
    double s = sin(theta), c = cos(theta);
    dmat4 m;
    dmat_identity(m);
    m[0][0] = ax * ax + (1 - ax * ax) * c;
    m[0][1] = ax * ay * (1 - c) - az * s;
    m[0][2] = ax * az * (1 - c) + ay * s;
    m[1][0] = ax * ay * (1 - c) + az * s;
    m[1][1] = ay * ay + (1 - ay * ay) * c;
    m[1][2] = ay * az * (1 - c) - ax * s;
    m[2][0] = ax * az * (1 - c) - ay * s;
    m[2][1] = ay * az * (1 - c) + ax * s;
    m[2][2] = az * az + (1 - az * az) * c;
    struct drt_xform x;
    to_float(m, x.m);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            x.inv[i][j] = x.m[j][i];
    return x;
}

/* pbrt-v4's LookAt: world_from_camera has the columns right, newUp, dir and
 * pos; the result is its inverse, camera_from_world. */
bool drt_xform_look_at(drt_vec3 eye, drt_vec3 look, drt_vec3 up, struct drt_xform *out)
{
    double dx = (double)look.x - eye.x, dy = (double)look.y - eye.y, dz = (double)look.z - eye.z;
    double dl = sqrt(dx * dx + dy * dy + dz * dz);
    double ul = sqrt((double)up.x * up.x + (double)up.y * up.y + (double)up.z * up.z);
    *out = drt_xform_identity();
    if (!(dl > 0) || !(ul > 0) || !isfinite(dl) || !isfinite(ul))
        return false;
    dx /= dl;
    dy /= dl;
    dz /= dl;
    double ux = up.x / ul, uy = up.y / ul, uz = up.z / ul;
    /* right = normalize(cross(normalize(up), dir)) */
    double rx = uy * dz - uz * dy, ry = uz * dx - ux * dz, rz = ux * dy - uy * dx;
    double rl = sqrt(rx * rx + ry * ry + rz * rz);
    if (!(rl > 0))
        return false;
    rx /= rl;
    ry /= rl;
    rz /= rl;
    /* newUp = cross(dir, right) */
    double nx = dy * rz - dz * ry, ny = dz * rx - dx * rz, nz = dx * ry - dy * rx;
    dmat4 wfc = {
        {rx, nx, dx, eye.x},
        {ry, ny, dy, eye.y},
        {rz, nz, dz, eye.z},
        {0, 0, 0, 1},
    };
    dmat4 cfw;
    if (!dmat_inverse(wfc, cfw))
        return false;
    to_float(cfw, out->m);
    to_float(wfc, out->inv);
    return true;
}

struct drt_xform drt_xform_mul(const struct drt_xform *a, const struct drt_xform *b)
{
    dmat4 am, bm, ai, bi, m, inv;
    to_double(a->m, am);
    to_double(b->m, bm);
    to_double(a->inv, ai);
    to_double(b->inv, bi);
    dmat_mul(am, bm, m);
    dmat_mul(bi, ai, inv); /* (a b)^-1 = b^-1 a^-1 */
    struct drt_xform x;
    to_float(m, x.m);
    to_float(inv, x.inv);
    return x;
}

struct drt_xform drt_xform_inverse(const struct drt_xform *a)
{
    struct drt_xform x;
    memcpy(x.m, a->inv, sizeof x.m);
    memcpy(x.inv, a->m, sizeof x.inv);
    return x;
}

bool drt_xform_is_identity(const struct drt_xform *a)
{
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (a->m[i][j] != (i == j ? 1.0f : 0.0f))
                return false;
    return true;
}

bool drt_xform_equal(const struct drt_xform *a, const struct drt_xform *b)
{
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (a->m[i][j] != b->m[i][j])
                return false;
    return true;
}

static double det3(double m[3][3])
{
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

double drt_xform_det3(const struct drt_xform *a)
{
    double m[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            m[i][j] = a->m[i][j];
    return det3(m);
}

bool drt_xform_swaps_handedness(const struct drt_xform *a) { return drt_xform_det3(a) < 0; }

bool drt_anim_xform_moves(const struct drt_anim_xform *a)
{
    return a->animated && !drt_xform_equal(&a->x[0], &a->x[1]);
}

drt_vec3 drt_xform_point(const struct drt_xform *a, drt_vec3 p)
{
    const float(*m)[4] = a->m;
    double x = p.x, y = p.y, z = p.z;
    double xp = m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3];
    double yp = m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3];
    double zp = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
    double wp = m[3][0] * x + m[3][1] * y + m[3][2] * z + m[3][3];
    if (wp != 1 && wp != 0) {
        xp /= wp;
        yp /= wp;
        zp /= wp;
    }
    return drt_v3((float)xp, (float)yp, (float)zp);
}

drt_vec3 drt_xform_vector(const struct drt_xform *a, drt_vec3 v)
{
    const float(*m)[4] = a->m;
    double x = v.x, y = v.y, z = v.z;
    return drt_v3((float)(m[0][0] * x + m[0][1] * y + m[0][2] * z),
                  (float)(m[1][0] * x + m[1][1] * y + m[1][2] * z),
                  (float)(m[2][0] * x + m[2][1] * y + m[2][2] * z));
}

drt_vec3 drt_xform_normal(const struct drt_xform *a, drt_vec3 n)
{
    const float(*mi)[4] = a->inv;
    double x = n.x, y = n.y, z = n.z;
    return drt_v3((float)(mi[0][0] * x + mi[1][0] * y + mi[2][0] * z),
                  (float)(mi[0][1] * x + mi[1][1] * y + mi[2][1] * z),
                  (float)(mi[0][2] * x + mi[1][2] * y + mi[2][2] * z));
}

/* ---- Decomposition and interpolation (pbrt's AnimatedTransform) ---- */

/* A rotation matrix to a unit quaternion (x, y, z, w): pbrt-v4's
 * Transform::operator Quaternion. */
static void quat_from_matrix(double m[3][3], double q[4])
{
    double trace = m[0][0] + m[1][1] + m[2][2];
    if (trace > 0) {
        /* Compute w from matrix trace, then xyz */
        double s = sqrt(trace + 1.0);
        q[3] = s / 2.0;
        s = 0.5 / s;
        q[0] = (m[2][1] - m[1][2]) * s;
        q[1] = (m[0][2] - m[2][0]) * s;
        q[2] = (m[1][0] - m[0][1]) * s;
    } else {
        /* Compute largest of x, y, or z, then remaining components */
        const int nxt[3] = {1, 2, 0};
        double qv[3];
        int i = 0;
        if (m[1][1] > m[0][0])
            i = 1;
        if (m[2][2] > m[i][i])
            i = 2;
        int j = nxt[i], k = nxt[j];
        double s = (m[i][i] - (m[j][j] + m[k][k])) + 1.0;
        s = s > 0 ? sqrt(s) : 0;
        qv[i] = s * 0.5;
        if (s != 0)
            s = 0.5 / s;
        q[3] = (m[k][j] - m[j][k]) * s;
        qv[j] = (m[j][i] + m[i][j]) * s;
        qv[k] = (m[k][i] + m[i][k]) * s;
        q[0] = qv[0];
        q[1] = qv[1];
        q[2] = qv[2];
    }
    double l = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (l > 0)
        for (int c = 0; c < 4; ++c)
            q[c] /= l;
    else {
        q[0] = q[1] = q[2] = 0;
        q[3] = 1;
    }
}

/* The rotation matrix of a unit quaternion (pbrt's Quaternion::ToTransform,
 * transposed there "since we are left-handed"; this is the same matrix). */
static void quat_to_matrix(const double q[4], double m[3][3])
{
    double x = q[0], y = q[1], z = q[2], w = q[3];
    double xx = x * x, yy = y * y, zz = z * z;
    double xy = x * y, xz = x * z, yz = y * z;
    double wx = x * w, wy = y * w, wz = z * w;
    m[0][0] = 1 - 2 * (yy + zz);
    m[0][1] = 2 * (xy - wz);
    m[0][2] = 2 * (xz + wy);
    m[1][0] = 2 * (xy + wz);
    m[1][1] = 1 - 2 * (xx + zz);
    m[1][2] = 2 * (yz - wx);
    m[2][0] = 2 * (xz - wy);
    m[2][1] = 2 * (yz + wx);
    m[2][2] = 1 - 2 * (xx + yy);
}

struct parts_d {
    double t[3], q[4], s[3][3];
};

/* pbrt's Transform::Decompose: translation, then the polar decomposition
 * M = R S by the iteration R <- (R + R^-T) / 2, then S = R^-1 M.  Unlike
 * pbrt (its "XXX TODO FIXME deal with flip"), a reflection is moved into S
 * so that R is a proper rotation and has a quaternion. */
static void decompose_d(const float mf[4][4], struct parts_d *p)
{
    double m[3][3], r[3][3];
    for (int i = 0; i < 3; ++i) {
        p->t[i] = mf[i][3];
        for (int j = 0; j < 3; ++j)
            m[i][j] = r[i][j] = mf[i][j];
    }
    bool ok = true;
    for (int count = 0; count < 100; ++count) {
        /* Compute next matrix Rnext in series */
        dmat4 rt, rit;
        dmat_identity(rt);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                rt[i][j] = r[j][i];
        if (!dmat_inverse(rt, rit)) {
            ok = false;
            break;
        }
        double rnext[3][3], norm = 0;
        for (int i = 0; i < 3; ++i) {
            double n = 0;
            for (int j = 0; j < 3; ++j) {
                rnext[i][j] = (r[i][j] + rit[i][j]) / 2;
                n += fabs(r[i][j] - rnext[i][j]);
            }
            norm = fmax(norm, n);
        }
        memcpy(r, rnext, sizeof r);
        if (!(norm > 1e-4))
            break;
    }
    if (!ok) {
        /* Singular (a zero scale): no unique rotation; keep M as the scale. */
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                r[i][j] = i == j ? 1.0 : 0.0;
    } else if (det3(r) < 0) {
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                r[i][j] = -r[i][j];
    }
    /* S = R^T M: R is orthonormal after convergence */
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0;
            for (int k = 0; k < 3; ++k)
                s += r[k][i] * m[k][j];
            p->s[i][j] = s;
        }
    quat_from_matrix(r, p->q);
}

void drt_xform_decompose(const struct drt_xform *a, struct drt_xform_parts *out)
{
    struct parts_d p;
    decompose_d(a->m, &p);
    out->t = drt_v3((float)p.t[0], (float)p.t[1], (float)p.t[2]);
    for (int c = 0; c < 4; ++c)
        out->q[c] = (float)p.q[c];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            out->s[i][j] = (float)p.s[i][j];
}

static double sin_x_over_x(double x)
{
    return 1 - x * x == 1 ? 1 : sin(x) / x;
}

/* pbrt-v4's Slerp, written with sin(x)/x so that it is stable near theta = 0. */
static void slerp(double t, const double q1[4], const double q2[4], double out[4])
{
    double dot = q1[0] * q2[0] + q1[1] * q2[1] + q1[2] * q2[2] + q1[3] * q2[3];
    double theta = acos(fmin(1.0, fmax(-1.0, dot)));
    double d = sin_x_over_x(theta);
    double a = (1 - t) * sin_x_over_x((1 - t) * theta) / d;
    double b = t * sin_x_over_x(t * theta) / d;
    double l = 0;
    for (int c = 0; c < 4; ++c) {
        out[c] = a * q1[c] + b * q2[c];
        l += out[c] * out[c];
    }
    l = sqrt(l);
    for (int c = 0; c < 4; ++c)
        out[c] = l > 0 ? out[c] / l : (c == 3 ? 1 : 0);
}

struct drt_xform drt_anim_xform_at(const struct drt_anim_xform *a, float time)
{
    if (!a->animated || !(time > a->t0))
        return a->x[0];
    if (time >= a->t1)
        return a->x[1];
    double dt = ((double)time - a->t0) / ((double)a->t1 - a->t0);

    struct parts_d p0, p1;
    decompose_d(a->x[0].m, &p0);
    decompose_d(a->x[1].m, &p1);
    /* Flip R[1] if needed to select shortest path */
    double dot = 0;
    for (int c = 0; c < 4; ++c)
        dot += p0.q[c] * p1.q[c];
    if (dot < 0)
        for (int c = 0; c < 4; ++c)
            p1.q[c] = -p1.q[c];

    /* Interpolate translation, rotation and scale at dt */
    double q[4], r[3][3], s[3][3];
    slerp(dt, p0.q, p1.q, q);
    quat_to_matrix(q, r);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            s[i][j] = (1 - dt) * p0.s[i][j] + dt * p1.s[i][j];

    /* M = Translate(T) * R * S */
    dmat4 m;
    dmat_identity(m);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            double v = 0;
            for (int k = 0; k < 3; ++k)
                v += r[i][k] * s[k][j];
            m[i][j] = v;
        }
        m[i][3] = (1 - dt) * p0.t[i] + dt * p1.t[i];
    }
    return xform_from_dmat(m);
}

struct drt_anim_xform drt_anim_xform_static(const struct drt_xform *x)
{
    struct drt_anim_xform a;
    a.x[0] = *x;
    a.x[1] = *x;
    a.t0 = 0;
    a.t1 = 1;
    a.animated = false;
    return a;
}
