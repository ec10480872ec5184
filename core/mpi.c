/* mpi.c: the MPI runtime (core/dist.h), the only includer of <mpi.h>.
 *
 * Built into ./drt-mpi only (tests/mpi.mk); ./drt links core/dist_local.c.
 *
 * A render is split by tiles, dealt round-robin (tile t to rank t % size):
 * interleaved tiles spread an uneven scene's expensive regions over every
 * rank, and each rank still renders its tiles with all its threads.  Rank 0
 * then gathers every other rank's tiles (their px floats and sum doubles,
 * one record per pixel) and copies them into its image.  Copying, never
 * adding, keeps the image bit-identical to one process's, -0.0 and NaN
 * included.
 *
 * Waiting.  OpenMPI's blocking calls spin a core while they wait; a rank
 * that finished early would steal that core from a rank still rendering on
 * the same machine.  So every wait that can be long (agreeing after a
 * render or a sweep's jobs, broadcasts) is a non-blocking call tested
 * with a short sleep in between.
 *
 * The default build leaves this file out (Makefile); should it be
 * compiled anyway, without DRT_MPI it is empty and ./drt stays MPI-free. */
#ifdef DRT_MPI /* tests/mpi.mk defines it; a default build compiles nothing here */
#include "dist.h"

#include <errno.h>
#include <limits.h>
#include <mpi.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "log.h"
#include "render.h"

/* render.c's tile edge, which decides which pixels a rank owns. */
#ifndef DRT_RENDER_TILE
#define DRT_RENDER_TILE 16
#endif

static int g_rank, g_size = 1, g_node_size = 1;
static bool g_init;
static char g_describe[MPI_MAX_LIBRARY_VERSION_STRING + 64] = "MPI (not initialised)";

drt_status drt_dist_init(int *argc, char ***argv, struct drt_diag *d)
{
    int provided = 0;
    int rc = MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    if (rc != MPI_SUCCESS) {
        char err[MPI_MAX_ERROR_STRING];
        int len = 0;
        MPI_Error_string(rc, err, &len);
        return drt_diag_set(d, DRT_ERR_MPI, "", 0, 0, "cannot start MPI: %s", err);
    }
    g_init = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_size);

    /* The ranks sharing this machine, for the default thread count. */
    MPI_Comm node;
    if (MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node) == MPI_SUCCESS) {
        MPI_Comm_size(node, &g_node_size);
        MPI_Comm_free(&node);
    }
    char lib[MPI_MAX_LIBRARY_VERSION_STRING];
    int len = 0;
    MPI_Get_library_version(lib, &len);
    lib[strcspn(lib, ",\n")] = 0; /* "Open MPI v4.1.4" */
    snprintf(g_describe, sizeof g_describe, "%s, %d rank%s (%d on this machine)", lib, g_size, g_size == 1 ? "" : "s",
             g_node_size);
    if (provided < MPI_THREAD_FUNNELED && g_rank == 0)
        drt_log(DRT_LOG_WARN, "drt: warning: the MPI library offers no thread support (level %d); drt's render "
                              "threads never call MPI, which usually works",
                provided);
    return DRT_OK;
}

void drt_dist_finalize(void)
{
    int fin = 0;
    if (g_init && MPI_Finalized(&fin) == MPI_SUCCESS && !fin)
        MPI_Finalize();
    g_init = false;
}

int drt_dist_rank(void)
{
    return g_rank;
}

int drt_dist_size(void)
{
    return g_size;
}

int drt_dist_node_size(void)
{
    return g_node_size;
}

const char *drt_dist_describe(void)
{
    return g_describe;
}

int drt_dist_threads(int requested)
{
    long online = sysconf(_SC_NPROCESSORS_ONLN);
    if (online < 1)
        online = 1;
    int bound = (int)online;
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0)
        bound = CPU_COUNT(&set);
    if (requested > 0) {
        if (requested > bound)
            drt_log(DRT_LOG_WARN,
                    "drt: warning: this rank is bound to %d CPU%s but renders with %d threads, which then share "
                    "them; give each rank its cores (mpirun --map-by slot:PE=%d or --bind-to none; srun "
                    "--cpus-per-task=%d)",
                    bound, bound == 1 ? "" : "s", requested, requested, requested);
        return requested;
    }
    if (bound < online)
        return bound;
    int share = (int)online / g_node_size;
    return share > 0 ? share : 1;
}

/* Wait for a non-blocking request, sleeping between tests: from 50 us up
 * to 2 ms, so a short wait stays short and a long one costs no CPU. */
static void wait_gently(MPI_Request *req)
{
    long ns = 50 * 1000;
    for (;;) {
        int done = 0;
        MPI_Test(req, &done, MPI_STATUS_IGNORE);
        if (done)
            return;
        struct timespec ts = {0, ns};
        nanosleep(&ts, NULL);
        if (ns < 2 * 1000 * 1000)
            ns *= 2;
    }
}

drt_status drt_dist_agree(drt_status st, struct drt_diag *d)
{
    if (g_size == 1)
        return st;
    /* The lowest failing rank, or size when every rank succeeded. */
    int mine = st != DRT_OK ? g_rank : g_size, first = g_size;
    MPI_Request req;
    MPI_Iallreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD, &req);
    wait_gently(&req);
    if (first == g_size)
        return DRT_OK;
    struct {
        int status;
        struct drt_diag diag;
    } m;
    memset(&m, 0, sizeof m);
    if (g_rank == first) {
        m.status = (int)st;
        if (d)
            m.diag = *d;
        if (!m.diag.msg[0])
            snprintf(m.diag.msg, sizeof m.diag.msg, "%s", drt_status_str(st));
    }
    MPI_Bcast(&m, (int)sizeof m, MPI_BYTE, first, MPI_COMM_WORLD);
    if (d) {
        *d = m.diag;
        size_t n = strlen(d->msg);
        if (first != 0)
            snprintf(d->msg + n, sizeof d->msg - n, " (on rank %d of %d)", first, g_size);
    }
    return (drt_status)m.status;
}

void drt_dist_bcast(void *buf, size_t n)
{
    if (g_size == 1)
        return;
    const size_t chunk = (size_t)1 << 30;
    for (size_t off = 0; off < n; off += chunk) {
        size_t k = n - off < chunk ? n - off : chunk;
        MPI_Request req;
        MPI_Ibcast((char *)buf + off, (int)k, MPI_BYTE, 0, MPI_COMM_WORLD, &req);
        wait_gently(&req);
    }
}

/* Gather records of rec bytes to rank 0: this rank sends n of them from
 * send; rank 0 receives counts[r] of them from rank r at displs[r] (in
 * records) in recv.  Counts are in records so that they fit an int. */
static void gather_records(const void *send, int n, size_t rec, void *recv, const int *counts, const int *displs)
{
    MPI_Datatype t;
    MPI_Type_contiguous((int)rec, MPI_BYTE, &t);
    MPI_Type_commit(&t);
    MPI_Gatherv(send, n, t, recv, counts, displs, t, 0, MPI_COMM_WORLD);
    MPI_Type_free(&t);
}

drt_status drt_dist_collect(void *rows, size_t row_size, size_t nrows, const int *owner, struct drt_diag *d)
{
    if (g_size == 1)
        return DRT_OK;
    int *counts = calloc((size_t)g_size, sizeof *counts), *displs = calloc((size_t)g_size, sizeof *displs);
    drt_status st = DRT_OK;
    char *send = NULL, *recv = NULL;
    if (!counts || !displs || nrows > INT_MAX) {
        st = drt_diag_set(d, DRT_ERR_NOMEM, "", 0, 0, "out of memory collecting results");
    } else {
        for (size_t i = 0; i < nrows; i++)
            counts[owner[i]]++;
        for (int r = 1; r < g_size; r++)
            displs[r] = displs[r - 1] + counts[r - 1];
        send = malloc(row_size * (size_t)counts[g_rank] + 1);
        recv = g_rank == 0 ? malloc(row_size * nrows + 1) : NULL;
        if (!send || (g_rank == 0 && !recv))
            st = drt_diag_set(d, DRT_ERR_NOMEM, "", 0, 0, "out of memory collecting results");
    }
    if ((st = drt_dist_agree(st, d)) == DRT_OK) {
        size_t k = 0;
        for (size_t i = 0; i < nrows; i++)
            if (owner[i] == g_rank)
                memcpy(send + row_size * k++, (char *)rows + row_size * i, row_size);
        gather_records(send, counts[g_rank], row_size, recv, counts, displs);
        if (g_rank == 0) {
            int *next = displs; /* consumed in place: the next row of each rank */
            for (size_t i = 0; i < nrows; i++)
                if (owner[i] != 0)
                    memcpy((char *)rows + row_size * i, recv + row_size * (size_t)next[owner[i]]++, row_size);
        }
    }
    free(send);
    free(recv);
    free(counts);
    free(displs);
    return st;
}

/* ---- the distributed render ------------------------------------------- */

struct tiling {
    int w, h, tiles_x, ntiles;
};

static struct tiling tiling_of(int w, int h)
{
    struct tiling t = {w, h, (w + DRT_RENDER_TILE - 1) / DRT_RENDER_TILE, 0};
    t.ntiles = t.tiles_x * ((h + DRT_RENDER_TILE - 1) / DRT_RENDER_TILE);
    return t;
}

/* The pixel rectangle [x0, x1) x [y0, y1) of tile i (render.c's order). */
static void tile_rect(const struct tiling *t, int i, int *x0, int *x1, int *y0, int *y1)
{
    *x0 = (i % t->tiles_x) * DRT_RENDER_TILE;
    *y0 = (i / t->tiles_x) * DRT_RENDER_TILE;
    *x1 = *x0 + DRT_RENDER_TILE < t->w ? *x0 + DRT_RENDER_TILE : t->w;
    *y1 = *y0 + DRT_RENDER_TILE < t->h ? *y0 + DRT_RENDER_TILE : t->h;
}

static size_t npx_of(const struct drt_image *img)
{
    return (size_t)img->w * (size_t)img->h;
}

static size_t owned_pixels(const struct tiling *t, int rank)
{
    size_t n = 0;
    for (int i = rank; i < t->ntiles; i += g_size) {
        int x0, x1, y0, y1;
        tile_rect(t, i, &x0, &x1, &y0, &y1);
        n += (size_t)(x1 - x0) * (size_t)(y1 - y0);
    }
    return n;
}

/* Copy the records of rank's tiles between the image and buf, in tile
 * order, then row by row: a record is a pixel's nch floats, then its 4
 * sum doubles.  pack: image -> buf; else buf -> image. */
static void copy_tiles(struct drt_image *img, const struct tiling *t, int rank, char *buf, bool pack)
{
    size_t fl = (size_t)img->nch * sizeof(float), db = 4 * sizeof(double), rec = fl + db;
    for (int i = rank; i < t->ntiles; i += g_size) {
        int x0, x1, y0, y1;
        tile_rect(t, i, &x0, &x1, &y0, &y1);
        for (int y = y0; y < y1; y++)
            for (int x = x0; x < x1; x++) {
                size_t p = (size_t)y * (size_t)img->w + (size_t)x;
                float *px = &img->px[p * (size_t)img->nch];
                double *sum = &img->sum[p * 4];
                if (pack) {
                    memcpy(buf, px, fl);
                    memcpy(buf + fl, sum, db);
                } else {
                    memcpy(px, buf, fl);
                    memcpy(sum, buf + fl, db);
                }
                buf += rec;
            }
    }
}

/* Rank 0 receives every other rank's tiles into img. */
static drt_status assemble(struct drt_image *img, struct drt_diag *d)
{
    struct tiling t = tiling_of(img->w, img->h);
    size_t rec = (size_t)img->nch * sizeof(float) + 4 * sizeof(double);
    size_t npx = (size_t)img->w * (size_t)img->h;
    int *counts = calloc((size_t)g_size, sizeof *counts), *displs = calloc((size_t)g_size, sizeof *displs);
    char *send = NULL, *recv = NULL;
    drt_status st = DRT_OK;
    if (npx > INT_MAX) {
        st = drt_diag_set(d, DRT_ERR_USAGE, "", 0, 0, "a %dx%d image is too large to distribute", img->w, img->h);
    } else if (!counts || !displs) {
        st = drt_diag_set(d, DRT_ERR_NOMEM, "", 0, 0, "out of memory");
    } else {
        /* Rank 0's own tiles are in place already: it receives the rest. */
        for (int r = 1; r < g_size; r++) {
            counts[r] = (int)owned_pixels(&t, r);
            displs[r] = displs[r - 1] + counts[r - 1];
        }
        if (g_rank == 0)
            recv = malloc(rec * (size_t)(displs[g_size - 1] + counts[g_size - 1]) + 1);
        else
            send = malloc(rec * (size_t)counts[g_rank] + 1);
        if (!(g_rank == 0 ? recv : send))
            st = drt_diag_set(d, DRT_ERR_NOMEM, "", 0, 0, "out of memory assembling a %dx%d image", img->w, img->h);
    }
    if ((st = drt_dist_agree(st, d)) == DRT_OK) {
        if (g_rank != 0)
            copy_tiles(img, &t, g_rank, send, true);
        gather_records(send, g_rank == 0 ? 0 : counts[g_rank], rec, recv, counts, displs);
        if (g_rank == 0)
            for (int r = 1; r < g_size; r++)
                copy_tiles(img, &t, r, recv + rec * (size_t)displs[r], false);
    }
    free(send);
    free(recv);
    free(counts);
    free(displs);
    return st;
}

drt_status drt_dist_render(const struct drt_scene *scene, const struct drt_render_opts *opts, struct drt_image *img,
                           struct drt_render_stats *stats, struct drt_diag *d)
{
    if (g_size == 1)
        return drt_render(scene, opts, img, stats, d);
    if (opts->tile_stride > 1) {
        memset(img, 0, sizeof *img);
        memset(stats, 0, sizeof *stats);
        return drt_diag_set(d, DRT_ERR_USAGE, "", 0, 0, "drt_dist_render chooses the tiles itself (tile_stride %d)",
                            opts->tile_stride);
    }
    struct drt_render_opts o = *opts;
    o.tile_stride = g_size;
    o.tile_offset = g_rank;
    /* render.c's progress bar counts this rank's tiles against all of
     * them, so it would stop at 1/size: only a single process shows one. */
    o.progress = false;
    o.no_sums = false; /* rank 0 gathers the sums with the pixels */
    char ckpt[PATH_MAX], resume[PATH_MAX];
    if (opts->checkpoint) {
        snprintf(ckpt, sizeof ckpt, "%s.rank%d-of-%d", opts->checkpoint, g_rank, g_size);
        o.checkpoint = ckpt;
    }
    if (opts->resume) {
        snprintf(resume, sizeof resume, "%s.rank%d-of-%d", opts->resume, g_rank, g_size);
        o.resume = resume;
    }

    /* A common start: every rank's times below are offsets from it. */
    MPI_Barrier(MPI_COMM_WORLD);
    double t0 = MPI_Wtime();
    drt_status st = drt_render(scene, &o, img, stats, d);
    double end = MPI_Wtime() - t0, start = end - stats->seconds;
    if (st != DRT_OK && o.resume && access(o.resume, R_OK) != 0 && d) {
        size_t n = strlen(d->msg);
        snprintf(d->msg + n, sizeof d->msg - n,
                 "; with %d ranks each rank resumes its own %s.rankR-of-%d: resume with the number of ranks that "
                 "made the checkpoint",
                 g_size, opts->resume, g_size);
    }
    if ((st = drt_dist_agree(st, d)) != DRT_OK) {
        drt_image_free(img);
        return st;
    }
    double agreed = MPI_Wtime() - t0;
    if ((st = assemble(img, d)) != DRT_OK) {
        drt_image_free(img);
        return st;
    }
    double assembled = MPI_Wtime() - t0;

    /* Totals on rank 0. */
    enum { NU = DRT_RAY_KINDS + 2 };
    uint64_t u[NU], usum[NU];
    for (int k = 0; k < DRT_RAY_KINDS; k++)
        u[k] = stats->rays[k];
    u[DRT_RAY_KINDS] = stats->bad_samples;
    u[DRT_RAY_KINDS + 1] = (uint64_t)stats->tiles_done;
    /* Maxima: build, memory, the last rank's end; minima (negated): the
     * first rank's start of tracing and the first rank's end. */
    double mx[5] = {stats->build_seconds, (double)stats->embree_bytes, end, -start, -end}, mxr[5];
    MPI_Reduce(u, usum, NU, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
    MPI_Reduce(mx, mxr, 5, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
    double first_start = -mxr[3];
    if (g_rank == 0) {
        for (int k = 0; k < DRT_RAY_KINDS; k++)
            stats->rays[k] = usum[k];
        stats->bad_samples = usum[DRT_RAY_KINDS];
        stats->tiles_done = (int)usum[DRT_RAY_KINDS + 1];
        stats->partial = stats->tiles_done < stats->tiles;
        stats->build_seconds = mxr[0];
        stats->embree_bytes = (long long)mxr[1];
        int s0 = opts->sample_begin, s1 = opts->sample_end > 0 ? opts->sample_end : stats->spp;
        stats->samples = (uint64_t)img->w * (uint64_t)img->h * (uint64_t)(s1 - s0);
        stats->seconds = assembled - first_start;
        size_t rec = (size_t)img->nch * sizeof(float) + 4 * sizeof(double);
        struct tiling t = tiling_of(img->w, img->h);
        double mb = 1e-6 * (double)rec * (double)(npx_of(img) - owned_pixels(&t, 0));
        drt_log(DRT_LOG_INFO,
                "drt: %d ranks: tracing from %.3f s to %.3f s (the first rank done at %.3f s), then %.3f s to "
                "gather %.1f MB of tiles on rank 0",
                g_size, first_start, mxr[2], -mxr[4], assembled - agreed, mb);
    }
    return DRT_OK;
}
#else
typedef int drt_mpi_not_built; /* ISO C wants a translation unit to declare something */
#endif
