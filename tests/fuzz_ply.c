/* fuzz_ply.c: a libFuzzer target for drt's PLY reader (core/mesh.c).
 *
 * Each input is the bytes of a PLY file: it is written to a private
 * temporary file and loaded with drt_mesh_load().  The target checks the
 * loader's contract (core/mesh.h) and traps when it is broken:
 *   - on failure: the mesh is empty (P NULL, counts 0), the status is one
 *     the header documents (IO, SCENE, NOMEM) and the message names the file;
 *   - on success: there are triangles, every index is below nverts, every
 *     position (and normal and uv) is finite.
 * Sanitizers (address, undefined, leak) catch the rest.  Run by `make fuzz`
 * after the scene-parser target (tests/fuzz.mk). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../core/log.h"
#include "../core/mesh.h"

static char g_path[64];

static void quiet(void *user, enum drt_log_level level, const char *msg)
{
    (void)level, (void)msg, (void)user;
}

static void cleanup(void) { unlink(g_path); }

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    snprintf(g_path, sizeof g_path, "/tmp/drt-fuzz-ply-%d.ply", (int)getpid());
    drt_log_set_sink(quiet, NULL);
    atexit(cleanup);
    return 0;
}

static void check(int ok)
{
    if (!ok)
        __builtin_trap();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    FILE *f = fopen(g_path, "wb");
    if (!f)
        return 0;
    size_t n = fwrite(data, 1, size, f);
    fclose(f);
    if (n != size)
        return 0;
    struct drt_mesh m;
    struct drt_diag d = {0};
    uint32_t dropped = 0;
    drt_status st = drt_mesh_load(g_path, &m, &dropped, &d);
    if (st != DRT_OK) {
        check(!m.P && !m.N && !m.uv && !m.indices && m.ntris == 0);
        check(st == DRT_ERR_IO || st == DRT_ERR_SCENE || st == DRT_ERR_NOMEM);
        check(d.msg[0] != '\0' && strcmp(d.file, g_path) == 0);
        return 0;
    }
    check(m.ntris > 0 && m.P && m.indices);
    for (size_t i = 0; i < 3 * (size_t)m.ntris; i++)
        check(m.indices[i] < m.nverts);
    for (size_t i = 0; i < 3 * (size_t)m.nverts; i++) {
        check(isfinite(m.P[i]));
        check(!m.N || isfinite(m.N[i]));
    }
    for (size_t i = 0; m.uv && i < 2 * (size_t)m.nverts; i++)
        check(isfinite(m.uv[i]));
    drt_mesh_free(&m);
    return 0;
}
