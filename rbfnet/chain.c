/* rbfnet's causal Leishman-Beddoes chain in C: the hidden states of a ROM with model.states.
 *
 * rbfnet.chain.BeddoesStep in C, one motion. Included by fmu.c (the FMU's chain) and compiled on
 * its own by rbfnet.chain (the whole-motion run rom.predict takes, rbfnet_bl_run below), each time
 * after formulas.h (rbfnet.ccode: rbfnet_quarter_chord and rbfnet_rate_34, generated from
 * rbfnet/aero/model.py). No -ffast-math: the chain's thresholds must see the Python chain's values. */

/* ---- the chain ----------------------------------------------------------------------------
 * rbfnet.chain.BeddoesStep in C, one motion; its constants k[] in the order of rbfnet.chain.CONSTANTS
 * and its state s[BL_STATE] in that of rbfnet.chain's docstring. Returns out[BL_OUT]: f'', min(tau_v, cap),
 * CN_v, f', CN' (the order of rbfnet.inputs.STATE_CHANNELS; a state model reads a leading run). */
enum {
    BL_E1, BL_G1, BL_E2, BL_G2, BL_EA, BL_GA, BL_EQ, BL_GQ, BL_EP, BL_GP, BL_CNA, BL_ALPHA0, BL_CN1, BL_DA1,
    BL_DAL, BL_S1, BL_S2, BL_WSTART, BL_WSPAN, BL_DS, BL_TVL, BL_STSH, BL_CAP, BL_INVM, BL_V, BL_CHORD,
    BL_PIVOT, BL_EF, BL_GF = BL_EF + 7, BL_EV = BL_GF + 7, BL_GV = BL_EV + 4, BL_N = BL_GV + 4
};
#define BL_STATE 15
#define BL_OUT 5

/* the static separation point f' at d = |alpha_f - alpha0| with break a1 (rad, from alpha0) */
static double bl_f(const double *k, double d, double a1)
{
    return d <= a1 ? 1.0 - 0.3 * exp(fmin(d - a1, 0.0) / k[BL_S1]) : 0.04 + 0.66 * exp(fmin(a1 - d, 0.0) / k[BL_S2]);
}

static double bl_cv(double c, double f2)
{
    const double kn = 0.5 * (1.0 + sqrt(f2));
    return c * (1.0 - kn * kn);
}

/* one sample: s the state at the previous one (NULL: steady start at this one), ns the next */
static void bl_step(const double *k, const double *s, double th, double thd, double atan_hv, double hd, double thdd,
                    double hdd, double *out, double *ns)
{
    double ang[3]; /* alpha_c4, q, alpha_34 (formulas.h) */
    rbfnet_quarter_chord(th, thd, -atan_hv, k[BL_V], k[BL_CHORD], k[BL_PIVOT], ang);
    const double ac4 = ang[0], q = ang[1], a34 = ang[2];
    const double a0 = k[BL_ALPHA0], cna = k[BL_CNA], tvl = k[BL_TVL];
    if (!s) {
        /* in equilibrium alpha_E = alpha_34, the impulsive terms and the pressure lag are zero */
        const double c = cna * (a34 - a0);
        const double fp = bl_f(k, fabs(c / cna + a0 - a0), k[BL_DA1]);
        const double tau = fabs(c) > k[BL_CN1] ? k[BL_DS] : 0.0;
        const double init[BL_STATE] = {0, 0, 0, 0, 0, a34, ac4, q, c, fp, fp, 0, tau, 0, bl_cv(c, fp)};
        memcpy(ns, init, sizeof init);
        out[0] = fp, out[1] = fmin(tau, k[BL_CAP]), out[2] = 0.0, out[3] = fp, out[4] = c;
        return;
    }
    const double x1 = k[BL_E1] * s[0] + k[BL_G1] * (a34 - s[5]);
    const double x2 = k[BL_E2] * s[1] + k[BL_G2] * (a34 - s[5]);
    const double alpha_e = a34 - x1 - x2;
    const double d_a = k[BL_EA] * s[2] + k[BL_GA] * (ac4 - s[6]);
    const double d_q = k[BL_EQ] * s[3] + k[BL_GQ] * (q - s[7]);
    const double cn_pot = cna * (alpha_e - a0) + (4.0 * k[BL_INVM] * d_a + d_q * k[BL_INVM]);
    const double d_p = k[BL_EP] * s[4] + k[BL_GP] * (cn_pot - s[8]);
    const double cn_prime = cn_pot - d_p;
    const double d = fabs(cn_prime / cna + a0 - a0);
    /* moving back toward alpha0, with d alpha_34 / dt from the motion (rbfnet.aero.model.rate_34) */
    const double rate = rbfnet_rate_34(thd, thdd, hd, hdd, k[BL_V], k[BL_CHORD], k[BL_PIVOT]);
    const int tw = (a34 - a0) * rate < 0.0;
    const int le = fabs(cn_prime) > k[BL_CN1];
    const double c = cna * (alpha_e - a0);
    const double f_prev = s[9], fpp = s[10];
    double tau = s[12];
    double w = (k[BL_WSTART] - fpp) / k[BL_WSPAN];
    w = w < 0.0 ? 0.0 : (w > 1.0 ? 1.0 : w);
    const double fp = bl_f(k, d, k[BL_DA1] - k[BL_DAL] * (tw ? w : 0.0));
    int kk;
    if (fp < fpp)
        kk = tw ? 3 : (le ? (fpp <= 0.7 ? 1 : 2) : 0);
    else
        kk = (tau > 0.0 && tau <= tvl) ? 4 : (tw ? 5 : 6);
    const double d_f = k[BL_EF + kk] * s[11] + k[BL_GF + kk] * (fp - f_prev);
    double f2 = fp - d_f;
    f2 = f2 < 0.0 ? 0.0 : (f2 > 1.0 ? 1.0 : f2);
    tau = (le || (tau > 0.0 && tau < 2.0 * tvl)) ? tau + k[BL_DS] : 0.0;
    if (le && tau > tvl + 2.0 * (1.0 - f2) / k[BL_STSH]) tau = 0.0; /* shed the next vortex */
    const double cv = bl_cv(c, f2);
    const int wake = tau > tvl;
    const int j = 2 * wake + tw;
    double cnv = k[BL_EV + j] * s[13] + ((tau > 0.0 && !wake) ? k[BL_GV + j] * (cv - s[14]) : 0.0);
    if (cnv * c < 0.0) cnv = 0.0;
    const double next[BL_STATE] = {x1, x2, d_a, d_q, d_p, a34, ac4, q, cn_pot, fp, f2, d_f, tau, cnv, cv};
    memcpy(ns, next, sizeof next);
    out[0] = f2, out[1] = fmin(tau, k[BL_CAP]), out[2] = cnv, out[3] = fp, out[4] = cn_prime;
}

/* A whole motion from steady flow at its first sample: mo (T, 6) rows theta rad, theta_dot rad/s,
 * h m, h_dot m/s, theta_ddot rad/s^2, h_ddot m/s^2; out (T, BL_OUT) as bl_step's. The
 * constants k[] are those of a chain at the motion's sample interval. Returns 0. */
int rbfnet_bl_run(const double *k, long T, const double *mo, double *out)
{
    double s[BL_STATE], ns[BL_STATE];
    for (long t = 0; t < T; t++) {
        const double *r = mo + 6 * t;
        bl_step(k, t ? s : NULL, r[0], r[1], atan(r[3] / k[BL_V]), r[3], r[4], r[5], out + BL_OUT * t, ns);
        memcpy(s, ns, sizeof s);
    }
    return 0;
}

/* One sample, for a stepper: mo[6] the motion at it (as rbfnet_bl_run's rows), s the state at the
 * previous sample (start != 0: the steady start at this one, s unread); out[BL_OUT] the states there, ns
 * the next state (it may be s). Returns 0. */
int rbfnet_bl_one(const double *k, long start, const double *s, const double *mo, double *out, double *ns)
{
    double next[BL_STATE];
    bl_step(k, start ? NULL : s, mo[0], mo[1], atan(mo[3] / k[BL_V]), mo[3], mo[4], mo[5], out, next);
    memcpy(ns, next, sizeof next);
    return 0;
}
