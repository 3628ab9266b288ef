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
 * yet ruled out; at the last level each sample is tested exactly (d^2 <= R^2), a chunk of samples
 * per UAV at a time. At the top two levels short runs of grid points (tiles) are first tested as one
 * disk around their centre (see tile_walk). */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#define UAVRL_MAX_UAVS 64 /* UAV sets are bit masks */

/* A request to stop (uavrl/core/stop.py: a signal asked the process to end), set from Python by
 * uavrl_set_stop while the kernel runs on other threads. Every long loop reads it once per block
 * of time samples (a relaxed load, one per top block: nothing per sample) and returns
 * UAVRL_STOPPED, leaving its outputs unfinished; the wrapper raises the interrupt. */
#define UAVRL_STOPPED 3
static int stop_flag;

void uavrl_set_stop(int on) { __atomic_store_n(&stop_flag, on, __ATOMIC_RELAXED); }

static inline int stopped(void) { return __atomic_load_n(&stop_flag, __ATOMIC_RELAXED); }

#define UAVRL_STOP_EVERY 1024 /* blocks of the table's passes between two reads of the flag */

enum { CX, CY, INNER, OUTER, R_IN, R_OUT, REACH, REC }; /* R_IN = R - r - eps, R_OUT = R + r + eps, REACH = r + eps
                                                          * (infinite for a block with a non-finite sample) */

/* The bounding box (lx, hx, ly, hy) of children j0 .. j1 - 1 of a level's boxes (4 doubles each in bb,
   j1 > j0): the parent's box, read before the parent's slot is written. */
static inline void children_box(const double *bb, int64_t j0, int64_t j1, double *lx, double *hx, double *ly,
                                double *hy)
{
    double a = bb[4 * j0], b = bb[4 * j0 + 1], c = bb[4 * j0 + 2], d = bb[4 * j0 + 3];
    for (int64_t j = j0 + 1; j < j1; j++) {
        const double *q = bb + 4 * j;
        a = q[0] < a ? q[0] : a;
        b = q[1] > b ? q[1] : b;
        c = q[2] < c ? q[2] : c;
        d = q[3] > d ? q[3] : d;
    }
    *lx = a, *hx = b, *ly = c, *hy = d;
}

/* Fills the table of nd designs for UAVs n0 .. n1 - 1: design b, level l starts at
 * tab + b * per_design + offset[l] and is (K_l, N, REC) with K_l = ceil(T / sizes[l]) blocks (the
 * last one may be short). A block with a non-finite sample gets bounds that decide nothing, so its
 * samples are tested one by one (and a NaN is never covered, as in the brute force). Levels are
 * filled finest first: a block's bounding box is the box of its children's boxes (min and max
 * compose exactly), so only the radius pass reads the samples again. bb: scratch of
 * 4 ceil(T / sizes[L-1]) doubles. */
static int block_table_uav(const double *u, int64_t N, int64_t n, int64_t T, int64_t L, const int64_t *sizes,
                           double R, double eps, double *out, double *bb)
{
    int64_t off[64], K_child = 0;
    off[0] = 0;
    for (int64_t l = 1; l < L; l++)
        off[l] = off[l - 1] + (T + sizes[l - 1] - 1) / sizes[l - 1] * N * REC;
    for (int64_t l = L - 1; l >= 0; l--) {
        const int64_t S = sizes[l], K = (T + S - 1) / S, m = l + 1 < L ? S / sizes[l + 1] : 0;
        for (int64_t k = 0; k < K; k++) {
            if (k % UAVRL_STOP_EVERY == 0 && stopped())
                return UAVRL_STOPPED;
            const int64_t t0 = k * S, t1 = t0 + S < T ? t0 + S : T;
            double lx, hx, ly, hy;
            if (m == 0) { /* the finest level: the box of the samples */
                lx = hx = u[2 * t0];
                ly = hy = u[2 * t0 + 1];
                for (int64_t t = t0 + 1; t < t1; t++) {
                    const double x = u[2 * t], y = u[2 * t + 1];
                    lx = x < lx ? x : lx;
                    hx = x > hx ? x : hx;
                    ly = y < ly ? y : ly;
                    hy = y > hy ? y : hy;
                }
            } else { /* children k m .. k m + m - 1 (fewer at the tail), read before bb[k] is written */
                children_box(bb, k * m, k * m + m < K_child ? k * m + m : K_child, &lx, &hx, &ly, &hy);
            }
            bb[4 * k] = lx, bb[4 * k + 1] = hx, bb[4 * k + 2] = ly, bb[4 * k + 3] = hy;
            const double cx = 0.5 * (lx + hx), cy = 0.5 * (ly + hy);
            double md = 0.0;
            int finite = 1;
            for (int64_t t = t0; t < t1; t++) {
                const double dx = u[2 * t] - cx, dy = u[2 * t + 1] - cy, d2 = dx * dx + dy * dy;
                md = d2 > md ? d2 : md;
                finite &= d2 <= DBL_MAX; /* false for NaN and inf */
            }
            const double r = sqrt(md) * (1.0 + 1e-9) + 1e-9;
            const double in = finite ? R - r - eps : -1.0, ou = finite ? R + r + eps : INFINITY;
            double *e = out + off[l] + (k * N + n) * REC;
            e[CX] = cx;
            e[CY] = cy;
            e[INNER] = in > 0.0 ? in * in : -1.0;
            e[OUTER] = ou * ou;
            e[R_IN] = in;
            e[R_OUT] = ou;
            e[REACH] = finite ? r + eps : INFINITY;
        }
        K_child = K;
    }
    return 0;
}

/* Rows r0 .. r1 - 1 of the (design, UAV) pairs, row = b N + n; xy and tab start at design 0.
 * Returns 0, 1 when the scratch cannot be allocated or L is out of range (1 .. 64), or
 * UAVRL_STOPPED. */
int uavrl_block_table(const double *xy, int64_t N, int64_t T, int64_t L, const int64_t *sizes, double radius_sq,
                      double *tab, int64_t per_design, int64_t r0, int64_t r1)
{
    const double R = sqrt(radius_sq), eps = 1e-6 * R + 1e-9;
    if (L < 1 || L > 64)
        return 1;
    double *bb = malloc(sizeof(double) * 4 * (size_t)((T + sizes[L - 1] - 1) / sizes[L - 1]));
    if (!bb)
        return 1;
    int code = 0;
    for (int64_t row = r0; row < r1 && !code; row++)
        code = block_table_uav(xy + row * T * 2, N, row % N, T, L, sizes, R, eps, tab + row / N * per_design, bb);
    free(bb);
    return code;
}

typedef struct {
    int64_t count, first, last, longest; /* covered samples, first/last covered, longest gap */
} Runs;

/* Samples a .. b (inclusive) are covered: extend the run statistics. */
static inline void cover(Runs *r, int64_t a, int64_t b)
{
    if (r->first < 0)
        r->first = a;
    else if (a - r->last - 1 > r->longest)
        r->longest = a - r->last - 1;
    r->count += b - a + 1;
    r->last = b;
}

/* Bit i of hit set: sample c0 + i is covered. Extends the run statistics by each run of covered
 * samples, in time order. */
static inline void cover_bits(Runs *r, int64_t c0, uint64_t hit)
{
    while (hit) {
        const int a = __builtin_ctzll(hit);
        const uint64_t rest = ~(hit >> a);
        const int n = rest ? __builtin_ctzll(rest) : 64 - a;
        cover(r, c0 + a, c0 + a + n - 1);
        hit = a + n >= 64 ? 0 : hit & ~((((uint64_t)1 << n) - 1) << a);
    }
}

typedef struct {
    const double *xy;      /* this design's positions (N, T, 2) */
    const double *tab;     /* this design's table */
    const int64_t *sizes;  /* block sizes per level */
    const int64_t *offset; /* doubles before each level in the table */
    int64_t N, T, L;
    double px, py, radius_sq;
    Runs runs;
    int64_t bound_tests, sample_tests; /* work done, for the benchmark */
} Walk;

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
            cover(&w->runs, t0, t1 - 1);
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
    /* the samples of the block in chunks of up to 64: a bit per sample, set when some UAV of
     * `near` covers it; each UAV tests the whole chunk (a loop the compiler vectorises) */
    for (int64_t c0 = t0; c0 < t1; c0 += 64) {
        const int64_t len = t1 - c0 < 64 ? t1 - c0 : 64;
        const uint64_t full = len == 64 ? ~(uint64_t)0 : (((uint64_t)1 << len) - 1);
        uint64_t hit = 0;
        for (uint64_t m = near; m && hit != full; m &= m - 1) {
            const double *u = w->xy + ((int64_t)__builtin_ctzll(m) * w->T + c0) * 2;
            uint64_t got = 0;
            for (int64_t i = 0; i < len; i++) {
                const double dx = w->px - u[2 * i], dy = w->py - u[2 * i + 1];
                got |= (uint64_t)(dx * dx + dy * dy <= w->radius_sq) << i;
            }
            w->sample_tests += len;
            hit |= got;
        }
        cover_bits(&w->runs, c0, hit);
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

/* Tiles tl .. th - 1 as disks: a malloc'ed (th - tl, 3) array of centre x, y and radius (m; -1 for
 * a tile of one point), or NULL out of memory. The radius is rounded up: every point of the tile
 * lies within it. */
static double *tile_disks(const double *points, const int64_t *tile_start, int64_t tl, int64_t th)
{
    double *disk = malloc((size_t)(th - tl) * 3 * sizeof(double));
    if (!disk)
        return NULL;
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
            const double dx = points[2 * (a + g)] - cx, dy = points[2 * (a + g) + 1] - cy, d2 = dx * dx + dy * dy;
            rho2 = d2 > rho2 ? d2 : rho2;
        }
        double *dk = disk + 3 * (tile - tl);
        dk[0] = cx;
        dk[1] = cy;
        dk[2] = G > 1 ? sqrt(rho2) * (1.0 + 1e-9) + 1e-9 : -1.0;
    }
    return disk;
}

#define UAVRL_MAX_TILE 64

/* Finishes one point: its count and longest outage (wrapped when wrap != 0) into the outputs. */
static void finish(const Runs *w, int64_t T, int wrap, int32_t *count, int32_t *longest_out)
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

#define UAVRL_TILE_LEVELS 2 /* levels a tile walks as one disk before its points walk alone (measured: 1-3) */

/* A tile of G consecutive grid points (centre c, radius rho: every point within rho of c) walks
 * the block hierarchy as one disk while it is decided or mixed: a block that some UAV covers
 * throughout for every point of the tile (|c - C| <= R - r - eps - rho) is covered for all of
 * them, one that every UAV misses for every point (|c - C| > R + r + eps + rho) is in outage for
 * all; a mixed block of the top level is split into its children, still as a tile; below
 * UAVRL_TILE_LEVELS (or at the last level) each point walks the mixed block on its own with the
 * UAVs the tile did not rule out. Every point's samples are still visited in time order. */
typedef struct {
    const double *tab;
    const int64_t *sizes, *offset;
    int64_t N, T, L;
    Walk *ws; /* the tile's points */
    int64_t G;
    double cx, cy, rho;
    int64_t tile_tests;
} TileWalk;

static void tile_walk(TileWalk *tw, int64_t l, int64_t k, uint64_t live)
{
    const int64_t S = tw->sizes[l], t0 = k * S, t1 = t0 + S < tw->T ? t0 + S : tw->T;
    const double *e = tw->tab + tw->offset[l] + k * tw->N * REC;
    uint64_t near = 0;
    for (uint64_t m = live; m; m &= m - 1) {
        const int n = __builtin_ctzll(m);
        const double *f = e + n * REC;
        const double dx = tw->cx - f[CX], dy = tw->cy - f[CY], d2 = dx * dx + dy * dy;
        const double in = f[R_IN] - tw->rho, ou = f[R_OUT] + tw->rho;
        tw->tile_tests++;
        if (in > 0.0 && d2 <= in * in) {
            for (int64_t g = 0; g < tw->G; g++)
                cover(&tw->ws[g].runs, t0, t1 - 1);
            return;
        }
        if (d2 <= ou * ou)
            near |= (uint64_t)1 << n;
    }
    if (!near)
        return;
    if (l + 1 < tw->L && l + 1 < UAVRL_TILE_LEVELS) {
        const int64_t c = tw->sizes[l + 1];
        for (int64_t j = t0 / c; j * c < t1; j++)
            tile_walk(tw, l + 1, j, near);
        return;
    }
    for (int64_t g = 0; g < tw->G; g++)
        walk(&tw->ws[g], l, k, near);
}

/* For flat (design, tile) indices q in [lo, hi): each point's covered sample count and longest
 * outage run in samples (wrapped around the end when wrap != 0); work[0..2] += the block bound
 * tests of points, of tiles, and single-sample tests done. At the top level a tile (centre c,
 * radius rho) is covered throughout a block if |c - C| <= R - r - eps - rho for some UAV and
 * missed by a UAV if |c - C| > R + r + eps + rho; otherwise its points walk on their own.
 * The loop runs over top blocks outside and tiles inside, so one block's table entries and
 * samples stay in cache while every point of the range walks them. ``states`` is scratch
 * space for one Walk per point of the range. Returns 0, -1 for bad sizes, -2 out of memory, or
 * UAVRL_STOPPED (read once per top block). */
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
        double *disk = tile_disks(points, tile_start, tl, th);
        if (!ws || !disk) {
            free(ws);
            free(disk);
            return -2;
        }
        for (int64_t i = 0; i < np; i++) {
            const Walk w = {xy + b * N * T * 2, tab + b * per_design, sizes, offset, N, T, L,
                            points[2 * (p0 + i)], points[2 * (p0 + i) + 1], radius_sq, {0, -1, -1, 0}, 0, 0};
            ws[i] = w;
        }
        TileWalk tw = {tab + b * per_design, sizes, offset, N, T, L, NULL, 0, 0.0, 0.0, 0.0, 0};
        for (int64_t k = 0; k < K0; k++) {
            if (stopped()) {
                free(ws);
                free(disk);
                return UAVRL_STOPPED;
            }
            for (int64_t tile = tl; tile < th; tile++) {
                const int64_t a = tile_start[tile] - p0, G = tile_start[tile + 1] - tile_start[tile];
                const double *dk = disk + 3 * (tile - tl);
                if (dk[2] < 0.0) { /* a single point walks alone */
                    walk(&ws[a], 0, k, all);
                    continue;
                }
                tw.ws = ws + a;
                tw.G = G;
                tw.cx = dk[0];
                tw.cy = dk[1];
                tw.rho = dk[2];
                tile_walk(&tw, 0, k, all);
            }
        }
        tile_tests += tw.tile_tests;
        for (int64_t i = 0; i < np; i++) {
            finish(&ws[i].runs, T, wrap, &count_out[b * P + p0 + i], &longest_out[b * P + p0 + i]);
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

/* ---- shared channels: the SINR of the closest UAV (uavrl/physics/interference.py) ---------------
 *
 * A point is served by its closest UAV s (lowest index among equals); the UAVs on s's channel
 * interfere: covered iff SNR_s >= gamma (1 + I), I = sum of their SNR_j = g0 / (h2 + d_j^2) in UAV
 * order; a UAV alone on its channel is tested as the disk model does, d_s^2 <= R^2. The block
 * hierarchy of the disk kernel (its table built for a disk of radius 0: the reach is the samples'
 * spread plus 1e-9 m) bounds every UAV's distance over a block, lo_j <= d_j <= hi_j (centre
 * distance -+ reach). Any UAV with lo_j <= min_k hi_k may be the closest at some sample: the block
 * is covered throughout if every such candidate covers it even with the least signal and the most
 * interference (SNR(hi_s) >= gamma (1 + sum SNR(lo_j)), with a slack), in outage throughout if none
 * covers it even with the most signal and the least interference; with every UAV on one channel
 * the fleet's totals give the same tests (see sinr_bounds). Otherwise its children are walked, and
 * each sample of an undecided block of the last level is computed as the torch path and the NumPy
 * oracle compute it (the same operations in the same order, no fused multiply-add).
 *
 * Vectorised: the children of a block are bounded BOUND_LANES (8) at a time in float, a lane per
 * child, and the samples of a block of the last level are computed SINR_LANES (4) at a time in
 * double, a lane per sample (fixed-length vector code; with GCC on Linux built for x86-64-v4
 * (AVX-512, GCC 12 and later), for AVX2 and for the baseline, the one the CPU runs chosen at load;
 * -ffp-contract=off keeps every clone's arithmetic the same). The bounds read the float table of
 * uavrl.physics.native.sinr_table, laid out (level, UAV, field, block) so that a lane's values are
 * adjacent. A range of points walks the top blocks in turn, so a block's samples and table stay in
 * cache while the range walks it. */
#define SINR_LANES 4
enum { SX, SY, SWX, SWY, SREC };

#if defined(UAVRL_ONE_TARGET) /* a build for one instruction set only (native.library_for) */
#define UAVRL_CLONES UAVRL_ONE_TARGET
#elif defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && __GNUC__ >= 12
#define UAVRL_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#elif defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define UAVRL_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define UAVRL_CLONES
#endif
#pragma GCC diagnostic ignored "-Wpsabi" /* the vectors never cross a call boundary but inlined ones */

typedef double vd __attribute__((vector_size(8 * SINR_LANES)));
typedef long long vi __attribute__((vector_size(8 * SINR_LANES)));

/* A load of a vector from memory, unaligned, and a lane-by-lane select (m ? a : b, m all ones or
 * zeros per lane), for a vector type V of elements E with mask type M. */
#define UAVRL_VECTOR_OPS(V, M, E, load, sel)                                                                         \
    static inline __attribute__((always_inline)) V load(const E *p)                                                  \
    {                                                                                                                \
        V v;                                                                                                         \
        __builtin_memcpy(&v, p, sizeof v);                                                                           \
        return v;                                                                                                    \
    }                                                                                                                \
    static inline __attribute__((always_inline)) V sel(M m, V a, V b) { return (V)(((M)a & m) | ((M)b & ~m)); }

UAVRL_VECTOR_OPS(vd, vi, double, vload, vsel)

/* Channels that change from sample to sample (scenario.assignment=proximity) come as smates: per
 * sample t and UAV s the bit mask of the UAVs on s's channel at t (0: s alone, the disk test), and
 * bmates: per level l, UAV s and block k the union (at boff[l] + 2 s kpad[l] + k, int32) and the
 * intersection (kpad[l] further on) of
 * those masks over the block's samples. The interference at any of its samples lies between the
 * least signal of the intersection's UAVs and the most of the union's; where s may be alone at
 * some samples and mated at others those SINR bounds decide, as they imply the disk test's answer. */

typedef struct {
    const double *xy;                   /* this design's positions (N, T, 2) */
    const float *soa;                   /* this design's float bounds, (level, UAV, field, block) */
    const int64_t *sizes, *soff, *kpad; /* block sizes, floats before each level, padded block counts */
    const int64_t *nblk, *fan;          /* block count of each level, children per block (sizes[l] / sizes[l + 1]) */
    int64_t N, T, L;
    double px, py, g0, h2, gamma, radius_sq;
    const int64_t *mates;               /* per UAV: the other UAVs on its channel (static channels) */
    const int64_t *channel;             /* per UAV: its channel (static channels) */
    const int64_t *smates;              /* NULL, or per (sample, UAV) the mates at that sample (T x N) */
    const int32_t *bmates;              /* per (level, UAV, union / intersection, block) of smates over the block */
    const int64_t *boff;                /* each level's first int32 in bmates */
    int float_ok;                       /* float_bounds_ok() of the scenario */
    int full;                           /* static channels, all one: every other UAV interferes */
    float pxf, pyf;                     /* the point in float */
    float f_h2, g0_lo, g0_hi, gam_in, gam_out, r2_lo, r2_hi, g1; /* the bounds' constants (see bounds_body) */
    Runs runs;
    int64_t bound_tests, sample_tests;
} SinrWalk;

/* Samples t0 .. t1 - 1 by the exact rule, SINR_LANES at a time, extending the run statistics. The
 * closest UAV is found as a scan j = 0 .. N - 1 keeping the first strictly closer one finds it;
 * the interference adds 0.0 for a UAV off the channel (exact: x + 0 = x), so every sum is the
 * oracle's, term by term in UAV order. */
static inline __attribute__((always_inline)) void leaf_body(SinrWalk *w, int64_t t0, int64_t t1, const int64_t N)
{
    const int64_t T = w->T;
    const vd zero = {0.0}, px = zero + w->px, py = zero + w->py;
    const vi zero_i = {0};
    vd d2[UAVRL_MAX_UAVS];
    for (int64_t c0 = t0; c0 < t1; c0 += SINR_LANES) {
        const int64_t len = t1 - c0 < SINR_LANES ? t1 - c0 : SINR_LANES;
        for (int64_t j = 0; j < N; j++) {
            const double *u = w->xy + (j * T + c0) * 2;
            double pad[2 * SINR_LANES] = {0.0};
            if (len < SINR_LANES) {
                __builtin_memcpy(pad, u, sizeof(double) * 2 * (size_t)len);
                u = pad;
            }
            const vd a = vload(u), b = vload(u + SINR_LANES);
            const vi ev = {0, 2, 4, 6}, od = {1, 3, 5, 7};
            const vd dx = px - __builtin_shuffle(a, b, ev), dy = py - __builtin_shuffle(a, b, od);
            d2[j] = dx * dx + dy * dy;
        }
        vd best = d2[0];
        vi s = {0}, cs = zero_i + w->channel[0]; /* the closest UAV and its channel */
        for (int64_t j = 1; j < N; j++) {
            const vi lt = d2[j] < best;
            best = vsel(lt, d2[j], best);
            s = (lt & j) | (~lt & s);
            cs = (lt & w->channel[j]) | (~lt & cs);
        }
        vi m = zero_i; /* per lane and sample: the mates of s (proximity) */
        if (w->smates) {
            for (int i = 0; i < SINR_LANES; i++)
                m[i] = i < len ? w->smates[(c0 + i) * N + s[i]] : 0;
        }
        vd inter = zero, sig = zero;
        vi mated = zero_i;
        for (int64_t j = 0; j < N; j++) {
            const vd term = w->g0 / (w->h2 + d2[j]);
            const vi self = s == j;
            vi on;
            if (w->smates)
                on = ((m >> j) & 1) != 0;
            else
                on = ~self & (cs == w->channel[j]);
            inter = inter + vsel(on, term, zero);
            sig = vsel(self, term, sig);
            mated |= on;
        }
        const vi ok = (mated & (sig >= w->gamma * (1.0 + inter))) | (~mated & (best <= w->radius_sq));
        uint64_t hit = 0;
        for (int i = 0; i < len; i++)
            hit |= (uint64_t)(ok[i] != 0) << i;
        w->sample_tests += len;
        cover_bits(&w->runs, c0, hit);
    }
}


/* Block bounds in float, BOUND_LANES blocks at a time, from the float table of
 * uavrl.physics.native.sinr_table: per block and UAV the box of its samples as a centre C rounded
 * to float and half-widths W_x, W_y (m) that cover every sample, |u_x - C_x| <= W_x, widened by
 * 2^-20 (|C_x| + x_max) (x_max: the largest |p_x| of the call's points) and then by 2e-6 of
 * themselves before they are rounded up to float (centre 0 and widths infinite where |C| > 1e11 m
 * or a sample is not finite). Per axis the distance of the point p to the samples lies in
 * [max(|p_x - C_x| - W_x, 0), |p_x - C_x| + W_x], so
 *   lo^2 = max(a_x - W_x, 0)^2 + max(a_y - W_y, 0)^2 <= d^2 <= (a_x + W_x)^2 + (a_y + W_y)^2 = hi^2
 * at every sample of the block, a = |p_f - C| in float (the table's 2^-20 x_max >= 2^-20 |p_x|
 * covers the 2^-24 |p| by which p moved when it was rounded to float): no square root, and a box is tighter
 * than its circumscribed disk (exact for a UAV that moves along one axis). Rounding: every float
 * step is rounded at most u = 2^-24 relative; the subtraction p_f - C errs by at most
 * u (|p| + |C|) and a - w, a + w by u of their terms; the margins 16 u (|p| + |C|) and 2e-6 W
 * exceed those by over 13 u (|p| + |C|) + 1.8e-6 W, which is over 7e-7 of a, w and so of each
 * axis bound: each axis bound is off the true one on the safe side by 7e-7 relative before it is
 * squared, more than the 3u of the squares and their sum, so lo^2 and hi^2 are sound by 1e-6 relative.
 *   - SNR(hi) = g0 (1 - WIDEN_S) / (h2 + hi^2) and SNR(lo) = g0 (1 + WIDEN_S) / (h2 + lo^2)
 *     (each within 3e-7 before the widening);
 *   - the SINR tests against gamma (1 -+ FLOAT_SLACK) (1 + sum) (sums of up to 63 terms round
 *     within 4e-6), the disk tests against R^2 (1 -+ WIDEN_S);
 *   - a UAV j is no candidate (never the closest, nor tied) where lo_j^2 > min_k hi_k^2: its
 *     samples are then farther than k's by 2e-6 relative, far beyond the double rounding of d^2.
 * Range: an hi^2 over 4e24 m^2 (a block with a sample that is not finite has infinite widths)
 * leaves its block undecided (walked further, its samples computed exactly), as do every block
 * of a point beyond 1e11 m (or beyond the table's x_max, y_max), of a centre beyond 1e11 m (the table makes its widths infinite) and of
 * a scenario whose g0, gamma, h2 or R^2 lies outside [1e-10, 1e20]. Inside it no float overflows
 * or underflows before a test (h2 + hi^2 < 5e24, SNR bounds within [2e-35, 1e30]; a threshold
 * gamma (1 + sum) that overflows to infinity exceeds every SNR bound, as the exact one does). A
 * sample that is not finite must not be bounded: a NaN position is no position, and a NaN in the
 * interference leaves the exact rule's point uncovered where bounds that take the UAV to be
 * anywhere (lo = 0, hi infinite) could find it covered throughout: the one-channel tests check
 * hi^2; the candidate tests need not, as such a UAV (lo = 0) is a candidate whose own test for covered
 * throughout fails, and an outage verdict holds at its other samples by the bounds and at its
 * own (the UAV serves no one there, and a NaN in a sum uncovers). Only bounds are
 * computed in float: a sample's verdict is always the exact rule's, in double. */
#define BOUND_LANES 8
enum { MIXED, IN, OUT }; /* a block's verdict */
#define BOX_MARGIN 0x1p-20      /* of |C| and |p|, per axis (see above) */
#define BOX_WIDEN (1.0 + 2e-6) /* of the half-widths */
#define WIDEN_S 1e-5f
#define FLOAT_SLACK 1e-4f
#define SUM_SLACK 1e-5f /* a float sum of up to 64 positive terms less one of them: within 64 2^-24 of the total */
typedef float vf __attribute__((vector_size(4 * BOUND_LANES)));
typedef int vfi __attribute__((vector_size(4 * BOUND_LANES)));

UAVRL_VECTOR_OPS(vf, vfi, float, floadv, fsel)

static inline __attribute__((always_inline)) vfi iloadv(const int32_t *p)
{
    vfi v;
    __builtin_memcpy(&v, p, sizeof v);
    return v;
}

static inline __attribute__((always_inline)) vf fabsv(vf a) { return (vf)((vfi)a & 0x7fffffff); }

/* One UAV's squared distance bounds lo2 <= d^2 <= hi2 (m^2) over BOUND_LANES blocks from its
 * table rows f (fields SX, SY, SWX, SWY, each Kp long; the widths hold the points' margins). */
static inline __attribute__((always_inline)) void box_bounds(const float *f, int64_t Kp, vf px, vf py, vf *lo2, vf *hi2)
{
    const vf zero = {0.0f};
    const vf ax = fabsv(px - floadv(f + SX * Kp)), ay = fabsv(py - floadv(f + SY * Kp));
    const vf wx = floadv(f + SWX * Kp), wy = floadv(f + SWY * Kp);
    const vf hx = ax + wx, hy = ay + wy, gx = ax - wx, gy = ay - wy;
    const vf lx = fsel(gx > 0.0f, gx, zero), ly = fsel(gy > 0.0f, gy, zero);
    *lo2 = lx * lx + ly * ly;
    *hi2 = hx * hx + hy * hy;
}

typedef float vf4 __attribute__((vector_size(16)));

static inline __attribute__((always_inline)) unsigned lane_bits(vfi m) /* bit i: lane i set (all bits or none) */
{
#if defined(__SSE__)
    const vf4 a = (vf4)__builtin_shufflevector(m, m, 0, 1, 2, 3), b = (vf4)__builtin_shufflevector(m, m, 4, 5, 6, 7);
    return (unsigned)__builtin_ia32_movmskps(a) | (unsigned)__builtin_ia32_movmskps(b) << 4;
#else
    unsigned r = 0;
    for (int i = 0; i < BOUND_LANES; i++)
        r |= (unsigned)(m[i] & 1) << i;
    return r;
#endif
}

/* Whether the scenario's values lie where the float bounds hold (see above). */
static int float_bounds_ok(double g0, double h2, double gamma, double radius_sq)
{
    const double v[4] = {g0, h2, gamma, radius_sq};
    for (int i = 0; i < 4; i++)
        if (!(v[i] >= 1e-10 && v[i] <= 1e20))
            return 0;
    return 1;
}

/* Blocks g .. g + BOUND_LANES - 1 of level l: bit i of *in set when block g + i is covered
 * throughout, of *mixed when it is undecided (lanes at or past j1 are computed from padding and
 * cleared). */
static inline __attribute__((always_inline)) void bounds_body(SinrWalk *w, int64_t l, int64_t g, int64_t j1,
                                                              unsigned *in, unsigned *mixed, const int64_t N, const int full)
{
    const int64_t Kp = w->kpad[l];
    const float *base = w->soa + w->soff[l] + g;
    const vf zero = {0.0f}, px = zero + w->pxf, py = zero + w->pyf, h2 = zero + w->f_h2;
    const vf g0_lo = zero + w->g0_lo, g0_hi = zero + w->g0_hi, gam_in = zero + w->gam_in, gam_out = zero + w->gam_out;
    const vf r2_lo = zero + w->r2_lo, r2_hi = zero + w->r2_hi;
    vf lo[UAVRL_MAX_UAVS], hi[UAVRL_MAX_UAVS], smin[UAVRL_MAX_UAVS], smax[UAVRL_MAX_UAVS]; /* lo, hi: squared (m^2) */
    vf min_hi = zero + INFINITY;
    vfi ok = (vfi){0} == 0, all_in = ok, all_out = ok;
    if (full) {
        /* every UAV on one channel. At any sample the closest UAV s has the largest SNR M and the
         * interference is the total S less M: covered iff (1 + gamma) M >= gamma (1 + S). The
         * serving UAV is a candidate (lo_s <= d_s <= d_k <= hi_k for every k). With one candidate
         * (every other UAV farther throughout) its bounds against the others' (the totals less its
         * own) decide; with several, the fleet's totals: covered if (1 + gamma) max smin >=
         * gamma (1 + total smax), in outage if (1 + gamma) max smax < gamma (1 + total smin)
         * (weaker, as the serving UAV's own spread counts twice, but sound); where that leaves a
         * lane with several candidates undecided, each candidate's own test against the others'
         * bounds: covered throughout if every candidate covers it so, in outage if none can.
         * The others' bounds: the totals widened by SUM_SLACK (1e-5) before the candidate's own
         * bound is taken off, so the float sum of the others (up to 63 terms, each step within
         * 2^-24) and the subtraction (within 2^-24 of a result below the total) stay on the safe
         * side by 1e-5 - 66 2^-24 > 6e-6 of the total. */
        vf tot_max = zero, tot_min = zero, s_min = zero, s_max = zero, top_max = zero;
        for (int64_t n = 0; n < N; n++) {
            vf h;
            box_bounds(base + n * SREC * Kp, Kp, px, py, &lo[n], &h);
            ok &= h <= 4e24f; /* false for a block whose widths are infinite */
            smin[n] = g0_lo / (h2 + h);
            smax[n] = g0_hi / (h2 + lo[n]);
            const vfi closer = h < min_hi;
            min_hi = fsel(closer, h, min_hi);
            s_min = fsel(closer, smin[n], s_min);
            s_max = fsel(closer, smax[n], s_max);
            top_max = fsel(smax[n] > top_max, smax[n], top_max);
            tot_max = tot_max + smax[n];
            tot_min = tot_min + smin[n];
        }
        vfi cands = (vfi){0};
        for (int64_t n = 0; n < N; n++)
            cands -= lo[n] <= min_hi; /* counts lanes' candidates (a mask is -1) */
        const vfi one = cands == 1; /* the one candidate is the UAV of the least hi */
        const vf most_all = tot_max + tot_max * SUM_SLACK, least_all = tot_min - tot_min * SUM_SLACK;
        const vf g1 = zero + w->g1;
        const vfi in_one = s_min >= gam_in * (1.0f + (most_all - s_max)), out_one = s_max < gam_out * (1.0f + (least_all - s_min));
        const vfi in_any = g1 * s_min >= gam_in * (1.0f + tot_max), out_any = g1 * top_max < gam_out * (1.0f + tot_min);
        all_in = (one & in_one) | (~one & in_any);
        all_out = (one & out_one) | (~one & out_any);
        if (lane_bits(~one & ok & ~(all_in | all_out))) { /* several candidates, undecided: each one's own test */
            vfi each_in = ok, each_out = ok;
            for (int64_t n = 0; n < N; n++) {
                const vfi cand = lo[n] <= min_hi;
                const vf most = most_all - smax[n], least = least_all - smin[n]; /* the others' bounds */
                each_in &= ~cand | (smin[n] >= gam_in * (1.0f + most));
                each_out &= ~cand | (smax[n] < gam_out * (1.0f + least));
            }
            all_in |= each_in;
            all_out |= each_out;
        }
    } else {
        for (int64_t n = 0; n < N; n++) {
            box_bounds(base + n * SREC * Kp, Kp, px, py, &lo[n], &hi[n]); /* no check: see "A sample that is not finite" */
            min_hi = fsel(hi[n] < min_hi, hi[n], min_hi);
            smin[n] = g0_lo / (h2 + hi[n]);
            smax[n] = g0_hi / (h2 + lo[n]);
        }
        for (int64_t s = 0; s < N; s++) {
            const vfi cand = lo[s] <= min_hi; /* a UAV that is never the closest decides nothing */
            if (!lane_bits(cand))
                continue;
            vfi in_ok, out_ok;
            if (w->smates) { /* mates that change: bounded by their union and intersection */
                const int32_t *bm = w->bmates + w->boff[l] + 2 * s * Kp + g; /* the lanes' masks, adjacent */
                const vfi some = iloadv(bm), every = iloadv(bm + Kp), one = some - some + 1;
                vf most = zero, least = zero;
                vfi mated = (vfi){0};
                for (int64_t j = 0; j < N; j++) {
                    const vfi on = ((some >> j) & one) != 0;
                    most = most + fsel(on, smax[j], zero);
                    least = least + fsel(((every >> j) & one) != 0, smin[j], zero);
                    mated |= on;
                }
                /* alone throughout: the disk test; else the SINR bounds, which imply the disk test's
                 * answer at samples where s is alone (SNR >= gamma (1 + SLACK) puts d^2 below R^2,
                 * SNR < gamma (1 - SLACK) above it, far beyond rounding) */
                in_ok = (mated & (smin[s] >= gam_in * (1.0f + most))) | (~mated & (hi[s] <= r2_lo));
                out_ok = (mated & (smax[s] < gam_out * (1.0f + least))) | (~mated & (lo[s] > r2_hi));
            } else if (!w->mates[s]) {
                in_ok = hi[s] <= r2_lo;
                out_ok = lo[s] > r2_hi;
            } else {
                vf most = zero, least = zero;
                for (uint64_t mm = (uint64_t)w->mates[s]; mm; mm &= mm - 1) {
                    const int j = __builtin_ctzll(mm);
                    most = most + smax[j];
                    least = least + smin[j];
                }
                in_ok = smin[s] >= gam_in * (1.0f + most);
                out_ok = smax[s] < gam_out * (1.0f + least);
            }
            all_in &= ~cand | in_ok;
            all_out &= ~cand | out_ok;
        }
    }
    const int64_t n_valid = j1 - g < BOUND_LANES ? j1 - g : BOUND_LANES;
    const unsigned valid = (1u << n_valid) - 1, good = w->float_ok ? lane_bits(ok) & valid : 0;
    *in = lane_bits(all_in) & good;
    *mixed = valid & ~(*in | (lane_bits(all_out) & good));
    w->bound_tests += N * n_valid;
}

/* The two bodies above for a fleet of 1 to 8 UAVs with N a constant (the compiler unrolls the
 * loops over UAVs and keeps their bounds in registers), else with N read at run time. */
#define UAVRL_BY_N(call, n)                                                                                          \
    switch (n) {                                                                                                     \
    case 1: call(1); break;                                                                                          \
    case 2: call(2); break;                                                                                          \
    case 3: call(3); break;                                                                                          \
    case 4: call(4); break;                                                                                          \
    case 5: call(5); break;                                                                                          \
    case 6: call(6); break;                                                                                          \
    case 7: call(7); break;                                                                                          \
    case 8: call(8); break;                                                                                          \
    default: call(n);                                                                                                \
    }

UAVRL_CLONES
static void sinr_leaf(SinrWalk *w, int64_t t0, int64_t t1)
{
#define UAVRL_LEAF(n) leaf_body(w, t0, t1, n)
    UAVRL_BY_N(UAVRL_LEAF, w->N)
#undef UAVRL_LEAF
}

UAVRL_CLONES
static void sinr_bounds(SinrWalk *w, int64_t l, int64_t g, int64_t j1, unsigned *in, unsigned *mixed)
{
#define UAVRL_BOUNDS(n) bounds_body(w, l, g, j1, in, mixed, n, 0)
#define UAVRL_BOUNDS_FULL(n) bounds_body(w, l, g, j1, in, mixed, n, 1)
    if (w->full)
        UAVRL_BY_N(UAVRL_BOUNDS_FULL, w->N)
    else
        UAVRL_BY_N(UAVRL_BOUNDS, w->N)
#undef UAVRL_BOUNDS
#undef UAVRL_BOUNDS_FULL
}

/* Blocks j0 .. j1 - 1 of level l, in time order (a run of covered blocks extends the runs once).
 * w->nblk[l]: the level's block count; block k's children are k m .. k m + m - 1 (m =
 * w->fan[l] = sizes[l] / sizes[l + 1]; fewer at the tail), so the walk divides nothing. */
static void sinr_walk(SinrWalk *w, int64_t l, int64_t j0, int64_t j1)
{
    const int64_t S = w->sizes[l], T = w->T;
    for (int64_t g = j0; g < j1; g += BOUND_LANES) {
        unsigned in, mixed;
        sinr_bounds(w, l, g, j1, &in, &mixed);
        for (unsigned todo = in | mixed; todo;) {
            const int i = __builtin_ctz(todo);
            const int64_t k = g + i, t0 = k * S;
            if (in >> i & 1) {
                const int n = __builtin_ctz(~(in >> i));
                const int64_t t1 = (k + n) * S < T ? (k + n) * S : T;
                cover(&w->runs, t0, t1 - 1);
                todo &= ~(((1u << n) - 1) << i);
                continue;
            }
            if (l + 1 < w->L) {
                const int64_t m = w->fan[l], c1 = (k + 1) * m;
                sinr_walk(w, l + 1, k * m, c1 < w->nblk[l + 1] ? c1 : w->nblk[l + 1]);
            } else
                sinr_leaf(w, t0, t0 + S < T ? t0 + S : T);
            todo &= todo - 1;
        }
    }
}

/* Channels by proximity (uavrl/physics/interference.py, proximity_labels and sample_mates) for flat
 * (design, sample) indices q in [q0, q1) of positions xy (B, N, T, 2), every one finite: at each
 * sample the first of the M partitions parts (M, N) (restricted-growth order) whose closest
 * co-channel pair is farthest apart (squared distances dx dx + dy dy, as torch computes them; a
 * partition without a co-channel pair scores +inf), then per UAV the bit mask of the other UAVs on
 * its channel: out (B, T, N). Returns 0, -1 for N outside 2 .. 8 (the pairs are a 32-bit mask), -2
 * out of memory, or UAVRL_STOPPED (read every UAVRL_STOP_EVERY samples). */
int uavrl_proximity_mates(const double *xy, int64_t N, int64_t T, const int64_t *parts, int64_t M, int64_t q0,
                          int64_t q1, int64_t *out)
{
    if (N < 2 || N > 8)
        return -1;
    int pa[28], pb[28], np = 0;
    for (int a = 0; a < N; a++)
        for (int b = a + 1; b < N; b++)
            pa[np] = a, pb[np] = b, np++;
    uint32_t *same = malloc(sizeof(uint32_t) * (size_t)(M > 0 ? M : 1));
    if (!same)
        return -2;
    for (int64_t m = 0; m < M; m++) {
        uint32_t bits = 0;
        for (int i = 0; i < np; i++)
            bits |= (uint32_t)(parts[m * N + pa[i]] == parts[m * N + pb[i]]) << i;
        same[m] = bits;
    }
    for (int64_t q = q0; q < q1; q++) {
        if ((q - q0) % UAVRL_STOP_EVERY == 0 && stopped()) {
            free(same);
            return UAVRL_STOPPED;
        }
        const int64_t b = q / T, t = q % T;
        double x[8], y[8], d2[28];
        for (int n = 0; n < N; n++) {
            x[n] = xy[((b * N + n) * T + t) * 2];
            y[n] = xy[((b * N + n) * T + t) * 2 + 1];
        }
        for (int i = 0; i < np; i++) {
            const double dx = x[pa[i]] - x[pb[i]], dy = y[pa[i]] - y[pb[i]];
            d2[i] = dx * dx + dy * dy;
        }
        int64_t best = 0;
        double best_score = -INFINITY;
        for (int64_t m = 0; m < M; m++) {
            double score = INFINITY;
            for (uint32_t bits = same[m]; bits; bits &= bits - 1) {
                const double d = d2[__builtin_ctz(bits)];
                score = d < score ? d : score;
            }
            if (score > best_score || m == 0)
                best = m, best_score = score;
        }
        const int64_t *lab = parts + best * N;
        for (int s = 0; s < N; s++) {
            int64_t mask = 0;
            for (int j = 0; j < N; j++)
                mask |= (int64_t)(j != s && lab[j] == lab[s]) << j;
            out[(b * T + t) * N + s] = mask;
        }
    }
    free(same);
    return 0;
}

/* The SINR kernel's table of block mates for designs b0 .. b1 - 1 of smates (B, T, N) (N <= 32):
 * per design (per_design int32 each), level l (first int32 boff[l]), UAV s and block k the union
 * of the masks over the block's samples at 2 s kpad[l] + k and their intersection kpad[l] further
 * on; the padding is zero. */
void uavrl_block_mates(const int64_t *smates, int64_t N, int64_t T, int64_t L, const int64_t *sizes,
                       const int64_t *kpad, const int64_t *boff, int32_t *out, int64_t b0, int64_t b1)
{
    const int64_t per = boff[L];
    for (int64_t b = b0; b < b1; b++) {
        const int64_t *sm = smates + b * T * N;
        int32_t *o = out + b * per;
        for (int64_t i = 0; i < per; i++)
            o[i] = 0;
        for (int64_t l = 0; l < L; l++) {
            const int64_t S = sizes[l], K = (T + S - 1) / S, Kp = kpad[l];
            for (int64_t s = 0; s < N; s++) {
                int32_t *some = o + boff[l] + 2 * s * Kp, *every = some + Kp;
                for (int64_t k = 0; k < K; k++) {
                    const int64_t t0 = k * S, t1 = t0 + S < T ? t0 + S : T;
                    uint32_t u = 0, v = ~(uint32_t)0;
                    for (int64_t t = t0; t < t1; t++) {
                        const uint32_t m = (uint32_t)sm[t * N + s];
                        u |= m;
                        v &= m;
                    }
                    some[k] = (int32_t)u;
                    every[k] = (int32_t)v;
                }
            }
        }
    }
}

/* A double rounded up to float (+inf stays). */
static inline float float_up(double v)
{
    const float f = (float)v;
    return (double)f < v ? nextafterf(f, INFINITY) : f;
}

/* The float table of the SINR bounds (layout as uavrl.physics.native.sinr_table says) for rows
 * r0 .. r1 - 1 of the (design, UAV) pairs, row = b N + n, straight from the positions xy
 * (B, N, T, 2): per level and block the box of the UAV's samples (finest level first; a block's
 * box is the box of its children's boxes: min and max compose exactly), as the float centre and
 * the half-widths rounded up, with the margins of points up to x_max, y_max (m) from the origin in
 * each axis (see "Block bounds in float"; the kernel decides nothing by bounds for a point beyond
 * them). A block with a sample that is not
 * finite, or whose centre lies beyond 1e11 m, gets centre 0 and infinite widths (its bounds
 * decide nothing in the one-channel tests; the candidate tests take such a UAV to be anywhere).
 * out: out_per_design floats per design, level offsets soff[l], padded block counts kpad[l]; the
 * padding is zero. Returns 0, 1 out of memory for the scratch (4 ceil(T / sizes[L-1]) doubles)
 * or UAVRL_STOPPED. */
int uavrl_sinr_table(const double *xy, int64_t N, int64_t T, int64_t L, const int64_t *sizes, double x_max,
                     double y_max, float *out, int64_t out_per_design, const int64_t *soff, const int64_t *kpad,
                     int64_t r0, int64_t r1)
{
    double *bb = malloc(sizeof(double) * 4 * (size_t)((T + sizes[L - 1] - 1) / sizes[L - 1]));
    if (!bb)
        return 1;
    for (int64_t row = r0; row < r1; row++) {
        const double *u = xy + row * T * 2;
        float *o = out + row / N * out_per_design;
        const int64_t n = row % N;
        int64_t K_child = 0;
        if (stopped()) {
            free(bb);
            return UAVRL_STOPPED;
        }
        for (int64_t l = L - 1; l >= 0; l--) {
            const int64_t S = sizes[l], K = (T + S - 1) / S, Kp = kpad[l], m = l + 1 < L ? S / sizes[l + 1] : 0;
            float *f = o + soff[l] + n * SREC * Kp;
            for (int64_t k = 0; k < K; k++) {
                double lx, hx, ly, hy;
                if (m == 0) { /* the samples; one that is not finite makes the box everything */
                    const int64_t t0 = k * S, t1 = t0 + S < T ? t0 + S : T;
                    lx = ly = INFINITY;
                    hx = hy = -INFINITY;
                    int finite = 1;
                    for (int64_t t = t0; t < t1; t++) {
                        const double x = u[2 * t], y = u[2 * t + 1];
                        finite &= fabs(x) <= DBL_MAX && fabs(y) <= DBL_MAX;
                        lx = x < lx ? x : lx;
                        hx = x > hx ? x : hx;
                        ly = y < ly ? y : ly;
                        hy = y > hy ? y : hy;
                    }
                    if (!finite)
                        lx = ly = -INFINITY, hx = hy = INFINITY;
                } else { /* children k m .. k m + m - 1 (fewer at the tail), read before bb[k] is written */
                    children_box(bb, k * m, k * m + m < K_child ? k * m + m : K_child, &lx, &hx, &ly, &hy);
                }
                bb[4 * k] = lx, bb[4 * k + 1] = hx, bb[4 * k + 2] = ly, bb[4 * k + 3] = hy;
                const double cx = 0.5 * lx + 0.5 * hx, cy = 0.5 * ly + 0.5 * hy; /* NaN for an infinite box */
                float fx = (float)cx, fy = (float)cy, wx = INFINITY, wy = INFINITY;
                if (fabs(cx) <= 1e11 && fabs(cy) <= 1e11) {
                    const double ex = hx - fx > fx - lx ? hx - fx : fx - lx, ey = hy - fy > fy - ly ? hy - fy : fy - ly;
                    wx = float_up((ex + (fabs((double)fx) + x_max) * BOX_MARGIN) * BOX_WIDEN);
                    wy = float_up((ey + (fabs((double)fy) + y_max) * BOX_MARGIN) * BOX_WIDEN);
                } else
                    fx = fy = 0.0f;
                f[SX * Kp + k] = fx;
                f[SY * Kp + k] = fy;
                f[SWX * Kp + k] = wx;
                f[SWY * Kp + k] = wy;
            }
            for (int64_t k = K; k < Kp; k++)
                for (int i = 0; i < SREC; i++)
                    f[i * Kp + k] = 0.0f;
            K_child = K;
        }
    }
    free(bb);
    return 0;
}

/* For flat (design, point) indices q in [lo, hi): covered count and longest outage run under the
 * SINR rule (wrapped when wrap != 0); work[0] += bound tests, work[2] += samples computed.
 * soa: the bounds per design (per_design floats each), soff / kpad: each level's offset in it and
 * its block count padded to SINR_LANES; channel: (N,) labels. Returns 0, -1 for bad sizes, -2 out
 * of memory, or UAVRL_STOPPED (read once per top block). */
int uavrl_sinr_stats(const double *xy, const float *soa, int64_t per_design, const int64_t *sizes,
                     const int64_t *soff, const int64_t *kpad, int64_t L, const double *points, int64_t P,
                     int64_t N, int64_t T, double g0, double h2, double gamma, double radius_sq,
                     const int64_t *channel, const int64_t *smates, const int32_t *bmates, const int64_t *boff,
                     const double *pmax, int wrap, int64_t lo, int64_t hi, int32_t *count_out, int32_t *longest_out, int64_t *work)
{
    if (N > UAVRL_MAX_UAVS || N < 1 || L < 1)
        return -1;
    int64_t mates[UAVRL_MAX_UAVS];
    for (int64_t a = 0; a < N; a++) {
        uint64_t m = 0;
        for (int64_t b = 0; b < N; b++)
            if (b != a && channel[b] == channel[a])
                m |= (uint64_t)1 << b;
        mates[a] = (int64_t)m;
    }
    if (L > 64)
        return -1;
    int64_t nblk[64], fan[64];
    for (int64_t l = 0; l < L; l++) {
        nblk[l] = (T + sizes[l] - 1) / sizes[l];
        fan[l] = l + 1 < L ? sizes[l] / sizes[l + 1] : 0;
    }
    const int64_t K0 = nblk[0], S0 = sizes[0];
    const int ok = float_bounds_ok(g0, h2, gamma, radius_sq);
    /* the bounds' constants, rounded to float once: h2, g0 (1 -+ WIDEN_S), gamma (1 +- FLOAT_SLACK),
     * R^2 (1 -+ WIDEN_S), 1 + gamma (each product rounded as the widening's margin allows) */
    const float w0[8] = {(float)h2, (float)g0 * (1.0f - WIDEN_S), (float)g0 * (1.0f + WIDEN_S),
                          (float)gamma * (1.0f + FLOAT_SLACK), (float)gamma * (1.0f - FLOAT_SLACK),
                          (float)radius_sq * (1.0f - WIDEN_S), (float)radius_sq * (1.0f + WIDEN_S), (float)(1.0 + gamma)};
    int full = !smates && N > 1;
    for (int64_t a = 1; a < N; a++)
        full &= channel[a] == channel[0];
    /* the range's points of one design at a time; they walk each top block in turn, so its samples
     * and table entries stay in cache while they do (the top blocks' verdicts come first, for all) */
    for (int64_t q0 = lo; q0 < hi;) {
        const int64_t b = q0 / P, q1 = (b + 1) * P < hi ? (b + 1) * P : hi, np = q1 - q0;
        SinrWalk *ws = malloc(sizeof(SinrWalk) * (size_t)np);
        unsigned char *verdict = malloc((size_t)(np * K0));
        if (!ws || !verdict) {
            free(ws);
            free(verdict);
            return -2;
        }
        for (int64_t i = 0; i < np; i++) {
            const int64_t p = (q0 + i) % P;
            const double x = points[2 * p], y = points[2 * p + 1];
            const int near = ok && fabs(x) <= 1e11 && fabs(y) <= 1e11 && fabs(x) <= pmax[0] && fabs(y) <= pmax[1];
            const SinrWalk w = {xy + b * N * T * 2, soa + b * per_design, sizes, soff, kpad, nblk, fan, N, T, L, x, y, g0, h2,
                                gamma, radius_sq, mates, channel, smates ? smates + b * T * N : NULL,
                                bmates ? bmates + b * boff[L] : NULL, boff, near, full, (float)x, (float)y,
                                w0[0], w0[1], w0[2], w0[3], w0[4], w0[5],
                                w0[6], w0[7], {0, -1, -1, 0}, 0, 0};
            ws[i] = w;
            for (int64_t g = 0; g < K0; g += BOUND_LANES) {
                if (g % (BOUND_LANES * UAVRL_STOP_EVERY) == 0 && stopped()) {
                    free(ws);
                    free(verdict);
                    return UAVRL_STOPPED;
                }
                unsigned in, mixed;
                sinr_bounds(&ws[i], 0, g, K0, &in, &mixed);
                for (int64_t k = g; k < K0 && k < g + BOUND_LANES; k++)
                    verdict[i * K0 + k] = in >> (k - g) & 1 ? IN : mixed >> (k - g) & 1 ? MIXED : OUT;
            }
        }
        for (int64_t k = 0; k < K0; k++) {
            if (stopped()) {
                free(ws);
                free(verdict);
                return UAVRL_STOPPED;
            }
            const int64_t t0 = k * S0, t1 = t0 + S0 < T ? t0 + S0 : T;
            for (int64_t i = 0; i < np; i++) {
                const int v = verdict[i * K0 + k];
                if (v == IN)
                    cover(&ws[i].runs, t0, t1 - 1);
                else if (v == MIXED && L > 1) {
                    const int64_t m = fan[0], c1 = (k + 1) * m;
                    sinr_walk(&ws[i], 1, k * m, c1 < nblk[1] ? c1 : nblk[1]);
                } else if (v == MIXED)
                    sinr_leaf(&ws[i], t0, t1);
            }
        }
        for (int64_t i = 0; i < np; i++) {
            finish(&ws[i].runs, T, wrap, &count_out[q0 + i], &longest_out[q0 + i]);
            work[0] += ws[i].bound_tests;
            work[2] += ws[i].sample_tests;
        }
        free(ws);
        free(verdict);
        q0 = q1;
    }
    return 0;
}

/* uavrl_outage_stats (sinr NULL; indices over (design, tile) pairs) or uavrl_sinr_stats (sinr =
 * {g0, h2, gamma}, channel; indices over (design, point) pairs, n_tiles = P) over [0, total) flat
 * indices on `threads` POSIX threads that take `grain` indices at a time from a shared counter (costly points cluster near the coverage
 * edge, so a fixed split would leave a thread idle). work[0..2] as in uavrl_outage_stats.
 * Returns 0, or the first non-zero code of a range (-3: a thread could not be started; UAVRL_STOPPED:
 * a stop was requested, and every thread leaves at its next top block). */
#include <pthread.h>

typedef struct {
    const double *xy, *tab, *points;
    const int64_t *sizes, *offset, *tile_start;
    int64_t per_design, L, n_tiles, N, T, total, grain;
    double radius_sq;
    int wrap;
    const double *sinr;      /* NULL: the disk rule over (design, tile) pairs; else {g0, h2, gamma, x_max, y_max} */
    const int64_t *channel;  /* the SINR rule's channels, over (design, point) pairs (n_tiles = P) */
    const int64_t *smates;   /* NULL, or per (design, sample, UAV) the mates at that sample */
    const int32_t *bmates;        /* with smates: per design, level, UAV and block their union and intersection */
    const int64_t *boff;
    const int64_t *kpad;     /* the SINR rule: tab is the (level, UAV, field, block) table, kpad its padded block counts */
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
        const int code = s->sinr
            ? uavrl_sinr_stats(s->xy, (const float *)s->tab, s->per_design, s->sizes, s->offset, s->kpad, s->L, s->points, s->n_tiles, s->N,
                               s->T, s->sinr[0], s->sinr[1], s->sinr[2], s->radius_sq, s->channel, s->smates,
                               s->bmates, s->boff, s->sinr + 3, s->wrap, lo, hi, s->count_out, s->longest_out, work)
            : uavrl_outage_stats(s->xy, s->tab, s->per_design, s->sizes, s->offset, s->L, s->points,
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
                               int64_t grain, int threads, const double *sinr, const int64_t *channel,
                               const int64_t *smates, const int32_t *bmates, const int64_t *boff,
                               const int64_t *kpad, int32_t *count_out, int32_t *longest_out, int64_t *work)
{
    Shared s = {xy, tab, points, sizes, offset, tile_start, per_design, L, n_tiles, N, T, total,
                grain < 1 ? 1 : grain, radius_sq, wrap, sinr, channel, smates, bmates, boff, kpad, count_out, longest_out, 0, 0,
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
