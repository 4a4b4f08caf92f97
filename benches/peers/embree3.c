/* Trace luch's ray batches with Embree 3.13 (Debian's libembree-dev) through every ray API it
 * has: single rays (rtcIntersect1 / rtcOccluded1), packets of 4, 8 and 16 rays and ray streams
 * (rtcIntersect1M / rtcOccluded1M), for closest hit and for occlusion, with the ROBUST scene
 * flag off and on, on 1 and 2 threads. Prints throughput, build time and bytes, and agreement
 * with luch's hits, as a Markdown table or JSON.
 *
 * It reads raw little-endian files that embree3_io.py converts from luch's .npz/.npy files
 * (embree3.sh does the conversion, the compile and the install): see README.md beside it.
 *
 *   embree3 --verts V.f32 --tris T.u32
 *           --batch NAME RAYS.f32 RAYS.npy [--hits-prim P.u32 --hits-t T.f32 [--hits-u U.f32 --hits-v V.f32]]
 *                                 [--hits-occ O.u8]   (repeat --batch ...)
 *           [--runs 5] [--build-runs 3] [--threads 1,2] [--robust off,on]
 *           [--query closest,occluded] [--variants single,p4,p8,p16,stream-inc,stream-coh]
 *           [--stream-chunk 1024] [--json]
 *
 * Each timed figure includes what luch's `trace` also does per ray: reading the ray from the
 * (N, 8) array into Embree's layout and writing the answer (prim, t, u, v or occluded) back to
 * arrays. Rays keep the file's order; packets are consecutive rays, the tail packet masked. */

#define _GNU_SOURCE
#include <embree3/rtcore.h>
#include <errno.h>
#include <math.h>
#include <pmmintrin.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <xmmintrin.h>

/* Embree's C header declares struct tags only. */
typedef struct RTCRay RTCRay;
typedef struct RTCRayHit RTCRayHit;
typedef struct RTCRay4 RTCRay4;
typedef struct RTCRayHit4 RTCRayHit4;
typedef struct RTCRay8 RTCRay8;
typedef struct RTCRayHit8 RTCRayHit8;
typedef struct RTCRay16 RTCRay16;
typedef struct RTCRayHit16 RTCRayHit16;
typedef struct RTCIntersectContext RTCIntersectContext;

#define MAX_BATCHES 16
#define MAX_THREADS 64
/* A shadow ray that ends on a surface has its nearest hit at t = tmax up to rounding: a tie,
 * not a disagreement (the same tolerance as embree.py, relative to t or tmax). */
#define TIE_REL 1e-4

enum query { CLOSEST, OCCLUDED, NQUERY };
enum variant { SINGLE, P4, P8, P16, STREAM_INC, STREAM_COH, NVARIANT };
static const char *QUERY_NAME[NQUERY] = {"closest", "occluded"};
static const char *VARIANT_NAME[NVARIANT] = {"single", "p4", "p8", "p16", "stream-inc", "stream-coh"};
static const char *VARIANT_API[2][NVARIANT] = {
    {"rtcIntersect1", "rtcIntersect4", "rtcIntersect8", "rtcIntersect16",
     "rtcIntersect1M incoherent", "rtcIntersect1M coherent"},
    {"rtcOccluded1", "rtcOccluded4", "rtcOccluded8", "rtcOccluded16",
     "rtcOccluded1M incoherent", "rtcOccluded1M coherent"}};

static void die(const char *fmt, const char *arg) {
    fprintf(stderr, "embree3: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n");
    exit(1);
}

static void *xalloc(size_t bytes) {
    /* 64-byte aligned so that any packet or stream layout can sit in it. */
    void *p = aligned_alloc(64, (bytes + 63) / 64 * 64 + 64);
    if (!p) die("out of memory (%s)", "alloc");
    return p;
}

/* Reads a whole raw file; `elem` is the element size, `extra` elements of zero padding follow. */
static void *read_raw(const char *path, size_t elem, size_t extra, size_t *count) {
    FILE *f = fopen(path, "rb");
    if (!f) die("cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    if (len < 0 || (size_t)len % elem) die("%s: size is not a multiple of the element size", path);
    size_t n = (size_t)len / elem;
    char *p = xalloc((n + extra) * elem);
    if (n && fread(p, elem, n, f) != n) die("cannot read %s", path);
    memset(p + n * elem, 0, extra * elem);
    fclose(f);
    *count = n;
    return p;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *x, int n) {
    qsort(x, n, sizeof *x, cmp_double);
    return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

/* Embree recommends flush-to-zero and denormals-are-zero on every thread that traces: denormal
 * arithmetic in the ray/box tests is slow. MXCSR is per thread, so each worker sets it. */
static void set_ftz_daz(void) {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

/* ---------------------------------------------------------------- memory and errors */

static _Atomic long long g_bytes; /* net bytes Embree has allocated (its memory monitor) */

static bool monitor(void *user, ssize_t bytes, bool post) {
    (void)user;
    (void)post;
    atomic_fetch_add(&g_bytes, (long long)bytes);
    return true;
}

static void on_error(void *user, enum RTCError code, const char *str) {
    (void)user;
    fprintf(stderr, "embree3: Embree error %d: %s\n", (int)code, str ? str : "");
    exit(1);
}

static RTCDevice new_device(int threads) {
    char cfg[64];
    snprintf(cfg, sizeof cfg, "threads=%d", threads);
    RTCDevice d = rtcNewDevice(cfg);
    if (!d) die("rtcNewDevice(\"%s\") failed", cfg);
    rtcSetDeviceErrorFunction(d, on_error, NULL);
    rtcSetDeviceMemoryMonitorFunction(d, monitor, NULL);
    return d;
}

/* ---------------------------------------------------------------- scene */

typedef struct {
    float *v; /* (nv, 3), padded: Embree may read 16 bytes at the last vertex */
    size_t nv;
    uint32_t *t; /* (nt, 3) */
    size_t nt;
} mesh_t;

/* Builds (commits) a scene; returns it and the seconds rtcCommitScene took and net bytes. */
static RTCScene build(RTCDevice dev, const mesh_t *m, int robust, double *seconds, long long *bytes) {
    long long before = atomic_load(&g_bytes);
    RTCScene s = rtcNewScene(dev);
    rtcSetSceneFlags(s, robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    /* Shared buffers: Embree reads luch's arrays in place, so the bytes below are its own. */
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, m->v, 0,
                               3 * sizeof(float), m->nv);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, m->t, 0,
                               3 * sizeof(uint32_t), m->nt);
    rtcCommitGeometry(g);
    rtcAttachGeometry(s, g);
    rtcReleaseGeometry(g);
    double t0 = now();
    rtcCommitScene(s);
    *seconds = now() - t0;
    *bytes = atomic_load(&g_bytes) - before;
    return s;
}

/* ---------------------------------------------------------------- tracing */

typedef struct {
    const float *r; /* (n, 8): ox oy oz dx dy dz tmin tmax */
    size_t n;
    /* outputs */
    uint32_t *prim;
    float *t, *u, *v;
    uint8_t *occ;
} io_t;

typedef struct {
    RTCScene scene;
    const io_t *io;
    size_t begin, end;
    enum query q;
    enum variant var;
    int chunk;
} job_t;

static inline void load_ray(RTCRay *ray, const float *x) {
    ray->org_x = x[0];
    ray->org_y = x[1];
    ray->org_z = x[2];
    /* Embree 3 honours tnear, so luch's tmin is passed as is (embreex had to move origins). */
    ray->tnear = x[6];
    ray->dir_x = x[3];
    ray->dir_y = x[4];
    ray->dir_z = x[5];
    ray->time = 0.0f;
    ray->tfar = x[7];
    ray->mask = 0xFFFFFFFFu;
    ray->id = 0;
    ray->flags = 0;
}

static inline void store_hit(const io_t *io, size_t i, const RTCRayHit *rh) {
    int hit = rh->hit.geomID != RTC_INVALID_GEOMETRY_ID;
    io->prim[i] = hit ? rh->hit.primID : 0xFFFFFFFFu;
    io->t[i] = hit ? rh->ray.tfar : INFINITY;
    io->u[i] = hit ? rh->hit.u : 0.0f;
    io->v[i] = hit ? rh->hit.v : 0.0f;
}

static void run_single(const job_t *j, RTCIntersectContext *ctx) {
    const io_t *io = j->io;
    for (size_t i = j->begin; i < j->end; i++) {
        if (j->q == CLOSEST) {
            RTCRayHit rh;
            load_ray(&rh.ray, io->r + 8 * i);
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(j->scene, ctx, &rh);
            store_hit(io, i, &rh);
        } else {
            RTCRay ray;
            load_ray(&ray, io->r + 8 * i);
            rtcOccluded1(j->scene, ctx, &ray);
            /* Embree marks an occluded ray by setting tfar to -inf. */
            io->occ[i] = ray.tfar < 0.0f;
        }
    }
}

/* One packet function per width: the same code, only the struct types and W differ. Lanes past
 * the end of the batch are invalid (valid = 0) and hold a harmless empty ray. */
#define PACKET_FN(W)                                                                              \
    static void run_p##W(const job_t *j, RTCIntersectContext *ctx) {                             \
        const io_t *io = j->io;                                                                   \
        int valid[W] __attribute__((aligned(64)));                                                \
        RTCRayHit##W rh __attribute__((aligned(64)));                                             \
        RTCRay##W *ray = &rh.ray;                                                                 \
        for (size_t b = j->begin; b < j->end; b += W) {                                           \
            size_t m = j->end - b < W ? j->end - b : W;                                           \
            for (size_t k = 0; k < W; k++) {                                                      \
                const float *x = io->r + 8 * (b + (k < m ? k : 0));                               \
                valid[k] = k < m ? -1 : 0;                                                        \
                ray->org_x[k] = x[0];                                                             \
                ray->org_y[k] = x[1];                                                             \
                ray->org_z[k] = x[2];                                                             \
                ray->tnear[k] = x[6];                                                             \
                ray->dir_x[k] = x[3];                                                             \
                ray->dir_y[k] = x[4];                                                             \
                ray->dir_z[k] = x[5];                                                             \
                ray->time[k] = 0.0f;                                                              \
                ray->tfar[k] = k < m ? x[7] : -INFINITY;                                          \
                ray->mask[k] = 0xFFFFFFFFu;                                                       \
                ray->id[k] = (unsigned)k;                                                         \
                ray->flags[k] = 0;                                                                \
                rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;                                       \
                rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;                                    \
            }                                                                                     \
            if (j->q == CLOSEST) {                                                                \
                rtcIntersect##W(valid, j->scene, ctx, &rh);                                       \
                for (size_t k = 0; k < m; k++) {                                                  \
                    int hit = rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;                        \
                    io->prim[b + k] = hit ? rh.hit.primID[k] : 0xFFFFFFFFu;                       \
                    io->t[b + k] = hit ? ray->tfar[k] : INFINITY;                                 \
                    io->u[b + k] = hit ? rh.hit.u[k] : 0.0f;                                      \
                    io->v[b + k] = hit ? rh.hit.v[k] : 0.0f;                                      \
                }                                                                                 \
            } else {                                                                              \
                rtcOccluded##W(valid, j->scene, ctx, ray);                                        \
                for (size_t k = 0; k < m; k++) io->occ[b + k] = ray->tfar[k] < 0.0f;              \
            }                                                                                     \
        }                                                                                         \
    }
PACKET_FN(4)
PACKET_FN(8)
PACKET_FN(16)

/* Streams: rays are copied into a per-thread buffer of `chunk` RTCRayHit (AoS, the layout
 * rtcIntersect1M takes) and traced with one call per chunk. */
static void run_stream(const job_t *j, RTCIntersectContext *ctx) {
    const io_t *io = j->io;
    size_t chunk = (size_t)j->chunk;
    RTCRayHit *buf = xalloc(chunk * sizeof(RTCRayHit));
    for (size_t b = j->begin; b < j->end; b += chunk) {
        size_t m = j->end - b < chunk ? j->end - b : chunk;
        for (size_t k = 0; k < m; k++) {
            load_ray(&buf[k].ray, io->r + 8 * (b + k));
            buf[k].hit.geomID = RTC_INVALID_GEOMETRY_ID;
            buf[k].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        }
        if (j->q == CLOSEST) {
            rtcIntersect1M(j->scene, ctx, buf, (unsigned)m, sizeof(RTCRayHit));
            for (size_t k = 0; k < m; k++) store_hit(io, b + k, &buf[k]);
        } else {
            /* RTCRayHit starts with its RTCRay, so the same buffer serves with the same stride. */
            rtcOccluded1M(j->scene, ctx, &buf[0].ray, (unsigned)m, sizeof(RTCRayHit));
            for (size_t k = 0; k < m; k++) io->occ[b + k] = buf[k].ray.tfar < 0.0f;
        }
    }
    free(buf);
}

static void *worker(void *arg) {
    const job_t *j = arg;
    set_ftz_daz();
    RTCIntersectContext ctx; /* one per thread, as Embree requires */
    rtcInitIntersectContext(&ctx);
    ctx.flags = j->var == STREAM_COH ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                                     : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    switch (j->var) {
    case SINGLE: run_single(j, &ctx); break;
    case P4: run_p4(j, &ctx); break;
    case P8: run_p8(j, &ctx); break;
    case P16: run_p16(j, &ctx); break;
    default: run_stream(j, &ctx); break;
    }
    return NULL;
}

/* Traces the whole batch on `threads` threads (contiguous ranges); returns seconds. */
static double trace(RTCScene s, const io_t *io, enum query q, enum variant var, int threads, int chunk) {
    job_t jobs[MAX_THREADS];
    pthread_t th[MAX_THREADS];
    size_t step = (io->n + threads - 1) / threads;
    /* Packet boundaries stay on multiples of 16 so that every thread count groups the same rays. */
    step = (step + 15) / 16 * 16;
    double t0 = now();
    for (int i = 0; i < threads; i++) {
        size_t b = (size_t)i * step, e = b + step;
        if (b > io->n) b = io->n;
        if (e > io->n) e = io->n;
        jobs[i] = (job_t){s, io, b, e, q, var, chunk};
        if (threads == 1) {
            worker(&jobs[0]);
        } else if (pthread_create(&th[i], NULL, worker, &jobs[i])) {
            die("pthread_create failed (%s)", strerror(errno));
        }
    }
    if (threads > 1)
        for (int i = 0; i < threads; i++) pthread_join(th[i], NULL);
    return now() - t0;
}

/* ---------------------------------------------------------------- agreement */

typedef struct {
    const char *name, *raw_path, *rays_path;
    io_t io;
    const uint32_t *h_prim;
    const float *h_t, *h_u, *h_v;
    const uint8_t *h_occ;
} batch_t;

typedef struct {
    int have;
    double same; /* fraction */
    long luch_only, embree_only, ties, real;
    double max_rel_t, max_uv;
} agree_t;

static agree_t agree_closest(const batch_t *b) {
    agree_t a = {0};
    if (!b->h_prim || !b->h_t) return a;
    a.have = 1;
    long same = 0;
    for (size_t i = 0; i < b->io.n; i++) {
        uint32_t ours = b->h_prim[i], theirs = b->io.prim[i];
        double tl = b->h_t[i], te = b->io.t[i];
        if (ours == theirs) {
            same++;
            if (theirs == 0xFFFFFFFFu) continue;
            double rel = fabs(te - tl) / fmax(fabs(tl), 1e-30);
            if (rel > a.max_rel_t) a.max_rel_t = rel;
            if (b->h_u && b->h_v) {
                double du = fabs(b->h_u[i] - b->io.u[i]), dv = fabs(b->h_v[i] - b->io.v[i]);
                if (du > a.max_uv) a.max_uv = du;
                if (dv > a.max_uv) a.max_uv = dv;
            }
        } else if (theirs == 0xFFFFFFFFu) {
            a.luch_only++, a.real++;
        } else if (ours == 0xFFFFFFFFu) {
            a.embree_only++, a.real++;
        } else if (fabs(te - tl) <= TIE_REL * fmax(fabs(tl), 1e-30)) {
            a.ties++; /* another triangle at the same distance: a shared edge or vertex */
        } else {
            a.real++;
        }
    }
    a.same = b->io.n ? (double)same / b->io.n : 1.0;
    return a;
}

/* A differing occlusion answer is a tie when Embree's nearest hit along the whole ray lies
 * within TIE_REL of the segment's end (the surface the shadow segment ends on). */
static agree_t agree_occluded(const batch_t *b, RTCScene s) {
    agree_t a = {0};
    if (!b->h_occ) return a;
    a.have = 1;
    long same = 0;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    for (size_t i = 0; i < b->io.n; i++) {
        int ours = b->h_occ[i] != 0, theirs = b->io.occ[i] != 0;
        if (ours == theirs) {
            same++;
            continue;
        }
        if (ours) a.luch_only++;
        else a.embree_only++;
        RTCRayHit rh;
        load_ray(&rh.ray, b->io.r + 8 * i);
        float tmax = rh.ray.tfar;
        rh.ray.tfar = INFINITY;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(s, &ctx, &rh);
        int hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        if (hit && fabs((double)rh.ray.tfar - tmax) <= TIE_REL * fmax(fabs((double)tmax), 1e-30))
            a.ties++;
        else
            a.real++;
    }
    a.same = b->io.n ? (double)same / b->io.n : 1.0;
    return a;
}

/* ---------------------------------------------------------------- main */

typedef struct {
    int batch, robust, threads_i;
    enum query q;
    enum variant var;
    double mrays[8];   /* per thread-count entry: median */
    double mrays_max[8]; /* fastest run */
    double hit_fraction;
    long diff_vs_single; /* rays whose answer differs from the single-ray variant's */
    agree_t agree;
} row_t;

static int parse_list(const char *s, const char *const *names, int n, int *on) {
    char buf[256];
    snprintf(buf, sizeof buf, "%s", s);
    for (int i = 0; i < n; i++) on[i] = 0;
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        int found = 0;
        for (int i = 0; i < n; i++)
            if (!strcmp(tok, names[i])) on[i] = found = 1;
        if (!found) die("unknown list entry '%s'", tok);
    }
    return 0;
}

int main(int argc, char **argv) {
    const char *verts = NULL, *tris = NULL;
    batch_t batches[MAX_BATCHES];
    int nb = 0, runs = 5, build_runs = 3, json = 0, chunk = 1024;
    int threads[8] = {1, 2}, nthreads = 2;
    int robust_on[2] = {1, 1}, query_on[NQUERY] = {1, 1}, var_on[NVARIANT];
    static const char *const ROBUST_NAME[2] = {"off", "on"};
    for (int i = 0; i < NVARIANT; i++) var_on[i] = 1;
    memset(batches, 0, sizeof batches);

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
#define NEXT() (i + 1 < argc ? argv[++i] : (die("%s needs a value", a), ""))
        if (!strcmp(a, "--verts")) verts = NEXT();
        else if (!strcmp(a, "--tris")) tris = NEXT();
        else if (!strcmp(a, "--batch")) {
            if (nb == MAX_BATCHES) die("too many batches (%s)", "16");
            batches[nb].name = NEXT();
            batches[nb].raw_path = NEXT();
            batches[nb].rays_path = NEXT(); /* the .npy it came from, for the report */
            nb++;
        } else if (!strncmp(a, "--hits-", 7)) {
            if (!nb) die("%s before any --batch", a);
            batch_t *b = &batches[nb - 1];
            const char *path = NEXT();
            size_t n;
            if (!strcmp(a, "--hits-prim")) b->h_prim = read_raw(path, 4, 0, &n);
            else if (!strcmp(a, "--hits-t")) b->h_t = read_raw(path, 4, 0, &n);
            else if (!strcmp(a, "--hits-u")) b->h_u = read_raw(path, 4, 0, &n);
            else if (!strcmp(a, "--hits-v")) b->h_v = read_raw(path, 4, 0, &n);
            else if (!strcmp(a, "--hits-occ")) b->h_occ = read_raw(path, 1, 0, &n);
            else die("unknown option %s", a);
            b->io.n = n; /* checked against the rays below */
        } else if (!strcmp(a, "--runs")) runs = atoi(NEXT());
        else if (!strcmp(a, "--build-runs")) build_runs = atoi(NEXT());
        else if (!strcmp(a, "--stream-chunk")) chunk = atoi(NEXT());
        else if (!strcmp(a, "--json")) json = 1;
        else if (!strcmp(a, "--threads")) {
            char buf[128];
            snprintf(buf, sizeof buf, "%s", NEXT());
            nthreads = 0;
            for (char *tok = strtok(buf, ","); tok && nthreads < 8; tok = strtok(NULL, ",")) {
                threads[nthreads] = atoi(tok);
                if (threads[nthreads] < 1 || threads[nthreads] > MAX_THREADS) die("bad --threads %s", tok);
                nthreads++;
            }
        } else if (!strcmp(a, "--robust")) parse_list(NEXT(), ROBUST_NAME, 2, robust_on);
        else if (!strcmp(a, "--query")) parse_list(NEXT(), QUERY_NAME, NQUERY, query_on);
        else if (!strcmp(a, "--variants")) parse_list(NEXT(), VARIANT_NAME, NVARIANT, var_on);
        else die("unknown option %s (see the comment at the top of embree3.c)", a);
    }
    if (!verts || !tris || !nb) die("%s", "--verts, --tris and at least one --batch are required");
    if (runs < 1 || build_runs < 1 || chunk < 1 || nthreads < 1) die("%s", "bad --runs/--build-runs/--stream-chunk/--threads");
    set_ftz_daz();

    mesh_t m;
    m.v = read_raw(verts, 4, 4, &m.nv);
    m.t = read_raw(tris, 4, 0, &m.nt);
    if (m.nv % 3 || m.nt % 3) die("%s", "vertex or triangle file is not (N, 3)");
    m.nv /= 3, m.nt /= 3;
    for (size_t i = 0; i < 3 * m.nt; i++)
        if (m.t[i] >= m.nv) die("%s", "triangle index out of range");

    for (int b = 0; b < nb; b++) {
        size_t hits_n = batches[b].io.n, n;
        io_t *io = &batches[b].io;
        io->r = read_raw(batches[b].raw_path, 4, 0, &n);
        if (n % 8) die("%s: not (N, 8) float32", batches[b].rays_path);
        io->n = n / 8;
        if ((batches[b].h_prim || batches[b].h_t || batches[b].h_occ) && hits_n != io->n)
            die("%s: hits and rays differ in count", batches[b].name);
        io->prim = xalloc(4 * io->n);
        io->t = xalloc(4 * io->n);
        io->u = xalloc(4 * io->n);
        io->v = xalloc(4 * io->n);
        io->occ = xalloc(io->n);
    }

    /* Builds: on a device of 1 and of 2 (TBB) threads, robust off and on; median of build_runs.
     * The scenes traced below are those of the device with the most threads (the BVH does not
     * depend on the thread count used to build it in any way that matters here). */
    int maxth = threads[0];
    for (int i = 1; i < nthreads; i++) maxth = threads[i] > maxth ? threads[i] : maxth;
    int build_threads[2] = {1, maxth > 1 ? maxth : 2};
    double build_med[2][2], build_min[2][2];
    long long bytes[2] = {0, 0};
    RTCDevice trace_dev = NULL;
    RTCScene scene[2] = {NULL, NULL};
    for (int d = 0; d < 2; d++) {
        RTCDevice dev = new_device(build_threads[d]);
        for (int r = 0; r < 2; r++) {
            double sec[64];
            int nr = build_runs < 64 ? build_runs : 64;
            for (int k = 0; k < nr; k++) {
                long long by;
                RTCScene s = build(dev, &m, r, &sec[k], &by);
                bytes[r] = by;
                if (d == 1 && k == nr - 1) scene[r] = s;
                else rtcReleaseScene(s);
            }
            build_med[d][r] = median(sec, nr);
            build_min[d][r] = sec[0]; /* sorted by median() */
        }
        if (d == 1) trace_dev = dev;
        else rtcReleaseDevice(dev);
    }
    /* So that a 1-thread trace figure is not a 2-thread build device's doing: tracing uses no
     * TBB threads, only the calling pthreads. */

    row_t *rows = calloc(nb * 2 * NQUERY * NVARIANT, sizeof(row_t));
    int nrows = 0;
    uint32_t *ref_prim = NULL;
    uint8_t *ref_occ = NULL;
    for (int b = 0; b < nb; b++) {
        batch_t *bt = &batches[b];
        io_t *io = &bt->io;
        free(ref_prim);
        free(ref_occ);
        ref_prim = xalloc(4 * io->n + 4);
        ref_occ = xalloc(io->n + 1);
        for (int q = 0; q < NQUERY; q++) {
            if (!query_on[q]) continue;
            for (int r = 0; r < 2; r++) {
                if (!robust_on[r]) continue;
                for (int v = 0; v < NVARIANT; v++) {
                    if (!var_on[v]) continue;
                    row_t *row = &rows[nrows++];
                    row->batch = b, row->robust = r, row->q = q, row->var = v;
                    trace(scene[r], io, q, v, maxth, chunk); /* warm-up: caches, page-in, threads */
                    for (int ti = 0; ti < nthreads; ti++) {
                        double sec[256];
                        int nr = runs < 256 ? runs : 256;
                        for (int k = 0; k < nr; k++) sec[k] = trace(scene[r], io, q, v, threads[ti], chunk);
                        double med = median(sec, nr);
                        row->mrays[ti] = med > 0 ? io->n / med / 1e6 : INFINITY;
                        row->mrays_max[ti] = sec[0] > 0 ? io->n / sec[0] / 1e6 : INFINITY;
                    }
                    long hits = 0, diff = 0;
                    for (size_t i = 0; i < io->n; i++) {
                        if (q == CLOSEST) {
                            hits += io->prim[i] != 0xFFFFFFFFu;
                            if (v == SINGLE) ref_prim[i] = io->prim[i];
                            else diff += ref_prim[i] != io->prim[i];
                        } else {
                            hits += io->occ[i] != 0;
                            if (v == SINGLE) ref_occ[i] = io->occ[i];
                            else diff += ref_occ[i] != io->occ[i];
                        }
                    }
                    row->hit_fraction = io->n ? (double)hits / io->n : 0.0;
                    row->diff_vs_single = var_on[SINGLE] ? diff : -1;
                    row->agree = q == CLOSEST ? agree_closest(bt) : agree_occluded(bt, scene[r]);
                }
            }
        }
    }

    /* ---- output */
    unsigned version = (unsigned)rtcGetDeviceProperty(trace_dev, RTC_DEVICE_PROPERTY_VERSION);
    int native16 = (int)rtcGetDeviceProperty(trace_dev, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED);
    int native8 = (int)rtcGetDeviceProperty(trace_dev, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED);
    int streams = (int)rtcGetDeviceProperty(trace_dev, RTC_DEVICE_PROPERTY_RAY_STREAM_SUPPORTED);
    int tasking = (int)rtcGetDeviceProperty(trace_dev, RTC_DEVICE_PROPERTY_TASKING_SYSTEM);
    if (json) {
        printf("{\n  \"peer\": \"embree3\",\n  \"embree_version\": \"%u.%u.%u\",\n", version / 10000,
               version / 100 % 100, version % 100);
        printf("  \"native_ray8\": %d, \"native_ray16\": %d, \"ray_streams\": %d, \"tasking\": %d,\n",
               native8, native16, streams, tasking);
        printf("  \"ftz_daz\": true, \"stream_chunk\": %d,\n", chunk);
        printf("  \"triangles\": %zu, \"vertices\": %zu, \"runs\": %d, \"build_runs\": %d,\n", m.nt, m.nv,
               runs, build_runs);
        printf("  \"builds\": [");
        for (int d = 0; d < 2; d++)
            for (int r = 0; r < 2; r++)
                printf("%s\n    {\"device_threads\": %d, \"robust\": %s, \"seconds_median\": %.6f, "
                       "\"seconds_min\": %.6f, \"bytes\": %lld, \"bytes_per_triangle\": %.3f}",
                       d + r ? "," : "", build_threads[d], r ? "true" : "false", build_med[d][r],
                       build_min[d][r], bytes[r], m.nt ? (double)bytes[r] / m.nt : 0.0);
        printf("\n  ],\n  \"threads\": [");
        for (int ti = 0; ti < nthreads; ti++) printf("%s%d", ti ? ", " : "", threads[ti]);
        printf("],\n  \"results\": [");
        for (int i = 0; i < nrows; i++) {
            row_t *w = &rows[i];
            batch_t *bt = &batches[w->batch];
            printf("%s\n    {\"batch\": \"%s\", \"rays_file\": \"%s\", \"rays\": %zu, \"query\": \"%s\", "
                   "\"robust\": %s, \"variant\": \"%s\", \"api\": \"%s\", \"hit_fraction\": %.17g, "
                   "\"differs_from_single\": %ld",
                   i ? "," : "", bt->name, bt->rays_path, bt->io.n, QUERY_NAME[w->q],
                   w->robust ? "true" : "false", VARIANT_NAME[w->var], VARIANT_API[w->q][w->var],
                   w->hit_fraction, w->diff_vs_single);
            for (int ti = 0; ti < nthreads; ti++)
                printf(", \"mrays_per_s_%dt\": %.4f, \"mrays_per_s_%dt_fastest\": %.4f", threads[ti],
                       w->mrays[ti], threads[ti], w->mrays_max[ti]);
            agree_t *a = &w->agree;
            if (a->have) {
                if (w->q == CLOSEST)
                    printf(", \"agreement\": {\"same_prim\": %.9f, \"hit_by_luch_only\": %ld, "
                           "\"hit_by_embree_only\": %ld, \"t_ties\": %ld, \"real_disagreements\": %ld, "
                           "\"max_rel_t_diff\": %.3e, \"max_uv_diff\": %.3e}",
                           a->same, a->luch_only, a->embree_only, a->ties, a->real, a->max_rel_t, a->max_uv);
                else
                    printf(", \"agreement\": {\"same_occluded\": %.9f, \"occluded_by_luch_only\": %ld, "
                           "\"occluded_by_embree_only\": %ld, \"end_ties\": %ld, \"real_disagreements\": %ld}",
                           a->same, a->luch_only, a->embree_only, a->ties, a->real);
            }
            printf("}");
        }
        printf("\n  ]\n}\n");
    } else {
        printf("Embree %u.%u.%u (native 8-wide %d, 16-wide %d, streams %d), FTZ/DAZ on, %zu triangles, "
               "median of %d runs, stream chunk %d rays\n\n",
               version / 10000, version / 100 % 100, version % 100, native8, native16, streams, m.nt, runs,
               chunk);
        printf("| build (rtcCommitScene) | device threads | seconds (median of %d) | min | bytes/triangle |\n",
               build_runs);
        printf("| --- | ---: | ---: | ---: | ---: |\n");
        for (int d = 0; d < 2; d++)
            for (int r = 0; r < 2; r++)
                printf("| robust %s | %d | %.4f | %.4f | %.1f |\n", ROBUST_NAME[r], build_threads[d],
                       build_med[d][r], build_min[d][r], m.nt ? (double)bytes[r] / m.nt : 0.0);
        printf("\n| batch | query | robust | API |");
        for (int ti = 0; ti < nthreads; ti++) printf(" Mrays/s %dt |", threads[ti]);
        printf(" hit %% | vs single | agreement with luch |\n| --- | --- | --- | --- |");
        for (int ti = 0; ti < nthreads; ti++) printf(" ---: |");
        printf(" ---: | ---: | --- |\n");
        for (int i = 0; i < nrows; i++) {
            row_t *w = &rows[i];
            printf("| %s | %s | %s | %s |", batches[w->batch].name, QUERY_NAME[w->q], ROBUST_NAME[w->robust],
                   VARIANT_API[w->q][w->var]);
            for (int ti = 0; ti < nthreads; ti++) printf(" %.2f |", w->mrays[ti]);
            printf(" %.2f | %ld |", 100 * w->hit_fraction, w->diff_vs_single);
            agree_t *a = &w->agree;
            if (!a->have) printf(" - |\n");
            else if (w->q == CLOSEST)
                printf(" same prim %.4f %%, %ld ties in t, %ld real (luch-only %ld, Embree-only %ld), "
                       "max rel dt %.1e |\n",
                       100 * a->same, a->ties, a->real, a->luch_only, a->embree_only, a->max_rel_t);
            else
                printf(" same %.4f %%, %ld end ties, %ld real (luch-only %ld, Embree-only %ld) |\n",
                       100 * a->same, a->ties, a->real, a->luch_only, a->embree_only);
        }
    }
    for (int r = 0; r < 2; r++) rtcReleaseScene(scene[r]);
    rtcReleaseDevice(trace_dev);
    return 0;
}
