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
 * yet ruled out; at the last level each sample is tested exactly (d^2 <= R^2). */
#include <math.h>
#include <stdint.h>

#define UAVRL_MAX_UAVS 64 /* UAV sets are bit masks */

enum { CX, CY, INNER, OUTER, REC };

/* Fills the table for nd designs: for level l, tab + offsets[l] * nd... is (nd, K_l, N, REC)
 * with K_l = ceil(T / sizes[l]) blocks; offsets[l] counts doubles per design before level l. */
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
                    for (int64_t t = t0; t < t1; t++) {
                        const double dx = u[2 * t] - cx, dy = u[2 * t + 1] - cy, d2 = dx * dx + dy * dy;
                        m = d2 > m ? d2 : m;
                    }
                    const double r = sqrt(m) * (1.0 + 1e-9) + 1e-9, in = R - r - eps, ou = R + r + eps;
                    double *e = out + (k * N + n) * REC;
                    e[CX] = cx;
                    e[CY] = cy;
                    e[INNER] = in > 0.0 ? in * in : -1.0;
                    e[OUTER] = ou * ou;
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
            if (dx * dx + dy * dy <= w->radius_sq) {
                cover(w, t, t);
                break;
            }
        }
}

/* For flat (design, point) indices q in [lo, hi): covered sample count and longest outage run
 * in samples (wrapped around the end when wrap != 0). Returns 0, or -1 if N is too large. */
int uavrl_outage_stats(const double *xy, const double *tab, int64_t per_design, const int64_t *sizes,
                       const int64_t *offset, int64_t L, const double *points, int64_t N, int64_t T,
                       int64_t P, double radius_sq, int wrap, int64_t lo, int64_t hi,
                       int32_t *count_out, int32_t *longest_out)
{
    if (N > UAVRL_MAX_UAVS || N < 1 || L < 1)
        return -1;
    const uint64_t all = N == 64 ? ~(uint64_t)0 : (((uint64_t)1 << N) - 1);
    const int64_t K0 = (T + sizes[0] - 1) / sizes[0];
    for (int64_t q = lo; q < hi; q++) {
        const int64_t b = q / P, p = q % P;
        Walk w = {xy + b * N * T * 2, tab + b * per_design, sizes, offset, N, T, L,
                  points[2 * p], points[2 * p + 1], radius_sq, 0, -1, -1, 0};
        for (int64_t k = 0; k < K0; k++)
            walk(&w, 0, k, all);
        int64_t longest = w.longest;
        if (w.first < 0)
            longest = T;
        else if (wrap) {
            if (w.first + (T - 1 - w.last) > longest)
                longest = w.first + (T - 1 - w.last);
        } else {
            if (w.first > longest)
                longest = w.first;
            if (T - 1 - w.last > longest)
                longest = T - 1 - w.last;
        }
        count_out[q] = (int32_t)w.count;
        longest_out[q] = (int32_t)longest;
    }
    return 0;
}
