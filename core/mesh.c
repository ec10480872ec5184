/* mesh.c: PLY files read directly, other mesh files through Assimp's C API,
 * and the mesh checks.  See mesh.h. */
#include "mesh.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <sys/stat.h>

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "log.h"

void drt_mesh_free(struct drt_mesh *m)
{
    if (!m)
        return;
    free(m->P);
    free(m->N);
    free(m->uv);
    free(m->indices);
    memset(m, 0, sizeof *m);
}

static bool tri_degenerate(const float *P, const uint32_t *t)
{
    const float *a = P + 3 * (size_t)t[0], *b = P + 3 * (size_t)t[1], *c = P + 3 * (size_t)t[2];
    double e1[3] = {(double)b[0] - a[0], (double)b[1] - a[1], (double)b[2] - a[2]};
    double e2[3] = {(double)c[0] - a[0], (double)c[1] - a[1], (double)c[2] - a[2]};
    double x = e1[1] * e2[2] - e1[2] * e2[1];
    double y = e1[2] * e2[0] - e1[0] * e2[2];
    double z = e1[0] * e2[1] - e1[1] * e2[0];
    return x == 0 && y == 0 && z == 0;
}

static bool all_finite(const float *v, size_t n, size_t *bad)
{
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(v[i])) {
            *bad = i;
            return false;
        }
    return true;
}

drt_status drt_mesh_check(struct drt_mesh *m, uint32_t *ndropped, char *msg, size_t msgsize)
{
    *ndropped = 0;
    size_t bad;
    /* Every index must name a vertex */
    for (size_t i = 0; i < 3 * (size_t)m->ntris; ++i)
        if (m->indices[i] >= m->nverts) {
            snprintf(msg, msgsize, "index %lu out of range for %lu vertices (triangle %lu)",
                     (unsigned long)m->indices[i], (unsigned long)m->nverts,
                     (unsigned long)(i / 3));
            return DRT_ERR_SCENE;
        }
    /* Every value must be finite */
    if (!all_finite(m->P, 3 * (size_t)m->nverts, &bad)) {
        snprintf(msg, msgsize, "vertex %lu has a non-finite position", (unsigned long)(bad / 3));
        return DRT_ERR_SCENE;
    }
    if (m->N && !all_finite(m->N, 3 * (size_t)m->nverts, &bad)) {
        snprintf(msg, msgsize, "vertex %lu has a non-finite normal", (unsigned long)(bad / 3));
        return DRT_ERR_SCENE;
    }
    if (m->uv && !all_finite(m->uv, 2 * (size_t)m->nverts, &bad)) {
        snprintf(msg, msgsize, "vertex %lu has a non-finite uv", (unsigned long)(bad / 2));
        return DRT_ERR_SCENE;
    }
    /* Drop zero-area triangles, keeping the order of the others */
    uint32_t kept = 0;
    for (uint32_t t = 0; t < m->ntris; ++t) {
        const uint32_t *tri = m->indices + 3 * (size_t)t;
        if (tri_degenerate(m->P, tri))
            continue;
        if (kept != t)
            memmove(m->indices + 3 * (size_t)kept, tri, 3 * sizeof *tri);
        ++kept;
    }
    *ndropped = m->ntris - kept;
    m->ntris = kept;
    return DRT_OK;
}

/* Does every mesh of the scene have this attribute?  (A merged mesh keeps an
 * attribute only if all its parts have it.) */
static bool all_have_normals(const struct aiScene *sc)
{
    for (unsigned i = 0; i < sc->mNumMeshes; ++i)
        if (sc->mMeshes[i]->mNumVertices > 0 && !sc->mMeshes[i]->mNormals)
            return false;
    return true;
}

static bool all_have_uvs(const struct aiScene *sc)
{
    for (unsigned i = 0; i < sc->mNumMeshes; ++i)
        if (sc->mMeshes[i]->mNumVertices > 0 && !sc->mMeshes[i]->mTextureCoords[0])
            return false;
    return true;
}

static bool any_has_normals(const struct aiScene *sc)
{
    for (unsigned i = 0; i < sc->mNumMeshes; ++i)
        if (sc->mMeshes[i]->mNormals)
            return true;
    return false;
}

static bool any_has_uvs(const struct aiScene *sc)
{
    for (unsigned i = 0; i < sc->mNumMeshes; ++i)
        if (sc->mMeshes[i]->mTextureCoords[0])
            return true;
    return false;
}

/* ---- PLY files are checked in full, then read ----
 *
 * A PLY file can say anything in its header: a 200-byte file may declare
 * 10^8 vertices, a header may never end, a face may name vertex 7 of 3
 * (Assimp trusted such files, and hung, aborted or leaked).  pbrt's meshes
 * are nearly all PLY, so drt walks the whole file first: the header must be
 * well formed and name vertex positions and faces, the body must hold
 * exactly what the header declares (binary) or at least that many values
 * (ascii), and every face index must name a vertex.  Only then is it read
 * (read_ply below).  Other formats go to Assimp. */

enum ply_format { PLY_ASCII, PLY_LE, PLY_BE };

#define PLY_MAX_ELEMENTS 32
#define PLY_MAX_PROPS 32

struct ply_type {
    int size; /* bytes; 0 for an unknown type */
    bool is_float, is_signed;
};

/* What a vertex property holds, for the reader. */
enum ply_role { PLY_OTHER, PLY_X, PLY_Y, PLY_Z, PLY_NX, PLY_NY, PLY_NZ, PLY_U, PLY_V };

struct ply_prop {
    struct ply_type item;  /* a scalar, or the items of a list */
    struct ply_type count; /* size 0 for a scalar */
    bool is_index;         /* the face's vertex_indices / vertex_index */
    enum ply_role role;    /* of a vertex scalar */
};

/* A checked header: what the body holds and where it starts. */
struct ply_header {
    enum ply_format fmt;
    size_t body;
    int nelems;
    struct ply_element *elems;
};

/* The role of vertex property `name`: the names pbrt-v4's reader (RPly)
 * and Assimp accept for positions, normals and texture coordinates. */
static enum ply_role ply_role(const char *name)
{
    static const struct {
        const char *name;
        enum ply_role role;
    } roles[] = {{"x", PLY_X},         {"y", PLY_Y},         {"z", PLY_Z},         {"nx", PLY_NX},
                 {"ny", PLY_NY},       {"nz", PLY_NZ},       {"u", PLY_U},         {"v", PLY_V},
                 {"s", PLY_U},         {"t", PLY_V},         {"texture_u", PLY_U}, {"texture_v", PLY_V},
                 {"texture_s", PLY_U}, {"texture_t", PLY_V}};
    for (size_t i = 0; i < sizeof roles / sizeof roles[0]; ++i)
        if (strcmp(name, roles[i].name) == 0)
            return roles[i].role;
    return PLY_OTHER;
}

struct ply_element {
    uint64_t count;
    int nprops;
    bool is_vertex, is_face;
    struct ply_prop props[PLY_MAX_PROPS];
};

static struct ply_type ply_type(const char *t)
{
    static const struct {
        const char *name;
        struct ply_type type;
    } types[] = {
        {"char", {1, false, true}},    {"uchar", {1, false, false}}, {"int8", {1, false, true}},
        {"uint8", {1, false, false}},  {"short", {2, false, true}},  {"ushort", {2, false, false}},
        {"int16", {2, false, true}},   {"uint16", {2, false, false}}, {"int", {4, false, true}},
        {"uint", {4, false, false}},   {"int32", {4, false, true}},  {"uint32", {4, false, false}},
        {"float", {4, true, true}},    {"float32", {4, true, true}}, {"double", {8, true, true}},
        {"float64", {8, true, true}},
    };
    for (size_t i = 0; i < sizeof types / sizeof types[0]; ++i)
        if (strcmp(t, types[i].name) == 0)
            return types[i].type;
    return (struct ply_type){0, false, false};
}

struct ply_reader {
    enum ply_format fmt;
    const unsigned char *q, *end;
};

/* The next value of type t as a double; false at the end of the data or,
 * in an ascii file, at a token that is not a number.  The one decoder of
 * both passes: check_ply and read_ply. */
static bool ply_next(struct ply_reader *r, struct ply_type t, double *out)
{
    if (r->fmt == PLY_ASCII) {
        const unsigned char *p = r->q;
        while (p < r->end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n'))
            ++p;
        const unsigned char *s = p;
        while (p < r->end && !(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n'))
            ++p;
        size_t n = (size_t)(p - s);
        char buf[64], *e;
        if (n == 0 || n >= sizeof buf)
            return false;
        memcpy(buf, s, n);
        buf[n] = '\0';
        *out = strtod(buf, &e);
        r->q = p;
        return *e == '\0';
    }
    if ((size_t)(r->end - r->q) < (size_t)t.size)
        return false;
    unsigned char b[8];
    for (int i = 0; i < t.size; ++i)
        b[i] = r->fmt == PLY_BE ? r->q[t.size - 1 - i] : r->q[i];
    r->q += t.size;
    if (t.is_float) {
        if (t.size == 4) {
            float f;
            memcpy(&f, b, 4);
            *out = f;
        } else {
            memcpy(out, b, 8);
        }
        return true;
    }
    uint64_t v = 0;
    for (int i = t.size - 1; i >= 0; --i)
        v = (v << 8) | b[i];
    if (t.is_signed && t.size < 8 && (v >> (8 * t.size - 1)) & 1)
        v |= ~(uint64_t)0 << (8 * t.size); /* sign-extend */
    *out = t.is_signed ? (double)(int64_t)v : (double)v;
    return true;
}

/* A count or an index: a non-negative integer (of any PLY type). */
static bool ply_uint(double v, uint64_t *out)
{
    if (!(v >= 0) || v != floor(v) || v > 1e18)
        return false;
    *out = (uint64_t)v;
    return true;
}

static drt_status ply_bad(const char *path, struct drt_diag *d, const char *why)
{
    return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0, "mesh file '%s' is truncated or corrupt: %s",
                        path, why);
}

static drt_status check_ply(const char *path, const char *data, size_t size,
                            struct ply_element *elems, struct ply_header *hdr, struct drt_diag *d)
{
    /* ---- The header, line by line ---- */
    enum ply_format fmt = PLY_ASCII;
    bool have_format = false, have_x = false, have_indices = false;
    int nelems = 0;
    const char *p = data, *end = data + size;
    size_t body = 0;
    for (bool first = true;; first = false) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        if (!nl)
            return ply_bad(path, d, "its PLY header has no end_header");
        char line[256];
        size_t n = (size_t)(nl - p);
        if (n >= sizeof line)
            n = sizeof line - 1;
        memcpy(line, p, n);
        line[n] = '\0';
        p = nl + 1;
        if (first) {
            if (strncmp(line, "ply", 3) != 0)
                return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0,
                                    "mesh file '%s' is not a PLY file (no \"ply\" magic)", path);
            continue;
        }
        char w[5][64] = {"", "", "", "", ""};
        int nw = sscanf(line, "%63s %63s %63s %63s %63s", w[0], w[1], w[2], w[3], w[4]);
        if (nw < 1 || strcmp(w[0], "comment") == 0 || strcmp(w[0], "obj_info") == 0)
            continue;
        if (strcmp(w[0], "end_header") == 0) {
            body = (size_t)(p - data);
            break;
        }
        if (strcmp(w[0], "format") == 0 && nw >= 2) {
            if (strcmp(w[1], "ascii") == 0)
                fmt = PLY_ASCII;
            else if (strcmp(w[1], "binary_little_endian") == 0)
                fmt = PLY_LE;
            else if (strcmp(w[1], "binary_big_endian") == 0)
                fmt = PLY_BE;
            else
                return ply_bad(path, d, "unknown PLY format");
            have_format = true;
        } else if (strcmp(w[0], "element") == 0 && nw >= 3) {
            if (nelems == PLY_MAX_ELEMENTS)
                return ply_bad(path, d, "too many PLY elements");
            struct ply_element *e = &elems[nelems++];
            memset(e, 0, sizeof *e);
            char *ep;
            errno = 0;
            unsigned long long c = strtoull(w[2], &ep, 10);
            if (*ep || errno || w[2][0] == '-' || c > ((uint64_t)1 << 40))
                return ply_bad(path, d, "a PLY element count is not a number");
            e->count = c;
            e->is_vertex = strcmp(w[1], "vertex") == 0;
            e->is_face = strcmp(w[1], "face") == 0;
        } else if (strcmp(w[0], "property") == 0 && nw >= 3) {
            if (nelems == 0)
                return ply_bad(path, d, "a PLY property outside any element");
            struct ply_element *e = &elems[nelems - 1];
            if (e->nprops == PLY_MAX_PROPS)
                return ply_bad(path, d, "too many properties in a PLY element");
            struct ply_prop *pr = &e->props[e->nprops++];
            const char *name;
            if (strcmp(w[1], "list") == 0) {
                if (nw < 5)
                    return ply_bad(path, d, "a PLY list property is incomplete");
                pr->count = ply_type(w[2]);
                pr->item = ply_type(w[3]);
                name = w[4];
                if (!pr->count.size)
                    return ply_bad(path, d, "unknown PLY list count type");
            } else {
                pr->count = (struct ply_type){0, false, false};
                pr->item = ply_type(w[1]);
                name = w[2];
            }
            if (!pr->item.size)
                return ply_bad(path, d, "unknown PLY property type");
            if (e->is_vertex && strcmp(name, "x") == 0)
                have_x = true;
            pr->role = e->is_vertex && !pr->count.size ? ply_role(name) : PLY_OTHER;
            pr->is_index = e->is_face && pr->count.size &&
                           (strcmp(name, "vertex_indices") == 0 || strcmp(name, "vertex_index") == 0);
            have_indices |= pr->is_index;
        } else {
            return ply_bad(path, d, "an unknown line in its PLY header");
        }
    }
    if (!have_format)
        return ply_bad(path, d, "its PLY header has no format line");
    if (!have_x)
        return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0,
                            "mesh file '%s' has no vertex positions (element vertex, property x)",
                            path);
    if (!have_indices)
        return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0,
                            "mesh file '%s' contains no faces (element face, list vertex_indices)",
                            path);
    uint64_t nverts = 0;
    for (int i = 0; i < nelems; ++i)
        if (elems[i].is_vertex)
            nverts = elems[i].count;
    *hdr = (struct ply_header){fmt, body, nelems, elems};

    /* ---- The body: exactly what the header declares ---- */
    struct ply_reader r = {fmt, (const unsigned char *)data + body, (const unsigned char *)end};
    for (int i = 0; i < nelems; ++i) {
        /* A binary element without lists has a fixed size: check it at once */
        bool fixed = fmt != PLY_ASCII;
        uint64_t item = 0;
        for (int j = 0; j < elems[i].nprops; ++j) {
            fixed &= elems[i].props[j].count.size == 0;
            item += (uint64_t)elems[i].props[j].item.size;
        }
        if (fixed) {
            if (item && elems[i].count > (uint64_t)(r.end - r.q) / item)
                return ply_bad(path, d, "its PLY data is shorter than its header declares");
            r.q += elems[i].count * item;
            continue;
        }
        for (uint64_t k = 0; elems[i].nprops > 0 && k < elems[i].count; ++k)
            for (int j = 0; j < elems[i].nprops; ++j) {
                const struct ply_prop *pr = &elems[i].props[j];
                uint64_t n = 1, v;
                double x;
                if (pr->count.size && !(ply_next(&r, pr->count, &x) && ply_uint(x, &n)))
                    return ply_bad(path, d, "its PLY data ends early or has a bad list count");
                if (fmt != PLY_ASCII && n > (uint64_t)(r.end - r.q) / (uint64_t)pr->item.size)
                    return ply_bad(path, d, "its PLY data is shorter than its header declares");
                for (uint64_t q = 0; q < n; ++q) {
                    if (!ply_next(&r, pr->item, &x))
                        return ply_bad(path, d, "its PLY data ends early or is not numeric");
                    if (pr->is_index && !(ply_uint(x, &v) && v < nverts))
                        return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0,
                                            "mesh file '%s': index %.17g out of range for %llu vertices", path, x,
                                            (unsigned long long)nverts);
                }
            }
    }
    return DRT_OK;
}

static bool is_ply(const char *path, FILE *f)
{
    char magic[4] = "";
    size_t n = fread(magic, 1, 3, f);
    rewind(f);
    const char *dot = strrchr(path, '.');
    return (n == 3 && memcmp(magic, "ply", 3) == 0) || (dot && strcasecmp(dot, ".ply") == 0);
}

/* ---- Reading a checked PLY file ----
 *
 * Assimp's PLY importer keeps every value of the file as a separate object
 * and then un-indexes and re-joins the vertices: for the million-triangle
 * benchmark mesh it takes ~1 s and ~380 MB beyond the mesh itself.  A file
 * check_ply accepted is simple to read directly: the vertices' positions,
 * normals and uvs as floats, and every face as a fan (0, k, k+1), as the
 * Assimp path does, straight into the drt_mesh arrays. */

static drt_status read_ply(const char *path, const char *data, size_t size, const struct ply_header *h,
                           struct drt_mesh *out, struct drt_diag *d)
{
    /* The vertex element check_ply indexed against (the last one), what it
     * holds, and how many triangles the faces make. */
    const struct ply_element *ve = NULL;
    bool has[PLY_V + 1] = {false};
    for (int i = 0; i < h->nelems; ++i)
        if (h->elems[i].is_vertex)
            ve = &h->elems[i];
    for (int j = 0; ve && j < ve->nprops; ++j)
        has[ve->props[j].role] = true;
    bool normals = has[PLY_NX] && has[PLY_NY] && has[PLY_NZ], uvs = has[PLY_U] && has[PLY_V];
    uint64_t nverts = ve ? ve->count : 0;
    if (nverts >= UINT32_MAX)
        return drt_diag_set(d, DRT_ERR_NOMEM, path, 0, 0, "mesh file '%s' is too large (%llu vertices)", path,
                            (unsigned long long)nverts);
    size_t tcap = 0;
    for (int i = 0; i < h->nelems; ++i)
        if (h->elems[i].is_face)
            tcap += (size_t)h->elems[i].count; /* a first guess: one triangle per face */
    out->nverts = (uint32_t)nverts;
    out->P = calloc(3 * (size_t)nverts + 1, sizeof(float));
    out->N = normals ? malloc((3 * (size_t)nverts + 1) * sizeof(float)) : NULL;
    out->uv = uvs ? malloc((2 * (size_t)nverts + 1) * sizeof(float)) : NULL;
    tcap = tcap ? tcap : 1;
    out->indices = malloc(3 * tcap * sizeof(uint32_t));
    if (!out->P || !out->indices || (normals && !out->N) || (uvs && !out->uv))
        goto nomem;

    struct ply_reader r = {h->fmt, (const unsigned char *)data + h->body, (const unsigned char *)data + size};
    size_t t = 0;
    for (int i = 0; i < h->nelems; ++i) {
        const struct ply_element *e = &h->elems[i];
        for (uint64_t k = 0; k < e->count && e->nprops > 0; ++k)
            for (int j = 0; j < e->nprops; ++j) {
                const struct ply_prop *pr = &e->props[j];
                double v, n = 1;
                if (pr->count.size && !ply_next(&r, pr->count, &n))
                    goto corrupt;
                if (!pr->count.size) {
                    if (!ply_next(&r, pr->item, &v))
                        goto corrupt;
                    if (e == ve) {
                        float f = (float)v;
                        switch (pr->role) {
                        case PLY_X: case PLY_Y: case PLY_Z:
                            out->P[3 * k + (size_t)(pr->role - PLY_X)] = f;
                            break;
                        case PLY_NX: case PLY_NY: case PLY_NZ:
                            if (normals)
                                out->N[3 * k + (size_t)(pr->role - PLY_NX)] = f;
                            break;
                        case PLY_U: case PLY_V:
                            if (uvs)
                                out->uv[2 * k + (size_t)(pr->role - PLY_U)] = f;
                            break;
                        default:
                            break;
                        }
                    }
                    continue;
                }
                /* A list: a face's vertex indices become a fan; others are skipped. */
                uint32_t first = 0, prev = 0;
                for (uint64_t q = 0; q < (uint64_t)n; ++q) {
                    if (!ply_next(&r, pr->item, &v))
                        goto corrupt;
                    if (!pr->is_index)
                        continue;
                    uint32_t idx = (uint32_t)v; /* check_ply: 0 <= v < nverts */
                    if (q == 0) {
                        first = idx;
                    } else if (q >= 2) {
                        if (t == tcap) {
                            size_t cap = 2 * tcap;
                            uint32_t *p = realloc(out->indices, 3 * cap * sizeof(uint32_t));
                            if (!p || cap >= UINT32_MAX / 3)
                                goto nomem;
                            out->indices = p;
                            tcap = cap;
                        }
                        out->indices[3 * t] = first;
                        out->indices[3 * t + 1] = prev;
                        out->indices[3 * t + 2] = idx;
                        ++t;
                    }
                    prev = idx;
                }
            }
    }
    if (t == 0) {
        drt_mesh_free(out);
        return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0, "mesh file '%s' contains no triangles", path);
    }
    out->ntris = (uint32_t)t;
    return DRT_OK;
corrupt:
    drt_mesh_free(out);
    return ply_bad(path, d, "its PLY data ends early");
nomem:
    drt_mesh_free(out);
    return drt_diag_set(d, DRT_ERR_NOMEM, path, 0, 0, "out of memory loading mesh file '%s'", path);
}

/* Checks a PLY file (see above) and reads it into *out. */
static drt_status load_ply_file(const char *path, FILE *f, uint64_t file_size, struct drt_mesh *out,
                                struct drt_diag *d)
{
    if (file_size > SIZE_MAX)
        return drt_diag_set(d, DRT_ERR_NOMEM, path, 0, 0, "mesh file '%s' is too large", path);
    void *map = mmap(NULL, (size_t)file_size, PROT_READ, MAP_PRIVATE, fileno(f), 0);
    if (map == MAP_FAILED)
        return drt_diag_set(d, DRT_ERR_IO, path, 0, 0, "cannot read mesh file '%s': %s", path,
                            strerror(errno));
    struct ply_element *elems = calloc(PLY_MAX_ELEMENTS, sizeof *elems);
    struct ply_header h = {PLY_ASCII, 0, 0, NULL};
    drt_status st = elems ? check_ply(path, map, (size_t)file_size, elems, &h, d)
                          : drt_diag_set(d, DRT_ERR_NOMEM, path, 0, 0, "out of memory");
    if (st == DRT_OK)
        st = read_ply(path, map, (size_t)file_size, &h, out, d);
    free(elems);
    munmap(map, (size_t)file_size);
    return st;
}

/* Merges the triangles of all meshes of `sc` into *out. */
static drt_status merge_meshes(const struct aiScene *sc, const char *path, struct drt_mesh *out,
                               struct drt_diag *d)
{
    uint64_t nverts = 0, ntris = 0;
    for (unsigned i = 0; i < sc->mNumMeshes; ++i) {
        const struct aiMesh *m = sc->mMeshes[i];
        nverts += m->mNumVertices;
        for (unsigned f = 0; f < m->mNumFaces; ++f)
            if (m->mFaces[f].mNumIndices >= 3)
                ntris += m->mFaces[f].mNumIndices - 2;
    }
    if (ntris == 0)
        return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0, "mesh file '%s' contains no triangles",
                            path);
    if (nverts >= UINT32_MAX || ntris >= UINT32_MAX / 3)
        return drt_diag_set(d, DRT_ERR_NOMEM, path, 0, 0,
                            "mesh file '%s' is too large (%llu vertices, %llu triangles)", path,
                            (unsigned long long)nverts, (unsigned long long)ntris);

    bool normals = all_have_normals(sc), uvs = all_have_uvs(sc);
    if (!normals && any_has_normals(sc))
        drt_warn_at(path, 0, 0, "only some meshes in '%s' have normals; normals ignored", path);
    if (!uvs && any_has_uvs(sc))
        drt_warn_at(path, 0, 0,
                    "only some meshes in '%s' have texture coordinates; uvs ignored", path);

    out->nverts = (uint32_t)nverts;
    out->ntris = (uint32_t)ntris;
    out->P = malloc(3 * (size_t)nverts * sizeof(float) + 1);
    out->indices = malloc(3 * (size_t)ntris * sizeof(uint32_t));
    out->N = normals ? malloc(3 * (size_t)nverts * sizeof(float) + 1) : NULL;
    out->uv = uvs ? malloc(2 * (size_t)nverts * sizeof(float) + 1) : NULL;
    if (!out->P || !out->indices || (normals && !out->N) || (uvs && !out->uv)) {
        drt_mesh_free(out);
        return drt_diag_set(d, DRT_ERR_NOMEM, path, 0, 0,
                            "out of memory loading mesh file '%s'", path);
    }

    /* Copy vertices and triangles, offsetting each mesh's indices */
    size_t v = 0, t = 0;
    for (unsigned i = 0; i < sc->mNumMeshes; ++i) {
        const struct aiMesh *m = sc->mMeshes[i];
        for (unsigned k = 0; k < m->mNumVertices; ++k) {
            out->P[3 * (v + k) + 0] = m->mVertices[k].x;
            out->P[3 * (v + k) + 1] = m->mVertices[k].y;
            out->P[3 * (v + k) + 2] = m->mVertices[k].z;
            if (normals) {
                out->N[3 * (v + k) + 0] = m->mNormals[k].x;
                out->N[3 * (v + k) + 1] = m->mNormals[k].y;
                out->N[3 * (v + k) + 2] = m->mNormals[k].z;
            }
            if (uvs) {
                out->uv[2 * (v + k) + 0] = m->mTextureCoords[0][k].x;
                out->uv[2 * (v + k) + 1] = m->mTextureCoords[0][k].y;
            }
        }
        for (unsigned f = 0; f < m->mNumFaces; ++f) {
            const struct aiFace *face = &m->mFaces[f];
            /* Polygons as fans (0, k, k+1), the split of Assimp's aiProcess_Triangulate
             * for convex polygons; points and lines are skipped */
            for (unsigned k = 1; k + 1 < face->mNumIndices; ++k) {
                const unsigned corner[3] = {0, k, k + 1};
                for (int c = 0; c < 3; ++c) {
                    /* Out-of-range indices stay out of range after the offset */
                    uint64_t idx = (uint64_t)face->mIndices[corner[c]];
                    idx = idx >= m->mNumVertices ? UINT32_MAX : idx + v;
                    out->indices[3 * t + c] = (uint32_t)idx;
                }
                ++t;
            }
        }
        v += m->mNumVertices;
    }
    return DRT_OK;
}

drt_status drt_mesh_load(const char *path, struct drt_mesh *out, uint32_t *ndropped,
                         struct drt_diag *d)
{
    memset(out, 0, sizeof *out);
    if (ndropped)
        *ndropped = 0;

    /* Open it ourselves first, for a plain system error message */
    FILE *f = fopen(path, "rb");
    if (!f)
        return drt_diag_set(d, DRT_ERR_IO, path, 0, 0, "cannot open mesh file '%s': %s", path,
                            strerror(errno));
    struct stat st;
    if (fstat(fileno(f), &st) != 0)
        st.st_mode = S_IFREG; /* let Assimp report it */
    if (S_ISDIR(st.st_mode)) {
        fclose(f);
        return drt_diag_set(d, DRT_ERR_IO, path, 0, 0, "cannot open mesh file '%s': %s", path,
                            strerror(EISDIR));
    }
    if (!S_ISREG(st.st_mode)) {
        fclose(f);
        return drt_diag_set(d, DRT_ERR_IO, path, 0, 0,
                            "cannot read mesh file '%s': not a regular file", path);
    }
    if (st.st_size == 0) {
        fclose(f);
        return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0, "mesh file '%s' is empty", path);
    }
    drt_status st2;
    if (is_ply(path, f)) {
        st2 = load_ply_file(path, f, (uint64_t)st.st_size, out, d);
        fclose(f);
    } else {
        fclose(f);
        const struct aiScene *sc =
            aiImportFile(path, aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices |
                                   aiProcess_ValidateDataStructure);
        if (!sc) {
            const char *why = aiGetErrorString();
            return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0, "cannot import mesh file '%s': %s",
                                path, why && *why ? why : "unknown Assimp error");
        }
        st2 = merge_meshes(sc, path, out, d);
        aiReleaseImport(sc);
    }
    if (st2 != DRT_OK)
        return st2;

    char msg[256];
    uint32_t dropped;
    drt_status cs = drt_mesh_check(out, &dropped, msg, sizeof msg);
    if (cs != DRT_OK) {
        drt_mesh_free(out);
        return drt_diag_set(d, cs, path, 0, 0, "mesh file '%s': %s", path, msg);
    }
    if (ndropped)
        *ndropped = dropped;
    else if (dropped)
        drt_warn_at(path, 0, 0, "mesh file '%s': dropped %lu degenerate (zero-area) triangle%s",
                    path, (unsigned long)dropped, dropped == 1 ? "" : "s");
    if (out->ntris == 0) {
        drt_mesh_free(out);
        return drt_diag_set(d, DRT_ERR_SCENE, path, 0, 0,
                            "mesh file '%s' has no triangles of nonzero area", path);
    }
    return DRT_OK;
}

/* ---- Loop subdivision (pbrt's loopsubdiv) ---- */

/* An edge of a triangle: its endpoints (lo < hi), the face's third vertex. */
struct sd_edge {
    uint32_t lo, hi, opp;
};

static int sd_edge_cmp(const void *pa, const void *pb)
{
    const struct sd_edge *a = pa, *b = pb;
    if (a->lo != b->lo)
        return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi)
        return a->hi < b->hi ? -1 : 1;
    return 0;
}

/* One level: the even (old) vertices moved by Loop's rules, one odd vertex
 * per edge, each triangle into four.  Edges with one face, or more than
 * two, are boundaries (creases), which follow the cubic B-spline rules.
 * With `limit`, the even vertices go to their limit positions instead. */
static drt_status sd_level(const float *P, uint32_t nv, const uint32_t *idx, uint32_t nt, bool limit, float **P_out,
                           uint32_t *nv_out, uint32_t **idx_out)
{
    size_t ne3 = 3 * (size_t)nt;
    struct sd_edge *e = malloc(ne3 * sizeof *e);
    uint32_t *edge_of = malloc(ne3 * sizeof *edge_of); /* face corner -> unique edge */
    double *sum = calloc((size_t)nv * 3, sizeof *sum), *bsum = calloc((size_t)nv * 3, sizeof *bsum);
    uint32_t *val = calloc(nv, sizeof *val), *bval = calloc(nv, sizeof *bval);
    float *Q = NULL;
    uint32_t *T = NULL;
    drt_status st = DRT_ERR_NOMEM;
    if (!e || !edge_of || !sum || !bsum || !val || !bval)
        goto done;
    for (uint32_t t = 0; t < nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t a = idx[3 * t + k], b = idx[3 * t + (k + 1) % 3], c = idx[3 * t + (k + 2) % 3];
            e[3 * (size_t)t + k] = (struct sd_edge){a < b ? a : b, a < b ? b : a, c};
        }
    /* Sort a copy to find the unique edges and their face counts */
    struct sd_edge *s = malloc(ne3 * sizeof *s);
    if (!s)
        goto done;
    memcpy(s, e, ne3 * sizeof *s);
    qsort(s, ne3, sizeof *s, sd_edge_cmp);
    size_t nu = 0;
    uint32_t *first = malloc((ne3 + 1) * sizeof *first); /* start of unique edge u in s */
    if (!first) {
        free(s);
        goto done;
    }
    for (size_t i = 0; i < ne3; i++)
        if (i == 0 || sd_edge_cmp(&s[i - 1], &s[i]) != 0)
            first[nu++] = (uint32_t)i;
    first[nu] = (uint32_t)ne3;
    if ((uint64_t)nv + nu > UINT32_MAX || 4 * (uint64_t)nt > UINT32_MAX / 3) {
        free(s);
        free(first);
        goto done;
    }
    /* The unique edges in order (their first entries), to look corners up in */
    struct sd_edge *uniq = limit ? NULL : malloc((nu ? nu : 1) * sizeof *uniq);
    if (!limit && !uniq) {
        free(s);
        free(first);
        goto done;
    }
    for (size_t u = 0; u < nu && !limit; u++)
        uniq[u] = s[first[u]];
    for (size_t c = 0; c < ne3 && !limit; c++)
        edge_of[c] = (uint32_t)((struct sd_edge *)bsearch(&e[c], uniq, nu, sizeof *uniq, sd_edge_cmp) - uniq);
    free(uniq);
    /* Neighbour sums: every unique edge once per endpoint */
    for (size_t u = 0; u < nu; u++) {
        const struct sd_edge *x = &s[first[u]];
        bool boundary = first[u + 1] - first[u] != 2;
        for (int k = 0; k < 2; k++) {
            uint32_t v = k ? x->hi : x->lo, w = k ? x->lo : x->hi;
            for (int j = 0; j < 3; j++)
                sum[3 * (size_t)v + j] += P[3 * (size_t)w + j];
            val[v]++;
            if (boundary) {
                for (int j = 0; j < 3; j++)
                    bsum[3 * (size_t)v + j] += P[3 * (size_t)w + j];
                bval[v]++;
            }
        }
    }
    /* the limit pass moves the old vertices only */
    uint32_t nq = limit ? nv : nv + (uint32_t)nu;
    Q = malloc((size_t)nq * 3 * sizeof *Q);
    T = limit ? NULL : malloc(12 * (size_t)nt * sizeof *T);
    if (!Q || (!limit && !T)) {
        free(s);
        free(first);
        goto done;
    }
    for (uint32_t v = 0; v < nv; v++) {
        const float *p = P + 3 * (size_t)v;
        double w_self, w_nb;
        const double *nb;
        if (bval[v] == 2) {
            /* a boundary curve: 3/4 v + 1/8 each neighbour (limit 3/5, 1/5) */
            w_self = limit ? 0.6 : 0.75;
            w_nb = limit ? 0.2 : 0.125;
            nb = bsum + 3 * (size_t)v;
        } else if (bval[v] > 0 || val[v] < 2) {
            w_self = 1, w_nb = 0, nb = sum + 3 * (size_t)v; /* a corner or a non-manifold vertex stays */
        } else {
            double n = val[v], beta = val[v] == 3 ? 3.0 / 16 : 3.0 / (8 * n);
            if (limit) {
                double gamma = 1 / (n + 3 / (8 * beta));
                w_self = 1 - n * gamma, w_nb = gamma;
            } else {
                w_self = 1 - n * beta, w_nb = beta;
            }
            nb = sum + 3 * (size_t)v;
        }
        for (int j = 0; j < 3; j++)
            Q[3 * (size_t)v + j] = (float)(w_self * p[j] + w_nb * nb[j]);
    }
    for (size_t u = 0; u < nu && !limit; u++) {
        size_t n = first[u + 1] - first[u];
        const struct sd_edge *x = &s[first[u]];
        float *q = Q + 3 * ((size_t)nv + u);
        for (int j = 0; j < 3; j++) {
            double a = P[3 * (size_t)x->lo + j], b = P[3 * (size_t)x->hi + j];
            if (n == 2)
                q[j] = (float)(0.375 * (a + b) + 0.125 * (P[3 * (size_t)x[0].opp + j] + P[3 * (size_t)x[1].opp + j]));
            else
                q[j] = (float)(0.5 * (a + b));
        }
    }
    for (uint32_t t = 0; t < nt && !limit; t++) {
        uint32_t a = idx[3 * t], b = idx[3 * t + 1], c = idx[3 * t + 2];
        uint32_t ab = nv + edge_of[3 * (size_t)t], bc = nv + edge_of[3 * (size_t)t + 1], ca = nv + edge_of[3 * (size_t)t + 2];
        uint32_t quad[12] = {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca};
        memcpy(T + 12 * (size_t)t, quad, sizeof quad);
    }
    free(s);
    free(first);
    *P_out = Q;
    *nv_out = nq;
    *idx_out = T;
    Q = NULL;
    T = NULL;
    st = DRT_OK;
done:
    free(e);
    free(edge_of);
    free(sum);
    free(bsum);
    free(val);
    free(bval);
    free(Q);
    free(T);
    return st;
}

/* Smooth vertex normals: the area-weighted normals of the faces around. */
static drt_status sd_normals(struct drt_mesh *m)
{
    float *N = calloc((size_t)m->nverts * 3, sizeof *N);
    if (!N)
        return DRT_ERR_NOMEM;
    for (uint32_t t = 0; t < m->ntris; t++) {
        const uint32_t *i = m->indices + 3 * (size_t)t;
        const float *a = m->P + 3 * (size_t)i[0], *b = m->P + 3 * (size_t)i[1], *c = m->P + 3 * (size_t)i[2];
        float u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        float n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        for (int k = 0; k < 3; k++)
            for (int j = 0; j < 3; j++)
                N[3 * (size_t)i[k] + j] += n[j];
    }
    for (uint32_t v = 0; v < m->nverts; v++) {
        float *n = N + 3 * (size_t)v;
        float l = sqrtf(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (l > 0)
            for (int j = 0; j < 3; j++)
                n[j] /= l;
    }
    free(m->N);
    m->N = N;
    return DRT_OK;
}

drt_status drt_mesh_loop_subdivide(struct drt_mesh *m, int levels)
{
    if (levels < 0)
        levels = 0;
    /* refuse before any work: ntris * 4^levels */
    uint64_t count = m->ntris;
    for (int l = 0; l < levels; l++)
        if ((count *= 4) > DRT_MESH_SUBDIVIDE_MAX_TRIS)
            return DRT_ERR_USAGE;
    for (int l = 0; l <= levels; l++) {
        /* the last pass moves the vertices to the limit surface and is not split */
        bool limit = l == levels;
        float *Q;
        uint32_t nq, *T;
        drt_status st = sd_level(m->P, m->nverts, m->indices, m->ntris, limit, &Q, &nq, &T);
        if (st != DRT_OK)
            return st;
        if (limit) {
            /* keep the topology, take the limit positions of the old vertices */
            memcpy(m->P, Q, (size_t)m->nverts * 3 * sizeof *Q);
            free(Q);
            break;
        }
        free(m->P);
        free(m->indices);
        free(m->uv);
        m->uv = NULL;
        m->P = Q;
        m->nverts = nq;
        m->indices = T;
        m->ntris *= 4;
    }
    return sd_normals(m);
}
