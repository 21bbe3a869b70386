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
 * with RBFNET_MAP_ONLY defined: the free run and the FMU share this one function, and the steady
 * solve below. */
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

/* F(y) = map([y, ..., y], [us, ..., us]): the map at a steady past, us (m) standardised inputs. */
static void rbfnet_steady_map(long p, long n, long lead, long m, long ry, long ru, long K, const double *us,
                              const double *y, const double *c, const double *w, const double *W,
                              const double *L, const double *bias, double *x, double *s, double *d, double *out)
{
    const long ny = n * p, D = ny + (n + lead) * m;
    for (long j = 0; j < n; j++) memcpy(x + j * p, y, sizeof(double) * (size_t)p);
    for (long j = 0; j < n + lead; j++) memcpy(x + ny + j * m, us, sizeof(double) * (size_t)m);
    rbfnet_map(p, ny, ry, ru, K, D, x, c, w, W, L, bias, INFINITY, s, d, out);
}

/* The steady outputs y (p) at inputs us (m, standardised): the fixed point of F, as
 * rbfnet.narx.FixedPoint (the reference, and the exported step's) solves it: 10 plain iterations
 * from 0, then Newton on g = F(y) - y with a central-difference Jacobian (h = 1e-6), at most
 * `iterations` steps, to max |g| < tol; a singular Jacobian takes the plain step y <- F(y).
 * Work: x (D), s (ry + ru), d (K), t (p (p + 6)). The loaded ROM (rbfnet_steady below) and the
 * FMU (rbfnet/fmu.c) share this one function. */
static void rbfnet_steady_one(long p, long n, long lead, long m, long ry, long ru, long K, const double *us,
                              const double *c, const double *w, const double *W, const double *L,
                              const double *bias, long iterations, double tol, double *x, double *s,
                              double *d, double *t, double *y)
{
    double *g = t, *f = t + p, *fp = t + 2 * p, *fm = t + 3 * p, *probe = t + 4 * p;
    double *J = t + 5 * p; /* (p, p + 1) row-major: the Jacobian beside -g's column */
    const double h = 1e-6;
    const long P1 = p + 1;
    for (long q = 0; q < p; q++) y[q] = 0.0;
    for (int it = 0; it < 10; it++) {
        rbfnet_steady_map(p, n, lead, m, ry, ru, K, us, y, c, w, W, L, bias, x, s, d, f);
        memcpy(y, f, sizeof(double) * (size_t)p);
    }
    for (long it = 0; it < iterations; it++) {
        double gmax = 0.0;
        int finite = 1;
        rbfnet_steady_map(p, n, lead, m, ry, ru, K, us, y, c, w, W, L, bias, x, s, d, f);
        for (long q = 0; q < p; q++) {
            g[q] = f[q] - y[q];
            if (!isfinite(g[q])) finite = 0;
            if (fabs(g[q]) > gmax) gmax = fabs(g[q]);
        }
        if (!finite || gmax < tol) break;
        for (long q = 0; q < p; q++) { /* column q: dg_i / dy_q */
            memcpy(probe, y, sizeof(double) * (size_t)p);
            probe[q] = y[q] + h;
            rbfnet_steady_map(p, n, lead, m, ry, ru, K, us, probe, c, w, W, L, bias, x, s, d, fp);
            probe[q] = y[q] - h;
            rbfnet_steady_map(p, n, lead, m, ry, ru, K, us, probe, c, w, W, L, bias, x, s, d, fm);
            for (long i = 0; i < p; i++) J[i * P1 + q] = (fp[i] - fm[i]) / (2 * h) - (i == q ? 1.0 : 0.0);
        }
        for (long i = 0; i < p; i++) J[i * P1 + p] = g[i];
        /* Gauss-Jordan with partial pivoting */
        int singular = 0;
        for (long col = 0; col < p && !singular; col++) {
            long piv = col;
            for (long i = col + 1; i < p; i++)
                if (fabs(J[i * P1 + col]) > fabs(J[piv * P1 + col])) piv = i;
            if (J[piv * P1 + col] == 0.0 || !isfinite(J[piv * P1 + col])) { singular = 1; break; }
            if (piv != col)
                for (long j = 0; j <= p; j++) {
                    double tmp = J[col * P1 + j];
                    J[col * P1 + j] = J[piv * P1 + j];
                    J[piv * P1 + j] = tmp;
                }
            for (long i = 0; i < p; i++) {
                if (i == col) continue;
                const double fct = J[i * P1 + col] / J[col * P1 + col];
                for (long j = col; j <= p; j++) J[i * P1 + j] -= fct * J[col * P1 + j];
            }
        }
        for (long q = 0; q < p; q++) y[q] = singular ? y[q] + g[q] : y[q] - J[q * P1 + p] / J[q * P1 + q];
    }
}

#ifndef RBFNET_MAP_ONLY
int rbfnet_kernel_version(void) { return 3; }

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
/* The steady outputs y (B, p) at inputs us (B, m) of B maneuvers (rbfnet_steady_one each). */
int rbfnet_steady(long B, long m, long p, long n, long lead, long ry, long ru, long K, const double *us,
                  const double *c, const double *w, const double *W, const double *L, const double *bias,
                  long iterations, double tol, double *y)
{
    const long D = n * p + (n + lead) * m;
    double *x = malloc(sizeof(double) * (size_t)D);
    double *s = malloc(sizeof(double) * (size_t)(ry + ru + 1));
    double *d = malloc(sizeof(double) * (size_t)K);
    double *t = malloc(sizeof(double) * (size_t)(p * (p + 6)));
    if (!x || !s || !d || !t) { free(x); free(s); free(d); free(t); return 1; }
    for (long b = 0; b < B; b++)
        rbfnet_steady_one(p, n, lead, m, ry, ru, K, us + b * m, c, w, W, L, bias, iterations, tol, x, s, d, t,
                          y + b * p);
    free(x); free(s); free(d); free(t);
    return 0;
}
#endif /* RBFNET_MAP_ONLY */
