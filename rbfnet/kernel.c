/* Closed-loop rollout of the NARX map, one compiled loop per maneuver (see rbfnet/kernel.py).
 *
 * For maneuver b and step k = 0 ... S-1 it predicts out[b, k+1] from the regressor
 *
 *     x_k = [ y[k], ..., y[k-n+1],  u[k+lead], ..., u[k-n+1] ]        (newest first, D entries)
 *
 * where u is the padded input sequence (n - 1 copies of u[0] in front, so padded row q holds the
 * unpadded u[q - (n - 1)] and u[k+lead] ... u[k-n+1] are padded rows k+n-1+lead ... k), and the
 * first n outputs are the steady start y[0]. The map is
 *
 *     y[k+1]_q = b_q + sum_i W[q, i] exp(-d_i) + sum_j L[q, j] x_j,
 *     d_i = sum_{j in s} w[j, i] (x_j - c[j, i])^2,
 *
 * s = the first ry output entries and the first ru input entries of x (the RBF part). The distance
 * is summed directly, not expanded into |x|^2 - 2 c.x + |c|^2, so nothing cancels.
 *
 * Arrays are C-contiguous float64: u (B, T + n - 1, m), y0 (B, p), c and w (ry + ru, K) (transposed
 * so that the inner loop over centres is contiguous), W (p, K), L (p, D), bias (p), out (B, S + 1, p).
 * A maneuver whose output leaves |y| <= bound stops there; bad[b] is that step (the index into
 * out), or -1. NaN is caught by the caller's check of out (this file may be built with
 * -ffast-math, under which NaN tests are not reliable).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* One step of the map: y (p) from the regressor x (D, as above); s (ry + ru) and d (K) are work
 * arrays. Returns whether some |y_q| > bound. The FMU export (rbfnet/fmu.c) includes this file
 * with RBFNET_MAP_ONLY defined: the free run and the FMU share this one function. */
static int rbfnet_map(long p, long ny, long ry, long ru, long K, long D, const double *x, const double *c,
                      const double *w, const double *W, const double *L, const double *bias, double bound,
                      double *s, double *d, double *y)
{
    const long Dr = ry + ru;
    for (long j = 0; j < ry; j++) s[j] = x[j];
    for (long j = 0; j < ru; j++) s[ry + j] = x[ny + j];
    for (long i = 0; i < K; i++) d[i] = 0.0;
    for (long j = 0; j < Dr; j++) {
        const double sj = s[j], *cj = c + j * K, *wj = w + j * K;
        for (long i = 0; i < K; i++) {
            const double t = sj - cj[i];
            d[i] += wj[i] * t * t;
        }
    }
    for (long i = 0; i < K; i++) d[i] = exp(-d[i]);
    int out_of_bound = 0;
    for (long q = 0; q < p; q++) {
        double acc = bias[q];
        const double *Wq = W + q * K, *Lq = L + q * D;
        for (long i = 0; i < K; i++) acc += Wq[i] * d[i];
        for (long j = 0; j < D; j++) acc += Lq[j] * x[j];
        y[q] = acc;
        if (fabs(acc) > bound) out_of_bound = 1;
    }
    return out_of_bound;
}

#ifndef RBFNET_MAP_ONLY
int rbfnet_kernel_version(void) { return 2; }

int rbfnet_rollout(long B, long S, long m, long p, long n, long lead, long ry, long ru, long K,
                   const double *u, const double *y0, const double *c, const double *w,
                   const double *W, const double *L, const double *bias, double bound,
                   double *out, long *bad)
{
    const long T_pad = S + 1 + n - 1;          /* padded input rows */
    const long ny = n * p, nu = (n + lead) * m, D = ny + nu, Dr = ry + ru;
    double *x = malloc(sizeof(double) * (size_t)D);
    double *d = malloc(sizeof(double) * (size_t)K);
    double *s = malloc(sizeof(double) * (size_t)Dr);
    if (!x || !d || !s) { free(x); free(d); free(s); return 1; }
    for (long b = 0; b < B; b++) {
        const double *ub = u + b * T_pad * m;
        double *ob = out + b * (S + 1) * p;
        bad[b] = -1;
        memcpy(ob, y0 + b * p, sizeof(double) * (size_t)p);
        for (long j = 0; j < n; j++)           /* the steady past: every output lag is y[0] */
            memcpy(x + j * p, y0 + b * p, sizeof(double) * (size_t)p);
        for (long k = 0; k < S; k++) {
            /* input lags, newest first: x[ny + j m ...] = padded row k + n - 1 + lead - j */
            for (long j = 0; j < n + lead; j++)
                memcpy(x + ny + j * m, ub + (k + n - 1 + lead - j) * m, sizeof(double) * (size_t)m);
            double *yk = ob + (k + 1) * p;
            if (rbfnet_map(p, ny, ry, ru, K, D, x, c, w, W, L, bias, bound, s, d, yk)) {
                bad[b] = k + 1;
                break;
            }
            memmove(x + p, x, sizeof(double) * (size_t)(ny - p));   /* shift in the newest output */
            memcpy(x, yk, sizeof(double) * (size_t)p);
        }
    }
    free(x); free(d); free(s);
    return 0;
}
#endif /* RBFNET_MAP_ONLY */
