/* Coverage run statistics per (design, ground point), exact at the sample level.
 *
 * Built on first use by uavrl/physics/native/__init__.py with the system C compiler
 * (-O3 -ffp-contract=off: no fused multiply-add, so d^2 is rounded exactly as the NumPy
 * brute force in tests/reference.py rounds it).
 *
 * Layout: xy is (B, N, T, 2) float64 in m, points (P, 2) float64 in m, all C-contiguous.
 *
 * Skipping: c[b, n, t] is the path length of UAV n of design b through its sampled positions up
 * to sample t. If a point is at distance d from the UAV at sample t, with margin m = |d - R|,
 * then for every j with c[t + j] - c[t] <= m - eps the distance at sample t + j is still on the
 * same side of R by at least eps (triangle inequality), so that UAV's covered/uncovered status
 * cannot change. eps
 * (1e-6 R, ~3 mm) is far above the float64 rounding of d^2 (~1e-16 relative), so the skipped
 * samples would have given the same answer under the brute force's own test d^2 <= R^2.
 * A point is covered while any UAV covers it; only when none does are the other UAVs
 * (lazily) re-tested. */
#include <math.h>
#include <stdint.h>

#define UAVRL_MAX_UAVS 256

/* c[k, t] for each of the BN (design, UAV) rows: path length in m through the sampled positions
 * from sample 0 to t (each step rounded up), so |u(t + j) - u(t)| <= c[t + j] - c[t]. */
void uavrl_path_lengths(const double *xy, int64_t BN, int64_t T, double *c, double *smax)
{
    for (int64_t k = 0; k < BN; k++) {
        const double *u = xy + k * T * 2;
        double *ck = c + k * T, acc = 0.0, m = 0.0;
        ck[0] = 0.0;
        for (int64_t t = 1; t < T; t++) {
            double dx = u[2 * t] - u[2 * t - 2], dy = u[2 * t + 1] - u[2 * t - 1];
            double step = sqrt(dx * dx + dy * dy) * (1.0 + 1e-9) + 1e-12;
            acc += step;
            ck[t] = acc;
            m = step > m ? step : m;
        }
        smax[k] = m * (1.0 + 1e-9);
    }
}

/* A j in [0, T - 1 - t] with c[t + j] - c[t] <= budget (budget > 0): samples in which the UAV
 * surely cannot use up a margin of ``budget`` m. Not always the largest such j (any one is
 * correct; larger ones skip more): budget / smax (smax >= every step) needs no look-up; where the
 * local speed promises clearly more, that guess is checked against c and stepped down. */
static int64_t safe_jump(const double *c, double smax, int64_t t, int64_t T, double budget)
{
    const double c0 = c[t];
    const int64_t room = T - 1 - t;
    if (!(smax > 0.0)) /* never moves */
        return room;
    const double sure = budget / smax;
    if (sure >= (double)room)
        return room;
    const int64_t js = (int64_t)sure;
    const double step = c[t + 1] - c0;
    if (step * 1.25 >= smax) /* moving near top speed: the sure jump is nearly the best */
        return js;
    const double g = budget / step;
    int64_t j = g >= (double)room ? room : (int64_t)g;
    for (double used; j > js && (used = c[t + j] - c0) > budget;) { /* secant step down */
        const int64_t k = (int64_t)((double)j * (budget / used));
        j = k < j ? k : j - 1;
    }
    return j > js ? j : js;
}

/* For flat (design, point) indices q in [lo, hi): covered sample count and longest outage run
 * in samples (wrapped around the end when wrap != 0). Returns 0, or -1 if N is too large. */
int uavrl_outage_stats(const double *xy, const double *points, const double *c,
                       const double *smax, int64_t N,
                       int64_t T, int64_t P, double radius_sq, int wrap, int64_t lo, int64_t hi,
                       int32_t *count_out, int32_t *longest_out)
{
    if (N > UAVRL_MAX_UAVS)
        return -1;
    const double R = sqrt(radius_sq), eps = 1e-6 * R + 1e-9;
    int64_t until[UAVRL_MAX_UAVS]; /* status of UAV n known through this sample */
    char cov[UAVRL_MAX_UAVS];
    for (int64_t q = lo; q < hi; q++) {
        const int64_t b = q / P, p = q % P;
        const double *U = xy + b * N * T * 2, *C = c + b * N * T, *SM = smax + b * N;
        const double px = points[2 * p], py = points[2 * p + 1];
        for (int64_t n = 0; n < N; n++) {
            until[n] = -1;
            cov[n] = 0;
        }
        int64_t t = 0, count = 0, first = -1, last = -1, longest = 0;
        while (t < T) {
            int64_t cu = -1; /* covered through sample cu */
            for (int64_t n = 0; n < N; n++) {
                const int64_t v = until[n];
                cu = (cov[n] && v > cu) ? v : cu;
            }
            if (cu < t) {
                cu = -1;
                int64_t mu = T; /* every UAV uncovered through mu */
                for (int64_t n = 0; n < N; n++) {
                    if (until[n] < t) {
                        const double *u = U + (n * T + t) * 2;
                        const double dx = px - u[0], dy = py - u[1];
                        const double d2 = dx * dx + dy * dy;
                        const double d = sqrt(d2);
                        const int hit = d2 <= radius_sq;
                        const double budget = (hit ? R - d : d - R) - eps;
                        until[n] = !(budget > 0.0) ? t : t + safe_jump(C + n * T, SM[n], t, T, budget);
                        cov[n] = (char)hit;
                        if (hit) {
                            cu = until[n];
                            break;
                        }
                    }
                    mu = until[n] < mu ? until[n] : mu;
                }
                if (cu < 0) {
                    t = mu + 1;
                    continue;
                }
            }
            if (cu >= T)
                cu = T - 1;
            if (first < 0)
                first = t;
            else if (t - last - 1 > longest)
                longest = t - last - 1;
            count += cu - t + 1;
            last = cu;
            t = cu + 1;
        }
        if (first < 0)
            longest = T;
        else if (wrap) {
            if (first + (T - 1 - last) > longest)
                longest = first + (T - 1 - last);
        } else {
            if (first > longest)
                longest = first;
            if (T - 1 - last > longest)
                longest = T - 1 - last;
        }
        count_out[q] = (int32_t)count;
        longest_out[q] = (int32_t)longest;
    }
    return 0;
}
