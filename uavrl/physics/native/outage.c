/* Coverage run statistics per (design, ground point), exact at the sample level.
 *
 * Built on first use by uavrl/physics/native/__init__.py with the system C compiler
 * (-ffp-contract=off: no fused multiply-add, so d^2 is rounded exactly as the NumPy brute force
 * in tests/reference.py rounds it).
 *
 * Layout: xy is (B, N, T, 2) float64 in m, points (P, 2) float64 in m, C-contiguous.
 *
 * Method (the same block hierarchy as the torch backend, walked per point): time is cut into
 * blocks at each of L levels (sizes[0] > sizes[1] > ... samples, each a multiple of the next;
 * the last block of a level may be short). Per (design, level, block, UAV) the table holds the
 * centre C of the bounding box of the UAV's samples in the block, and with r the largest distance
 * of those samples from C (rounded up):
 *   inner = (R - r - eps)^2 (or -1): |p - C|^2 <= inner  =>  every sample is within R - eps of p;
 *   outer = (R + r + eps)^2:         |p - C|^2 >  outer  =>  every sample is beyond R + eps.
 * eps (1e-6 R, ~3 mm) dwarfs the float64 rounding of these squares (~1e-16 relative), so a
 * decided block gives what the brute force's own test d^2 <= R^2 gives on each of its samples.
 * A point walks the blocks in time order: a block that some UAV covers throughout is covered, one
 * that every UAV misses is in outage, otherwise its children are walked with only the UAVs not
 * yet ruled out; at the last level each sample is tested exactly (d^2 <= R^2). At the top level
 * short runs of grid points (tiles) are first tested as one disk around their centre. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#define UAVRL_MAX_UAVS 64 /* UAV sets are bit masks */

enum { CX, CY, INNER, OUTER, R_IN, R_OUT, REC }; /* R_IN = R - r - eps, R_OUT = R + r + eps */

/* Fills the table of nd designs: design b, level l starts at tab + b * per_design + offset[l]
 * and is (K_l, N, REC) with K_l = ceil(T / sizes[l]) blocks (the last one may be short). A block
 * with a non-finite sample gets bounds that decide nothing, so its samples are tested one by one
 * (and a NaN is never covered, as in the brute force). */
void uavrl_block_table(const double *xy, int64_t nd, int64_t N, int64_t T, int64_t L,
                       const int64_t *sizes, double radius_sq, double *tab, int64_t per_design)
{
    const double R = sqrt(radius_sq), eps = 1e-6 * R + 1e-9;
    for (int64_t b = 0; b < nd; b++) {
        double *out = tab + b * per_design;
        for (int64_t l = 0; l < L; l++) {
            const int64_t S = sizes[l], K = (T + S - 1) / S;
            for (int64_t k = 0; k < K; k++) {
                const int64_t t0 = k * S, t1 = t0 + S < T ? t0 + S : T;
                for (int64_t n = 0; n < N; n++) {
                    const double *u = xy + ((b * N + n) * T) * 2;
                    double lx = u[2 * t0], hx = lx, ly = u[2 * t0 + 1], hy = ly;
                    for (int64_t t = t0 + 1; t < t1; t++) {
                        const double x = u[2 * t], y = u[2 * t + 1];
                        lx = x < lx ? x : lx;
                        hx = x > hx ? x : hx;
                        ly = y < ly ? y : ly;
                        hy = y > hy ? y : hy;
                    }
                    const double cx = 0.5 * (lx + hx), cy = 0.5 * (ly + hy);
                    double m = 0.0;
                    int finite = 1;
                    for (int64_t t = t0; t < t1; t++) {
                        const double dx = u[2 * t] - cx, dy = u[2 * t + 1] - cy, d2 = dx * dx + dy * dy;
                        m = d2 > m ? d2 : m;
                        finite &= d2 <= DBL_MAX; /* false for NaN and inf */
                    }
                    const double r = sqrt(m) * (1.0 + 1e-9) + 1e-9;
                    const double in = finite ? R - r - eps : -1.0, ou = finite ? R + r + eps : INFINITY;
                    double *e = out + (k * N + n) * REC;
                    e[CX] = cx;
                    e[CY] = cy;
                    e[INNER] = in > 0.0 ? in * in : -1.0;
                    e[OUTER] = ou * ou;
                    e[R_IN] = in;
                    e[R_OUT] = ou;
                }
            }
            out += K * N * REC;
        }
    }
}

typedef struct {
    const double *xy;      /* this design's positions (N, T, 2) */
    const double *tab;     /* this design's table */
    const int64_t *sizes;  /* block sizes per level */
    const int64_t *offset; /* doubles before each level in the table */
    int64_t N, T, L;
    double px, py, radius_sq;
    int64_t count, first, last, longest; /* covered samples, first/last covered, longest gap */
    int64_t bound_tests, sample_tests;   /* work done, for the benchmark */
} Walk;

/* Samples a .. b (inclusive) are covered: extend the run statistics. */
static inline void cover(Walk *w, int64_t a, int64_t b)
{
    if (w->first < 0)
        w->first = a;
    else if (a - w->last - 1 > w->longest)
        w->longest = a - w->last - 1;
    w->count += b - a + 1;
    w->last = b;
}

static void walk(Walk *w, int64_t l, int64_t k, uint64_t live)
{
    const int64_t S = w->sizes[l], t0 = k * S, t1 = t0 + S < w->T ? t0 + S : w->T;
    const double *e = w->tab + w->offset[l] + k * w->N * REC;
    uint64_t near = 0;
    for (uint64_t m = live; m; m &= m - 1) {
        const int n = __builtin_ctzll(m);
        const double *f = e + n * REC;
        const double dx = w->px - f[CX], dy = w->py - f[CY], d2 = dx * dx + dy * dy;
        w->bound_tests++;
        if (d2 <= f[INNER]) {
            cover(w, t0, t1 - 1);
            return;
        }
        if (d2 <= f[OUTER])
            near |= (uint64_t)1 << n;
    }
    if (!near)
        return;
    if (l + 1 < w->L) {
        const int64_t c = w->sizes[l + 1];
        for (int64_t j = t0 / c; j * c < t1; j++)
            walk(w, l + 1, j, near);
        return;
    }
    for (int64_t t = t0; t < t1; t++)
        for (uint64_t m = near; m; m &= m - 1) {
            const double *u = w->xy + ((int64_t)__builtin_ctzll(m) * w->T + t) * 2;
            const double dx = w->px - u[0], dy = w->py - u[1];
            w->sample_tests++;
            if (dx * dx + dy * dy <= w->radius_sq) {
                cover(w, t, t);
                break;
            }
        }
}

/* Cuts the P points into tiles: runs of consecutive points with the same y whose x spread is at
 * most 2 rmax (m), at most max_tile long. tile_start (P + 1) gets the first point of each tile
 * and then P; returns the number of tiles. Any cut is correct (a tile's radius is measured);
 * grid rows make tiles narrow, so whole tiles are decided at the top level at once. */
int64_t uavrl_tiles(const double *points, int64_t P, int64_t max_tile, double rmax, int64_t *tile_start)
{
    int64_t n = 0;
    for (int64_t i = 0; i < P;) {
        int64_t j = i + 1;
        while (j < P && j - i < max_tile && points[2 * j + 1] == points[2 * i + 1] &&
               fabs(points[2 * j] - points[2 * i]) <= 2.0 * rmax)
            j++;
        tile_start[n++] = i;
        i = j;
    }
    tile_start[n] = P;
    return n;
}

#define UAVRL_MAX_TILE 64

/* Finishes one point: its count and longest outage (wrapped when wrap != 0) into the outputs. */
static void finish(const Walk *w, int64_t T, int wrap, int32_t *count, int32_t *longest_out)
{
    int64_t longest = w->longest;
    if (w->first < 0)
        longest = T;
    else if (wrap) {
        if (w->first + (T - 1 - w->last) > longest)
            longest = w->first + (T - 1 - w->last);
    } else {
        if (w->first > longest)
            longest = w->first;
        if (T - 1 - w->last > longest)
            longest = T - 1 - w->last;
    }
    *count = (int32_t)w->count;
    *longest_out = (int32_t)longest;
}

/* For flat (design, tile) indices q in [lo, hi): each point's covered sample count and longest
 * outage run in samples (wrapped around the end when wrap != 0); work[0..2] += the block bound
 * tests of points, of tiles, and single-sample tests done. At the top level a tile (centre c,
 * radius rho) is covered throughout a block if |c - C| <= R - r - eps - rho for some UAV and
 * missed by a UAV if |c - C| > R + r + eps + rho; otherwise its points walk on their own.
 * The loop runs over top blocks outside and tiles inside, so one block's table entries and
 * samples stay in cache while every point of the range walks them. ``states`` is scratch
 * space for one Walk per point of the range. Returns 0, or -1 for bad sizes. */
int uavrl_outage_stats(const double *xy, const double *tab, int64_t per_design, const int64_t *sizes,
                       const int64_t *offset, int64_t L, const double *points, const int64_t *tile_start,
                       int64_t n_tiles, int64_t N, int64_t T, double radius_sq, int wrap, int64_t lo,
                       int64_t hi, int32_t *count_out, int32_t *longest_out, int64_t *work)
{
    if (N > UAVRL_MAX_UAVS || N < 1 || L < 1 || n_tiles < 1)
        return -1;
    const uint64_t all = N == 64 ? ~(uint64_t)0 : (((uint64_t)1 << N) - 1);
    const int64_t K0 = (T + sizes[0] - 1) / sizes[0], P = tile_start[n_tiles];
    int64_t bound_tests = 0, tile_tests = 0, sample_tests = 0;
    for (int64_t q0 = lo; q0 < hi;) {
        /* the tiles of one design in this range */
        const int64_t b = q0 / n_tiles, tl = q0 % n_tiles;
        const int64_t th = (hi - b * n_tiles) < n_tiles ? hi - b * n_tiles : n_tiles;
        const int64_t p0 = tile_start[tl], np = tile_start[th] - p0;
        Walk *ws = malloc((size_t)np * sizeof(Walk));
        double *disk = malloc((size_t)(th - tl) * 3 * sizeof(double)); /* tile centre, radius */
        if (!ws || !disk) {
            free(ws);
            free(disk);
            return -2;
        }
        for (int64_t tile = tl; tile < th; tile++) {
            const int64_t a = tile_start[tile], G = tile_start[tile + 1] - a;
            double cx = 0.0, cy = 0.0, rho2 = 0.0;
            for (int64_t g = 0; g < G; g++) {
                cx += points[2 * (a + g)];
                cy += points[2 * (a + g) + 1];
            }
            cx /= (double)G;
            cy /= (double)G;
            for (int64_t g = 0; g < G; g++) {
                const double px = points[2 * (a + g)], py = points[2 * (a + g) + 1];
                const Walk w = {xy + b * N * T * 2, tab + b * per_design, sizes, offset, N, T, L,
                                px, py, radius_sq, 0, -1, -1, 0, 0, 0};
                ws[a - p0 + g] = w;
                const double dx = px - cx, dy = py - cy, d2 = dx * dx + dy * dy;
                rho2 = d2 > rho2 ? d2 : rho2;
            }
            double *dk = disk + 3 * (tile - tl);
            dk[0] = cx;
            dk[1] = cy;
            dk[2] = G > 1 ? sqrt(rho2) * (1.0 + 1e-9) + 1e-9 : -1.0; /* -1: a single point */
        }
        const double *top = tab + b * per_design;
        for (int64_t k = 0; k < K0; k++) {
            const int64_t t0 = k * sizes[0], t1 = t0 + sizes[0] < T ? t0 + sizes[0] : T;
            const double *e = top + k * N * REC;
            for (int64_t tile = tl; tile < th; tile++) {
                const int64_t a = tile_start[tile] - p0, G = tile_start[tile + 1] - tile_start[tile];
                const double *dk = disk + 3 * (tile - tl), rho = dk[2];
                uint64_t near = all;
                if (rho >= 0.0) {
                    near = 0;
                    int full = 0;
                    for (int64_t n = 0; n < N; n++) {
                        const double *f = e + n * REC;
                        const double dx = dk[0] - f[CX], dy = dk[1] - f[CY], d2 = dx * dx + dy * dy;
                        const double in = f[R_IN] - rho, ou = f[R_OUT] + rho;
                        tile_tests++;
                        if (in > 0.0 && d2 <= in * in) {
                            full = 1;
                            break;
                        }
                        if (d2 <= ou * ou)
                            near |= (uint64_t)1 << n;
                    }
                    if (full) {
                        for (int64_t g = 0; g < G; g++)
                            cover(&ws[a + g], t0, t1 - 1);
                        continue;
                    }
                }
                if (near)
                    for (int64_t g = 0; g < G; g++)
                        walk(&ws[a + g], 0, k, near);
            }
        }
        for (int64_t i = 0; i < np; i++) {
            finish(&ws[i], T, wrap, &count_out[b * P + p0 + i], &longest_out[b * P + p0 + i]);
            bound_tests += ws[i].bound_tests;
            sample_tests += ws[i].sample_tests;
        }
        free(ws);
        free(disk);
        q0 = b * n_tiles + th;
    }
    work[0] += bound_tests;
    work[1] += tile_tests;
    work[2] += sample_tests;
    return 0;
}

/* uavrl_outage_stats over [0, total) flat (design, tile) indices on `threads` POSIX threads that
 * take `grain` indices at a time from a shared counter (costly points cluster near the coverage
 * edge, so a fixed split would leave a thread idle). work[0..2] as in uavrl_outage_stats.
 * Returns 0, or the first non-zero code of a range (-3: a thread could not be started). */
#include <pthread.h>

typedef struct {
    const double *xy, *tab, *points;
    const int64_t *sizes, *offset, *tile_start;
    int64_t per_design, L, n_tiles, N, T, total, grain;
    double radius_sq;
    int wrap;
    int32_t *count_out, *longest_out;
    int64_t next; /* taken with __atomic_fetch_add */
    int code;     /* first failure, set with __atomic_compare_exchange */
    pthread_mutex_t lock;
    int64_t work[3];
} Shared;

static void *worker(void *arg)
{
    Shared *s = arg;
    int64_t work[3] = {0, 0, 0};
    for (;;) {
        const int64_t lo = __atomic_fetch_add(&s->next, s->grain, __ATOMIC_RELAXED);
        if (lo >= s->total)
            break;
        const int64_t hi = lo + s->grain < s->total ? lo + s->grain : s->total;
        const int code = uavrl_outage_stats(s->xy, s->tab, s->per_design, s->sizes, s->offset, s->L, s->points,
                                            s->tile_start, s->n_tiles, s->N, s->T, s->radius_sq, s->wrap, lo, hi,
                                            s->count_out, s->longest_out, work);
        if (code) {
            int zero = 0;
            __atomic_compare_exchange_n(&s->code, &zero, code, 0, __ATOMIC_RELAXED, __ATOMIC_RELAXED);
            break;
        }
    }
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < 3; i++)
        s->work[i] += work[i];
    pthread_mutex_unlock(&s->lock);
    return NULL;
}

int uavrl_outage_stats_threads(const double *xy, const double *tab, int64_t per_design, const int64_t *sizes,
                               const int64_t *offset, int64_t L, const double *points, const int64_t *tile_start,
                               int64_t n_tiles, int64_t N, int64_t T, double radius_sq, int wrap, int64_t total,
                               int64_t grain, int threads, int32_t *count_out, int32_t *longest_out, int64_t *work)
{
    Shared s = {xy, tab, points, sizes, offset, tile_start, per_design, L, n_tiles, N, T, total,
                grain < 1 ? 1 : grain, radius_sq, wrap, count_out, longest_out, 0, 0,
                PTHREAD_MUTEX_INITIALIZER, {0, 0, 0}};
    pthread_t ids[256];
    int started = 0;
    threads = threads < 1 ? 1 : threads > 256 ? 256 : threads;
    for (; started < threads - 1; started++)
        if (pthread_create(&ids[started], NULL, worker, &s))
            break; /* the threads already started and this one share the work */
    worker(&s);
    for (int i = 0; i < started; i++)
        pthread_join(ids[i], NULL);
    for (int i = 0; i < 3; i++)
        work[i] += s.work[i];
    return s.code;
}
