/* mesh.h: triangle meshes from files (PLY, OBJ, glTF and the other formats
 * Assimp reads) and the checks every triangle mesh in a scene passes.
 *
 * PLY files (pbrt's plymesh) are checked in full by drt (header, sizes,
 * face indices) and read by drt itself: Assimp's PLY importer trusts the
 * header (and hangs, aborts or leaks on some malformed files) and needs
 * ~1 s and ~380 MB beyond the mesh for a million triangles.  Every other
 * format goes through Assimp's C API (assimp/cimport.h; mesh.c is its only
 * includer): all meshes of a file are merged, with node transforms applied
 * (aiProcess_PreTransformVertices) and identical vertices joined.  Either
 * way polygons become fans (0, k, k+1), so a quad splits along its 0-2
 * diagonal; normals are taken from the file when it has them and never
 * generated. */
#ifndef DRT_CORE_MESH_H
#define DRT_CORE_MESH_H

#include <stddef.h>
#include <stdint.h>

#include "status.h"

/* A triangle mesh in its own (object) space.  Arrays are malloc'd and owned
 * by whoever holds the struct; drt_mesh_free releases them. */
struct drt_mesh {
    uint32_t nverts, ntris;
    float *P;          /* 3 * nverts */
    float *N;          /* 3 * nverts, or NULL when the file has no normals */
    float *uv;         /* 2 * nverts, or NULL when the file has no texture coordinates */
    uint32_t *indices; /* 3 * ntris */
};

/* Loads `path`.  On success fills *out, already checked and cleaned by
 * drt_mesh_check; the number of degenerate triangles dropped goes to
 * *ndropped, or, when ndropped is NULL, into one warning naming `path`.
 * Errors, with d->file = path and line/col 0 (callers that know where the
 * file was named re-locate the message):
 *   DRT_ERR_IO     the file cannot be opened or read ("cannot open mesh file ...: <strerror>"),
 *                  or is not a regular file;
 *   DRT_ERR_SCENE  Assimp cannot import it (Assimp's message), it is empty,
 *                  it is a PLY file that is truncated or inconsistent with its
 *                  header or has no faces, it holds no triangles, an index is
 *                  out of range, or a value is NaN/inf;
 *   DRT_ERR_NOMEM  out of memory, or more than 2^32 - 1 vertices.
 * *out is zeroed on error. */
drt_status drt_mesh_load(const char *path, struct drt_mesh *out, uint32_t *ndropped,
                         struct drt_diag *d);

/* Checks a mesh in place: every index < nverts, every P (and N, uv)
 * component finite; then removes zero-area triangles (exactly zero cross
 * product, which includes repeated indices), compacting `indices` and
 * lowering ntris.  *ndropped receives the number removed.  On failure
 * returns DRT_ERR_SCENE with a message naming the offending triangle or
 * vertex (for example "index 7 out of range for 4 vertices") and leaves the
 * mesh unchanged; the caller fills in the location. */
drt_status drt_mesh_check(struct drt_mesh *m, uint32_t *ndropped, char *msg, size_t msgsize);

void drt_mesh_free(struct drt_mesh *m); /* accepts NULL; zeroes *m */

/* pbrt's loopsubdiv: `levels` rounds of Loop subdivision (Loop 1987: each
 * triangle into four, even vertices by the valence rule beta = 3/16 or
 * 3/(8n), odd ones 3/8 + 3/8 + 1/8 + 1/8; boundary and non-manifold edges
 * as creases with the cubic B-spline rules), then every vertex moved to its
 * limit position, and smooth vertex normals.  uvs are dropped (pbrt's
 * loopsubdiv has none).  DRT_ERR_USAGE when the result would exceed
 * DRT_MESH_SUBDIVIDE_MAX_TRIS triangles, DRT_ERR_NOMEM when out of memory;
 * the mesh is valid either way. */
#define DRT_MESH_SUBDIVIDE_MAX_TRIS (1u << 20)
drt_status drt_mesh_loop_subdivide(struct drt_mesh *m, int levels);

#endif
